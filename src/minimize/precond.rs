//! Preconditioners of L-BFGS's initial inverse Hessian: the diagonal stiffness (cheap, stays
//! on any backend) or the factorized Gauss–Newton Hessian of [`crate::model::hessian`], which
//! removes the stretching/bending stiffness gap that makes ultra-thin sheets slow.
//!
//! The Gauss–Newton factor lives on the host (sparse Cholesky, AMD ordering, supernodal, from
//! faer): each application downloads one vector and uploads one, so on a GPU backend it costs
//! two transfers of 3N reals per iteration. It is refactored every `refresh` iterations, at
//! iterations that are multiples of `refresh`, from positions that checkpoints store, so a
//! resumed run factors exactly the matrices an uninterrupted one would.

use crate::backend::{Backend, Vector};
use crate::model::hessian::HessianPattern;
use crate::model::Model;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{MatMut, Side};
use serde::{Deserialize, Serialize};
use std::time::Instant;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PreconditionerKind {
    /// Inverse diagonal stiffness per point (model::diagonal_stiffness).
    Diagonal,
    /// Factorized Gauss–Newton Hessian (stretching + bending + wall).
    GaussNewton,
}

impl PreconditionerKind {
    pub fn name(&self) -> &'static str {
        match self {
            PreconditionerKind::Diagonal => "diagonal",
            PreconditionerKind::GaussNewton => "gauss-newton",
        }
    }
}

/// Relative diagonal shift μ of P = H + μ·diag(H): H is singular along rigid rotations about
/// the axis (no term of the energy resists them), and the shift keeps P definite. Raised
/// ×100 while the factorization fails.
const SHIFT: f64 = 1e-8;

/// What the Gauss–Newton preconditioner has cost so far (reported in summary.json).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct FactorStats {
    pub factorizations: u64,
    pub assembly_seconds: f64,
    pub factor_seconds: f64,
    pub solves: u64,
    pub solve_seconds: f64,
    /// Nonzeros of the lower triangle of H, and the largest shift μ that was needed.
    pub nnz: usize,
    pub max_shift: f64,
}

pub struct GaussNewton {
    pattern: HessianPattern,
    symbolic: SymbolicLlt<usize>,
    llt: Option<Llt<usize, f64>>,
    pub refresh: u64,
    /// Iteration of the current factorization, and the positions it was assembled at.
    pub at_iteration: Option<u64>,
    pub at_x: Vec<f64>,
    pub stats: FactorStats,
    /// Why the last factorization failed (the run reports it as its stop reason).
    pub failure: Option<String>,
}

impl GaussNewton {
    pub fn new(m: &Model, refresh: u64) -> GaussNewton {
        let pattern = HessianPattern::new(m);
        let symbolic = SymbolicLlt::try_new(symbolic_of(&pattern).as_ref(), Side::Lower)
            .expect("symbolic Cholesky of a valid lower-triangular pattern");
        let nnz = pattern.nnz();
        GaussNewton {
            pattern,
            symbolic,
            llt: None,
            refresh: refresh.max(1),
            at_iteration: None,
            at_x: Vec::new(),
            stats: FactorStats { nnz, ..Default::default() },
            failure: None,
        }
    }

    /// Assemble H at x and factor H + μ·diag(H) for the smallest μ ≥ SHIFT that works.
    /// Fails only if no μ ≤ 1 does, which for a PSD H means non-finite entries.
    pub fn factor(&mut self, m: &Model, x: &[f64], iteration: u64) -> Result<(), String> {
        let t = Instant::now();
        let h = self.pattern.assemble(m, x);
        self.stats.assembly_seconds += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let diag: Vec<usize> = (0..self.pattern.dim).map(|c| self.pattern.col_ptr[c]).collect();
        let mut mu = SHIFT;
        let llt = loop {
            let mut val = h.clone();
            for &s in &diag {
                val[s] += mu * h[s].abs() + f64::MIN_POSITIVE;
            }
            let mat = SparseColMat::new(symbolic_of(&self.pattern), val);
            match Llt::try_new_with_symbolic(self.symbolic.clone(), mat.as_ref(), Side::Lower) {
                Ok(l) => break l,
                // H is PSD, so H + μ diag(H) is definite for any μ > 0 in exact arithmetic;
                // rounding is all a retry has to overcome. Past μ = 1, H is not finite.
                Err(_) if mu < 1.0 => mu *= 100.0,
                Err(e) => {
                    let bad = h.iter().filter(|v| !v.is_finite()).count();
                    self.failure = Some(format!(
                        "Gauss–Newton preconditioner: Cholesky of H + diag(H) failed at iteration {iteration} \
                         ({e:?}; {bad} non-finite entries in H)"
                    ));
                    return Err(self.failure.clone().unwrap());
                }
            }
        };
        self.stats.max_shift = self.stats.max_shift.max(mu);
        self.llt = Some(llt);
        self.stats.factor_seconds += t.elapsed().as_secs_f64();
        self.stats.factorizations += 1;
        self.at_iteration = Some(iteration);
        self.at_x = x.to_vec();
        Ok(())
    }

    /// v ← P⁻¹ v.
    pub fn solve(&mut self, v: &mut [f64]) {
        let t = Instant::now();
        let n = v.len();
        self.llt.as_ref().expect("factor before solve").solve_in_place(MatMut::from_column_major_slice_mut(v, n, 1));
        self.stats.solves += 1;
        self.stats.solve_seconds += t.elapsed().as_secs_f64();
    }

    pub fn is_due(&self, iteration: u64) -> bool {
        self.llt.is_none() || (iteration.is_multiple_of(self.refresh) && self.at_iteration != Some(iteration))
    }
}

fn symbolic_of(p: &HessianPattern) -> SymbolicSparseColMat<usize> {
    SymbolicSparseColMat::new_checked(p.dim, p.dim, p.col_ptr.clone(), None, p.row_idx.clone())
}

pub enum Preconditioner {
    Diagonal(Vector),
    GaussNewton(Box<GaussNewton>),
}

impl Preconditioner {
    pub fn kind(&self) -> PreconditionerKind {
        match self {
            Preconditioner::Diagonal(_) => PreconditionerKind::Diagonal,
            Preconditioner::GaussNewton(_) => PreconditionerKind::GaussNewton,
        }
    }

    /// r ← P⁻¹ q.
    pub fn apply<B: Backend>(&mut self, b: &mut B, q: Vector, r: Vector) {
        match self {
            Preconditioner::Diagonal(w) => {
                b.axpby(0.0, q, 0.0, r);
                b.axpy_weighted(1.0, *w, q, r);
            }
            Preconditioner::GaussNewton(gn) => {
                let mut v = b.download(q);
                gn.solve(&mut v);
                b.upload(r, &v);
            }
        }
    }

    /// Refactor at x if this iteration is due (a no-op for the diagonal).
    pub fn refresh<B: Backend>(&mut self, b: &mut B, x: Vector, iteration: u64) -> Result<(), String> {
        if let Preconditioner::GaussNewton(gn) = self {
            if gn.is_due(iteration) {
                let xh = b.download(x);
                return gn.factor(b.model(), &xh, iteration);
            }
        }
        Ok(())
    }

    pub fn stats(&self) -> Option<FactorStats> {
        match self {
            Preconditioner::Diagonal(_) => None,
            Preconditioner::GaussNewton(gn) => Some(gn.stats),
        }
    }
}
