//! FIRE 2.0 (Guénolé et al., Comput. Mater. Sci. 175, 109584 (2020), algorithm 2) with its
//! published defaults, semi-implicit Euler, the half step back on uphill motion, per-point
//! masses (a diagonal preconditioner) and a cap on each point's displacement per step.

use crate::backend::{Backend, Eval, Vector};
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

/// What one batch did.
#[derive(Debug, Clone, Copy)]
pub struct FireBatch {
    pub steps: u64,
    pub eval: Eval,
    pub max_force: f64,
    pub rms_force: f64,
    pub converged: bool,
    /// Non-finite energy or n_neg_max consecutive uphill steps.
    pub failed: bool,
}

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

/// Host-driven FIRE on any backend: each iteration evaluates once (forces F = −g).
pub fn reference_steps<B: Backend>(b: &mut B, st: &mut FireState, steps: usize) -> FireBatch {
    if !st.fresh {
        st.last = b.evaluate(st.x, st.g);
        st.fresh = true;
    }
    let mut out =
        FireBatch { steps: 0, eval: st.last, max_force: 0.0, rms_force: 0.0, converged: false, failed: false };
    let (mut fmax, mut frms) = b.point_norms(st.g);
    for _ in 0..steps {
        if fmax <= st.tol_max && frms <= st.tol_rms {
            out.converged = true;
            break;
        }
        // P = F·v = −g·v.
        let power = -b.dot(st.g, st.v);
        if update_scalars(&st.params, &mut st.s, power) {
            b.axpby(-0.5 * st.s.dt, st.v, 1.0, st.x);
            b.axpby(0.0, st.v, 0.0, st.v);
        }
        if st.s.n_neg > st.params.n_neg_max {
            out.failed = true;
            break;
        }
        // Semi-implicit Euler: v += dt·F/m, then mix v ← (1−α)v + α|v|F̂, then x += dt·v.
        b.axpy_weighted(-st.s.dt, st.inv_mass, st.g, st.v);
        let vn = b.dot(st.v, st.v).sqrt();
        let gn = b.dot(st.g, st.g).sqrt();
        if gn > 0.0 {
            b.axpby(-st.s.alpha * vn / gn, st.g, 1.0 - st.s.alpha, st.v);
        }
        b.step_capped(st.x, st.v, st.s.dt, st.cap);
        out.eval = b.evaluate(st.x, st.g);
        st.last = out.eval;
        st.s.iteration += 1;
        out.steps += 1;
        (fmax, frms) = b.point_norms(st.g);
        if !out.eval.energy.is_finite() || !fmax.is_finite() {
            out.failed = true;
            break;
        }
    }
    if fmax <= st.tol_max && frms <= st.tol_rms {
        out.converged = true;
    }
    out.max_force = fmax;
    out.rms_force = frms;
    out
}

impl<B: Backend> super::Solver<B> for FireState {
    fn label(&self) -> String {
        "fire".into()
    }
    fn steps(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> super::Progress {
        (self.tol_max, self.tol_rms) = tol;
        let r = b.fire_steps(self, n);
        super::Progress {
            steps: r.steps,
            eval: r.eval,
            max_force: r.max_force,
            rms_force: r.rms_force,
            converged: r.converged,
            failed: r.failed,
        }
    }
    fn batch(&self) -> usize {
        200
    }
    fn x(&self) -> Vector {
        self.x
    }
    fn g(&self) -> Vector {
        self.g
    }
    fn iterations(&self) -> u64 {
        self.s.iteration
    }
    fn evaluations(&self) -> u64 {
        self.s.iteration + 1
    }
    fn save(&self, b: &mut B) -> super::Saved {
        super::Saved {
            vectors: vec![("x".into(), b.download(self.x)), ("v".into(), b.download(self.v))],
            scalars: serde_json::json!({"fire": self.s, "params": self.params}),
        }
    }
    fn restore(
        &mut self,
        b: &mut B,
        vector: &dyn Fn(&str) -> Result<Vec<f64>, String>,
        scalars: &serde_json::Value,
    ) -> Result<(), String> {
        self.s = super::scalars_of(scalars, "fire")?;
        self.params = super::scalars_of(scalars, "params")?;
        b.upload_positions(self.x, &vector("x")?);
        b.upload(self.v, &vector("v")?);
        self.last = b.evaluate(self.x, self.g);
        self.fresh = true;
        Ok(())
    }
}
