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

#[cfg(test)]
mod tests {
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
    fn sign_convention() {
        // Wing b bent down below the plane of (p, q, a): seen from either triangle the other
        // wing lies below its normal, so θ < 0 (z ≈ dθ).
        let (t, _) = hinge_angle([0.0; 3], [1.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.5, -1.0, -0.1]);
        assert!(t < 0.0 && (t + 0.1f64.atan()).abs() < 1e-12);
    }
}
