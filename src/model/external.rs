//! External potentials of §II: the rim wall U_rim = Σ_j C_p/[(ρ_j−R)² + z_j²]⁴ and the
//! pushing potential U_force = −(z₁+a)·G(x₁,y₁)·F with G = [(1+(x₁/ξ)²)(1+(y₁/ξ)²)]⁻¹.
//!
//! Automatic wall constant: the paper picks C_p "so that the shortest distance between the
//! lattice points and the rim is approximately the local lattice spacing in the radial
//! direction". With N_c points sharing the rim's reaction F_ref at distance s, each feels
//! 8C_p/s⁹ = F_ref/N_c, so C_p = F_ref s⁹/(8N_c), with s the radial row spacing (√3/2 of the
//! local edge length) at the rim and N_c = 2πR/(local edge length). F_ref is F in force
//! control and the measured d-cone force 300κε/R in deflection control
//! (`scene::FORCE_PER_KAPPA_EPSILON`; s ∝ (C_p/F)^{1/9}, so a wrong estimate by 10× moves
//! the gap by only 29%).

use super::geometry::V3;
use serde::Serialize;

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Wall {
    pub radius: f64,
    pub cp: f64,
}

impl Wall {
    /// Distance s of a point from the rim circle.
    #[inline]
    pub fn distance(&self, x: V3) -> f64 {
        let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
        ((rho - self.radius).powi(2) + x[2] * x[2]).sqrt()
    }

    /// Energy and gradient at one point. On the axis (ρ = 0) the radial direction is
    /// undefined; the wall's in-plane force there is C_p/R⁹-small and set to zero.
    #[inline]
    pub fn point(&self, x: V3) -> (f64, V3) {
        let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
        let dr = rho - self.radius;
        let s2 = dr * dr + x[2] * x[2];
        let s4 = s2 * s2;
        let u = self.cp / (s4 * s4);
        // dU/d(s²) = −4U/s²; ∂s²/∂x = 2(ρ−R)x/ρ, ∂s²/∂z = 2z.
        let f = -4.0 * u / s2;
        let radial = if rho > 0.0 { 2.0 * dr / rho } else { 0.0 };
        (u, [f * radial * x[0], f * radial * x[1], f * 2.0 * x[2]])
    }

    /// The radial gap ρ − R at x = a + u from the anchor a and q = a_x² + a_y² − R²
    /// computed apart: (q + 2(a_x u_x + a_y u_y) + u_x² + u_y²)/(ρ + R) has no cancellation
    /// of two terms of size R, which in f32 would round the gap to ~6e-8 R — a relative
    /// error of ~1e-5 in s and of ~1e-4 in the s⁻⁹ force at a spacing of R/100. The GPU's
    /// f32 vertex kernel uses it (shaders/vertex.wgsl).
    pub fn gap_from_anchor(&self, a: V3, q: f64, u: V3) -> f64 {
        let (x, y) = (a[0] + u[0], a[1] + u[1]);
        let rho = (x * x + y * y).sqrt();
        ((q + 2.0 * (a[0] * u[0] + a[1] * u[1])) + (u[0] * u[0] + u[1] * u[1])) / (rho + self.radius)
    }

    /// The PSD part U''(s) ∇s∇sᵀ of the wall's Hessian at one point (s: distance to the rim
    /// circle, U = C_p s⁻⁸, so U'' = 72 C_p s⁻¹⁰); the rest, U'(s)∇²s, is dropped by the
    /// Gauss–Newton preconditioner (model::hessian).
    pub fn normal_hessian(&self, x: V3) -> [[f64; 3]; 3] {
        let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
        let dr = rho - self.radius;
        let s2 = dr * dr + x[2] * x[2];
        let upp = 72.0 * self.cp / (s2 * s2 * s2 * s2 * s2);
        // ∇s·s = ((ρ−R)x/ρ, (ρ−R)y/ρ, z); U''∇s∇sᵀ = U''/s² (s∇s)(s∇s)ᵀ.
        let radial = if rho > 0.0 { dr / rho } else { 0.0 };
        let g = [radial * x[0], radial * x[1], x[2]];
        let mut h = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                h[a][b] = upp / s2 * g[a] * g[b];
            }
        }
        h
    }
}

impl Wall {
    /// The full Hessian of the wall at one point: with q = s² = (ρ−R)² + z² and U = C_p q⁻⁴,
    /// ∇²U = U_qq ∇q∇qᵀ + U_q ∇²q, ∇²q = 2[x̂x̂ᵀ + (ρ−R)/ρ (I − x̂x̂ᵀ)] in the plane and 2 along z.
    /// On the axis the in-plane part is dropped, as in [`Wall::point`].
    pub fn hessian(&self, x: V3) -> [[f64; 3]; 3] {
        let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
        let dr = rho - self.radius;
        let q = dr * dr + x[2] * x[2];
        let q2 = q * q;
        let q5 = q2 * q2 * q;
        let uq = -4.0 * self.cp / q5;
        let uqq = 20.0 * self.cp / (q5 * q);
        let mut h = [[0.0; 3]; 3];
        let (radial, n) = if rho > 0.0 { (dr / rho, [x[0] / rho, x[1] / rho]) } else { (0.0, [0.0, 0.0]) };
        let gq = [2.0 * radial * x[0], 2.0 * radial * x[1], 2.0 * x[2]];
        for a in 0..3 {
            for b in 0..3 {
                h[a][b] = uqq * gq[a] * gq[b];
            }
        }
        if rho > 0.0 {
            for a in 0..2 {
                for b in 0..2 {
                    let id = if a == b { 1.0 } else { 0.0 };
                    h[a][b] += uq * 2.0 * (n[a] * n[b] + radial * (id - n[a] * n[b]));
                }
            }
        }
        h[2][2] += uq * 2.0;
        h
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Push {
    pub force: f64,
    pub xi: f64,
    /// The offset a in −(z₁+a): the lattice spacing at the centre.
    pub offset: f64,
}

impl Push {
    #[inline]
    pub fn point(&self, x: V3) -> (f64, V3) {
        let gx = 1.0 / (1.0 + (x[0] / self.xi).powi(2));
        let gy = 1.0 / (1.0 + (x[1] / self.xi).powi(2));
        let g = gx * gy;
        let zc = x[2] + self.offset;
        // ∂G/∂x = −2x/ξ² gx² gy.
        let dgx = -2.0 * x[0] / (self.xi * self.xi) * gx * gx * gy;
        let dgy = -2.0 * x[1] / (self.xi * self.xi) * gy * gy * gx;
        (-zc * g * self.force, [-zc * dgx * self.force, -zc * dgy * self.force, -g * self.force])
    }

    /// The Hessian of the pushing potential at the centre point (g_x'' = −2/ξ² g_x² + 8x²/ξ⁴ g_x³).
    pub fn hessian(&self, x: V3) -> [[f64; 3]; 3] {
        let xi2 = self.xi * self.xi;
        let gx = 1.0 / (1.0 + x[0] * x[0] / xi2);
        let gy = 1.0 / (1.0 + x[1] * x[1] / xi2);
        let dgx = -2.0 * x[0] / xi2 * gx * gx;
        let dgy = -2.0 * x[1] / xi2 * gy * gy;
        let ddgx = -2.0 / xi2 * gx * gx + 8.0 * x[0] * x[0] / (xi2 * xi2) * gx * gx * gx;
        let ddgy = -2.0 / xi2 * gy * gy + 8.0 * x[1] * x[1] / (xi2 * xi2) * gy * gy * gy;
        let (f, zc) = (self.force, x[2] + self.offset);
        let (hxy, hxz, hyz) = (-zc * f * dgx * dgy, -f * dgx * gy, -f * gx * dgy);
        [[-zc * f * ddgx * gy, hxy, hxz], [hxy, -zc * f * gx * ddgy, hyz], [hxz, hyz, 0.0]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gap_from_the_anchor_is_the_gap() {
        let w = Wall { radius: 1.0, cp: 1e-20 };
        let a: V3 = [0.6012, -0.7901, -0.013];
        let u: V3 = [3e-4, -2e-4, 1e-5];
        let q = a[0] * a[0] + a[1] * a[1] - 1.0;
        let x = [a[0] + u[0], a[1] + u[1], a[2] + u[2]];
        let direct = (x[0] * x[0] + x[1] * x[1]).sqrt() - 1.0;
        assert!((w.gap_from_anchor(a, q, u) - direct).abs() <= 1e-16);
    }
}
