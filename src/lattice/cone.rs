//! c-cone lattices (§II): cut along θ = 0, compress θ' = sin(θ₀)·θ, and join the two cut
//! lines. The hexagon's points on θ = 0 are already single vertices, so joining changes no
//! connectivity: it only gives the material plane an angular period Θ = 2π sin θ₀. Every
//! triangle and curvature patch reads its rest coordinates unwrapped around itself, which is
//! the unfolded flat sector across the seam.

use std::f64::consts::TAU;

/// Polar angle in [0, 2π).
pub fn angle(p: [f64; 2]) -> f64 {
    let t = p[1].atan2(p[0]);
    if t < 0.0 {
        t + TAU
    } else {
        t
    }
}

/// Compress a uniform-lattice point at polar (r̃, θ) onto the sector of half-angle θ₀.
pub fn compress(rt: f64, theta: f64, sin_half_angle: f64) -> [f64; 2] {
    let t = theta * sin_half_angle;
    [rt * t.cos(), rt * t.sin()]
}

/// `p` rotated by a multiple of the period so that its angle lies within half a period of
/// `reference`. Points that need no shift are returned bit for bit, so flat sheets (and all
/// patches away from the seam) see their stored coordinates.
pub fn unwrap_near(p: [f64; 2], reference: f64, period: f64) -> [f64; 2] {
    let r2 = p[0] * p[0] + p[1] * p[1];
    if r2 == 0.0 {
        return p;
    }
    let t = angle(p);
    let mut shifted = t;
    while shifted - reference > 0.5 * period {
        shifted -= period;
    }
    while shifted - reference < -0.5 * period {
        shifted += period;
    }
    if shifted == t {
        return p;
    }
    let r = r2.sqrt();
    [r * shifted.cos(), r * shifted.sin()]
}
