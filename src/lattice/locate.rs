//! Point location on a rest triangulation: which triangle of a flat lattice holds a point of
//! the material plane, and with what barycentric coordinates. A bucket grid answers points
//! inside the lattice in constant time; points outside it (a turned outline's corners, a
//! larger sheet's rim) extrapolate from the triangle whose least barycentric coordinate is
//! largest. It serves the pattern turn (`minimize::turn`) and the transfer of a state from
//! one lattice of a sheet to another (`io::state::read_start`).

/// The rest triangulation with a bucket grid for point location.
pub struct RestLocator {
    pub rest: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    /// CSR buckets: triangles whose bounding box meets each cell.
    starts: Vec<u32>,
    items: Vec<u32>,
    /// The least sin(α_min/2)/h_max over the triangles (α_min a triangle's smallest angle,
    /// h_max its largest height): a point at distance D from a triangle's centroid has a
    /// barycentric coordinate ≤ 1/3 − D·sin(α_min/2)/h_max in it, since some outward edge
    /// normal lies within (π − α_min)/2 of the direction to the point. It bounds how far the
    /// search for an outside point's triangle must look.
    reach: f64,
}

impl RestLocator {
    /// For rest points and counter-clockwise triangles of a flat lattice (at least one).
    pub fn new(rest: &[[f64; 2]], triangles: &[[u32; 3]]) -> RestLocator {
        assert!(!triangles.is_empty(), "a locator needs a triangle");
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in rest {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        // About two triangles per cell on average.
        let area = (hi[0] - lo[0]) * (hi[1] - lo[1]);
        let cell = (2.0 * area / triangles.len() as f64).sqrt().max(f64::MIN_POSITIVE);
        let nx = ((hi[0] - lo[0]) / cell).ceil() as usize + 1;
        let ny = ((hi[1] - lo[1]) / cell).ceil() as usize + 1;
        let cell_of = |v: f64, o: f64, n: usize| (((v - o) / cell).floor().max(0.0) as usize).min(n - 1);
        let mut counts = vec![0u32; nx * ny + 1];
        let boxes: Vec<[usize; 4]> = triangles
            .iter()
            .map(|t| {
                let ps = t.map(|v| rest[v as usize]);
                let (x0, x1) = (
                    ps.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min),
                    ps.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max),
                );
                let (y0, y1) = (
                    ps.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min),
                    ps.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max),
                );
                [cell_of(x0, lo[0], nx), cell_of(x1, lo[0], nx), cell_of(y0, lo[1], ny), cell_of(y1, lo[1], ny)]
            })
            .collect();
        for b in &boxes {
            for j in b[2]..=b[3] {
                for i in b[0]..=b[1] {
                    counts[j * nx + i + 1] += 1;
                }
            }
        }
        for c in 1..counts.len() {
            counts[c] += counts[c - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; *counts.last().unwrap() as usize];
        for (t, b) in boxes.iter().enumerate() {
            for j in b[2]..=b[3] {
                for i in b[0]..=b[1] {
                    let c = j * nx + i;
                    items[fill[c] as usize] = t as u32;
                    fill[c] += 1;
                }
            }
        }
        let reach = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| rest[v as usize]);
                let len = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
                let (la, lb, lc) = (len(b, c), len(c, a), len(a, b));
                let twice_area = ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs();
                let h_max = twice_area / la.min(lb).min(lc);
                // The smallest angle faces the shortest edge: sin(α/2) = √((1 − cos α)/2).
                let (s0, s1, s2) = sorted3(la, lb, lc);
                let cos_min = (s1 * s1 + s2 * s2 - s0 * s0) / (2.0 * s1 * s2);
                ((1.0 - cos_min) / 2.0).max(0.0).sqrt() / h_max
            })
            .fold(f64::INFINITY, f64::min);
        RestLocator {
            rest: rest.to_vec(),
            triangles: triangles.to_vec(),
            origin: lo,
            cell,
            nx,
            ny,
            starts: counts,
            items,
            reach,
        }
    }

    /// Barycentric coordinates of q in triangle t.
    pub fn barycentric(&self, t: usize, q: [f64; 2]) -> [f64; 3] {
        let [a, b, c] = self.triangles[t].map(|v| self.rest[v as usize]);
        let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
        let l1 = ((q[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (q[1] - a[1])) / det;
        let l2 = ((b[0] - a[0]) * (q[1] - a[1]) - (q[0] - a[0]) * (b[1] - a[1])) / det;
        [1.0 - l1 - l2, l1, l2]
    }

    /// The triangle holding q and q's barycentric coordinates in it; outside the lattice,
    /// the triangle whose coordinates are least negative (extrapolation from the nearest).
    pub fn locate(&self, q: [f64; 2]) -> (usize, [f64; 3]) {
        let i = ((q[0] - self.origin[0]) / self.cell).floor();
        let j = ((q[1] - self.origin[1]) / self.cell).floor();
        if i >= 0.0 && j >= 0.0 && (i as usize) < self.nx && (j as usize) < self.ny {
            let c = j as usize * self.nx + i as usize;
            for &t in &self.items[self.starts[c] as usize..self.starts[c + 1] as usize] {
                let l = self.barycentric(t as usize, q);
                if l.iter().all(|&v| v >= -1e-12) {
                    return (t as usize, l);
                }
            }
        }
        self.nearest(q)
    }

    /// For q outside the lattice (rare: the outline's corners): the triangle whose least
    /// barycentric coordinate of q is largest — ties to the lowest index, as a scan of the
    /// whole list would give — searched ring by ring of cells about q's cell, until no
    /// triangle beyond can do better (`reach`).
    pub fn nearest(&self, q: [f64; 2]) -> (usize, [f64; 3]) {
        let (ci, cj) = (
            ((q[0] - self.origin[0]) / self.cell).floor() as i64,
            ((q[1] - self.origin[1]) / self.cell).floor() as i64,
        );
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        let last_ring = ci.max(nx - 1 - ci).max(cj).max(ny - 1 - cj).max(0);
        let mut best = (usize::MAX, [0.0; 3], f64::NEG_INFINITY);
        for r in 0..=last_ring {
            for j in (cj - r).max(0)..=(cj + r).min(ny - 1) {
                // The ring's cells only: its top and bottom rows whole, else its two ends.
                let step = if (j - cj).abs() == r { 1 } else { (2 * r).max(1) };
                let mut i = ci - r;
                while i <= ci + r {
                    if (0..nx).contains(&i) {
                        let c = (j * nx + i) as usize;
                        for &t in &self.items[self.starts[c] as usize..self.starts[c + 1] as usize] {
                            let t = t as usize;
                            let l = self.barycentric(t, q);
                            let worst = l.iter().cloned().fold(f64::INFINITY, f64::min);
                            if worst > best.2 || (worst == best.2 && t < best.0) {
                                best = (t, l, worst);
                            }
                        }
                    }
                    i += step;
                }
            }
            // Every triangle not seen yet lies at least r cells from q.
            if best.0 != usize::MAX && 1.0 / 3.0 - r as f64 * self.cell * self.reach < best.2 {
                break;
            }
        }
        (best.0.min(self.triangles.len() - 1), best.1)
    }

    /// The displacement u = x − X at material point q, interpolated linearly on the triangle
    /// that holds q (extrapolated outside); x holds 3 reals per rest point.
    pub fn displacement(&self, x: &[f64], q: [f64; 2]) -> [f64; 3] {
        let (t, l) = self.locate(q);
        let mut w = [0.0; 3];
        for (k, &v) in self.triangles[t].iter().enumerate() {
            let (v, p) = (v as usize, self.rest[v as usize]);
            let u = [x[3 * v] - p[0], x[3 * v + 1] - p[1], x[3 * v + 2]];
            for d in 0..3 {
                w[d] += l[k] * u[d];
            }
        }
        w
    }
}

/// Positions on the rest points `to` of another lattice of the same flat sheet: each point
/// moved by the displacement of `x` (3 reals per point of `from`'s lattice) interpolated at
/// its rest position.
pub fn transfer(from: &RestLocator, x: &[f64], to: &[[f64; 2]]) -> Vec<f64> {
    to.iter()
        .flat_map(|&p| {
            let u = from.displacement(x, p);
            [p[0] + u[0], p[1] + u[1], u[2]]
        })
        .collect()
}

/// (a, b, c) in increasing order.
fn sorted3(a: f64, b: f64, c: f64) -> (f64, f64, f64) {
    let mut v = [a, b, c];
    v.sort_by(f64::total_cmp);
    (v[0], v[1], v[2])
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::config::{BoundaryBending, DensityRegion, LatticeConfig, LatticeKind, SymmetryKind};
    use crate::lattice::Lattice;

    /// A disk with a denser rim band, as the d-cone scenes have (also the pattern turn's).
    pub(crate) fn lattice(rings: usize) -> Lattice {
        Lattice::build(&LatticeConfig {
            kind: LatticeKind::Disk,
            rings,
            side: 1.5,
            half_angle_deg: None,
            boundary_bending: BoundaryBending::None,
            density: vec![DensityRegion { r: 0.9, w: 0.1, s: -0.003 }],
            symmetry: SymmetryKind::None,
            resolve: None,
        })
        .unwrap()
    }

    /// The ring search finds what a scan of every triangle finds, for points off the
    /// outline (turned corners), far outside it, and inside it.
    #[test]
    fn the_outside_search_finds_the_triangle_a_scan_of_all_finds() {
        let lat = lattice(12);
        let grid = RestLocator::new(&lat.rest, &lat.triangles);
        let scan = |q: [f64; 2]| {
            let mut best = (0, [0.0; 3], f64::NEG_INFINITY);
            for t in 0..grid.triangles.len() {
                let l = grid.barycentric(t, q);
                let worst = l.iter().cloned().fold(f64::INFINITY, f64::min);
                if worst > best.2 {
                    best = (t, l, worst);
                }
            }
            (best.0, best.1)
        };
        let corners: Vec<[f64; 2]> = (0..6)
            .map(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_3;
                [1.5 * a.cos(), 1.5 * a.sin()]
            })
            .collect();
        let mut tried = 0;
        for c in &corners {
            for (phi, scale) in [(0.05, 1.0), (0.2, 1.0), (-0.15, 1.02), (0.1, 1.3), (0.7, 4.0), (0.3, 0.5)] {
                let (s, co) = f64::sin_cos(phi);
                let q = [scale * (co * c[0] - s * c[1]), scale * (s * c[0] + co * c[1])];
                assert_eq!(grid.nearest(q), scan(q), "q = {q:?}");
                tried += 1;
            }
        }
        assert_eq!(tried, 36);
    }

    /// A linear displacement field is interpolated exactly at any point of the sheet, from a
    /// lattice of other points.
    #[test]
    fn a_linear_field_interpolates_exactly() {
        let (coarse, fine) = (lattice(7), lattice(12));
        let grid = RestLocator::new(&coarse.rest, &coarse.triangles);
        let u = |p: [f64; 2]| [0.02 * p[0] - 0.01 * p[1], 0.03 * p[1], 0.1 + 0.2 * p[0] - 0.05 * p[1]];
        let x: Vec<f64> = coarse
            .rest
            .iter()
            .flat_map(|&p| {
                let w = u(p);
                [p[0] + w[0], p[1] + w[1], w[2]]
            })
            .collect();
        for &q in &fine.rest {
            let (got, want) = (grid.displacement(&x, q), u(q));
            for d in 0..3 {
                assert!((got[d] - want[d]).abs() < 1e-12, "at {q:?}: {got:?} against {want:?}");
            }
        }
    }
}
