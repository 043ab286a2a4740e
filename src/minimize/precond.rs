//! Preconditioners of L-BFGS's initial inverse Hessian: the diagonal stiffness (cheap, stays
//! on any backend) or the Gauss–Newton Hessian of [`crate::model::hessian`], which removes
//! the stretching/bending stiffness gap that makes ultra-thin sheets slow — inverted either
//! by its sparse Cholesky factor (exact, fill n·log n) or by a multigrid V-cycle on the
//! lattice's hierarchy ([`crate::multigrid`]: approximate, memory linear in n).
//!
//! The Gauss–Newton factor lives on the host (sparse Cholesky, AMD ordering, supernodal, from
//! faer): each application downloads one vector and uploads one, so on a GPU backend it costs
//! two transfers of 3N reals per iteration. The multigrid cycle runs where the vectors are
//! (on a GPU, as kernels; only its coarsest solve on the host). It is refactored every `refresh` iterations, at
//! iterations that are multiples of `refresh`, from positions that checkpoints store, so a
//! resumed run factors exactly the matrices an uninterrupted one would.

use super::FactorStats;
use crate::backend::{Backend, Vector};
use crate::config::{MultigridConfig, PreconditionerKind};
use crate::model::hessian::HessianKind;
use crate::model::symmetry::{Symmetry, SystemHessian};
use crate::model::Model;
use crate::multigrid::Multigrid;
use crate::sparse::SparseFactor;
use std::sync::Arc;
use std::time::Instant;

/// Relative diagonal shift μ of P = H + μ·diag(H): H is singular along rigid rotations about
/// the axis (no term of the energy resists them), and the shift keeps P definite. Raised
/// ×100 while the factorization fails.
const SHIFT: f64 = 1e-8;

/// How P⁻¹ is applied.
enum Inverse {
    Factor(SparseFactor),
    Multigrid(Box<Multigrid>),
}

pub struct GaussNewton {
    /// The whole sheet's H, or on a symmetric reduction K = PᵀHP (`model::symmetry`).
    hessian: SystemHessian,
    /// H's values at the last factorization, their storage kept for the next one (empty
    /// under multigrid, whose hierarchy keeps its own copy).
    values: Vec<f64>,
    /// The factor's diagonal shift, likewise.
    shift: Vec<f64>,
    inverse: Inverse,
    pub refresh: u64,
    /// Iteration of the current factorization, and the positions it was assembled at.
    pub at_iteration: Option<u64>,
    pub at_x: Vec<f64>,
    pub stats: FactorStats,
    /// Why the last factorization failed (the run reports it as its stop reason).
    pub failure: Option<String>,
}

impl GaussNewton {
    /// With its sparse factor (`multigrid` None) or a multigrid hierarchy (whole sheets
    /// only).
    pub fn new(
        m: &Model,
        symmetry: Option<&Arc<Symmetry>>,
        refresh: u64,
        multigrid: Option<&MultigridConfig>,
    ) -> Result<GaussNewton, String> {
        let hessian = SystemHessian::new(m, HessianKind::GaussNewton, symmetry);
        let (inverse, factor_nnz) = match multigrid {
            None => {
                let f = hessian.factor()?;
                let nnz = f.factor_nnz();
                (Inverse::Factor(f), nnz)
            }
            Some(_) if hessian.is_reduced() => {
                return Err("preconditioner multigrid works on the whole sheet, not on a symmetric reduction \
                            (lattice.symmetry = \"none\", or preconditioner gauss-newton)"
                    .into())
            }
            Some(params) => {
                let p = &hessian.pattern;
                let mg = Multigrid::new(&m.held, &p.col_ptr, &p.row_idx, *params)?;
                (Inverse::Multigrid(Box::new(mg)), 0)
            }
        };
        let bytes = match &inverse {
            Inverse::Factor(f) => f.factor_bytes(),
            Inverse::Multigrid(mg) => mg.bytes(),
        };
        let stats = FactorStats { nnz: hessian.nnz(), factor_nnz, bytes, ..Default::default() };
        Ok(GaussNewton {
            hessian,
            values: Vec::new(),
            shift: Vec::new(),
            inverse,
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
        self.hessian.assemble_into(m, x, self.hessian.pattern.kind(), &mut self.values);
        self.stats.assembly_seconds += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let bad = self.values.iter().filter(|v| !v.is_finite()).count();
        if let Inverse::Multigrid(mg) = &mut self.inverse {
            // The hierarchy keeps its own copy: free this one before the coarse levels are built.
            let p = &self.hessian.pattern;
            mg.load(&p.col_ptr, &p.row_idx, &self.values);
            self.values = Vec::new();
        }
        let mut mu = SHIFT;
        loop {
            let ok = match &mut self.inverse {
                Inverse::Factor(f) => {
                    let h = &self.values;
                    self.shift.clear();
                    self.shift.extend(f.diagonal_slots().map(|s| mu * h[s].abs() + f64::MIN_POSITIVE));
                    f.factor(h, &self.shift)
                }
                Inverse::Multigrid(mg) => {
                    let ok = bad == 0 && mg.build(mu);
                    (self.stats.factor_nnz, self.stats.bytes) = (mg.coarse_factor_nnz(), mg.bytes());
                    ok
                }
            };
            if ok {
                break;
            }
            self.stats.failed_factorizations += 1;
            // H is PSD, so H + μ diag(H) is definite for any μ > 0 in exact arithmetic;
            // rounding is all a retry has to overcome. Past μ = 1, H is not finite.
            if mu >= 1.0 || bad > 0 {
                let what = match self.inverse {
                    Inverse::Factor(_) => "Cholesky of H + diag(H)",
                    Inverse::Multigrid(_) => "the multigrid hierarchy's coarsest Cholesky factor",
                };
                self.failure = Some(format!(
                    "Gauss–Newton preconditioner: {what} failed at iteration {iteration} \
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
        self.at_x.clear();
        self.at_x.extend_from_slice(x);
        Ok(())
    }

    /// v ← P⁻¹ v.
    pub fn solve(&mut self, v: &mut [f64]) {
        let t = Instant::now();
        self.hessian.weight_rhs(v);
        match &mut self.inverse {
            Inverse::Factor(f) => f.solve(v),
            Inverse::Multigrid(mg) => mg.apply(v),
        }
        self.stats.solves += 1;
        self.stats.solve_seconds += t.elapsed().as_secs_f64();
    }

    /// r ← P⁻¹ q where the backend keeps its vectors: the multigrid cycle runs on the
    /// backend's device where it has one (`Backend::multigrid_apply`); the factor's solve
    /// is on the host between a download and an upload.
    fn apply_on<B: Backend>(&mut self, b: &mut B, q: Vector, r: Vector) {
        if let Inverse::Multigrid(mg) = &mut self.inverse {
            // A whole sheet (multigrid refuses reductions), so the right-hand side has no weights.
            let t = Instant::now();
            if b.multigrid_apply(mg, q, r) {
                self.stats.device_solves += 1;
            }
            self.stats.solves += 1;
            self.stats.solve_seconds += t.elapsed().as_secs_f64();
            return;
        }
        let mut v = b.download(q);
        self.solve(&mut v);
        b.upload(r, &v);
    }

    pub fn is_multigrid(&self) -> bool {
        matches!(self.inverse, Inverse::Multigrid(_))
    }

    pub fn is_due(&self, iteration: u64) -> bool {
        self.at_iteration.is_none() || (iteration.is_multiple_of(self.refresh) && self.at_iteration != Some(iteration))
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
            Preconditioner::GaussNewton(gn) if gn.is_multigrid() => PreconditionerKind::Multigrid,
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
            Preconditioner::GaussNewton(gn) => gn.apply_on(b, q, r),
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
