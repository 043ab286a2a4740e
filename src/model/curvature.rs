//! The per-triangle curvature tensor C read as the analysis reads it (§II, end): its
//! principal curvatures, and its radial and azimuthal components C_rr, C_θθ in material
//! polar coordinates about the centre (state.vtu's fields and the rim observables).

use crate::lattice::{cone, Lattice};

#[derive(Debug, Clone, Copy, Default)]
pub struct TriangleCurvature {
    /// Material polar coordinates of the triangle's centroid (unwrapped sector angle).
    pub r: f64,
    pub theta: f64,
    pub c_rr: f64,
    pub c_tt: f64,
    pub c_rt: f64,
    /// Principal curvatures k1 ≥ k2, and the angle of k1's direction in material axes.
    pub k1: f64,
    pub k2: f64,
    pub k1_angle: f64,
}

/// Principal curvatures (k1 ≥ k2) and k1's direction angle of a symmetric tensor (xx, yy, xy).
pub fn principal(c: [f64; 3]) -> (f64, f64, f64) {
    let mean = 0.5 * (c[0] + c[1]);
    let half = 0.5 * (c[0] - c[1]);
    let rad = (half * half + c[2] * c[2]).sqrt();
    let angle = 0.5 * c[2].atan2(half);
    (mean + rad, mean - rad, angle)
}

/// Components along the radial direction at polar angle φ: (C_rr, C_θθ, C_rθ).
pub fn polar_components(c: [f64; 3], phi: f64) -> (f64, f64, f64) {
    let (s, co) = phi.sin_cos();
    let rr = co * co * c[0] + s * s * c[1] + 2.0 * s * co * c[2];
    let tt = s * s * c[0] + co * co * c[1] - 2.0 * s * co * c[2];
    let rt = s * co * (c[1] - c[0]) + (co * co - s * s) * c[2];
    (rr, tt, rt)
}

/// Material centroid of every triangle (unwrapped across a c-cone seam).
pub fn centroids(lat: &Lattice) -> Vec<[f64; 2]> {
    lat.triangles
        .iter()
        .map(|t| {
            let c = lat.patch_coords(t);
            [(c[0][0] + c[1][0] + c[2][0]) / 3.0, (c[0][1] + c[1][1] + c[2][1]) / 3.0]
        })
        .collect()
}

pub fn analyze(lat: &Lattice, curvature: &[[f64; 3]]) -> Vec<TriangleCurvature> {
    centroids(lat)
        .iter()
        .zip(curvature)
        .map(|(p, &c)| {
            let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
            let phi = if r > 0.0 { p[1].atan2(p[0]) } else { 0.0 };
            let (c_rr, c_tt, c_rt) = polar_components(c, phi);
            let (k1, k2, k1_angle) = principal(c);
            TriangleCurvature {
                r,
                theta: if r > 0.0 { cone::angle(*p) } else { 0.0 },
                c_rr,
                c_tt,
                c_rt,
                k1,
                k2,
                k1_angle,
            }
        })
        .collect()
}
