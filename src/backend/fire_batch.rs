//! FIRE's parameters, scalars and vectors, and its scalar update: the data a backend needs
//! to run FIRE's iterations itself (the GPU's device-resident batch, `gpu/fire.rs`), so that
//! the backend does not reach up to the minimizer. The algorithm is `minimize::fire`.

use super::{Eval, Vector};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct FireParams {
    /// Initial time step Δt₀ (unitless with diagonal-stiffness masses).
    pub dt0: f64,
    pub dt_max_factor: f64,
    pub dt_min_factor: f64,
    pub n_delay: u32,
    pub f_inc: f64,
    pub f_dec: f64,
    pub alpha0: f64,
    pub f_alpha: f64,
    /// Stop after this many consecutive uphill steps (diverging or stuck).
    pub n_neg_max: u32,
}

impl Default for FireParams {
    fn default() -> Self {
        FireParams {
            dt0: 0.1,
            dt_max_factor: 10.0,
            dt_min_factor: 0.02,
            n_delay: 20,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha0: 0.25,
            f_alpha: 0.99,
            n_neg_max: 2000,
        }
    }
}

/// FIRE's scalars (the GPU keeps them in a device buffer) and its vectors.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FireScalars {
    pub dt: f64,
    pub alpha: f64,
    pub n_pos: u32,
    pub n_neg: u32,
    /// Iterations done (each is one evaluation).
    pub iteration: u64,
}

pub struct FireState {
    pub params: FireParams,
    pub s: FireScalars,
    pub x: Vector,
    pub v: Vector,
    /// Gradient at x (valid after the first batch).
    pub g: Vector,
    /// Inverse masses per component.
    pub inv_mass: Vector,
    /// Per-point displacement cap per step.
    pub cap: Vector,
    /// Convergence thresholds on max and RMS per-point force (absolute).
    pub tol_max: f64,
    pub tol_rms: f64,
    /// Whether `g` holds the gradient at `x`, and the evaluation there.
    pub fresh: bool,
    pub last: Eval,
}

/// What one batch did: the minimizers' progress record.
pub type FireBatch = super::Progress;

impl FireState {
    pub fn new(params: FireParams, x: Vector, v: Vector, g: Vector, inv_mass: Vector, cap: Vector) -> FireState {
        FireState {
            s: FireScalars { dt: params.dt0, alpha: params.alpha0, n_pos: 0, n_neg: 0, iteration: 0 },
            params,
            x,
            v,
            g,
            inv_mass,
            cap,
            tol_max: 0.0,
            tol_rms: 0.0,
            fresh: false,
            last: Eval::default(),
        }
    }
}

/// The FIRE 2.0 scalar update for power P = F·v: returns whether to do the uphill
/// correction (half step back, v = 0). Shared by the host reference and mirrored by the
/// GPU's one-thread kernel.
pub fn update_scalars(p: &FireParams, s: &mut FireScalars, power: f64) -> bool {
    if power > 0.0 {
        s.n_pos += 1;
        s.n_neg = 0;
        if s.n_pos > p.n_delay {
            s.dt = (s.dt * p.f_inc).min(p.dt_max_factor * p.dt0);
            s.alpha *= p.f_alpha;
        }
        false
    } else {
        s.n_pos = 0;
        s.n_neg += 1;
        if s.iteration >= p.n_delay as u64 && s.dt * p.f_dec >= p.dt_min_factor * p.dt0 {
            s.dt *= p.f_dec;
        }
        s.alpha = p.alpha0;
        true
    }
}
