//! Sparse symmetric factorization on a fixed pattern: the one place the project talks to
//! faer's sparse Cholesky. The symbolic analysis (AMD ordering, supernodes) is done once per
//! pattern; each numeric factorization and solve reuses the factor's storage and one
//! workspace, so a loop of factorizations (Gauss–Newton refreshes, Newton iterations, the
//! stability certificate) allocates nothing after the first.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LdltRef, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Estimated peak bytes of the symbolic analysis and factor of a `dim`-row stiffness matrix
/// of a triangulated sheet, before its pattern exists. The symbolic analysis itself needs
/// memory of the order of the factor (measured: a 1,000,519-point sheet passed 20 GB within
/// two minutes of it), so this is checked first: nnz(L) ≈ 25·n·log₂n, fitted to the
/// 67,951-point paper sheet (89.3 M nonzeros for n = 203,853), as fill grows for a planar
/// mesh under a good ordering; 8 bytes each, ×2.5 for the analysis's own structures and the
/// matrix copies.
pub fn estimated_factor_bytes(dim: usize) -> u64 {
    let n = dim as f64;
    (2.5 * 8.0 * 25.0 * n * n.log2().max(1.0)) as u64
}

/// A symmetric matrix's lower triangle in compressed columns (rows sorted in each column,
/// the diagonal first), and a Cholesky (LLᵀ) or, for an indefinite matrix, an LDLᵀ
/// factorization of it plus a diagonal shift.
pub struct SparseFactor {
    dim: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    /// The values factored last (the matrix plus its shift), kept for the permutation pass.
    shifted: Vec<f64>,
    work: MemBuffer,
    work_bytes: usize,
    par: Par,
    factored: Option<Kind>,
}

/// Which factorization `l_values` holds.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Llt,
    Ldlt,
}

impl SparseFactor {
    pub fn new(dim: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Result<SparseFactor, String> {
        SparseFactor::with_order(dim, col_ptr, row_idx, None)
    }

    /// With `order` (the unknowns in elimination order) instead of faer's AMD ordering.
    pub fn with_order(
        dim: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        order: Option<&[usize]>,
    ) -> Result<SparseFactor, String> {
        let sym = SymbolicSparseColMatRef::new_checked(dim, dim, &col_ptr, None, &row_idx);
        if let Some(o) = order {
            let mut seen = vec![false; dim];
            if o.len() != dim || !o.iter().all(|&k| k < dim && !std::mem::replace(&mut seen[k], true)) {
                return Err(format!("an ordering of {} unknowns is not a permutation of the {dim} rows", o.len()));
            }
        }
        let inverse: Option<Vec<usize>> = order.map(|o| {
            let mut inv = vec![0; o.len()];
            for (new, &old) in o.iter().enumerate() {
                inv[old] = new;
            }
            inv
        });
        let ordering = match (order, &inverse) {
            (Some(f), Some(i)) => SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(f, i, dim)),
            _ => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(sym, Side::Lower, ordering, Default::default())
            .map_err(|e| format!("symbolic Cholesky analysis failed: {e:?}"))?;
        let par = faer::get_global_parallelism();
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        ]);
        let nnz = row_idx.len();
        Ok(SparseFactor {
            dim,
            col_ptr,
            row_idx,
            l_values: Vec::new(),
            shifted: vec![0.0; nnz],
            work: MemBuffer::new(req),
            work_bytes: req.size_bytes(),
            symbolic,
            par,
            factored: None,
        })
    }

    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Nonzeros of the factor L (from the symbolic analysis, before any numeric work).
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }
    /// Bytes the numeric factorization will hold: L, the shifted copy of the matrix and the
    /// workspace.
    pub fn factor_bytes(&self) -> u64 {
        8 * (self.symbolic.len_val() + self.row_idx.len()) as u64 + self.work_bytes as u64
    }

    /// Positions of the diagonal entries in the value array.
    pub fn diagonal_slots(&self) -> impl Iterator<Item = usize> + '_ {
        self.col_ptr[..self.dim].iter().copied()
    }

    /// Refuse, before any numeric work, a factor that would not fit in the memory available
    /// now (the symbolic analysis knows its size exactly).
    pub fn check_memory(&self, what: &str) -> Result<(), String> {
        let need = self.factor_bytes();
        let avail = crate::config::available_memory_bytes();
        if need > avail {
            return Err(format!(
                "{what}: the sparse Cholesky factor needs {} MiB ({} nonzeros in L), more than the {} MiB of memory available; \
                 use a coarser lattice or a method without a factor (fire, cg, lbfgs with the diagonal preconditioner)",
                need >> 20,
                self.factor_nnz(),
                avail >> 20
            ));
        }
        Ok(())
    }

    /// Factor A + diag(shift); false (and nothing usable) when it is not numerically
    /// definite.
    pub fn factor(&mut self, values: &[f64], shift: &[f64]) -> bool {
        self.load_shifted(values, shift);
        let a = lower_ref(self.dim, &self.col_ptr, &self.row_idx, &self.shifted);
        let stack = MemStack::new(&mut self.work);
        let ok = self
            .symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                a,
                Side::Lower,
                LltRegularization::default(),
                self.par,
                stack,
                Default::default(),
            )
            .is_ok();
        self.factored = ok.then_some(Kind::Llt);
        ok
    }

    /// Factor A + diag(shift) as L D Lᵀ without pivoting (in the fill-reducing order), for
    /// a matrix that need not be definite; the number of negative pivots, which is the
    /// number of negative eigenvalues (Sylvester's law of inertia), or None where a pivot
    /// is zero or not finite. Without pivoting this is only as stable as the matrix is
    /// close to definite: meant for a few negative eigenvalues well apart from zero.
    pub fn factor_ldlt(&mut self, values: &[f64], shift: &[f64]) -> Option<usize> {
        self.load_shifted(values, shift);
        let a = lower_ref(self.dim, &self.col_ptr, &self.row_idx, &self.shifted);
        let stack = MemStack::new(&mut self.work);
        let ok = self
            .symbolic
            .factorize_numeric_ldlt(
                &mut self.l_values,
                a,
                Side::Lower,
                LdltRegularization::default(),
                self.par,
                stack,
                Default::default(),
            )
            .is_ok();
        self.factored = None;
        if !ok {
            return None;
        }
        let pivots = self.ldlt_pivots();
        if pivots.iter().any(|d| !d.is_finite() || *d == 0.0) {
            return None;
        }
        self.factored = Some(Kind::Ldlt);
        Some(pivots.iter().filter(|d| **d < 0.0).count())
    }

    /// The diagonal D of the LDLᵀ factor just computed: the first value of each column
    /// (simplicial), or the diagonal of each supernode's column-major block (supernodal).
    fn ldlt_pivots(&self) -> Vec<f64> {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => s.col_ptr()[..self.dim].iter().map(|&c| self.l_values[c]).collect(),
            SymbolicCholeskyRaw::Supernodal(s) => {
                let mut d = Vec::with_capacity(self.dim);
                let (begin, end) = (s.supernode_begin(), s.supernode_end());
                let (vptr, rptr) = (s.col_ptr_for_val(), s.col_ptr_for_row_idx());
                for k in 0..s.n_supernodes() {
                    let cols = end[k] - begin[k];
                    let rows = cols + (rptr[k + 1] - rptr[k]);
                    d.extend((0..cols).map(|j| self.l_values[vptr[k] + j * rows + j]));
                }
                d
            }
        }
    }

    /// The matrix to factor, A + diag(shift), into `self.shifted` (and the factor's storage
    /// allocated on first use).
    fn load_shifted(&mut self, values: &[f64], shift: &[f64]) {
        if self.l_values.is_empty() {
            self.l_values = vec![0.0; self.symbolic.len_val()];
        }
        self.shifted.copy_from_slice(values);
        for (c, s) in self.col_ptr[..self.dim].iter().zip(shift) {
            self.shifted[*c] += s;
        }
    }

    pub fn is_factored(&self) -> bool {
        self.factored.is_some()
    }

    /// v ← (A + diag(shift))⁻¹ v with the last successful factorization.
    pub fn solve(&mut self, v: &mut [f64]) {
        let n = v.len();
        let rhs = MatMut::from_column_major_slice_mut(v, n, 1);
        let stack = MemStack::new(&mut self.work);
        match self.factored.expect("solve before a successful factorization") {
            Kind::Llt => {
                LltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(Conj::No, rhs, self.par, stack)
            }
            Kind::Ldlt => {
                LdltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(Conj::No, rhs, self.par, stack)
            }
        }
    }
}

fn lower_ref<'a>(
    dim: usize,
    col_ptr: &'a [usize],
    row_idx: &'a [usize],
    val: &'a [f64],
) -> SparseColMatRef<'a, usize, f64> {
    SparseColMatRef::new(SymbolicSparseColMatRef::new_checked(dim, dim, col_ptr, None, row_idx), val)
}

/// y = A x for a symmetric A given by its lower triangle (col_ptr, row_idx, val).
pub fn symmetric_multiply(col_ptr: &[usize], row_idx: &[usize], val: &[f64], x: &[f64]) -> Vec<f64> {
    let dim = col_ptr.len() - 1;
    let mut y = vec![0.0; dim];
    for c in 0..dim {
        let span = col_ptr[c]..col_ptr[c + 1];
        for (&r, &h) in row_idx[span.clone()].iter().zip(&val[span]) {
            y[r] += h * x[c];
            if r != c {
                y[c] += h * x[r];
            }
        }
    }
    y
}

/// A fill-reducing order of a matrix's points from their geometry: nested dissection by
/// recursive coordinate bisection (issue 15). The points are split at the median of their
/// longer extent; the points of the lower half coupled to the upper half form the
/// separator, ordered last; both halves are ordered the same way first, down to `leaf`
/// points. On a planar lattice a separator is a row of points across the sheet, so the
/// factor of an n-point sheet fills like n·log n with a small constant (George's nested
/// dissection). `coupled[v]` lists the points v shares a matrix entry with. Returns the
/// points in elimination order.
pub fn nested_dissection(xy: &[[f64; 2]], coupled: &[Vec<usize>], leaf: usize) -> Vec<usize> {
    let n = xy.len();
    let mut side = vec![0u8; n]; // 1: lower half, 2: upper half of the current split
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<(Vec<usize>, bool)> = vec![((0..n).collect(), false)];
    // An explicit stack: (set, emitted) — a set is split, its parts pushed, and its
    // separator emitted after both parts (post-order), without recursion depth limits.
    let mut pending_separators: Vec<Vec<usize>> = Vec::new();
    while let Some((mut set, is_separator)) = stack.pop() {
        if is_separator {
            order.extend(set);
            continue;
        }
        if set.len() <= leaf.max(1) {
            order.extend(set);
            continue;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &v in &set {
            for k in 0..2 {
                lo[k] = lo[k].min(xy[v][k]);
                hi[k] = hi[k].max(xy[v][k]);
            }
        }
        let axis = if hi[0] - lo[0] >= hi[1] - lo[1] { 0 } else { 1 };
        set.sort_by(|&a, &b| xy[a][axis].total_cmp(&xy[b][axis]).then(a.cmp(&b)));
        let mid = set.len() / 2;
        for (i, &v) in set.iter().enumerate() {
            side[v] = if i < mid { 1 } else { 2 };
        }
        let (mut lower, mut separator) = (Vec::new(), Vec::new());
        for &v in &set[..mid] {
            if coupled[v].iter().any(|&w| side[w] == 2) {
                separator.push(v);
            } else {
                lower.push(v);
            }
        }
        let upper = set[mid..].to_vec();
        for &v in &set {
            side[v] = 0;
        }
        // Popped in reverse: lower, then upper, then the separator.
        pending_separators.push(separator);
        stack.push((pending_separators.pop().unwrap(), true));
        stack.push((upper, false));
        stack.push((lower, false));
    }
    debug_assert_eq!(order.len(), n);
    order
}

/// The points coupled to each point by a lower-triangle pattern whose unknowns are the
/// `per_point` components of consecutive points.
pub fn coupled_points(n_points: usize, per_point: usize, col_ptr: &[usize], row_idx: &[usize]) -> Vec<Vec<usize>> {
    let mut c: Vec<Vec<usize>> = vec![Vec::new(); n_points];
    for j in 0..col_ptr.len() - 1 {
        for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
            let (a, b) = (i / per_point, j / per_point);
            if a != b {
                c[a].push(b);
                c[b].push(a);
            }
        }
    }
    for v in &mut c {
        v.sort_unstable();
        v.dedup();
    }
    c
}

/// The unknowns' elimination order from the points' order (`per_point` components each).
pub fn expand_order(points: &[usize], per_point: usize) -> Vec<usize> {
    points.iter().flat_map(|&p| (0..per_point).map(move |k| per_point * p + k)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 5-point Laplacian of an n×n grid minus σ: its eigenvalues are
    /// 4 − 2cos(iπ/(n+1)) − 2cos(jπ/(n+1)) − σ, so the number below zero is known exactly.
    /// Large enough (n = 150, 22,500 unknowns) for faer to factor it supernodally; small
    /// ones go the simplicial way (n = 6), and both must count the same inertia.
    fn shifted_laplacian(n: usize, sigma: f64) -> (SparseFactor, Vec<f64>, usize) {
        let dim = n * n;
        let (mut col_ptr, mut row_idx, mut val) = (vec![0], Vec::new(), Vec::new());
        for c in 0..dim {
            let (i, j) = (c / n, c % n);
            row_idx.push(c);
            val.push(4.0 - sigma);
            if j + 1 < n {
                row_idx.push(c + 1);
                val.push(-1.0);
            }
            if i + 1 < n {
                row_idx.push(c + n);
                val.push(-1.0);
            }
            col_ptr.push(row_idx.len());
        }
        let h = std::f64::consts::PI / (n + 1) as f64;
        let below = (1..=n)
            .flat_map(|i| (1..=n).map(move |j| 4.0 - 2.0 * (i as f64 * h).cos() - 2.0 * (j as f64 * h).cos()))
            .filter(|l| *l < sigma)
            .count();
        (SparseFactor::new(dim, col_ptr, row_idx).unwrap(), val, below)
    }

    #[test]
    fn ldlt_counts_the_negative_eigenvalues_and_solves() {
        for (n, sigma) in [(6, 0.0), (6, 1.3), (150, 0.0), (150, 0.003), (150, 0.02)] {
            let (mut f, val, below) = shifted_laplacian(n, sigma);
            let zero = vec![0.0; n * n];
            let supernodal = matches!(f.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_));
            assert_eq!(supernodal, n == 150, "n = {n}: the factor's kind");
            assert_eq!(f.factor(&val, &zero), below == 0, "n = {n}, σ = {sigma}: Cholesky succeeds only if definite");
            assert_eq!(f.factor_ldlt(&val, &zero), Some(below), "n = {n}, σ = {sigma}: inertia");
            let x: Vec<f64> = (0..n * n).map(|k| (k as f64 * 0.37).sin()).collect();
            let mut b = symmetric_multiply(&f.col_ptr, &f.row_idx, &val, &x);
            f.solve(&mut b);
            let err = b.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(err < 1e-8, "n = {n}, σ = {sigma}: LDLᵀ solve error {err:e}");
        }
    }
}
