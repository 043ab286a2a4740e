//! The Gauss–Newton approximation of the energy's Hessian, as a sparse symmetric matrix over
//! the 3N components (lower triangle, compressed columns).
//!
//! Per triangle the energy is quadratic in γ = O_tΔ and in C = K_tθ (equations (1)–(2) with
//! the operators of appendix A), so its Hessian is
//!   A_t J_Δᵀ O_tᵀ S O_t J_Δ + A_b J_θᵀ K_tᵀ B K_t J_θ + Σ_e (∂E/∂Δ_e) ∂²Δ_e + Σ_e (∂E/∂θ_e) ∂²θ_e,
//! with S, B the (constant) Hessians of the energy densities and J the Jacobians of the edge
//! measures. Gauss–Newton keeps the first two terms: positive semi-definite, and exactly the
//! split between stiff stretching (∝ Yh/a²) and soft bending (∝ Yh³/a⁴) that makes thin
//! sheets ill-conditioned. Of the rest it keeps the tension part of the edge term
//! (∂E/∂Δ_e > 0 times ∂²Δ_e = [[I, −I], [−I, I]]/ℓ₀) and the wall's normal term
//! U''(s)∇s∇sᵀ (§II, r⁻⁸ rim), both PSD too. Held points get identity rows.
//!
//! The exact Hessian ([`HessianKind::Exact`], for Newton and the stability certificate)
//! keeps all four terms, the unclipped density Hessians (κ_G makes the bending one
//! indefinite), the full 3×3 wall Hessian and the push term's Hessian at the centre point.

use super::geometry::{edge_strain, hinge_angle, hinge_hessian};
use super::material::Material;
use super::operators::{apply, apply_t, Op};
use super::Model;
use crate::lattice::NONE;
use nalgebra::{Matrix3, SymmetricEigen};
use rayon::prelude::*;

/// Up to six points per triangle: its own three and the wing points of its edges.
const MAX_PATCH: usize = 6;
type Patch = ([u32; MAX_PATCH], usize);
/// A dense element matrix over a patch's 3·6 components.
type Element = [[f64; 3 * MAX_PATCH]; 3 * MAX_PATCH];

/// How many times each triangle's element and each point's wall and push terms enter an
/// assembly (0: not evaluated).
#[derive(Debug, Clone)]
pub(crate) struct ElementWeights {
    pub triangle: Vec<f64>,
    pub point: Vec<f64>,
}

/// Which approximation of the energy's Hessian to assemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HessianKind {
    /// Positive semi-definite: the Gram terms, tension edges and the wall's normal term.
    GaussNewton,
    /// The full second derivative of the energy.
    Exact,
}

/// The fixed sparsity pattern (lower triangle of the 3N × 3N matrix) and each triangle's patch.
#[derive(Debug, Clone)]
pub struct HessianPattern {
    pub dim: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Per point: the points it couples to with index ≥ its own, sorted (itself first).
    upper: Vec<Vec<u32>>,
    patches: Vec<Patch>,
    kind: HessianKind,
    /// Hessians of the stretching and bending densities, projected to PSD (Gauss–Newton)
    /// and exact.
    s_hess: Matrix3<f64>,
    b_hess: Matrix3<f64>,
    s_exact: Matrix3<f64>,
    b_exact: Matrix3<f64>,
}

/// The lower triangle, in compressed columns, of a matrix of 3×3 blocks over points whose
/// coupled points w ≥ v are `upper[v]` (v itself first; the rest is sorted and deduplicated
/// here). Within a column's block of point w the three rows are contiguous.
pub(crate) fn lower_block_pattern(upper: &mut [Vec<u32>]) -> (Vec<usize>, Vec<usize>) {
    for u in upper.iter_mut() {
        u[1..].sort_unstable();
        u.dedup();
    }
    let mut col_ptr = Vec::with_capacity(3 * upper.len() + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0);
    for (v, u) in upper.iter().enumerate() {
        for a in 0..3 {
            for &w in u {
                let first = if w as usize == v { a } else { 0 };
                for b in first..3 {
                    row_idx.push(3 * w as usize + b);
                }
            }
            col_ptr.push(row_idx.len());
        }
    }
    (col_ptr, row_idx)
}

/// Index into the values of [`lower_block_pattern`] of entry (row 3w+b, column 3v+a), w ≥ v
/// (b ≥ a within one point).
pub(crate) fn block_slot(col_ptr: &[usize], upper: &[Vec<u32>], v: usize, a: usize, w: usize, b: usize) -> usize {
    let c = 3 * v + a;
    if w == v {
        return col_ptr[c] + b - a;
    }
    let rank = upper[v][1..].binary_search(&(w as u32)).expect("pair outside the pattern") + 1;
    col_ptr[c] + (3 - a) + 3 * (rank - 1) + b
}

/// The symbolic Cholesky analysis of a Hessian pattern of `kind` (the whole sheet's or a
/// symmetric reduction's), refused before any work where its factor would not fit in memory.
pub(crate) fn symbolic_factor(
    kind: HessianKind,
    dim: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
) -> Result<crate::sparse::SparseFactor, String> {
    let what = match kind {
        HessianKind::GaussNewton => "Gauss–Newton preconditioner",
        HessianKind::Exact => "exact Hessian",
    };
    let estimate = crate::sparse::estimated_factor_bytes(dim) as f64;
    let avail = crate::config::available_memory_bytes() as f64;
    if estimate > avail {
        return Err(format!(
            "{what}: a sparse Cholesky factor of this {}-point lattice needs an estimated {:.1} GiB, more than the \
             {:.1} GiB of memory available; use a coarser lattice or a method without a factor (fire, cg, \
             lbfgs with the diagonal preconditioner)",
            dim / 3,
            estimate / (1u64 << 30) as f64,
            avail / (1u64 << 30) as f64
        ));
    }
    let f = crate::sparse::SparseFactor::new(dim, col_ptr.to_vec(), row_idx.to_vec())?;
    f.check_memory(what)?;
    Ok(f)
}

fn patch_of(m: &Model, t: usize) -> Patch {
    let mut p = ([NONE; MAX_PATCH], 0);
    let mut add = |v: u32| {
        if v != NONE && !p.0[..p.1].contains(&v) {
            p.0[p.1] = v;
            p.1 += 1;
        }
    };
    for &e in &m.tri_edges[t] {
        let e = e as usize;
        m.edges[e].into_iter().for_each(&mut add);
        m.wings[e].into_iter().for_each(&mut add);
    }
    p
}

/// The Hessian of a quadratic density from its gradient function (exact: the gradient is
/// linear); with `clip`, negative eigenvalues are clipped so the approximation stays PSD for
/// any κ_G.
fn density_hessian(grad: impl Fn([f64; 3]) -> [f64; 3], clip: bool) -> Matrix3<f64> {
    let g0 = grad([0.0; 3]);
    let mut h = Matrix3::zeros();
    for j in 0..3 {
        let mut u = [0.0; 3];
        u[j] = 1.0;
        let g = grad(u);
        for i in 0..3 {
            h[(i, j)] = g[i] - g0[i];
        }
    }
    let h = 0.5 * (h + h.transpose());
    if !clip {
        return h;
    }
    let eig = SymmetricEigen::new(h);
    let d = Matrix3::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0)));
    eig.eigenvectors * d * eig.eigenvectors.transpose()
}

fn op_matrix(op: &Op) -> Matrix3<f64> {
    Matrix3::from_row_slice(op)
}

impl HessianPattern {
    pub fn new(m: &Model, kind: HessianKind) -> HessianPattern {
        let n = m.n_points;
        let patches: Vec<Patch> = (0..m.n_triangles()).map(|t| patch_of(m, t)).collect();
        let mut upper: Vec<Vec<u32>> = (0..n as u32).map(|v| vec![v]).collect();
        for (p, k) in &patches {
            for &a in &p[..*k] {
                for &b in &p[..*k] {
                    if b > a {
                        upper[a as usize].push(b);
                    }
                }
            }
        }
        let (col_ptr, row_idx) = lower_block_pattern(&mut upper);
        let dim = 3 * n;
        let mat: Material = m.material;
        HessianPattern {
            dim,
            col_ptr,
            row_idx,
            upper,
            patches,
            kind,
            s_hess: density_hessian(|g| mat.stretching(g).1, true),
            b_hess: density_hessian(|c| mat.bending(c).2, true),
            s_exact: density_hessian(|g| mat.stretching(g).1, false),
            b_exact: density_hessian(|c| mat.bending(c).2, false),
        }
    }

    pub fn kind(&self) -> HessianKind {
        self.kind
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The symbolic Cholesky analysis of this pattern, ready for numeric factorizations.
    pub fn factor(&self) -> Result<crate::sparse::SparseFactor, String> {
        symbolic_factor(self.kind, self.dim, &self.col_ptr, &self.row_idx)
    }

    /// Index into the value array of entry (row 3w+b, column 3v+a), w ≥ v.
    pub(crate) fn slot(&self, v: usize, a: usize, w: usize, b: usize) -> usize {
        block_slot(&self.col_ptr, &self.upper, v, a, w, b)
    }

    /// Per point v: the points w ≥ v it couples to (itself first, then ascending).
    pub(crate) fn coupled(&self) -> &[Vec<u32>] {
        &self.upper
    }

    fn element(&self, m: &Model, x: &[f64], t: usize, kind: HessianKind, out: &mut Element) {
        for row in out.iter_mut() {
            row.fill(0.0);
        }
        let (pv, k) = &self.patches[t];
        let local = |v: u32| pv[..*k].iter().position(|&u| u == v).expect("point of the patch");
        let pt = |v: u32| {
            let i = 3 * v as usize;
            [x[i], x[i + 1], x[i + 2]]
        };
        let te = m.tri_edges[t];
        // Rows of J_Δ and J_θ over the patch's components.
        let mut jd = [[0.0; 3 * MAX_PATCH]; 3];
        let mut jt = [[0.0; 3 * MAX_PATCH]; 3];
        let mut delta = [0.0; 3];
        let mut theta = [0.0; 3];
        let exact = kind == HessianKind::Exact;
        for (kk, &e) in te.iter().enumerate() {
            let e = e as usize;
            let [p, q] = m.edges[e];
            let (dv, dq) = edge_strain(pt(p), pt(q), m.rest_length[e]);
            delta[kk] = dv;
            let (lp, lq) = (local(p), local(q));
            for c in 0..3 {
                jd[kk][3 * lq + c] = dq[c];
                jd[kk][3 * lp + c] = -dq[c];
            }
            let [a, b] = m.wings[e];
            if b != NONE {
                let (th, g) = hinge_angle(pt(p), pt(q), pt(a), pt(b));
                theta[kk] = th;
                for (r, v) in [p, q, a, b].into_iter().enumerate() {
                    let l = local(v);
                    for c in 0..3 {
                        jt[kk][3 * l + c] += g[r][c];
                    }
                }
            }
        }
        // Stretching: A_t Oᵀ S O, and the tension term of each edge.
        let o = op_matrix(&m.strain_op[t]);
        let (s_hess, b_hess) = if exact { (self.s_exact, self.b_exact) } else { (self.s_hess, self.b_hess) };
        let ws = m.area[t] * o.transpose() * s_hess * o;
        let gamma = apply(&m.strain_op[t], delta);
        let de = apply_t(&m.strain_op[t], m.material.stretching(gamma).1);
        let n = 3 * k;
        let mut add_gram = |w: &Matrix3<f64>, j: &[[f64; 3 * MAX_PATCH]; 3]| {
            for i in 0..3 {
                for l in 0..3 {
                    let wil = w[(i, l)];
                    if wil == 0.0 {
                        continue;
                    }
                    for r in 0..n {
                        let jr = wil * j[i][r];
                        if jr == 0.0 {
                            continue;
                        }
                        for c in 0..n {
                            out[r][c] += jr * j[l][c];
                        }
                    }
                }
            }
        };
        add_gram(&ws, &jd);
        if m.bend_area[t] > 0.0 {
            let kop = op_matrix(&m.curvature_op[t]);
            let wb = m.bend_area[t] * kop.transpose() * b_hess * kop;
            add_gram(&wb, &jt);
        }
        for (kk, &e) in te.iter().enumerate() {
            let sigma = m.area[t] * de[kk];
            if sigma > 0.0 || (exact && sigma != 0.0) {
                let e = e as usize;
                let [p, q] = m.edges[e];
                let w = sigma / m.rest_length[e];
                let (lp, lq) = (local(p), local(q));
                for c in 0..3 {
                    out[3 * lp + c][3 * lp + c] += w;
                    out[3 * lq + c][3 * lq + c] += w;
                    out[3 * lp + c][3 * lq + c] -= w;
                    out[3 * lq + c][3 * lp + c] -= w;
                }
            }
        }
        if exact && m.bend_area[t] > 0.0 {
            // Σ_e (∂E/∂θ_e) ∂²θ_e over the triangle's hinges.
            let c = apply(&m.curvature_op[t], theta);
            let dth = apply_t(&m.curvature_op[t], m.material.bending(c).2);
            for (kk, &e) in te.iter().enumerate() {
                let e = e as usize;
                let [p, q] = m.edges[e];
                let [a, b] = m.wings[e];
                let tau = m.bend_area[t] * dth[kk];
                if b == NONE || tau == 0.0 {
                    continue;
                }
                let hh = hinge_hessian(pt(p), pt(q), pt(a), pt(b));
                let loc = [p, q, a, b].map(local);
                for (i, &li) in loc.iter().enumerate() {
                    for (j, &lj) in loc.iter().enumerate() {
                        for r in 0..3 {
                            for cc in 0..3 {
                                out[3 * li + r][3 * lj + cc] += tau * hh[3 * i + r][3 * j + cc];
                            }
                        }
                    }
                }
            }
        }
    }

    /// The Hessian of this pattern's kind at positions x, as values on this pattern.
    pub fn assemble(&self, m: &Model, x: &[f64]) -> Vec<f64> {
        self.assemble_as(m, x, self.kind)
    }

    /// The Hessian of either kind (the pattern is the same for both).
    pub fn assemble_as(&self, m: &Model, x: &[f64], kind: HessianKind) -> Vec<f64> {
        let mut val = Vec::new();
        self.assemble_weighted(m, x, kind, None, &mut val);
        val
    }

    /// The Hessian with each triangle's element and each point's wall and push terms counted
    /// `weights` times, a weight 0 not evaluated: on a symmetric state one member of each
    /// orbit, counted for all (`symmetry::orbit_weights`), gives the same reduction PᵀHP.
    ///
    /// The triangles' elements are summed in parallel by column ranges: the value array is
    /// stored by columns, so each task owns a contiguous slice of it — the columns of a run
    /// of points — and adds, in triangle order, the entries of every element whose patch
    /// reaches those columns. A triangle on the boundary of two ranges is evaluated by both
    /// (each keeps its own columns' entries). The sum in every slot runs in the same order
    /// as a serial loop over the triangles, so the values do not depend on the threads.
    ///
    /// The values go into `val`, whose storage a loop of assemblies reuses: allocated
    /// afresh, the paper sheet's 47 MB array cost Newton 11,500 page faults an iteration.
    pub(crate) fn assemble_weighted(
        &self,
        m: &Model,
        x: &[f64],
        kind: HessianKind,
        weights: Option<&ElementWeights>,
        val: &mut Vec<f64>,
    ) {
        let tri_weight = |t: usize| weights.map_or(1.0, |w| w.triangle[t]);
        let point_weight = |v: usize| weights.map_or(1.0, |w| w.point[v]);
        val.clear();
        val.resize(self.nnz(), 0.0);
        let n = m.n_points;
        // A few ranges per thread balance the load; each should hold many rings' points.
        let parts = (4 * rayon::current_num_threads()).min(n.div_ceil(512)).max(1);
        let bounds: Vec<usize> = (0..=parts).map(|p| p * n / parts).collect();
        let mut slices: Vec<(usize, usize, &mut [f64])> = Vec::with_capacity(parts);
        let mut rest: &mut [f64] = val;
        for p in 0..parts {
            let (lo, hi) = (bounds[p], bounds[p + 1]);
            let len = self.col_ptr[3 * hi] - self.col_ptr[3 * lo];
            let (mine, tail) = std::mem::take(&mut rest).split_at_mut(len);
            slices.push((lo, hi, mine));
            rest = tail;
        }
        slices.into_par_iter().for_each(|(lo, hi, out)| {
            let offset = self.col_ptr[3 * lo];
            let mut el: Element = [[0.0; 3 * MAX_PATCH]; 3 * MAX_PATCH];
            for (t, (pv, k)) in self.patches.iter().enumerate() {
                let pv = &pv[..*k];
                let weight = tri_weight(t);
                if weight == 0.0 || !pv.iter().any(|&v| (lo..hi).contains(&(v as usize))) {
                    continue;
                }
                self.element(m, x, t, kind, &mut el);
                for (li, &vi) in pv.iter().enumerate() {
                    for (lj, &vj) in pv.iter().enumerate() {
                        let (vi, vj) = (vi as usize, vj as usize);
                        // Column point v ≤ row point w; within one point, row ≥ column.
                        if vj > vi || !(lo..hi).contains(&vj) || m.held[vi] || m.held[vj] {
                            continue;
                        }
                        for a in 0..3 {
                            for b in 0..3 {
                                if vi == vj && b < a {
                                    continue;
                                }
                                out[self.slot(vj, a, vi, b) - offset] += weight * el[3 * li + b][3 * lj + a];
                            }
                        }
                    }
                }
            }
        });
        let exact = kind == HessianKind::Exact;
        if let Some(wall) = m.wall {
            for v in (0..m.n_points).filter(|&v| !m.held[v] && point_weight(v) != 0.0) {
                let xv = [x[3 * v], x[3 * v + 1], x[3 * v + 2]];
                let h = if exact { wall.hessian(xv) } else { wall.normal_hessian(xv) };
                for a in 0..3 {
                    for b in a..3 {
                        val[self.slot(v, a, v, b)] += point_weight(v) * h[a][b];
                    }
                }
            }
        }
        if let (true, Some((v, push))) = (exact, m.push) {
            if !m.held[v] {
                let h = push.hessian([x[3 * v], x[3 * v + 1], x[3 * v + 2]]);
                for a in 0..3 {
                    for b in a..3 {
                        val[self.slot(v, a, v, b)] += point_weight(v) * h[a][b];
                    }
                }
            }
        }
        for v in (0..m.n_points).filter(|&v| m.held[v]) {
            for a in 0..3 {
                val[self.slot(v, a, v, a)] = 1.0;
            }
        }
    }

    /// y = H x for values `val` on this pattern.
    pub fn multiply(&self, val: &[f64], x: &[f64]) -> Vec<f64> {
        crate::sparse::symmetric_multiply(&self.col_ptr, &self.row_idx, val, x)
    }
}
