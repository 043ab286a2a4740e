//! Per-edge geometry: the edge strain measure and the hinge (dihedral) angle, with their
//! exact gradients. These are the only places where positions enter the elastic energy
//! (DESIGN: "energy as a function of edge lengths and hinge angles").

pub type V3 = [f64; 3];

#[inline]
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Edge strain measure Δ = (ℓ² − ℓ₀²)/(2ℓ₀) of edge p→q.
///
/// Appendix A linearises Δd = ℓ − ℓ₀; this measure agrees with it to first order (the order
/// the appendix keeps) and makes γ = S·G⁻¹Δ the exact Green strain of any uniform in-plane
/// deformation, so planar stress is reproduced to rounding. Returns (Δ, ∂Δ/∂x_q); ∂Δ/∂x_p is
/// its negative.
#[inline]
pub fn edge_strain(xp: V3, xq: V3, l0: f64) -> (f64, V3) {
    let e = sub(xq, xp);
    let l2 = dot(e, e);
    ((l2 - l0 * l0) / (2.0 * l0), scale(e, 1.0 / l0))
}

/// The strain measure of [`edge_strain`] for an edge vector E + δ, E that of an anchor
/// state and q = |E|² − ℓ₀² computed apart: ℓ² − ℓ₀² = q + 2E·δ + δ·δ adds terms of the
/// size of the strain and of δ, where ℓ² − ℓ₀² cancels two terms of size ℓ₀². The GPU's
/// f32 kernels use it (shaders/edge.wgsl, backend::gpu::anchor); in exact arithmetic it
/// is `edge_strain`.
pub fn edge_strain_from_anchor(e: V3, q: f64, d: V3, l0: f64) -> f64 {
    ((q + 2.0 * dot(e, d)) + dot(d, d)) / (2.0 * l0)
}

/// Signed dihedral angle of hinge (p, q) with wing a (left of p→q, in the edge's first
/// triangle) and wing b (right, second triangle). θ > 0 when each wing lies on the side of
/// the other triangle's normal: the neighbour's opposite point sits at z ≈ d·θ in a
/// triangle's frame (appendix A, z_D ≈ d_{D,AC} θ₁). Flat gives 0.
///
/// Returns θ and ∂θ/∂(x_p, x_q, x_a, x_b) (Bridson et al. 2003 form, exact).
pub fn hinge_angle(xp: V3, xq: V3, xa: V3, xb: V3) -> (f64, [V3; 4]) {
    let e = sub(xq, xp);
    let n1 = cross(e, sub(xa, xp));
    let n2 = cross(sub(xb, xp), e);
    let le2 = dot(e, e);
    let le = le2.sqrt();
    let n1n = dot(n1, n1);
    let n2n = dot(n2, n2);
    let sin_part = dot(cross(n2, n1), e) / le;
    let cos_part = dot(n1, n2);
    let theta = sin_part.atan2(cos_part);
    let ua = scale(n1, le / n1n);
    let ub = scale(n2, le / n2n);
    let aa = dot(sub(xa, xp), e) / le2;
    let ab = dot(sub(xb, xp), e) / le2;
    let gp = [
        -(1.0 - aa) * ua[0] - (1.0 - ab) * ub[0],
        -(1.0 - aa) * ua[1] - (1.0 - ab) * ub[1],
        -(1.0 - aa) * ua[2] - (1.0 - ab) * ub[2],
    ];
    let gq = [-aa * ua[0] - ab * ub[0], -aa * ua[1] - ab * ub[1], -aa * ua[2] - ab * ub[2]];
    (theta, [gp, gq, ua, ub])
}

/// The gradient of the hinge angle in any number type: [`hinge_angle`]'s closed form,
/// written once more over `T` so that dual numbers differentiate it.
fn hinge_gradient_in<T: num_dual::DualNum + Copy>(x: [[T; 3]; 4]) -> [[T; 3]; 4] {
    let sub = |a: [T; 3], b: [T; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [T; 3], b: [T; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross =
        |a: [T; 3], b: [T; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let [xp, xq, xa, xb] = x;
    let e = sub(xq, xp);
    let n1 = cross(e, sub(xa, xp));
    let n2 = cross(sub(xb, xp), e);
    let le2 = dot(e, e);
    let le = le2.sqrt();
    let (fa, fb) = (le / dot(n1, n1), le / dot(n2, n2));
    let ua = [n1[0] * fa, n1[1] * fa, n1[2] * fa];
    let ub = [n2[0] * fb, n2[1] * fb, n2[2] * fb];
    let aa = dot(sub(xa, xp), e) / le2;
    let ab = dot(sub(xb, xp), e) / le2;
    let one = T::one();
    let gp = [0, 1, 2].map(|c| -(one - aa) * ua[c] - (one - ab) * ub[c]);
    let gq = [0, 1, 2].map(|c| -aa * ua[c] - ab * ub[c]);
    [gp, gq, ua, ub]
}

/// ∂²θ/∂(x_p, x_q, x_a, x_b)² of [`hinge_angle`], 12 × 12 (point-major), exact to rounding:
/// forward-mode differentiation of the closed-form gradient, one direction per component.
pub fn hinge_hessian(xp: V3, xq: V3, xa: V3, xb: V3) -> [[f64; 12]; 12] {
    use num_dual::Dual64;
    let pts = [xp, xq, xa, xb];
    let mut h = [[0.0; 12]; 12];
    for j in 0..12 {
        let x = std::array::from_fn(|i| {
            std::array::from_fn(|c| Dual64::new(pts[i][c], if 3 * i + c == j { 1.0 } else { 0.0 }))
        });
        let g = hinge_gradient_in(x);
        for i in 0..12 {
            h[i][j] = g[i / 3][i % 3].eps;
        }
    }
    // Symmetric in exact arithmetic; average away the rounding.
    for i in 0..12 {
        for j in 0..i {
            let s = 0.5 * (h[i][j] + h[j][i]);
            h[i][j] = s;
            h[j][i] = s;
        }
    }
    h
}

#[cfg(test)]
mod tests {

    #[test]
    fn the_anchored_strain_is_the_strain_and_f32_keeps_its_digits() {
        // An edge of length 1e-2 at x ~ 1, strained by 1e-6, moved by δ ~ 1e-4 since the anchor.
        let (xp, xq) = ([0.71, -0.43, 0.12], [0.717, -0.4371, 0.1201]);
        let l0 = (dot(sub(xq, xp), sub(xq, xp))).sqrt() / (1.0 + 1e-6);
        let (ap, aq) = ([0.7101, -0.4299, 0.1199], [0.7171, -0.4370, 0.1200]);
        let e = sub(aq, ap);
        let q = dot(e, e) - l0 * l0;
        let d = sub(sub(xq, aq), sub(xp, ap));
        let (direct, _) = edge_strain(xp, xq, l0);
        assert!((edge_strain_from_anchor(e, q, d, l0) - direct).abs() <= 1e-15);
        // The same two formulas in f32 arithmetic (what the GPU computes).
        let f = |v: V3| v.map(|c| c as f32);
        let (xp32, xq32) = (f(xp), f(xq));
        let ev: Vec<f32> = (0..3).map(|k| xq32[k] - xp32[k]).collect();
        let l2 = ev.iter().map(|c| c * c).sum::<f32>();
        let absolute = ((l2 - (l0 * l0) as f32) / (2.0 * l0 as f32)) as f64;
        let (e32, d32) = (f(e), f(d));
        let ed: f32 = (0..3).map(|k| e32[k] * d32[k]).sum();
        let dd: f32 = (0..3).map(|k| d32[k] * d32[k]).sum();
        let anchored = (((q as f32 + 2.0 * ed) + dd) / (2.0 * l0 as f32)) as f64;
        let (err_abs, err_anc) = ((absolute - direct).abs() / direct, (anchored - direct).abs() / direct);
        assert!(
            err_anc < 1e-3 && err_abs > 30.0 * err_anc,
            "f32 strain errors: absolute {err_abs:e}, anchored {err_anc:e}"
        );
    }

    use super::*;
    fn fd_check(x: [V3; 4]) {
        let (_, g) = hinge_angle(x[0], x[1], x[2], x[3]);
        let h = 1e-6;
        for i in 0..4 {
            for c in 0..3 {
                let mut xp = x;
                let mut xm = x;
                xp[i][c] += h;
                xm[i][c] -= h;
                let fp = hinge_angle(xp[0], xp[1], xp[2], xp[3]).0;
                let fm = hinge_angle(xm[0], xm[1], xm[2], xm[3]).0;
                let fd = (fp - fm) / (2.0 * h);
                assert!((fd - g[i][c]).abs() < 1e-7, "point {i} comp {c}: fd {fd} vs {}", g[i][c]);
            }
        }
    }
    #[test]
    fn hinge_gradient_matches_finite_differences() {
        fd_check([[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.4, 0.9, 0.2], [0.6, -0.8, -0.3]]);
        fd_check([[0.1, 0.0, 0.3], [1.0, 0.2, -0.1], [0.2, 1.1, 0.5], [0.7, -0.9, 0.4]]);
    }
    #[test]
    fn hinge_hessian_matches_finite_differences_of_the_gradient() {
        for x in [
            [[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.4, 0.9, 0.2], [0.6, -0.8, -0.3]],
            [[0.1, 0.0, 0.3], [1.0, 0.2, -0.1], [0.2, 1.1, 0.5], [0.7, -0.9, 0.4]],
        ] {
            let h = hinge_hessian(x[0], x[1], x[2], x[3]);
            let eps = 1e-6;
            for j in 0..12 {
                let (mut xp, mut xm) = (x, x);
                xp[j / 3][j % 3] += eps;
                xm[j / 3][j % 3] -= eps;
                let gp = hinge_angle(xp[0], xp[1], xp[2], xp[3]).1;
                let gm = hinge_angle(xm[0], xm[1], xm[2], xm[3]).1;
                for i in 0..12 {
                    let fd = (gp[i / 3][i % 3] - gm[i / 3][i % 3]) / (2.0 * eps);
                    assert!((fd - h[i][j]).abs() < 1e-6 * (1.0 + fd.abs()), "({i},{j}): fd {fd} vs {}", h[i][j]);
                }
            }
        }
    }
    #[test]
    fn sign_convention() {
        // Wing b bent down below the plane of (p, q, a): seen from either triangle the other
        // wing lies below its normal, so θ < 0 (z ≈ dθ).
        let (t, _) = hinge_angle([0.0; 3], [1.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.5, -1.0, -0.1]);
        assert!(t < 0.0 && (t + 0.1f64.atan()).abs() < 1e-12);
    }
}
