//! Line search on the directional derivative φ′(α) = g(x+αd)·d only.
//!
//! Near a minimum of a thin sheet, total-energy differences fall below rounding long before
//! forces do (DESIGN, "Precision"), so no decision here compares two energies: the step is
//! accepted when |φ′(α)| ≤ c|φ′(0)| (the curvature condition of strong Wolfe; with a
//! bracket φ′(lo) < 0 < φ′(hi) it also guarantees descent, as in Hager–Zhang's approximate
//! Wolfe conditions). Trial steps are secant steps on φ′, safeguarded inside the bracket;
//! a non-finite energy (a step through the r⁻⁸ wall) shrinks the step.

use crate::backend::{Backend, Eval, Vector};

#[derive(Debug, Clone, Copy)]
pub struct LineSearch {
    /// Curvature constant c: 0.1 suits CG, 0.9 suits L-BFGS.
    pub c: f64,
    pub max_evals: usize,
}

pub struct Accepted {
    pub alpha: f64,
    pub eval: Eval,
    pub slope: f64,
    pub evals: usize,
}

impl LineSearch {
    /// Search along d from x (slope0 = g(x)·d < 0). Trial points go to `xt`, their
    /// gradients to `gt`; on return `xt`, `gt` hold the accepted point. None if no step with
    /// φ′ < 0 → acceptable could be found (the caller restarts or stops).
    #[allow(clippy::too_many_arguments)]
    pub fn search<B: Backend>(
        &self,
        b: &mut B,
        x: Vector,
        d: Vector,
        xt: Vector,
        gt: Vector,
        slope0: f64,
        alpha0: f64,
        alpha_max: f64,
    ) -> Option<Accepted> {
        let target = self.c * slope0.abs();
        let (mut lo, mut slo) = (0.0, slope0);
        let (mut hi, mut shi) = (f64::INFINITY, 0.0);
        let mut alpha = alpha0.min(alpha_max);
        let mut best: Option<Accepted> = None;
        for evals in 1..=self.max_evals {
            b.copy(x, xt);
            b.axpby(alpha, d, 1.0, xt);
            let eval = b.evaluate(xt, gt);
            let slope = b.dot(gt, d);
            if !eval.energy.is_finite() || !slope.is_finite() {
                hi = alpha;
                shi = f64::NAN;
                alpha = 0.5 * (lo + alpha);
                continue;
            }
            if slope.abs() <= target {
                return Some(Accepted { alpha, eval, slope, evals });
            }
            if slope < 0.0 {
                lo = alpha;
                slo = slope;
                best = Some(Accepted { alpha, eval, slope, evals });
                if hi.is_infinite() {
                    if alpha >= alpha_max {
                        return best; // capped step, still descending: take it
                    }
                    alpha = (4.0 * alpha).min(alpha_max);
                    continue;
                }
            } else {
                hi = alpha;
                shi = slope;
            }
            // Secant on φ′ inside the bracket, kept off its ends.
            let w = hi - lo;
            let sec = if shi.is_finite() && shi != slo { lo - slo * w / (shi - slo) } else { lo + 0.5 * w };
            alpha = sec.clamp(lo + 0.1 * w, hi - 0.1 * w);
        }
        // Out of evaluations: the last descending point, re-evaluated into xt/gt.
        best.map(|a| {
            b.copy(x, xt);
            b.axpby(a.alpha, d, 1.0, xt);
            let eval = b.evaluate(xt, gt);
            Accepted { alpha: a.alpha, eval, slope: a.slope, evals: self.max_evals + 1 }
        })
    }
}
