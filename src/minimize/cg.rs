//! Nonlinear conjugate gradient, Polak–Ribière+ (as the paper's code, §II, after Numerical
//! Recipes), diagonally preconditioned by the inverse masses, with restarts when β ≤ 0, when
//! successive gradients lose orthogonality (Powell: |g·z_old| ≥ 0.2 g·z) and when d is not
//! a descent direction. Line search: [`LineSearch`] on φ′ only.

use super::line_search::LineSearch;
use super::Progress;
use crate::backend::{Backend, Eval, Vector};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CgScalars {
    pub iteration: u64,
    pub evaluations: u64,
    /// g·z at the current point, and the previous accepted step and slope.
    pub gz: f64,
    pub alpha_prev: f64,
    pub slope_prev: f64,
    pub restarts: u64,
}

pub struct CgState {
    pub s: CgScalars,
    pub x: Vector,
    pub g: Vector,
    pub z: Vector,
    pub d: Vector,
    pub xt: Vector,
    pub gt: Vector,
    pub w: Vector,
    /// Largest step a single point may take in one line-search trial.
    pub max_move: f64,
    pub fresh: bool,
    pub last: Eval,
}

impl CgState {
    pub fn new<B: Backend>(b: &mut B, x: Vector, w: Vector, max_move: f64) -> CgState {
        CgState {
            s: CgScalars { iteration: 0, evaluations: 0, gz: 0.0, alpha_prev: 0.0, slope_prev: 0.0, restarts: 0 },
            x,
            g: b.alloc(),
            z: b.alloc(),
            d: b.alloc(),
            xt: b.alloc(),
            gt: b.alloc(),
            w,
            max_move,
            fresh: false,
            last: Eval::default(),
        }
    }

    pub fn steps<B: Backend>(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> Progress {
        let ls = LineSearch { c: 0.1, max_evals: 30 };
        if !self.fresh {
            self.last = b.evaluate(self.x, self.g);
            self.s.evaluations += 1;
            precondition(b, self.w, self.g, self.z);
            self.s.gz = b.dot(self.g, self.z);
            b.axpby(-1.0, self.z, 0.0, self.d);
            self.fresh = true;
        }
        let mut p = Progress::measured(b, self.last, self.g);
        for _ in 0..n {
            if p.meets(tol) {
                break;
            }
            let mut slope0 = b.dot(self.g, self.d);
            if slope0 >= 0.0 || self.s.iteration == 0 {
                b.axpby(-1.0, self.z, 0.0, self.d);
                slope0 = -self.s.gz;
                self.s.restarts += 1;
            }
            let (dmax, _) = b.point_norms(self.d);
            if dmax == 0.0 {
                p.converged = p.max_force <= tol.0;
                break;
            }
            let alpha_max = self.max_move / dmax;
            let alpha0 =
                if self.s.alpha_prev > 0.0 { self.s.alpha_prev * self.s.slope_prev / slope0 } else { alpha_max };
            let Some(acc) = ls.search(b, self.x, self.d, self.xt, self.gt, slope0, alpha0, alpha_max) else {
                p.failed = true;
                break;
            };
            self.s.evaluations += acc.evals as u64;
            self.s.alpha_prev = acc.alpha;
            self.s.slope_prev = slope0;
            // New point: swap trial and current handles.
            std::mem::swap(&mut self.x, &mut self.xt);
            std::mem::swap(&mut self.g, &mut self.gt);
            let g_zold = b.dot(self.g, self.z);
            precondition(b, self.w, self.g, self.z);
            let gz_new = b.dot(self.g, self.z);
            let beta = if g_zold.abs() >= 0.2 * gz_new { 0.0 } else { ((gz_new - g_zold) / self.s.gz).max(0.0) };
            b.axpby(-1.0, self.z, beta, self.d);
            self.s.gz = gz_new;
            self.s.iteration += 1;
            self.last = acc.eval;
            p = Progress::measured(b, acc.eval, self.g);
            p.steps += 1;
        }
        p.meets(tol);
        p
    }
}

/// z ← w ∘ g.
pub fn precondition<B: Backend>(b: &mut B, w: Vector, g: Vector, z: Vector) {
    b.axpby(0.0, g, 0.0, z);
    b.axpy_weighted(1.0, w, g, z);
}

impl<B: Backend> super::Solver<B> for CgState {
    fn label(&self) -> String {
        "cg".into()
    }
    fn steps(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> Progress {
        CgState::steps(self, b, n, tol)
    }
    fn position(&self) -> super::Position {
        super::Position { x: self.x, g: self.g, iterations: self.s.iteration, evaluations: self.s.evaluations }
    }
    fn save(&self, b: &mut B) -> super::Saved {
        super::Saved {
            vectors: vec![("x".into(), b.download(self.x)), ("d".into(), b.download(self.d))],
            scalars: serde_json::json!({"cg": self.s}),
        }
    }
    fn restore(&mut self, b: &mut B, vector: super::VectorLookup, scalars: &serde_json::Value) -> Result<(), String> {
        self.s = super::scalars_of(scalars, "cg")?;
        b.upload_positions(self.x, &vector("x")?);
        b.upload(self.d, &vector("d")?);
        self.last = b.evaluate(self.x, self.g);
        precondition(b, self.w, self.g, self.z);
        self.s.gz = b.dot(self.g, self.z);
        self.fresh = true;
        Ok(())
    }
}
