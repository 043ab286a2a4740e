//! L-BFGS (Nocedal 1980, two-loop recursion) with memory m and the φ′ line search. Its
//! initial inverse Hessian is a [`Preconditioner`]: the diagonal stiffness scaled by
//! s·y / y·Wy, or the Gauss–Newton factor unscaled (it already carries the curvature's scale,
//! and scaling would cost a second solve per iteration).

use super::line_search::LineSearch;
use super::precond::Preconditioner;
use super::Progress;
use crate::backend::{Backend, Eval, Vector};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct LbfgsScalars {
    pub iteration: u64,
    pub evaluations: u64,
    pub memory: usize,
    /// ρ_i = 1/(y_i·s_i) of the stored pairs, oldest first.
    pub rho: Vec<f64>,
    pub gamma: f64,
    pub resets: u64,
}

pub struct LbfgsState {
    pub s: LbfgsScalars,
    pub x: Vector,
    pub g: Vector,
    pub d: Vector,
    pub xt: Vector,
    pub gt: Vector,
    pub pre: Preconditioner,
    /// Stored pairs, oldest first (only the first rho.len() are in use).
    pub sv: Vec<Vector>,
    pub yv: Vec<Vector>,
    pub max_move: f64,
    pub fresh: bool,
    pub last: Eval,
}

impl LbfgsState {
    pub fn new<B: Backend>(b: &mut B, x: Vector, pre: Preconditioner, memory: usize, max_move: f64) -> LbfgsState {
        LbfgsState {
            s: LbfgsScalars { iteration: 0, evaluations: 0, memory, rho: Vec::new(), gamma: 1.0, resets: 0 },
            x,
            g: b.alloc(),
            d: b.alloc(),
            xt: b.alloc(),
            gt: b.alloc(),
            pre,
            sv: (0..memory).map(|_| b.alloc()).collect(),
            yv: (0..memory).map(|_| b.alloc()).collect(),
            max_move,
            fresh: false,
            last: Eval::default(),
        }
    }

    /// d ← −H g by the two-loop recursion.
    fn direction<B: Backend>(&mut self, b: &mut B) {
        let k = self.s.rho.len();
        let q = self.d;
        b.copy(self.g, q);
        let mut a = vec![0.0; k];
        for i in (0..k).rev() {
            a[i] = self.s.rho[i] * b.dot(self.sv[i], q);
            b.axpby(-a[i], self.yv[i], 1.0, q);
        }
        // r = γ P⁻¹ q, computed into xt as scratch (xt is overwritten by the line search).
        let r = self.xt;
        self.pre.apply(b, q, r);
        if self.s.gamma != 1.0 {
            b.axpby(0.0, q, self.s.gamma, r);
        }
        for i in 0..k {
            let beta = self.s.rho[i] * b.dot(self.yv[i], r);
            b.axpby(a[i] - beta, self.sv[i], 1.0, r);
        }
        b.axpby(-1.0, r, 0.0, q);
    }

    pub fn steps<B: Backend>(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> Progress {
        let ls = LineSearch { c: 0.9, max_evals: 30 };
        let mut p = super::progress_at(b, (self.x, self.g), &mut self.fresh, &mut self.last, &mut self.s.evaluations);
        for _ in 0..n {
            if p.meets(tol) {
                break;
            }
            if self.pre.refresh(b, self.x, self.s.iteration).is_err() {
                p.failed = true; // the reason is kept in the preconditioner
                break;
            }
            self.direction(b);
            let mut slope0 = b.dot(self.g, self.d);
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as "not descent"
            if !(slope0 < 0.0) {
                // Not a descent direction: forget the memory, use the preconditioned gradient.
                self.s.rho.clear();
                self.s.resets += 1;
                self.direction(b);
                slope0 = b.dot(self.g, self.d);
            }
            let (dmax, _) = b.point_norms(self.d);
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as "not descent"
            if dmax == 0.0 || !(slope0 < 0.0) {
                break;
            }
            let alpha_max = self.max_move / dmax;
            let alpha0 = if self.s.rho.is_empty() { alpha_max.min(1.0) } else { 1.0f64.min(alpha_max) };
            let Some(acc) = ls.search(b, self.x, self.d, self.xt, self.gt, slope0, alpha0, alpha_max) else {
                if self.s.rho.is_empty() {
                    p.failed = true;
                    break;
                }
                self.s.rho.clear();
                self.s.resets += 1;
                continue;
            };
            self.s.evaluations += acc.evals as u64;
            // New pair s = x_t − x, y = g_t − g; when the memory is full the oldest pair is
            // dropped and its vectors reused for the new one.
            if self.s.rho.len() == self.s.memory {
                self.sv.rotate_left(1);
                self.yv.rotate_left(1);
                self.s.rho.remove(0);
            }
            let slot = self.s.rho.len();
            let (sn, yn) = (self.sv[slot], self.yv[slot]);
            b.copy(self.xt, sn);
            b.axpby(-1.0, self.x, 1.0, sn);
            b.copy(self.gt, yn);
            b.axpby(-1.0, self.g, 1.0, yn);
            let sy = b.dot(sn, yn);
            std::mem::swap(&mut self.x, &mut self.xt);
            std::mem::swap(&mut self.g, &mut self.gt);
            if sy > 0.0 {
                if let Preconditioner::Diagonal(_) = self.pre {
                    // γ = s·y / y·W y, with W y computed into xt (free now).
                    self.pre.apply(b, yn, self.xt);
                    let ywy = b.dot(yn, self.xt);
                    self.s.gamma = sy / ywy;
                }
                self.s.rho.push(1.0 / sy);
            }
            self.s.iteration += 1;
            self.last = acc.eval;
            p = Progress::measured(b, acc.eval, self.g);
            p.steps += 1;
        }
        p.meets(tol);
        p
    }
}

impl<B: Backend> super::Solver<B> for LbfgsState {
    fn label(&self) -> String {
        match self.pre.kind() {
            crate::config::PreconditionerKind::Diagonal => "lbfgs".into(),
            k => format!("lbfgs/{}", k.name()),
        }
    }
    fn steps(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> Progress {
        LbfgsState::steps(self, b, n, tol)
    }
    fn position(&self) -> super::Position {
        super::Position { x: self.x, g: self.g, iterations: self.s.iteration, evaluations: self.s.evaluations }
    }
    fn save(&self, b: &mut B) -> super::Saved {
        let mut vectors = vec![("x".into(), b.download(self.x))];
        for i in 0..self.s.rho.len() {
            vectors.push((format!("s{i}"), b.download(self.sv[i])));
            vectors.push((format!("y{i}"), b.download(self.yv[i])));
        }
        // The Gauss–Newton factor is rebuilt on resume from the positions it was assembled at.
        let gn = match &self.pre {
            Preconditioner::GaussNewton(gn) => Some(gn),
            Preconditioner::Diagonal(_) => None,
        };
        if let Some(gn) = gn.filter(|gn| !gn.at_x.is_empty()) {
            vectors.push(("x_pre".into(), gn.at_x.clone()));
        }
        super::Saved {
            vectors,
            scalars: serde_json::json!({
                "lbfgs": self.s,
                "gauss_newton": gn.map(|gn| serde_json::json!({"at_iteration": gn.at_iteration, "stats": gn.stats})),
            }),
        }
    }
    fn restore(&mut self, b: &mut B, vector: super::VectorLookup, scalars: &serde_json::Value) -> Result<(), String> {
        self.s = super::scalars_of(scalars, "lbfgs")?;
        b.upload_positions(self.x, &vector("x")?);
        for i in 0..self.s.rho.len() {
            b.upload(self.sv[i], &vector(&format!("s{i}"))?);
            b.upload(self.yv[i], &vector(&format!("y{i}"))?);
        }
        self.last = b.evaluate(self.x, self.g);
        self.fresh = true;
        if let Preconditioner::GaussNewton(gn) = &mut self.pre {
            let g = &scalars["gauss_newton"];
            if let Some(it) = g["at_iteration"].as_u64() {
                gn.factor(b.model(), &vector("x_pre")?, it)?;
            }
            // The rebuild is not counted: the stats continue the interrupted run's.
            gn.stats = super::scalars_of(g, "stats")?;
        }
        Ok(())
    }
    fn factor_stats(&self) -> Option<super::FactorStats> {
        self.pre.stats()
    }
    fn failure(&self) -> Option<String> {
        match &self.pre {
            Preconditioner::GaussNewton(gn) => gn.failure.clone(),
            Preconditioner::Diagonal(_) => None,
        }
    }
}
