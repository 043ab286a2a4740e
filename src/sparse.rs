//! Sparse symmetric factorization on a fixed pattern: the one place the project talks to
//! faer's sparse Cholesky. The symbolic analysis (AMD ordering, supernodes) is done once per
//! pattern; each numeric factorization and solve reuses the factor's storage and one
//! workspace, so a loop of factorizations (Gauss–Newton refreshes, Newton iterations, the
//! stability certificate) allocates nothing after the first.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering};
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
/// the diagonal first), and a Cholesky factorization of it plus a diagonal shift.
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
    factored: bool,
}

impl SparseFactor {
    pub fn new(dim: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Result<SparseFactor, String> {
        let sym = SymbolicSparseColMatRef::new_checked(dim, dim, &col_ptr, None, &row_idx);
        let symbolic = factorize_symbolic_cholesky(sym, Side::Lower, SymmetricOrdering::Amd, Default::default())
            .map_err(|e| format!("symbolic Cholesky analysis failed: {e:?}"))?;
        let par = faer::get_global_parallelism();
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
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
            factored: false,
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
        if self.l_values.is_empty() {
            self.l_values = vec![0.0; self.symbolic.len_val()];
        }
        self.shifted.copy_from_slice(values);
        for (c, s) in self.col_ptr[..self.dim].iter().zip(shift) {
            self.shifted[*c] += s;
        }
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(self.dim, self.dim, &self.col_ptr, None, &self.row_idx),
            &self.shifted,
        );
        let stack = MemStack::new(&mut self.work);
        self.factored = self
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
        self.factored
    }

    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// v ← (A + diag(shift))⁻¹ v with the last successful factorization.
    pub fn solve(&mut self, v: &mut [f64]) {
        assert!(self.factored, "solve before a successful factorization");
        let l = LltRef::new(&self.symbolic, &self.l_values);
        let n = v.len();
        l.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(v, n, 1),
            self.par,
            MemStack::new(&mut self.work),
        );
    }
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
