//! Minimizers, written once against the [`Backend`](crate::backend::Backend) interface:
//! the loop lives on the host, the vectors in the backend.

pub mod cg;
pub mod fire;
pub mod lbfgs;
pub mod line_search;
pub mod precond;

use crate::backend::{Backend, Eval, Vector};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Fire,
    Cg,
    Lbfgs,
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Fire => "fire",
            Method::Cg => "cg",
            Method::Lbfgs => "lbfgs",
        }
    }
}

/// Where a batch of iterations left the minimizer.
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress {
    pub steps: u64,
    pub eval: Eval,
    pub max_force: f64,
    pub rms_force: f64,
    pub converged: bool,
    pub failed: bool,
}

impl Progress {
    pub fn at(eval: Eval) -> Progress {
        Progress { eval, ..Default::default() }
    }
}

/// One minimizer of any method, with its vectors in backend `B`.
pub enum Minimizer {
    Fire(fire::FireState),
    Cg(cg::CgState),
    Lbfgs(lbfgs::LbfgsState),
}

/// Every minimizer `run` offers, as (method, preconditioner): FIRE, CG, and L-BFGS with the
/// diagonal and with the Gauss–Newton preconditioner.
pub const ALL_SOLVERS: [(Method, precond::PreconditionerKind); 4] = [
    (Method::Fire, precond::PreconditionerKind::Diagonal),
    (Method::Cg, precond::PreconditionerKind::Diagonal),
    (Method::Lbfgs, precond::PreconditionerKind::Diagonal),
    (Method::Lbfgs, precond::PreconditionerKind::GaussNewton),
];

/// Memory of L-BFGS.
pub const LBFGS_MEMORY: usize = 8;

impl Minimizer {
    /// `x` holds the start, `w` the per-component inverse masses (diagonal preconditioner),
    /// `cap` each point's largest move per step; `tol` the absolute (max, rms) force targets.
    /// `gauss_newton` replaces the diagonal preconditioner of L-BFGS (the others ignore it:
    /// the caller refuses that combination).
    #[allow(clippy::too_many_arguments)] // one call site (run.rs); each argument is distinct
    pub fn new<B: Backend>(
        b: &mut B,
        method: Method,
        x: Vector,
        w: Vector,
        cap: Vector,
        max_move: f64,
        tol: (f64, f64),
        gauss_newton: Option<Box<precond::GaussNewton>>,
    ) -> Minimizer {
        match method {
            Method::Fire => {
                let (v, g) = (b.alloc(), b.alloc());
                let mut st = fire::FireState::new(fire::FireParams::default(), x, v, g, w, cap);
                st.tol_max = tol.0;
                st.tol_rms = tol.1;
                Minimizer::Fire(st)
            }
            Method::Cg => Minimizer::Cg(cg::CgState::new(b, x, w, max_move)),
            Method::Lbfgs => {
                let pre = match gauss_newton {
                    Some(gn) => precond::Preconditioner::GaussNewton(gn),
                    None => precond::Preconditioner::Diagonal(w),
                };
                Minimizer::Lbfgs(lbfgs::LbfgsState::new(b, x, pre, LBFGS_MEMORY, max_move))
            }
        }
    }

    pub fn steps<B: Backend>(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> Progress {
        match self {
            Minimizer::Fire(st) => {
                st.tol_max = tol.0;
                st.tol_rms = tol.1;
                let r = b.fire_steps(st, n);
                Progress {
                    steps: r.steps,
                    eval: r.eval,
                    max_force: r.max_force,
                    rms_force: r.rms_force,
                    converged: r.converged,
                    failed: r.failed,
                }
            }
            Minimizer::Cg(st) => st.steps(b, n, tol),
            Minimizer::Lbfgs(st) => st.steps(b, n, tol),
        }
    }

    /// The method and preconditioner, as checkpoints and summaries name them.
    pub fn label(&self) -> String {
        match self {
            Minimizer::Fire(_) => "fire".into(),
            Minimizer::Cg(_) => "cg".into(),
            Minimizer::Lbfgs(s) => match s.pre.kind() {
                precond::PreconditionerKind::Diagonal => "lbfgs".into(),
                k => format!("lbfgs/{}", k.name()),
            },
        }
    }

    /// The Gauss–Newton preconditioner, if this minimizer has one.
    pub fn gauss_newton(&self) -> Option<&precond::GaussNewton> {
        match self {
            Minimizer::Lbfgs(lbfgs::LbfgsState { pre: precond::Preconditioner::GaussNewton(gn), .. }) => Some(gn),
            _ => None,
        }
    }
    pub fn gauss_newton_mut(&mut self) -> Option<&mut precond::GaussNewton> {
        match self {
            Minimizer::Lbfgs(lbfgs::LbfgsState { pre: precond::Preconditioner::GaussNewton(gn), .. }) => Some(gn),
            _ => None,
        }
    }

    /// The vector holding the current positions.
    pub fn x(&self) -> Vector {
        match self {
            Minimizer::Fire(s) => s.x,
            Minimizer::Cg(s) => s.x,
            Minimizer::Lbfgs(s) => s.x,
        }
    }
    pub fn g(&self) -> Vector {
        match self {
            Minimizer::Fire(s) => s.g,
            Minimizer::Cg(s) => s.g,
            Minimizer::Lbfgs(s) => s.g,
        }
    }

    pub fn iterations(&self) -> u64 {
        match self {
            Minimizer::Fire(s) => s.s.iteration,
            Minimizer::Cg(s) => s.s.iteration,
            Minimizer::Lbfgs(s) => s.s.iteration,
        }
    }
    /// Energy-and-gradient evaluations so far.
    pub fn evaluations(&self) -> u64 {
        match self {
            Minimizer::Fire(s) => s.s.iteration + 1,
            Minimizer::Cg(s) => s.s.evaluations,
            Minimizer::Lbfgs(s) => s.s.evaluations,
        }
    }
}
