//! Turning a relaxed pattern against the lattice: a collective move for Newton's method.
//!
//! Inside an axisymmetric ring the continuum sheet's energy does not change when its whole
//! pattern (fold, lifted region) turns about the axis; only the lattice — its rows, its
//! hexagonal outline — tells one azimuth from another, so the fold's azimuth is a very soft
//! coordinate. Leaving the symmetric saddle of a one-fold d-cone the fold must travel about
//! 9° to the minimum of the paper lattice, and Newton's straight steps follow that curved
//! valley only in displacements of about b/70 each (≈250 iterations, README "Newton's
//! method"). This module moves along the valley itself: the displacement field u = x − X,
//! interpolated linearly on the rest triangulation, is turned by φ,
//!
//!   x_i(φ) = X_i + R_φ u(R_{−φ} X_i),
//!
//! and a few Newton steps then remove the lattice-scale error the interpolation leaves.
//! Rest points that turn outside the lattice (the hexagon's corners) extrapolate from the
//! triangle whose least barycentric coordinate is largest, found by a search of the bucket
//! grid outwards from the point; held points stay where they are.

use crate::lattice::locate::RestLocator;
use crate::lattice::Lattice;

/// The turn of a flat lattice's displacement field, by point location on its rest triangulation.
pub struct PatternTurn {
    grid: RestLocator,
}

impl PatternTurn {
    /// For a flat (disk) lattice centred on the axis; None for a c-cone's sector, whose
    /// material plane is not the space plane.
    pub fn new(lat: &Lattice) -> Option<PatternTurn> {
        if !lat.is_flat() || lat.triangles.is_empty() {
            return None;
        }
        Some(PatternTurn { grid: RestLocator::new(&lat.rest, &lat.triangles) })
    }

    /// x_i(φ) = X_i + R_φ u(R_{−φ} X_i) for every free point (x: 3 reals per point); held
    /// points keep their positions.
    pub fn turned(&self, x: &[f64], phi: f64, held: &[bool]) -> Vec<f64> {
        let (s, c) = phi.sin_cos();
        let mut out = x.to_vec();
        for (v, p) in self.grid.rest.iter().enumerate() {
            if held.get(v).copied().unwrap_or(false) {
                continue;
            }
            let w = self.grid.displacement(x, [c * p[0] + s * p[1], -s * p[0] + c * p[1]]);
            out[3 * v] = p[0] + c * w[0] - s * w[1];
            out[3 * v + 1] = p[1] + s * w[0] + c * w[1];
            out[3 * v + 2] = w[2];
        }
        out
    }
}

impl PatternTurn {
    /// ∂x/∂φ at φ = 0 by the central difference of two small turns, which cancels the
    /// interpolation's even error.
    pub fn tangent(&self, x: &[f64], held: &[bool]) -> Vec<f64> {
        let eta = 1e-4;
        let (a, b) = (self.turned(x, eta, held), self.turned(x, -eta, held));
        a.iter().zip(&b).map(|(a, b)| (a - b) / (2.0 * eta)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 12-ring disk with a denser rim band.
    fn lattice() -> Lattice {
        crate::lattice::locate::tests::lattice(12)
    }

    /// A displacement field that is itself axisymmetric turns into itself (up to the
    /// interpolation of a linear field, which is exact), and a field turned by φ and back
    /// by −φ returns where linear interpolation is exact.
    #[test]
    fn turning_an_axisymmetric_field_changes_nothing() {
        let lat = lattice();
        let turn = PatternTurn::new(&lat).unwrap();
        // u = (a·X, a·Y, 0) + z = b·(X + 2Y) is linear: interpolation is exact; the in-plane
        // part is isotropic, so it turns into itself; the height turns as a tilted plane.
        let (a, bz) = (0.03, 0.1);
        let x: Vec<f64> =
            lat.rest.iter().flat_map(|p| [p[0] * (1.0 + a), p[1] * (1.0 + a), bz * (p[0] + 2.0 * p[1])]).collect();
        let held = vec![false; lat.rest.len()];
        let phi = 0.3f64;
        let y = turn.turned(&x, phi, &held);
        let (s, c) = phi.sin_cos();
        for (v, p) in lat.rest.iter().enumerate() {
            // Height at X: the plane evaluated at R_{−φ}X.
            let q = [c * p[0] + s * p[1], -s * p[0] + c * p[1]];
            let z = bz * (q[0] + 2.0 * q[1]);
            assert!((y[3 * v] - x[3 * v]).abs() < 1e-12, "point {v}: x moved");
            assert!((y[3 * v + 1] - x[3 * v + 1]).abs() < 1e-12, "point {v}: y moved");
            assert!((y[3 * v + 2] - z).abs() < 1e-12, "point {v}: z {} against {z}", y[3 * v + 2]);
        }
    }

    #[test]
    fn a_turn_by_a_lattice_symmetry_permutes_the_points() {
        // The hexagonal lattice is six-fold symmetric: a turn by 60° carries every rest point
        // onto another, so any field turns exactly (the values are permuted and rotated).
        let lat = lattice();
        let turn = PatternTurn::new(&lat).unwrap();
        let x: Vec<f64> = lat
            .rest
            .iter()
            .flat_map(|p| [p[0] + 0.01 * p[1] * p[1], p[1] - 0.02 * p[0], (3.0 * p[0]).sin() * p[1]])
            .collect();
        let held = vec![false; lat.rest.len()];
        let phi = std::f64::consts::FRAC_PI_3;
        let y = turn.turned(&x, phi, &held);
        let (s, c) = phi.sin_cos();
        for (v, p) in lat.rest.iter().enumerate() {
            let q = [c * p[0] + s * p[1], -s * p[0] + c * p[1]];
            let w = lat.rest.iter().position(|r| (r[0] - q[0]).hypot(r[1] - q[1]) < 1e-9).expect("a lattice point");
            let u = [x[3 * w] - q[0], x[3 * w + 1] - q[1], x[3 * w + 2]];
            let want = [p[0] + c * u[0] - s * u[1], p[1] + s * u[0] + c * u[1], u[2]];
            for d in 0..3 {
                assert!((y[3 * v + d] - want[d]).abs() < 1e-9, "point {v}, component {d}");
            }
        }
    }
}
