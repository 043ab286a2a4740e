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
        if !self.fresh {
            self.last = b.evaluate(self.x, self.g);
            self.s.evaluations += 1;
            self.fresh = true;
        }
        let mut p = Progress::at(self.last);
        (p.max_force, p.rms_force) = b.point_norms(self.g);
        for _ in 0..n {
            if p.max_force <= tol.0 && p.rms_force <= tol.1 {
                p.converged = true;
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
            p = Progress::at(acc.eval);
            (p.max_force, p.rms_force) = b.point_norms(self.g);
            p.steps += 1;
        }
        p.converged |= p.max_force <= tol.0 && p.rms_force <= tol.1;
        p
    }
}
