//! Triangle operators fixed at start-up from the rest geometry (appendix A):
//! - the strain operator O_t = S·G⁻¹ mapping the three edge strain measures Δ_k to
//!   (γ_xx, γ_yy, γ_xy);
//! - the curvature operator K_t mapping the three hinge angles θ_k to (C_xx, C_yy, C_xy),
//!   from the paraboloid fit z = a₁ + a₂x + a₃y + a₄x² + a₅xy + a₆y² through the triangle's
//!   points (z = 0) and its three neighbours' opposite points (z ≈ d·θ), C_xx = 2a₄,
//!   C_xy = a₅, C_yy = 2a₆.
//!
//! Both are expressed in the material x–y frame of the (unwrapped) rest sheet rather than in
//! the appendix's per-triangle frame (A at the origin, C on the x axis); the invariants that
//! enter E_S and E_B are the same, and tensors in one frame serve every triangle's analysis.
//! Local edge k of triangle (v0, v1, v2) runs v_{k+1} → v_{k+2}, opposite v_k.

use nalgebra::{Matrix3, Matrix6, Vector6};

pub type Op = [f64; 9];

/// O_t: inverse of the map γ ↦ Δ_k = (e_k·γ·e_k)/|e_k| (which S·G⁻¹ inverts, appendix A);
/// None for a degenerate rest triangle.
pub fn strain_operator(c: &[[f64; 2]; 3]) -> Option<Op> {
    let mut l = Matrix3::zeros();
    for k in 0..3 {
        let p = c[(k + 1) % 3];
        let q = c[(k + 2) % 3];
        let e = [q[0] - p[0], q[1] - p[1]];
        let len = (e[0] * e[0] + e[1] * e[1]).sqrt();
        l[(k, 0)] = e[0] * e[0] / len;
        l[(k, 1)] = e[1] * e[1] / len;
        l[(k, 2)] = 2.0 * e[0] * e[1] / len;
    }
    let o = l.try_inverse()?;
    let mut out = [0.0; 9];
    for i in 0..3 {
        for k in 0..3 {
            out[3 * i + k] = o[(i, k)];
        }
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// The appendix's S·G⁻¹ literally (triangle frame: A = (0,0), B = (x_B, y_B), C = (x_C, 0);
/// columns Δd₁ = |AB|, Δd₂ = |BC|, Δd₃ = |CA|). Kept to test `strain_operator` against.
pub fn paper_sg_inverse(xb: f64, yb: f64, xc: f64) -> Matrix3<f64> {
    let s = Matrix3::new(0.0, 0.0, 1.0 / xc, 0.0, 1.0 / yb, 0.0, 1.0 / (2.0 * yb), 0.0, -xb / (2.0 * yb * xc));
    let d1 = (xb * xb + yb * yb).sqrt();
    let d2 = ((xb - xc).powi(2) + yb * yb).sqrt();
    let g = Matrix3::new(xb / d1, yb / d1, 0.0, (xb - xc) / d2, yb / d2, (xc - xb) / d2, 0.0, 0.0, 1.0);
    s * g.try_inverse().unwrap()
}

/// Distance d of the opposite point D_k from the line of the triangle's local edge k (the
/// edge from v_{k+1} to v_{k+2}): the lever arm of its hinge, z_D ≈ d θ (appendix A).
fn opposite_distance(patch: &[[f64; 2]; 6], k: usize) -> f64 {
    let p = patch[(k + 1) % 3];
    let q = patch[(k + 2) % 3];
    let d = patch[3 + k];
    let e = [q[0] - p[0], q[1] - p[1]];
    ((d[0] - p[0]) * e[1] - (d[1] - p[1]) * e[0]).abs() / (e[0] * e[0] + e[1] * e[1]).sqrt()
}

/// K_t from the six patch points (triangle v0..v2, then the opposite points D0..D2 across
/// local edges 0..2, unwrapped rest coordinates); None for a degenerate patch (six points on
/// one conic, or non-finite coordinates).
pub fn curvature_operator(patch: &[[f64; 2]; 6]) -> Option<Op> {
    let cx = (patch[0][0] + patch[1][0] + patch[2][0]) / 3.0;
    let cy = (patch[0][1] + patch[1][1] + patch[2][1]) / 3.0;
    // Scale coordinates by the triangle size so the 6×6 fit stays well conditioned.
    let size = ((patch[1][0] - patch[0][0]).powi(2) + (patch[1][1] - patch[0][1]).powi(2)).sqrt();
    let mut m = Matrix6::zeros();
    for (i, p) in patch.iter().enumerate() {
        let x = (p[0] - cx) / size;
        let y = (p[1] - cy) / size;
        let row = Vector6::new(1.0, x, y, x * x, x * y, y * y);
        m.set_row(i, &row.transpose());
    }
    let minv = m.try_inverse()?;
    let mut out = [0.0; 9];
    for k in 0..3 {
        let dist = opposite_distance(patch, k);
        // z_D = d θ (physical units); a₄ etc. scale as 1/size².
        let s2 = size * size;
        out[k] = 2.0 * minv[(3, 3 + k)] * dist / s2; // C_xx
        out[3 + k] = 2.0 * minv[(5, 3 + k)] * dist / s2; // C_yy
        out[6 + k] = minv[(4, 3 + k)] * dist / s2; // C_xy
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Mirror image of `v` across the line p–q (a flat ghost neighbour).
pub fn reflect(v: [f64; 2], p: [f64; 2], q: [f64; 2]) -> [f64; 2] {
    let e = [q[0] - p[0], q[1] - p[1]];
    let t = ((v[0] - p[0]) * e[0] + (v[1] - p[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1]);
    let foot = [p[0] + t * e[0], p[1] + t * e[1]];
    [2.0 * foot[0] - v[0], 2.0 * foot[1] - v[1]]
}

/// Apply a row-major 3×3 operator.
#[inline]
pub fn apply(op: &Op, v: [f64; 3]) -> [f64; 3] {
    [
        op[0] * v[0] + op[1] * v[1] + op[2] * v[2],
        op[3] * v[0] + op[4] * v[1] + op[5] * v[2],
        op[6] * v[0] + op[7] * v[1] + op[8] * v[2],
    ]
}

/// Transposed application: ∂E/∂(inputs) from ∂E/∂(outputs).
#[inline]
pub fn apply_t(op: &Op, w: [f64; 3]) -> [f64; 3] {
    [
        op[0] * w[0] + op[3] * w[1] + op[6] * w[2],
        op[1] * w[0] + op[4] * w[1] + op[7] * w[2],
        op[2] * w[0] + op[5] * w[1] + op[8] * w[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn strain_operator_is_the_papers_sg_inverse() {
        // Appendix A frame: A = (0,0), B = (xb, yb), C = (xc, 0). Its edges d1 = AB,
        // d2 = BC, d3 = CA are our local edges 2 (A→B), 0 (B→C), 1 (C→A) of (A, B, C)…
        // but (A, B, C) with B above the x axis is clockwise; use (A, C, B), CCW, whose
        // local edges are 0: C→B (= d2), 1: B→A (= d1), 2: A→C (= d3).
        let (xb, yb, xc) = (0.3, 0.8, 1.1);
        let ours = strain_operator(&[[0.0, 0.0], [xc, 0.0], [xb, yb]]).unwrap();
        let paper = paper_sg_inverse(xb, yb, xc);
        // paper columns: d1, d2, d3 -> ours: column 1, 0, 2.
        let map = [1usize, 0, 2];
        for i in 0..3 {
            for (pc, &oc) in map.iter().enumerate() {
                assert!((paper[(i, pc)] - ours[3 * i + oc]).abs() < 1e-12, "row {i} col {pc}");
            }
        }
    }
    #[test]
    fn curvature_fit_recovers_a_paraboloid() {
        // Heights z = ½(A x² + 2B xy + C y²) above a flat patch, fed as d·θ with θ = z/d.
        let patch = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.9], [1.2, 0.8], [-0.3, 0.7], [0.4, -0.85]];
        let op = curvature_operator(&patch).unwrap();
        let (a, b, c) = (0.3, -0.2, 0.5);
        let z = |p: [f64; 2]| 0.5 * (a * p[0] * p[0] + 2.0 * b * p[0] * p[1] + c * p[1] * p[1]);
        // Remove the plane through the triangle points so those have z = 0.
        let m = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.5, 0.9);
        let coef = m.try_inverse().unwrap() * nalgebra::Vector3::new(z(patch[0]), z(patch[1]), z(patch[2]));
        let zr = |p: [f64; 2]| z(p) - coef[0] - coef[1] * p[0] - coef[2] * p[1];
        let mut theta = [0.0; 3];
        for k in 0..3 {
            theta[k] = zr(patch[3 + k]) / opposite_distance(&patch, k);
        }
        let cv = apply(&op, theta);
        assert!((cv[0] - a).abs() < 1e-12 && (cv[1] - c).abs() < 1e-12 && (cv[2] - b).abs() < 1e-12, "{cv:?}");
    }
}
