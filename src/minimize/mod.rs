//! Minimizers, written once against the [`Backend`](crate::backend::Backend) interface:
//! the loop lives on the host, the vectors in the backend.
//!
//! Each method is one file with one type implementing [`Solver`]: its step, its vectors,
//! its counters and its checkpoint content. The executor (`run.rs`) owns the loop,
//! tolerances, limits, checkpoints and progress, and knows no method by name; [`build`] is
//! the one place that maps a [`Method`] to its type.

pub mod cg;
pub mod fire;
pub mod lbfgs;
pub mod line_search;
pub mod newton;
pub mod precond;
pub mod turn;

use crate::backend::{Backend, Vector};
pub use crate::config::{Method, PreconditionerKind};
use serde::Serialize;

pub use crate::backend::Progress;

/// What a solver stores in a checkpoint: named host copies of its vectors and its scalars.
pub struct Saved {
    pub vectors: Vec<(String, Vec<f64>)>,
    pub scalars: serde_json::Value,
}

/// Cost of a solver's sparse factorizations (Gauss–Newton preconditioner, Newton), for
/// summary.json.
#[derive(Debug, Clone, Copy, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct FactorStats {
    pub factorizations: u64,
    /// Factorizations that failed (not definite) and were retried with a larger shift.
    #[serde(default)]
    pub failed_factorizations: u64,
    pub assembly_seconds: f64,
    pub factor_seconds: f64,
    /// The part of `factor_seconds` spent in factorizations that failed: the sparse
    /// Cholesky stops at the first pivot that is not positive.
    #[serde(default)]
    pub failed_factor_seconds: f64,
    pub solves: u64,
    pub solve_seconds: f64,
    /// Nonzeros of the lower triangle of H and of the factor L.
    pub nnz: usize,
    #[serde(default)]
    pub factor_nnz: usize,
    /// The largest relative diagonal shift μ that was needed, and the last one.
    pub max_shift: f64,
    #[serde(default)]
    pub last_shift: f64,
    /// Newton iterations that stepped with the Gauss–Newton Hessian because the exact one
    /// was indefinite.
    #[serde(default)]
    pub gauss_newton_steps: u64,
    /// Newton iterations whose exact factorization was not tried: the probe vector v of the
    /// last indefinite H had vᵀ(H + μD)v < 0 at the largest exact shift, so it would have
    /// failed.
    #[serde(default)]
    pub indefinite_by_probe: u64,
    /// LDLᵀ factorizations of an indefinite exact Hessian, inside the pattern turn's held
    /// trials (`newton/mod.rs`, `held_definite`); counted in `factorizations` too.
    #[serde(default)]
    pub ldlt_factorizations: u64,
    /// Newton steps along the negative mode of a nearby saddle.
    #[serde(default)]
    pub negative_curvature_steps: u64,
    /// Bytes the preconditioner holds: the factor (with the matrix's shifted copy and its
    /// workspace), or the multigrid hierarchy (operators, transfers, smoother blocks, work
    /// vectors and the coarsest factor).
    #[serde(default)]
    pub bytes: u64,
    /// Applications of the preconditioner that ran on the backend's device (the multigrid
    /// cycle on a GPU); the rest of `solves` ran on the host.
    #[serde(default)]
    pub device_solves: u64,
    /// Newton's curved steps accepted after an exact step (`newton/curve.rs`), each one
    /// trial point x₀ + td + ½t²a.
    #[serde(default)]
    pub curve_steps: u64,
}

/// One pattern turn of Newton's method (`newton/mod.rs`, `turn_search`), for summary.json: the
/// state it started from and its relaxed trials in the order tried.
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct TurnRecord {
    pub start_energy: f64,
    /// dE/dφ along the turn at the start (per radian).
    pub start_slope: f64,
    pub trials: Vec<TurnTrialRecord>,
    /// The angle kept (degrees), None where no trial lay below the start.
    pub kept_degrees: Option<f64>,
}

/// One relaxed trial of a pattern turn: its angle from the start (degrees), energy, slope
/// dE/dφ (per radian) and the held Newton steps that relaxed it.
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct TurnTrialRecord {
    pub degrees: f64,
    pub energy: f64,
    pub slope: f64,
    pub steps: u64,
}

/// One Newton iteration, a row of steps.csv (`io::steps`): the step's kind, shift and
/// length, and what it gained; every relaxation step of a pattern turn's trial is one.
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct StepRecord {
    pub iteration: u64,
    pub kind: StepKind,
    /// The trial's angle from the turn's start (degrees) while a pattern turn's trial
    /// relaxes with the turn held; None for a free step.
    pub trial_degrees: Option<f64>,
    /// The shift μ of H + μD (relative to diag|H|) that factored; None along a negative mode.
    pub shift: Option<f64>,
    /// The accepted step length along the direction (1: the full Newton step).
    pub alpha: f64,
    /// The line search's slope at the start, g·d; None along a negative mode, where the
    /// search starts from a flat slope.
    pub slope: Option<f64>,
    /// Energy evaluations the iteration made (line search and curve).
    pub evaluations: u64,
    pub energy: f64,
    /// The energy after minus before (negative: a gain).
    pub energy_change: f64,
    pub max_force: f64,
    /// Points of the curve (`newton/curve.rs`) kept after the step, on a symmetric reduction.
    pub curve_steps: u64,
    /// cos² of a free exact step with the pattern turn's tangent, where the crawl test
    /// measured it (TURN_CRAWL in `newton/mod.rs`).
    pub turn_share: Option<f64>,
}

/// What kind of step a Newton iteration took.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum StepKind {
    /// With the exact Hessian (shifted).
    Exact,
    /// With the Gauss–Newton Hessian, where the exact one was indefinite.
    GaussNewton,
    /// Along the exact Hessian's lowest mode, leaving a saddle.
    NegativeCurvature,
}

impl StepKind {
    pub fn label(self) -> &'static str {
        match self {
            StepKind::Exact => "exact",
            StepKind::GaussNewton => "gauss-newton",
            StepKind::NegativeCurvature => "negative-curvature",
        }
    }
}

/// One minimization method. `B` is the backend its vectors live in.
pub trait Solver<B: Backend> {
    /// The method (and preconditioner), as checkpoints and summaries name it.
    fn label(&self) -> String;
    /// Advance by up to `n` iterations, stopping early when the (max, rms) force targets
    /// `tol` are met or no step can be made.
    fn steps(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> Progress;
    /// Iterations between the executor's looks at the state (progress, limits, checkpoints).
    fn batch(&self) -> usize {
        20
    }
    /// Where it stands: the vectors of its positions and gradient, and its counters.
    fn position(&self) -> Position;
    fn x(&self) -> Vector {
        self.position().x
    }
    fn g(&self) -> Vector {
        self.position().g
    }
    fn iterations(&self) -> u64 {
        self.position().iterations
    }
    fn evaluations(&self) -> u64 {
        self.position().evaluations
    }
    fn save(&self, b: &mut B) -> Saved;
    /// Continue from a checkpoint's content (`vector` looks a stored vector up by name), so
    /// that the run proceeds bit for bit as if uninterrupted.
    fn restore(&mut self, b: &mut B, vector: VectorLookup, scalars: &serde_json::Value) -> Result<(), String>;
    /// Cost of its sparse factorizations, if it has any.
    fn factor_stats(&self) -> Option<FactorStats> {
        None
    }
    /// Newton's pattern turns, if it made any.
    fn turns(&self) -> Vec<TurnRecord> {
        Vec::new()
    }
    /// Each iteration's step, for a method that records them (Newton: steps.csv).
    fn step_records(&self) -> Vec<StepRecord> {
        Vec::new()
    }
    /// Why the last step failed, where the method knows more than "no descent step".
    fn failure(&self) -> Option<String> {
        None
    }
}

/// A solver's current state as the executor reads it ([`Solver::position`]).
#[derive(Debug, Clone, Copy)]
pub struct Position {
    /// The vectors holding the current positions and the gradient there.
    pub x: Vector,
    pub g: Vector,
    pub iterations: u64,
    /// Energy-and-gradient evaluations so far.
    pub evaluations: u64,
}

/// The progress at `x`: evaluated into `g` (and counted in `evaluations`) unless `last`
/// already holds that evaluation (`fresh`), as a batch of steps begins.
pub(crate) fn progress_at<B: Backend>(
    b: &mut B,
    (x, g): (Vector, Vector),
    fresh: &mut bool,
    last: &mut crate::backend::Eval,
    evaluations: &mut u64,
) -> Progress {
    if !*fresh {
        *last = b.evaluate(x, g);
        *evaluations += 1;
        *fresh = true;
    }
    Progress::measured(b, *last, g)
}

/// How `Solver::restore` looks up a stored vector by name.
pub type VectorLookup<'a> = &'a dyn Fn(&str) -> Result<Vec<f64>, String>;

/// Everything a solver is built from.
pub struct Setup {
    pub method: Method,
    pub preconditioner: PreconditionerKind,
    pub refresh_iters: u64,
    /// The hierarchy, for preconditioner multigrid.
    pub multigrid: crate::config::MultigridConfig,
    /// Start positions (the vector becomes the solver's), inverse masses / diagonal
    /// preconditioner, and each point's displacement cap per step (FIRE).
    pub x: Vector,
    pub w: Vector,
    pub cap: Vector,
    /// Largest move of any point in one line-search trial.
    pub max_move: f64,
    /// FIRE's Δt₀ override.
    pub dt0: Option<f64>,
    /// Newton's collective move along the pattern's azimuth, where the scene allows it.
    pub turn: Option<turn::PatternTurn>,
    /// The whole sheet's mirror, where the scene has one: Newton's curved step is used while
    /// the state is symmetric, as on the mirror reduction.
    pub mirror: Option<std::sync::Arc<crate::model::symmetry::Symmetry>>,
}

/// Every solver `run` offers, as (method, preconditioner).
pub const ALL_SOLVERS: [(Method, PreconditionerKind); 5] = [
    (Method::Fire, PreconditionerKind::Diagonal),
    (Method::Cg, PreconditionerKind::Diagonal),
    (Method::Lbfgs, PreconditionerKind::Diagonal),
    (Method::Lbfgs, PreconditionerKind::GaussNewton),
    (Method::Newton, PreconditionerKind::Diagonal),
];

/// Memory of L-BFGS.
pub const LBFGS_MEMORY: usize = 8;

/// The registry: a [`Method`] to its solver. The pairing rule is checked by the caller
/// (`config::solver_pair_ok`).
pub fn build<'a, B: Backend + 'a>(b: &mut B, s: Setup) -> Result<Box<dyn Solver<B> + 'a>, String> {
    Ok(match s.method {
        Method::Fire => {
            let (v, g) = (b.alloc(), b.alloc());
            let mut params = fire::FireParams::default();
            if let Some(dt0) = s.dt0 {
                params.dt0 = dt0;
            }
            Box::new(fire::FireState::new(params, s.x, v, g, s.w, s.cap))
        }
        Method::Cg => Box::new(cg::CgState::new(b, s.x, s.w, s.max_move)),
        Method::Lbfgs => {
            let pre = match s.preconditioner {
                PreconditionerKind::GaussNewton => precond::Preconditioner::GaussNewton(Box::new(
                    precond::GaussNewton::new(b.model(), b.symmetry(), s.refresh_iters, None)?,
                )),
                PreconditionerKind::Multigrid => precond::Preconditioner::GaussNewton(Box::new(
                    precond::GaussNewton::new(b.model(), b.symmetry(), s.refresh_iters, Some(&s.multigrid))?,
                )),
                PreconditionerKind::Diagonal => precond::Preconditioner::Diagonal(s.w),
            };
            Box::new(lbfgs::LbfgsState::new(b, s.x, pre, LBFGS_MEMORY, s.max_move))
        }
        Method::Newton => Box::new(newton::NewtonState::new(b, s.x, s.max_move, s.turn, s.mirror)?),
        Method::Auto => return Err("method auto is resolved by the run before a solver is built".into()),
    })
}

/// Decode a checkpoint's scalar record of one method.
pub fn scalars_of<T: serde::de::DeserializeOwned>(v: &serde_json::Value, key: &str) -> Result<T, String> {
    serde_json::from_value(v[key].clone()).map_err(|e| format!("scalars `{key}`: {e}"))
}
