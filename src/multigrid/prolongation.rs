//! Interpolation from a coarse hexagon of ⌈n/2⌉ rings to the hexagon of n rings by one step
//! of Loop subdivision (Loop 1987): the lattice of n rings is, point for point, the 1-to-4
//! refinement of the coarse one (a coarse point (I, J) in axial coordinates is the fine
//! point (2I, 2J), an edge's midpoint is the fine point between). Where n is odd the coarse
//! hexagon reaches one fine ring beyond the sheet and the refinement's outermost ring is
//! dropped.
//!
//! Why Loop and not linear interpolation: bending is a fourth-order operator, and a
//! piecewise-linear coarse function seen on the fine lattice is folded along every coarse
//! edge; its fine bending energy grows with the fine resolution, so a linear Galerkin
//! coarse operator overestimates the bending stiffness of smooth modes and the coarse
//! correction fails for thin sheets. Loop's limit functions are C², the stencils reproduce
//! constants and (inside) linear functions, so rigid motions and smooth bending are
//! represented on every level (Green, Turkiyyah & Storti 2002 use the same idea for
//! thin-shell multigrid). The weights depend on the lattice's connectivity only, so the
//! same interpolation serves every radial density map and the c-cone's compressed sector.

use crate::lattice::hexagon::hexagon;

/// A sparse interpolation matrix P (fine points × coarse points), by fine rows.
#[derive(Debug, Clone)]
pub struct Prolongation {
    pub n_fine: usize,
    pub n_coarse: usize,
    row_ptr: Vec<usize>,
    cols: Vec<u32>,
    weights: Vec<f64>,
}

impl Prolongation {
    /// The coarse points and weights of fine row `f`.
    pub fn row(&self, f: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let span = self.row_ptr[f]..self.row_ptr[f + 1];
        self.cols[span.clone()].iter().map(|&c| c as usize).zip(self.weights[span].iter().copied())
    }

    /// Row pointers, columns and weights (compressed rows), as a device copies them.
    pub fn parts(&self) -> (&[usize], &[u32], &[f64]) {
        (&self.row_ptr, &self.cols, &self.weights)
    }

    pub fn bytes(&self) -> u64 {
        (self.cols.len() * 12 + self.row_ptr.len() * 8) as u64
    }

    /// Pᵀ, by coarse rows (fine rows ascending in each).
    pub fn transpose(&self) -> Prolongation {
        let mut count = vec![0usize; self.n_coarse + 1];
        for &c in &self.cols {
            count[c as usize + 1] += 1;
        }
        for i in 0..self.n_coarse {
            count[i + 1] += count[i];
        }
        let mut next = count.clone();
        let (mut cols, mut weights) = (vec![0u32; self.cols.len()], vec![0.0; self.cols.len()]);
        for f in 0..self.n_fine {
            for (c, w) in self.row(f) {
                cols[next[c]] = f as u32;
                weights[next[c]] = w;
                next[c] += 1;
            }
        }
        Prolongation { n_fine: self.n_coarse, n_coarse: self.n_fine, row_ptr: count, cols, weights }
    }

    /// Zero the rows of the fine points for which `keep` is false (held points: the coarse
    /// correction must not move them).
    pub fn drop_rows(&mut self, keep: impl Fn(usize) -> bool) {
        let (mut row_ptr, mut cols, mut weights) = (vec![0], Vec::new(), Vec::new());
        for f in 0..self.n_fine {
            if keep(f) {
                for (c, w) in self.row(f) {
                    cols.push(c as u32);
                    weights.push(w);
                }
            }
            row_ptr.push(cols.len());
        }
        (self.row_ptr, self.cols, self.weights) = (row_ptr, cols, weights);
    }

    /// x_fine += P x_coarse, per component (3 per point).
    pub fn interpolate_add(&self, coarse: &[f64], fine: &mut [f64]) {
        use rayon::prelude::*;
        fine.par_chunks_mut(3).enumerate().for_each(|(f, xf)| {
            for (c, w) in self.row(f) {
                for k in 0..3 {
                    xf[k] += w * coarse[3 * c + k];
                }
            }
        });
    }
}

/// Axial coordinates of the points of `hexagon(n)` in its numbering, and the index of each
/// axial coordinate pair (u32::MAX outside).
struct Axial {
    n: i64,
    coords: Vec<(i64, i64)>,
    index: Vec<u32>,
}

impl Axial {
    fn new(n: usize) -> Axial {
        let hex = hexagon(n);
        let n = n as i64;
        let side = 2 * n + 1;
        let mut index = vec![u32::MAX; (side * side) as usize];
        let coords: Vec<(i64, i64)> = hex
            .points
            .iter()
            .map(|p| {
                let j = (p[1] * 2.0 / 3f64.sqrt()).round() as i64;
                let i = (p[0] - 0.5 * j as f64).round() as i64;
                (i, j)
            })
            .collect();
        for (k, &(i, j)) in coords.iter().enumerate() {
            index[((i + n) * side + (j + n)) as usize] = k as u32;
        }
        Axial { n, coords, index }
    }

    fn ring(i: i64, j: i64) -> i64 {
        i.abs().max(j.abs()).max((i + j).abs())
    }

    fn at(&self, i: i64, j: i64) -> Option<usize> {
        if Self::ring(i, j) > self.n {
            return None;
        }
        let side = 2 * self.n + 1;
        Some(self.index[((i + self.n) * side + (j + self.n)) as usize] as usize)
    }
}

/// The six axial directions, counter-clockwise.
const DIRS: [(i64, i64); 6] = [(1, 0), (0, 1), (-1, 1), (-1, 0), (0, -1), (1, -1)];

/// Rings of the coarse level of a hexagon of `n` rings.
pub fn coarse_rings(n: usize) -> usize {
    n.div_ceil(2)
}

/// Loop subdivision from `coarse_rings(n)` rings to `n` rings. Boundary rules on the
/// coarse hexagon's outer ring: an edge along it interpolates its end points (½, ½), a
/// point on it takes ¾ of itself and ⅛ of its two neighbours along the ring, and the six
/// corners stay where they are.
pub fn loop_subdivision(n: usize) -> Prolongation {
    let nc = coarse_rings(n);
    let (fine, coarse) = (Axial::new(n), Axial::new(nc));
    let ncr = nc as i64;
    let on_rim = |i: i64, j: i64| Axial::ring(i, j) == ncr;
    let (mut row_ptr, mut cols, mut weights) = (vec![0], Vec::new(), Vec::new());
    let mut push = |terms: &[((i64, i64), f64)]| {
        for &((i, j), w) in terms {
            let c = coarse.at(i, j).expect("a Loop stencil point inside the coarse hexagon");
            cols.push(c as u32);
            weights.push(w);
        }
        row_ptr.push(cols.len());
    };
    for &(i, j) in &fine.coords {
        if i % 2 == 0 && j % 2 == 0 {
            let v = (i / 2, j / 2);
            let nbrs: Vec<(i64, i64)> =
                DIRS.iter().map(|d| (v.0 + d.0, v.1 + d.1)).filter(|&(a, b)| Axial::ring(a, b) <= ncr).collect();
            if !on_rim(v.0, v.1) {
                let mut t = vec![(v, 10.0 / 16.0)];
                t.extend(nbrs.iter().map(|&u| (u, 1.0 / 16.0)));
                push(&t);
            } else if nbrs.len() == 3 {
                push(&[(v, 1.0)]); // a corner
            } else {
                let mut t = vec![(v, 0.75)];
                t.extend(nbrs.iter().filter(|&&(a, b)| on_rim(a, b)).map(|&u| (u, 0.125)));
                debug_assert_eq!(t.len(), 3);
                push(&t);
            }
        } else {
            // The midpoint of the coarse edge (a, b); its opposite points are c and d.
            let (a, d) = match (i.rem_euclid(2), j.rem_euclid(2)) {
                (1, 0) => (((i - 1) / 2, j / 2), (1, 0)),
                (0, 1) => ((i / 2, (j - 1) / 2), (0, 1)),
                _ => (((i + 1) / 2, (j - 1) / 2), (-1, 1)),
            };
            let b = (a.0 + d.0, a.1 + d.1);
            // The edge's two triangles have their third points at a + d′, d′ the
            // directions 60° either side of d.
            let k = DIRS.iter().position(|&e| e == d).unwrap();
            let (e1, e2) = (DIRS[(k + 1) % 6], DIRS[(k + 5) % 6]);
            let (c1, c2) = ((a.0 + e1.0, a.1 + e1.1), (a.0 + e2.0, a.1 + e2.1));
            let inside = |p: (i64, i64)| Axial::ring(p.0, p.1) <= ncr;
            if inside(c1) && inside(c2) {
                push(&[(a, 0.375), (b, 0.375), (c1, 0.125), (c2, 0.125)]);
            } else {
                push(&[(a, 0.5), (b, 0.5)]);
            }
        }
    }
    Prolongation { n_fine: fine.coords.len(), n_coarse: coarse.coords.len(), row_ptr, cols, weights }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_sum_to_one_and_every_coarse_point_is_used() {
        for n in [1, 2, 3, 4, 7, 10, 11] {
            let p = loop_subdivision(n);
            assert_eq!(p.n_coarse, 3 * coarse_rings(n) * (coarse_rings(n) + 1) + 1);
            let mut used = vec![false; p.n_coarse];
            for f in 0..p.n_fine {
                let s: f64 = p
                    .row(f)
                    .map(|(c, w)| {
                        used[c] = true;
                        w
                    })
                    .sum();
                assert!((s - 1.0).abs() < 1e-15, "n = {n}: row {f} sums to {s}");
            }
            assert!(used.iter().all(|&u| u), "n = {n}: a coarse point interpolates to no fine point");
        }
    }

    #[test]
    fn linear_functions_are_reproduced_inside() {
        // Loop's interior stencils are affine invariant: a linear function of the coarse
        // positions interpolates to the same linear function of the fine ones.
        let n = 8;
        let p = loop_subdivision(n);
        let (fine, coarse) = (hexagon(n), hexagon(coarse_rings(n)));
        let f = |q: [f64; 2]| 0.3 + 1.7 * q[0] - 0.6 * q[1];
        let ring = |q: [f64; 2]| {
            let j = (q[1] * 2.0 / 3f64.sqrt()).round() as i64;
            let i = (q[0] - 0.5 * j as f64).round() as i64;
            Axial::ring(i, j)
        };
        for (k, &q) in fine.points.iter().enumerate() {
            if ring(q) >= n as i64 - 2 {
                continue;
            }
            let v: f64 = p.row(k).map(|(c, w)| w * f([2.0 * coarse.points[c][0], 2.0 * coarse.points[c][1]])).sum();
            assert!((v - f(q)).abs() < 1e-12, "point {k}: {v} vs {}", f(q));
        }
    }
}
