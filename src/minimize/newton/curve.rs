//! The curved step: after a free exact Newton step on a symmetric reduction, go on along
//! the parabola x₀ + t·d + ½t²·a that bends with the valley.
//!
//! At the thin end the mirror half's last iterations crawl down a curved valley: each
//! exact step aims at the minimum (cos 0.996–0.9998 with x* − x) but stops at its line's
//! minimum, because a straight chord of a near-isometric motion (the flap outside the ring
//! sinking) stretches the sheet by its sagitta, and along d the energy rises like t⁴ past
//! the step (README "Newton's method", the symmetric crawl; raw data in
//! `docs/measurements/newton/thin-crawl/`). The bend is the geodesic acceleration of the
//! Newton flow, a = −H⁻¹ ∂³E[d, d], with ∂³E[d, d] from the gradient's central second
//! difference over ±αd (one evaluation more: g(x₀ + αd) and g(x₀) are known; exact for the
//! stretching energy, a quartic of the positions). Its part along d is removed in the
//! energy's slope (a − (g₀·a / g₀·d)·d): along d the line search has already found the best
//! progress, and left in, that part doubled or undid it. The curve is then searched at
//! t = α, 2α, 4α, … while the energy falls.
//!
//! Only on a reduction, or on a whole sheet while its state is mirror-symmetric: on a
//! tilted whole sheet the fold's turn about the axis is a second curved valley, and the
//! curve rode it in a slow two-cycle and kept the pattern turn from starting (measured on the
//! paper lattice at R/h = 3464: not converged in 64 against 60); a reduction pins the
//! pattern's azimuth, and on a symmetric state the turn (an antisymmetric motion) has no
//! part in d or a. Measured on that lattice's mirror half from the whole sheet's 1732
//! minimum: 40 iterations without the curve, 26 with it (`docs/measurements/newton/curve/`);
//! on the whole sheet from that minimum symmetrized, 25 (README, "Iterations against
//! thickness").

use super::{remove_along, NewtonState, Progress};
use crate::backend::Backend;

/// A whole sheet's state counts as symmetric, and takes the curve, while its asymmetry is
/// at most this fraction of its extent: rounding leaves ~10⁻¹⁵, a tilted fold 10⁻².
const SYMMETRIC: f64 = 1e-9;

/// Whether a whole sheet's state `x` is mirror-symmetric (a continuation started on the
/// symmetric branch): there the turn is not in play (its generator is antisymmetric, so
/// neither d nor a has a part along it) and the curve does what it does on the half.
pub(super) fn symmetric(mirror: Option<&crate::model::symmetry::Symmetry>, x: &[f64]) -> bool {
    mirror.is_some_and(|m| {
        let extent = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        m.asymmetry(x) <= SYMMETRIC * extent
    })
}

/// The largest bend used, |a| / |d|: beyond it the parabola's second-order term is no
/// longer a correction of the step (without the projection and the gate, |a| / |d| ran from
/// 0.03 to 527 on the mirror half at R/h = 3464, the large ones where the quadratic model
/// says little).
const CURVE_GATE: f64 = 0.5;
/// Trials along the curve, t = α·2ᵏ for k below this.
const CURVE_TRIALS: usize = 8;

impl NewtonState {
    /// From x₀ (`x0`, the state before the accepted exact step α·d; self.x holds x₀ + αd,
    /// self.gt g(x₀)), move along the curve while it goes down; `p` is updated to the state
    /// kept. Once g(x₀) is read, the line search's trial vectors (xt, gt) hold the curve's.
    /// `rotation`: the iteration's rotation generator at x₀, projected out of a as out of d.
    pub(super) fn curve<B: Backend>(
        &mut self,
        b: &mut B,
        tol: (f64, f64),
        p: &mut Progress,
        (x0, rotation): (&[f64], Option<&[f64]>),
        alpha: f64,
    ) {
        if p.meets(tol) || !(alpha > 0.0) {
            return;
        }
        let d = b.download(self.d);
        let (g1, g0) = (b.download(self.g), b.download(self.gt));
        let back: Vec<f64> = x0.iter().zip(&d).map(|(x, d)| x - alpha * d).collect();
        b.upload_positions(self.xt, &back);
        let before = b.evaluate(self.xt, self.gt);
        self.s.evaluations += 1;
        if !before.energy.total().is_finite() {
            return;
        }
        let gm = b.download(self.gt);
        let mut a: Vec<f64> =
            g1.iter().zip(&gm).zip(&g0).map(|((p, m), z)| (p + m - 2.0 * z) / (alpha * alpha)).collect();
        self.hessian.weight_rhs(&mut a);
        self.factor.solve(&mut a);
        self.s.stats.solves += 1;
        a.iter_mut().for_each(|c| *c = -*c);
        if let Some(r) = rotation {
            remove_along(&self.hessian, &mut a, r);
        }
        let slope = self.hessian.dot(&g0, &d);
        if slope != 0.0 {
            let k = self.hessian.dot(&g0, &a) / slope;
            a.iter_mut().zip(&d).for_each(|(a, d)| *a -= k * d);
        }
        let (na, nd) = (self.hessian.dot(&a, &a).sqrt(), self.hessian.dot(&d, &d).sqrt());
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as "too large"
        if !(na <= CURVE_GATE * nd) {
            return;
        }
        let mut best = self.last.energy.total();
        let mut t = alpha;
        let mut y = vec![0.0; x0.len()];
        for _ in 0..CURVE_TRIALS {
            for (((y, x), d), a) in y.iter_mut().zip(x0).zip(&d).zip(&a) {
                *y = x + t * d + 0.5 * t * t * a;
            }
            b.upload_positions(self.xt, &y);
            let e = b.evaluate(self.xt, self.gt);
            self.s.evaluations += 1;
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must end the search
            if !(e.energy.total() < best) {
                break;
            }
            best = e.energy.total();
            self.s.stats.curve_steps += 1;
            std::mem::swap(&mut self.x, &mut self.xt);
            std::mem::swap(&mut self.g, &mut self.gt);
            self.last = e;
            t *= 2.0;
        }
        let steps = p.steps;
        *p = Progress::measured(b, self.last, self.g);
        p.steps = steps;
    }
}
