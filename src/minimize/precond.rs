//! Preconditioners of L-BFGS's initial inverse Hessian: the diagonal stiffness (cheap, stays
//! on any backend) or the factorized Gauss–Newton Hessian of [`crate::model::hessian`], which
//! removes the stretching/bending stiffness gap that makes ultra-thin sheets slow.
//!
//! The Gauss–Newton factor lives on the host (sparse Cholesky, AMD ordering, supernodal, from
//! faer): each application downloads one vector and uploads one, so on a GPU backend it costs
//! two transfers of 3N reals per iteration. It is refactored every `refresh` iterations, at
//! iterations that are multiples of `refresh`, from positions that checkpoints store, so a
//! resumed run factors exactly the matrices an uninterrupted one would.

use super::FactorStats;
use crate::backend::{Backend, Vector};
use crate::config::PreconditionerKind;
use crate::model::hessian::HessianKind;
use crate::model::symmetry::{Symmetry, SystemHessian};
use crate::model::Model;
use crate::sparse::SparseFactor;
use std::sync::Arc;
use std::time::Instant;

/// Relative diagonal shift μ of P = H + μ·diag(H): H is singular along rigid rotations about
/// the axis (no term of the energy resists them), and the shift keeps P definite. Raised
/// ×100 while the factorization fails.
const SHIFT: f64 = 1e-8;

pub struct GaussNewton {
    /// The whole sheet's H, or on a symmetric reduction K = PᵀHP (`model::symmetry`).
    hessian: SystemHessian,
    factor: SparseFactor,
    pub refresh: u64,
    /// Iteration of the current factorization, and the positions it was assembled at.
    pub at_iteration: Option<u64>,
    pub at_x: Vec<f64>,
    pub stats: FactorStats,
    /// Why the last factorization failed (the run reports it as its stop reason).
    pub failure: Option<String>,
}

impl GaussNewton {
    pub fn new(m: &Model, symmetry: Option<&Arc<Symmetry>>, refresh: u64) -> Result<GaussNewton, String> {
        let hessian = SystemHessian::new(m, HessianKind::GaussNewton, symmetry);
        let factor = hessian.factor()?;
        let stats = FactorStats { nnz: hessian.nnz(), factor_nnz: factor.factor_nnz(), ..Default::default() };
        Ok(GaussNewton {
            hessian,
            factor,
            refresh: refresh.max(1),
            at_iteration: None,
            at_x: Vec::new(),
            stats,
            failure: None,
        })
    }

    /// Assemble H at x and factor H + μ·diag(H) for the smallest μ ≥ SHIFT that works.
    /// Fails only if no μ ≤ 1 does, which for a PSD H means non-finite entries.
    pub fn factor(&mut self, m: &Model, x: &[f64], iteration: u64) -> Result<(), String> {
        let t = Instant::now();
        let h = self.hessian.assemble(m, x);
        self.stats.assembly_seconds += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let diag: Vec<f64> = self.factor.diagonal_slots().map(|s| h[s].abs()).collect();
        let mut mu = SHIFT;
        loop {
            let shift: Vec<f64> = diag.iter().map(|d| mu * d + f64::MIN_POSITIVE).collect();
            if self.factor.factor(&h, &shift) {
                break;
            }
            self.stats.failed_factorizations += 1;
            // H is PSD, so H + μ diag(H) is definite for any μ > 0 in exact arithmetic;
            // rounding is all a retry has to overcome. Past μ = 1, H is not finite.
            if mu >= 1.0 {
                let bad = h.iter().filter(|v| !v.is_finite()).count();
                self.failure = Some(format!(
                    "Gauss–Newton preconditioner: Cholesky of H + diag(H) failed at iteration {iteration} \
                     ({bad} non-finite entries in H)"
                ));
                return Err(self.failure.clone().unwrap_or_default());
            }
            mu *= 100.0;
        }
        self.stats.max_shift = self.stats.max_shift.max(mu);
        self.stats.last_shift = mu;
        self.stats.factor_seconds += t.elapsed().as_secs_f64();
        self.stats.factorizations += 1;
        self.at_iteration = Some(iteration);
        self.at_x = x.to_vec();
        Ok(())
    }

    /// v ← P⁻¹ v.
    pub fn solve(&mut self, v: &mut [f64]) {
        let t = Instant::now();
        self.hessian.weight_rhs(v);
        self.factor.solve(v);
        self.stats.solves += 1;
        self.stats.solve_seconds += t.elapsed().as_secs_f64();
    }

    pub fn is_due(&self, iteration: u64) -> bool {
        !self.factor.is_factored() || (iteration.is_multiple_of(self.refresh) && self.at_iteration != Some(iteration))
    }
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
