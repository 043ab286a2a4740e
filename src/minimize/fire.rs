//! FIRE 2.0 (Guénolé et al., Comput. Mater. Sci. 175, 109584 (2020), algorithm 2) with its
//! published defaults, semi-implicit Euler, the half step back on uphill motion, per-point
//! masses (a diagonal preconditioner) and a cap on each point's displacement per step.

use crate::backend::Backend;

pub use crate::backend::fire_batch::{update_scalars, FireBatch, FireParams, FireScalars, FireState};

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
        b.fire_steps(self, n).unwrap_or_else(|| reference_steps(b, self, n))
    }
    fn batch(&self) -> usize {
        200
    }
    /// One evaluation per iteration, and the first.
    fn position(&self) -> super::Position {
        super::Position { x: self.x, g: self.g, iterations: self.s.iteration, evaluations: self.s.iteration + 1 }
    }
    fn save(&self, b: &mut B) -> super::Saved {
        super::Saved {
            vectors: vec![("x".into(), b.download(self.x)), ("v".into(), b.download(self.v))],
            scalars: serde_json::json!({"fire": self.s, "params": self.params}),
        }
    }
    fn restore(&mut self, b: &mut B, vector: super::VectorLookup, scalars: &serde_json::Value) -> Result<(), String> {
        self.s = super::scalars_of(scalars, "fire")?;
        self.params = super::scalars_of(scalars, "params")?;
        b.upload_positions(self.x, &vector("x")?);
        b.upload(self.v, &vector("v")?);
        self.last = b.evaluate(self.x, self.g);
        self.fresh = true;
        Ok(())
    }
}
