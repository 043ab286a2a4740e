//! Symmetric reductions (issue 13): relax a scene that has a symmetry on one point of each
//! orbit, with the symmetry kept exactly.
//!
//! The hexagonal lattice is mapped onto itself by the mirror y → −y (the lattice line
//! through the centre along +x, where the one-fold d-cone's start puts its fold) and by the
//! rotation by 60° (in the uniform lattice; a c-cone's compressed sector turns by
//! 60°·sin θ₀ in material coordinates and by 60° in space). The rim wall, the push and the
//! held centre are invariant, and the energy is invariant under the lattice's symmetries
//! (isotropic densities of γ and C; the per-triangle operators are built from rest
//! coordinates, which the symmetry maps isometrically). So a state x = P y, with
//!   x_p = Q_p (Π_r y_r),  r = rep(p),
//! (Q_p the group element taking the orbit's representative r to p, Π_r the projection onto
//! what a point fixed by part of the group may do: y = 0 on the mirror line, the axis at the
//! wedge's centre) stays symmetric, and the minimizers work on y.
//!
//! A reduced vector holds the representatives' values of a symmetric vector of the whole
//! sheet, so inner products are the whole sheet's: ⟨a, b⟩ = Σ_r |orbit r| a_r·b_r. With that
//! metric the gradient of E(P y) is the orbit average M⁻¹Pᵀg (M = diag|orbit|) — the whole
//! sheet's gradient at the representatives — and per-point force norms, RMS and every
//! energy are the whole sheet's: a reduced run iterates like the whole sheet restricted to
//! symmetric states. Hessians reduce as K = PᵀHP, and a Newton-type solve H d = −g on the
//! symmetric subspace is K d = −M g̃.

use super::hessian::{block_slot, lower_block_pattern, ElementWeights, HessianKind, HessianPattern};
use super::Model;
use crate::config::SymmetryKind;
use crate::lattice::{hexagon, Lattice};
use crate::sparse::SparseFactor;
use std::borrow::Cow;
use std::collections::HashMap;
use std::sync::Arc;

type M3 = [[f64; 3]; 3];

/// The orbits of a lattice under a symmetry group, and the linear map P between the reduced
/// and the whole sheet's 3N components.
#[derive(Debug, Clone)]
pub struct Symmetry {
    pub kind: SymmetryKind,
    /// Whole-sheet point of each representative (reduced index r → point).
    pub reps: Vec<u32>,
    /// Per point: its representative's reduced index and the group element taking the
    /// representative to it (index into `group`).
    pub rep_of: Vec<u32>,
    element: Vec<u8>,
    group: Vec<M3>,
    /// Per representative: orbit size, and the components it may move (0 or 1 each).
    pub orbit: Vec<u32>,
    pub mask: Vec<[f64; 3]>,
}

fn rz(angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn mul_t(q: &M3, v: [f64; 3]) -> [f64; 3] {
    // qᵀ v
    [0, 1, 2].map(|a| q[0][a] * v[0] + q[1][a] * v[1] + q[2][a] * v[2])
}

fn mul(q: &M3, v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|a| q[a][0] * v[0] + q[a][1] * v[1] + q[a][2] * v[2])
}

impl Symmetry {
    /// The orbits of `lat`'s points under `kind`; None for `SymmetryKind::None`. The lattice
    /// is the uniform hexagon of `lat.rings` rings mapped radially (and, for c-cones,
    /// compressed in angle), so orbits are found on the hexagon's integer coordinates.
    pub fn build(lat: &Lattice, kind: SymmetryKind) -> Option<Symmetry> {
        if kind == SymmetryKind::None {
            return None;
        }
        let hex = hexagon::hexagon(lat.rings);
        let h = 0.5 * 3f64.sqrt();
        // Axial coordinates (i, j): position i·e₁ + j·e₂, e₁ = (1, 0), e₂ = (½, √3/2).
        let axial: Vec<(i64, i64)> = hex
            .points
            .iter()
            .map(|p| {
                let j = (p[1] / h).round() as i64;
                ((p[0] - 0.5 * j as f64).round() as i64, j)
            })
            .collect();
        let index: HashMap<(i64, i64), u32> = axial.iter().enumerate().map(|(v, &ij)| (ij, v as u32)).collect();
        let n = axial.len();
        let (group, fundamental): (Vec<M3>, Box<dyn Fn(i64, i64) -> bool>) = match kind {
            SymmetryKind::Mirror => {
                (vec![rz(0.0), [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]], Box::new(|_, j| j >= 0))
            }
            // The sector 0 ≤ θ < 60° of the uniform hexagon, and the centre.
            _ => (
                (0..6).map(|k| rz(k as f64 * std::f64::consts::FRAC_PI_3)).collect(),
                Box::new(|i, j| (i > 0 && j >= 0) || (i, j) == (0, 0)),
            ),
        };
        // Each point's preimage in the fundamental domain and the element that maps it there.
        let to_domain = |(i, j): (i64, i64)| -> ((i64, i64), u8) {
            match kind {
                SymmetryKind::Mirror => {
                    if j >= 0 {
                        ((i, j), 0)
                    } else {
                        ((i + j, -j), 1)
                    }
                }
                _ => {
                    // Undo 60° turns, (i, j) ↦ (i + j, −i), until in the sector.
                    let (mut a, mut b, mut k) = (i, j, 0u8);
                    while !fundamental(a, b) {
                        (a, b) = (a + b, -a);
                        k += 1;
                    }
                    ((a, b), k)
                }
            }
        };
        let mut reps = Vec::new();
        let mut reduced = vec![u32::MAX; n];
        for (v, &(i, j)) in axial.iter().enumerate() {
            if fundamental(i, j) {
                reduced[v] = reps.len() as u32;
                reps.push(v as u32);
            }
        }
        let mut rep_of = vec![0u32; n];
        let mut element = vec![0u8; n];
        let mut orbit = vec![0u32; reps.len()];
        for (v, &ij) in axial.iter().enumerate() {
            let (d, k) = to_domain(ij);
            let r = reduced[index[&d] as usize];
            rep_of[v] = r;
            element[v] = k;
            orbit[r as usize] += 1;
        }
        let mask = reps
            .iter()
            .map(|&v| {
                let (i, j) = axial[v as usize];
                match kind {
                    SymmetryKind::Mirror if j == 0 => [1.0, 0.0, 1.0],
                    SymmetryKind::Wedge if (i, j) == (0, 0) => [0.0, 0.0, 1.0],
                    _ => [1.0; 3],
                }
            })
            .collect();
        debug_assert_eq!(lat.n_points(), n);
        Some(Symmetry { kind, reps, rep_of, element, group, orbit, mask })
    }

    pub fn n_reduced(&self) -> usize {
        self.reps.len()
    }

    pub fn n_points(&self) -> usize {
        self.rep_of.len()
    }

    fn q(&self, p: usize) -> &M3 {
        &self.group[self.element[p] as usize]
    }

    fn masked(&self, r: usize, v: [f64; 3]) -> [f64; 3] {
        let m = self.mask[r];
        [v[0] * m[0], v[1] * m[1], v[2] * m[2]]
    }

    /// x = P y: the whole sheet's symmetric vector from its representatives' values.
    pub fn expand(&self, y: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; 3 * self.n_points()];
        self.expand_into(y, &mut x);
        x
    }

    pub fn expand_into(&self, y: &[f64], x: &mut [f64]) {
        for (p, &r) in self.rep_of.iter().enumerate() {
            let r = r as usize;
            let v = self.masked(r, [y[3 * r], y[3 * r + 1], y[3 * r + 2]]);
            x[3 * p..3 * p + 3].copy_from_slice(&mul(self.q(p), v));
        }
    }

    /// y = M⁻¹Pᵀx: the orbit average, mapped back to each representative. For a symmetric x
    /// it gives the representatives' values (so `expand` inverts it); for any x it is the
    /// closest symmetric state (a perturbed start is symmetrized by it), and for a gradient
    /// of the whole sheet it is the gradient in the reduced metric.
    pub fn average(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; 3 * self.n_reduced()];
        self.average_into(x, &mut y);
        y
    }

    pub fn average_into(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        for (p, &r) in self.rep_of.iter().enumerate() {
            let r = r as usize;
            let v = mul_t(self.q(p), [x[3 * p], x[3 * p + 1], x[3 * p + 2]]);
            for a in 0..3 {
                y[3 * r + a] += v[a];
            }
        }
        for r in 0..self.n_reduced() {
            let v = self.masked(r, [y[3 * r], y[3 * r + 1], y[3 * r + 2]]);
            let k = self.orbit[r] as f64;
            for a in 0..3 {
                y[3 * r + a] = v[a] / k;
            }
        }
    }

    /// P M⁻¹Pᵀx: the closest symmetric state of the whole sheet (a continuation start whose
    /// asymmetry is predicted to vanish is replaced by it, `study::branch`).
    pub fn symmetric_part(&self, x: &[f64]) -> Vec<f64> {
        self.expand(&self.average(x))
    }

    /// max over points of |x_p − (P M⁻¹Pᵀx)_p|: how far x is from symmetric (a length; for
    /// the mirror, half of max |x_p − the mirror image of its partner|).
    pub fn asymmetry(&self, x: &[f64]) -> f64 {
        let s = self.symmetric_part(x);
        x.chunks_exact(3)
            .zip(s.chunks_exact(3))
            .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt())
            .fold(0.0, f64::max)
    }

    /// A per-point field at the representatives (spacings, masses, held flags).
    pub fn at_reps<T: Copy>(&self, per_point: &[T]) -> Vec<T> {
        self.reps.iter().map(|&v| per_point[v as usize]).collect()
    }

    /// "mirror half, 2,601 of 5,101 points" — for logs and summaries.
    pub fn describe(&self) -> String {
        let what = match self.kind {
            SymmetryKind::Mirror => "mirror half (y ≥ 0)",
            SymmetryKind::Wedge => "60° wedge",
            SymmetryKind::None => "whole sheet",
        };
        format!("{what}: {} of {} points", self.n_reduced(), self.n_points())
    }
}

/// One 3×3 block of the whole sheet's lower triangle and where it lands in K = PᵀHP.
#[derive(Debug, Clone)]
struct BlockMap {
    /// Column and row points (v ≤ w) of the whole sheet's block.
    v: u32,
    w: u32,
    /// Value slots of the block's entries (row b, column a) in the whole sheet's pattern;
    /// usize::MAX above the diagonal of a diagonal block.
    full: [usize; 9],
    /// Value slots (row α, column β) of the reduced lower block it adds to, usize::MAX above
    /// the diagonal of a diagonal block; `transpose`: the block lands as its transpose;
    /// `symmetrize`: two points of one orbit couple, so T + Tᵀ lands on the diagonal block.
    reduced: [usize; 9],
    transpose: bool,
    symmetrize: bool,
}

/// K = PᵀHP on its own block pattern, assembled from the whole sheet's values.
#[derive(Debug, Clone)]
pub struct ReducedHessian {
    pub dim: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    blocks: Vec<BlockMap>,
    /// Diagonal slots set to 1: components no state of the reduction moves, and held points.
    fixed: Vec<usize>,
}

impl ReducedHessian {
    /// The reduced pattern of the whole sheet's Hessian pattern, and the map of each block
    /// (`held`: the model's held points, identity rows).
    pub fn new(sym: &Symmetry, pattern: &HessianPattern, held: &[bool]) -> ReducedHessian {
        let coupled = pattern.coupled();
        let full_slot = |v, a, w, b| pattern.slot(v, a, w, b);
        let nr = sym.n_reduced();
        let mut upper: Vec<Vec<u32>> = (0..nr as u32).map(|r| vec![r]).collect();
        for (v, ws) in coupled.iter().enumerate() {
            for &w in ws {
                let (rv, rw) = (sym.rep_of[v], sym.rep_of[w as usize]);
                let (lo, hi) = (rv.min(rw), rv.max(rw));
                if lo != hi {
                    upper[lo as usize].push(hi);
                }
            }
        }
        let (col_ptr, row_idx) = lower_block_pattern(&mut upper);
        let red_slot = |c: usize, beta: usize, r: usize, alpha: usize| block_slot(&col_ptr, &upper, c, beta, r, alpha);
        let mut blocks = Vec::new();
        for (v, ws) in coupled.iter().enumerate() {
            for &w in ws {
                let w = w as usize;
                let mut full = [usize::MAX; 9];
                for b in 0..3 {
                    for a in 0..3 {
                        if w != v || b >= a {
                            full[3 * b + a] = full_slot(v, a, w, b);
                        }
                    }
                }
                let (rv, rw) = (sym.rep_of[v] as usize, sym.rep_of[w] as usize);
                let transpose = rw < rv;
                let (row, col) = if transpose { (rv, rw) } else { (rw, rv) };
                let mut reduced = [usize::MAX; 9];
                for alpha in 0..3 {
                    for beta in 0..3 {
                        if row != col || alpha >= beta {
                            reduced[3 * alpha + beta] = red_slot(col, beta, row, alpha);
                        }
                    }
                }
                blocks.push(BlockMap {
                    v: v as u32,
                    w: w as u32,
                    full,
                    reduced,
                    transpose,
                    symmetrize: w != v && rw == rv,
                });
            }
        }
        let mut fixed = Vec::new();
        for r in 0..nr {
            for a in 0..3 {
                if sym.mask[r][a] == 0.0 || held[sym.reps[r] as usize] {
                    fixed.push(red_slot(r, a, r, a));
                }
            }
        }
        ReducedHessian { dim: 3 * nr, col_ptr, row_idx, blocks, fixed }
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// K's values from the whole sheet's H on its pattern (held points: identity rows).
    pub fn reduce(&self, sym: &Symmetry, h: &[f64]) -> Vec<f64> {
        let mut k = vec![0.0; self.nnz()];
        for bm in &self.blocks {
            let (v, w) = (bm.v as usize, bm.w as usize);
            let mut blk = [[0.0; 3]; 3]; // blk[b][a]: row component b of w, column a of v
            for b in 0..3 {
                for a in 0..3 {
                    let s = bm.full[3 * b + a];
                    if s != usize::MAX {
                        blk[b][a] = h[s];
                    }
                }
            }
            if v == w {
                for b in 0..3 {
                    for a in b + 1..3 {
                        blk[b][a] = blk[a][b];
                    }
                }
            }
            // T = A_wᵀ blk A_v with A_p = Q_p Π_rep(p).
            let (qw, qv) = (sym.q(w), sym.q(v));
            let (mw, mv) = (sym.mask[sym.rep_of[w] as usize], sym.mask[sym.rep_of[v] as usize]);
            let mut t = [[0.0; 3]; 3];
            for alpha in 0..3 {
                for beta in 0..3 {
                    let mut s = 0.0;
                    for b in 0..3 {
                        for a in 0..3 {
                            s += qw[b][alpha] * blk[b][a] * qv[a][beta];
                        }
                    }
                    t[alpha][beta] = s * mw[alpha] * mv[beta];
                }
            }
            for alpha in 0..3 {
                for beta in 0..3 {
                    let slot = bm.reduced[3 * alpha + beta];
                    if slot == usize::MAX {
                        continue;
                    }
                    k[slot] += if bm.symmetrize {
                        t[alpha][beta] + t[beta][alpha]
                    } else if bm.transpose {
                        t[beta][alpha]
                    } else {
                        t[alpha][beta]
                    };
                }
            }
        }
        for &s in &self.fixed {
            k[s] = 1.0;
        }
        k
    }

    /// The symbolic factorization of K (refused where its factor would not fit).
    pub fn factor(&self, kind: HessianKind) -> Result<crate::sparse::SparseFactor, String> {
        super::hessian::symbolic_factor(kind, self.dim, &self.col_ptr, &self.row_idx)
    }

    /// y = K x.
    pub fn multiply(&self, val: &[f64], x: &[f64]) -> Vec<f64> {
        crate::sparse::symmetric_multiply(&self.col_ptr, &self.row_idx, val, x)
    }
}

/// One triangle of each orbit, and one point of each orbit for the wall and push terms,
/// counted as many times as the orbit has members. On a symmetric state the members'
/// elements land in K = PᵀHP as the same blocks, so K needs 1/|G| of the elements. None
/// where the image of some triangle is not one of the model's (then all are assembled).
fn orbit_weights(sym: &Symmetry, m: &Model) -> Option<ElementWeights> {
    let compose = |g: usize, k: u8| match sym.kind {
        SymmetryKind::Mirror => g ^ k as usize,
        _ => (g + k as usize) % sym.group.len(),
    };
    let member: HashMap<(u32, usize), u32> =
        (0..sym.n_points()).map(|p| ((sym.rep_of[p], sym.element[p] as usize), p as u32)).collect();
    // The point that group element g takes p to (a point fixed by g: itself).
    let image = |p: u32, g: usize| -> Option<u32> {
        let r = sym.rep_of[p as usize];
        match member.get(&(r, compose(g, sym.element[p as usize]))) {
            Some(&q) => Some(q),
            None if sym.orbit[r as usize] == 1 => Some(p),
            None => None,
        }
    };
    let corners = |t: usize| -> [u32; 3] {
        let mut c: Vec<u32> = m.tri_edges[t].iter().flat_map(|&e| m.edges[e as usize]).collect();
        c.sort_unstable();
        c.dedup();
        [c[0], c[1], c[2]]
    };
    let index: HashMap<[u32; 3], usize> = (0..m.n_triangles()).map(|t| (corners(t), t)).collect();
    let mut triangle = vec![0.0; m.n_triangles()];
    for (t, weight) in triangle.iter_mut().enumerate() {
        let mut orbit = Vec::with_capacity(sym.group.len());
        for g in 0..sym.group.len() {
            let mut c = corners(t).map(|p| image(p, g));
            if c.iter().any(Option::is_none) {
                return None;
            }
            c.sort_unstable();
            orbit.push(*index.get(&c.map(Option::unwrap))?);
        }
        orbit.sort_unstable();
        orbit.dedup();
        if orbit[0] == t {
            *weight = orbit.len() as f64;
        }
    }
    let point = (0..sym.n_points())
        .map(|v| {
            let r = sym.rep_of[v] as usize;
            if sym.reps[r] as usize == v {
                sym.orbit[r] as f64
            } else {
                0.0
            }
        })
        .collect();
    Some(ElementWeights { triangle, point })
}

/// The Hessian in a backend's coordinates, for the solvers that factor it (the Gauss–Newton
/// preconditioner, Newton): the whole sheet's pattern, or its reduction K = PᵀHP.
#[derive(Debug, Clone)]
pub struct SystemHessian {
    pub pattern: HessianPattern,
    reduction: Option<(Arc<Symmetry>, ReducedHessian, Option<ElementWeights>)>,
}

impl SystemHessian {
    pub fn new(m: &Model, kind: HessianKind, symmetry: Option<&Arc<Symmetry>>) -> SystemHessian {
        let pattern = HessianPattern::new(m, kind);
        let reduction = symmetry.map(|s| (s.clone(), ReducedHessian::new(s, &pattern, &m.held), orbit_weights(s, m)));
        SystemHessian { pattern, reduction }
    }

    pub fn is_reduced(&self) -> bool {
        self.reduction.is_some()
    }

    /// How many of the model's triangles an assembly evaluates (one of each orbit where the
    /// reduction has its orbits' weights).
    pub fn triangles_assembled(&self, m: &Model) -> usize {
        match &self.reduction {
            Some((_, _, Some(w))) => w.triangle.iter().filter(|&&c| c != 0.0).count(),
            _ => m.n_triangles(),
        }
    }

    pub fn nnz(&self) -> usize {
        match &self.reduction {
            Some((_, k, _)) => k.nnz(),
            None => self.pattern.nnz(),
        }
    }

    /// The symbolic factorization (refused where the factor would not fit).
    pub fn factor(&self) -> Result<SparseFactor, String> {
        match &self.reduction {
            Some((_, k, _)) => k.factor(self.pattern.kind()),
            None => self.pattern.factor(),
        }
    }

    /// The whole sheet's vector for one in these coordinates (a state or a direction).
    pub fn whole<'a>(&self, x: &'a [f64]) -> Cow<'a, [f64]> {
        match &self.reduction {
            Some((s, _, _)) => Cow::Owned(s.expand(x)),
            None => Cow::Borrowed(x),
        }
    }

    pub fn assemble(&self, m: &Model, x: &[f64]) -> Vec<f64> {
        self.assemble_as(m, x, self.pattern.kind())
    }

    /// The Hessian of either kind at x (in these coordinates), as values on this pattern.
    pub fn assemble_as(&self, m: &Model, x: &[f64], kind: HessianKind) -> Vec<f64> {
        let mut val = Vec::new();
        self.assemble_into(m, x, kind, &mut val);
        val
    }

    /// The same into `val`, reusing its storage on the whole sheet (a reduction, a fraction
    /// of the sheet, assembles the whole sheet's H into a temporary first).
    pub fn assemble_into(&self, m: &Model, x: &[f64], kind: HessianKind, val: &mut Vec<f64>) {
        match &self.reduction {
            Some((s, k, w)) => {
                let mut whole = Vec::new();
                self.pattern.assemble_weighted(m, &s.expand(x), kind, w.as_ref(), &mut whole);
                *val = k.reduce(s, &whole);
            }
            None => self.pattern.assemble_weighted(m, x, kind, None, val),
        }
    }

    /// A v for values `val` of this system's matrix (the whole sheet's H or K).
    pub fn multiply(&self, val: &[f64], v: &[f64]) -> Vec<f64> {
        match &self.reduction {
            Some((_, k, _)) => k.multiply(val, v),
            None => self.pattern.multiply(val, v),
        }
    }

    /// A gradient in these coordinates made the right-hand side of a solve: on a reduction
    /// the metric's gradient g̃ becomes Pᵀg = M g̃ (so K d = −M g̃ is H d = −g).
    pub fn weight_rhs(&self, v: &mut [f64]) {
        if let Some((s, _, _)) = &self.reduction {
            for (r, &k) in s.orbit.iter().enumerate() {
                v[3 * r..3 * r + 3].iter_mut().for_each(|c| *c *= k as f64);
            }
        }
    }

    /// ⟨a, b⟩ of the whole sheet, for vectors in these coordinates.
    pub fn dot(&self, a: &[f64], b: &[f64]) -> f64 {
        match &self.reduction {
            Some((s, _, _)) => (0..s.n_reduced())
                .map(|r| s.orbit[r] as f64 * (0..3).map(|c| a[3 * r + c] * b[3 * r + c]).sum::<f64>())
                .sum(),
            None => a.iter().zip(b).map(|(x, y)| x * y).sum(),
        }
    }

    /// The unit rotation about the axis in these coordinates, where it is a zero mode of
    /// the problem (`Model::rotation_generator`); a mirror breaks it, a wedge keeps it.
    pub fn rotation(&self, m: &Model, x: &[f64]) -> Option<Vec<f64>> {
        let r = m.rotation_generator(&self.whole(x))?;
        match &self.reduction {
            None => Some(r),
            Some((s, _, _)) => {
                let red = s.average(&r);
                // In the subspace only if averaging kept it (unit norm in the whole metric).
                let n2 = self.dot(&red, &red);
                (n2 > 0.5).then(|| red.iter().map(|v| v / n2.sqrt()).collect())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{BoundaryBending, LatticeConfig, LatticeKind};

    fn lattice(kind: LatticeKind, rings: usize) -> Lattice {
        Lattice::build(&LatticeConfig {
            kind,
            rings,
            side: 1.2,
            half_angle_deg: (kind == LatticeKind::Cone).then_some(80.0),
            boundary_bending: BoundaryBending::None,
            density: vec![crate::config::DensityRegion { r: 0.9, w: 0.1, s: -0.003 }],
            symmetry: SymmetryKind::None,
            resolve: None,
        })
        .unwrap()
    }

    #[test]
    fn orbits_cover_the_lattice_once() {
        for (lk, kind, rings) in
            [(LatticeKind::Disk, SymmetryKind::Mirror, 5), (LatticeKind::Cone, SymmetryKind::Wedge, 6)]
        {
            let lat = lattice(lk, rings);
            let s = Symmetry::build(&lat, kind).unwrap();
            let n = lat.n_points();
            assert_eq!(s.orbit.iter().sum::<u32>() as usize, n);
            match kind {
                // 2n+1 points on the mirror line, the rest in pairs.
                SymmetryKind::Mirror => assert_eq!(s.n_reduced(), (n + 2 * rings + 1) / 2),
                _ => assert_eq!(s.n_reduced(), (n - 1) / 6 + 1),
            }
            // The group maps rest coordinates onto rest coordinates (in space, for the
            // c-cone, a turn by 60° is one by 60°·sin θ₀ in material angle).
            let sin0 = lat.half_angle.map(|t| t.sin()).unwrap_or(1.0);
            for p in 0..n {
                let r = s.reps[s.rep_of[p] as usize] as usize;
                let (a, b) = (lat.rest[r], lat.rest[p]);
                let turn = |u: [f64; 2]| {
                    let t = crate::lattice::cone::angle(u) / sin0;
                    let rr = (u[0] * u[0] + u[1] * u[1]).sqrt();
                    [rr * t.cos(), rr * t.sin(), 0.0]
                };
                let m = mul(s.q(p), turn(a));
                let t = turn(b);
                assert!((m[0] - t[0]).abs() < 1e-9 && (m[1] - t[1]).abs() < 1e-9, "point {p}: {m:?} vs {t:?}");
            }
        }
    }

    #[test]
    fn expand_and_average_are_adjoint_and_inverse() {
        let lat = lattice(LatticeKind::Cone, 5);
        let s = Symmetry::build(&lat, SymmetryKind::Wedge).unwrap();
        let y: Vec<f64> = (0..3 * s.n_reduced()).map(|i| ((i * 37 % 101) as f64 - 50.0) / 7.0).collect();
        let y = s.average(&s.expand(&y)); // onto the reduction's subspace (the centre on the axis)
        let x = s.expand(&y);
        let back = s.average(&x);
        assert!(y.iter().zip(&back).all(|(a, b)| (a - b).abs() < 1e-12));
        // ⟨P y, g⟩ = Σ_r |orbit r| y_r·(M⁻¹Pᵀg)_r for any g.
        let g: Vec<f64> = (0..3 * s.n_points()).map(|i| ((i * 53 % 89) as f64 - 44.0) / 5.0).collect();
        let lhs: f64 = x.iter().zip(&g).map(|(a, b)| a * b).sum();
        let gr = s.average(&g);
        let rhs: f64 = (0..s.n_reduced())
            .map(|r| s.orbit[r] as f64 * (0..3).map(|a| y[3 * r + a] * gr[3 * r + a]).sum::<f64>())
            .sum();
        assert!((lhs - rhs).abs() < 1e-9 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
    }
}
