//! Newton's method on the exact Hessian (`model::hessian`, [`HessianKind::Exact`]), the
//! static solve of shell codes such as libshell: each iteration assembles H at x, factors
//! H + μ·diag|H| by sparse Cholesky with a tiny shift μ (MU_MIN, raised to at most
//! MU_EXACT: it only keeps the exact zero mode of rotation about the axis from breaking the
//! factorization) and takes the step d = −(H + μD)⁻¹g with the φ′ line search. MU_EXACT is
//! the certificate's marginal level: the soft bending modes of a thin sheet have scaled
//! eigenvalues far below 10⁻¹⁰, and a larger shift let Newton settle at a saddle whose
//! negative eigenvalue it hid (measured on the paper sheet).
//!
//! Where H is indefinite (near the saddles of a buckling sheet) a shift large enough to make
//! it definite would also damp every soft bending mode below it — measured: 101 creeping
//! iterations on a 12-ring d-cone — so the iteration steps instead with the Gauss–Newton
//! Hessian (PSD, the per-element projection of libshell's "projected Newton" in its cheap
//! form), which the same factor structure serves. Near a minimum H is definite and the
//! convergence quadratic. Leaving a saddle the method converged to is the stability
//! certificate's job (`certificate.rs`, `run --escape`).
//!
//! Leaving a symmetric saddle, a d-cone's fold must still turn about the axis to its place,
//! 9–13° off the lattice's mirror line; straight Newton steps follow that curved valley in
//! displacements of about b/70 (250 iterations on the paper sheet). After an escape, and
//! where free steps crawl along the turn without a saddle (a thickness continuation's start:
//! TURN_CRAWL), the iteration therefore turns the whole pattern (`turn.rs`) to the energy's
//! minimum along the turn, found from a few trials relaxed with the turn held (so that they
//! converge quadratically instead of crawling on along the valley), and goes on from the
//! best trial (`[solver] turn_pattern`, on by default where it applies). On a symmetric
//! reduction, where the pattern cannot turn, each free exact step instead goes on along a
//! parabola that follows the thin sheet's other curved valley (`curve.rs`).
//!
//! The factor lives on the host: a GPU backend pays one download of x and g and one upload
//! of d per iteration (and, where the scene has a turn, a download of the new x and of d
//! for the crawl test, whose two turns of the tangent cost ~13 ms each at 68k points). The
//! symbolic analysis and all factor storage are reused.

mod curve;

use super::line_search::LineSearch;
use super::{FactorStats, Progress, Saved, StepKind};
use crate::backend::{Backend, Eval, Vector};
use crate::model::hessian::HessianKind;
use crate::model::symmetry::SystemHessian;
use crate::sparse::SparseFactor;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Relative shifts: the smallest, the largest for the exact Hessian (beyond it the
/// Gauss–Newton Hessian steps), the Gauss–Newton one (as for L-BFGS's preconditioner) and
/// the largest of all.
const MU_MIN: f64 = 1e-15;
const MU_EXACT: f64 = 1e-13;
const MU_GN: f64 = 1e-8;
const MU_MAX: f64 = 1e3;
/// First-try successes of a shift before the next iteration tries a ten times smaller one.
const LOWER_AFTER: u32 = 3;
/// How much further than the per-trial move cap a Gauss–Newton step may be stretched.
const GN_REACH: f64 = 16.0;
/// The line search's curvature constants. For a step with the exact Hessian, nearly an
/// exact line search: an evaluation costs a small fraction of a factorization, and along the
/// soft mode of a settling fold the energy is strongly non-quadratic beyond displacements of
/// about b/70 (b the rim band's width, measured at R/h = 100 and 866), so the best step is
/// rarely the Newton step's length; L-BFGS's 0.9 accepted steps several times shorter than the line minimum
/// (default d-cone: 217 iterations with 0.9, 76 with 0.1). Gauss–Newton steps, taken where
/// H is indefinite, keep 0.9: there the tighter search made the crossing of the buckling
/// instability longer (small d-cone at R/h = 100: 198 iterations against 102). README,
/// "Newton's method".
const EXACT_CURVATURE: f64 = 0.1;
const GN_CURVATURE: f64 = 0.9;
/// Below this many force tolerances an indefinite H means a saddle is near: look for its
/// negative mode and move along it instead of creeping past with Gauss–Newton steps.
const SADDLE_FORCE: f64 = 1e4;
/// So does an exact H that stayed indefinite for this many Gauss–Newton steps in a row,
/// whatever the forces: the state creeps along a direction of negative curvature that the
/// Gauss–Newton model does not see. Measured: the force-controlled d-cone
/// (`configs/dcone-force.toml`) took 4,903 iterations, 4,870 of them Gauss–Newton steps,
/// and takes 133 with this; 10 or 25 made the small d-cone at R/h = 50 longer (162, 167
/// against 129), 50 changed no other scene measured (README, "Newton's method").
const GN_CRAWL: u32 = 50;
/// The Krylov space that looks for the exact H's negative curvature after it failed to
/// factor (`update_probe`): this many vectors, one solve with the Gauss–Newton factor each
/// but the first (a solve costs about a tenth of a factorization); fewer where the last
/// probe still showed negative curvature.
const PROBE_KRYLOV: usize = 4;
const PROBE_KRYLOV_KEPT: usize = 2;
/// The pattern turn (`turn.rs`): the first trial angle after an escape from a saddle and
/// after a crawl (TURN_CRAWL), the most Newton steps that relax a trial and when it counts
/// as relaxed (MAX_TURNS says how many turns a run may make). A crawl starts near the
/// valley's bottom (the turns kept after crawls: 3.5°, 4.9° and 4.2° on the paper lattice at
/// R/h = 866, 1732 and 3464 by continuation); at 3464 a first trial at 8° ran into the
/// relaxation cap, which ends the search, and was kept: 321 iterations, against 60 from 4°.
const TURN_PROBE_DEG: f64 = 8.0;
const TURN_CRAWL_PROBE_DEG: f64 = 4.0;
const TURN_RELAX: usize = 12;
const TURN_SETTLED: f64 = 1e-4;
const TURN_TRIALS: usize = 8;
const TURN_PRECISION_DEG: f64 = 0.05;
/// How far a search may turn, in multiples of its first trial: 32° after a crawl, 64° after
/// an escape, beyond the 30° between the hexagonal lattice's mirror lines (stationary points
/// of the turn, so no valley's bottom lies further). With 4×, the paper lattice at R/h =
/// 3464 from the cone stopped its crawl turn at 15°, the bottom at 28° (not converged after
/// 359 iterations); with 8× it converges in 311. No other measured search came near 4×.
const TURN_EXTENT: f64 = 8.0;
/// A run's turns: the first after an escape or a crawl, later ones after crawls only. A
/// saddle met after the first turn is left without one: with a turn at every escape,
/// `dcone-force.toml` took 112 iterations instead of 78, and `dcone.toml` at R/h = 50 ended
/// in a minimum 0.9% higher. A crawl after a turn is the turn's own unfinished business: the
/// paper lattice at R/h = 2449 from 1732's minimum kept a capped 8° trial past the valley's
/// bottom and crawled back for 180 iterations with cos² ≈ 0.9998 between step and turn.
const MAX_TURNS: usize = 3;
/// Free exact Newton steps that are mostly the turn (cos² of their direction with its
/// tangent at least TURN_CRAWL_SHARE) and leave the max force above TURN_CRAWL_RATE of
/// what it was, TURN_CRAWL in a row all turning the same way, crawl along the turn's
/// valley: search the turn instead. Near convergence the softest mode, the turn, dominates
/// the Newton step too, but there the force falls fast (`dcone-thin.toml`: three such steps
/// in a row, the force falling 12× at the second; turned, the valley's bottom lay 0.09°
/// away and the search cost 6 to 66 iterations).
const TURN_CRAWL_SHARE: f64 = 0.5;
const TURN_CRAWL_RATE: f64 = 0.25;
const TURN_CRAWL: u32 = 3;
/// After a turn, a crawl must last longer to turn again: the tail of a turn that landed
/// near the bottom is mostly the turn as well, its force falling about 2× a step (R/h =
/// 2449: three such steps started a second search, 19 steps for nothing, where the next
/// free step met the tolerance), while the crawl back from an overshooting turn went on
/// for 180 steps, the force falling 0.5% a step.
const TURN_CRAWL_AGAIN: u32 = 10;

/// A point of the energy along the turn: angle φ, energy, slope dE/dφ.
#[derive(Clone, Copy)]
struct TurnPoint {
    phi: f64,
    energy: f64,
    slope: f64,
}

/// The local minimum of the cubic through two points' energies and slopes, inside or
/// outside their interval; None where the cubic has none. With t = φ − φ_a and
/// p(t) = E_a + s_a t + c₂t² + c₃t³, the minimum is the root of p′ where p″ > 0,
/// t = −s_a / (c₂ + √(c₂² − 3c₃s_a)) (the form without cancellation, and c₃ = 0 included).
fn cubic_minimum(a: TurnPoint, b: TurnPoint) -> Option<f64> {
    let h = b.phi - a.phi;
    let mean = (b.energy - a.energy) / h;
    let c2 = (3.0 * mean - 2.0 * a.slope - b.slope) / h;
    let c3 = (a.slope + b.slope - 2.0 * mean) / (h * h);
    let disc = c2 * c2 - 3.0 * c3 * a.slope;
    let den = c2 + disc.sqrt();
    // NaN (a negative discriminant) fails the test too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(den > 0.0) {
        return None;
    }
    let m = a.phi - a.slope / den;
    m.is_finite().then_some(m)
}

/// Whether a run that has made `turns` pattern turns may start another, after an escape from
/// a saddle or after a crawl along the turn (MAX_TURNS).
fn may_turn(turns: usize, after_escape: bool) -> bool {
    turns < MAX_TURNS && (turns == 0 || !after_escape)
}

/// The next trial angle of the turn search from the start (`points[0]`, φ = 0) and the
/// trials so far, all measured along `side` (±1): where the slope changes sign between two
/// neighbours (the valley's bottom between them), the cubic's minimum inside them, else
/// their midpoint; where every point still descends, the cubic's minimum beyond the
/// farthest two (where their mean slope lies between their slopes, else one interval
/// further), at least a quarter and at most three times their distance further. The start
/// is not relaxed with the turn held as the trials are, and its slope bends the cubic (the
/// default d-cone at R/h = 50 crept 8°, 6.05°, 5.44°, 5.09° towards 3.07° from it): it
/// bounds one cubic (`start_bracketed` records it), then only midpoints. A start that
/// already ascends brackets nothing and is left out; None where the nearest trial ascends
/// too.
fn next_turn_angle(points: &[TurnPoint], side: f64, start_bracketed: &mut bool) -> Option<f64> {
    let skip = usize::from(points[0].slope * side >= 0.0);
    let mut p = points[skip..].to_vec();
    p.sort_by(|a, b| (a.phi * side).total_cmp(&(b.phi * side)));
    match p.iter().position(|q| q.slope * side >= 0.0) {
        Some(0) => None,
        Some(i) => {
            let (l, h) = (p[i - 1], p[i]);
            let (lo, hi) = (l.phi.min(h.phi), l.phi.max(h.phi));
            // Trials never lie at φ = 0 exactly: the start is the point there.
            let from_start = l.phi == 0.0;
            let again = from_start && *start_bracketed;
            *start_bracketed |= from_start;
            let cubic = cubic_minimum(l, h).filter(|m| *m > lo && *m < hi && !again);
            Some(cubic.unwrap_or(0.5 * (lo + hi)))
        }
        None => {
            let [.., a, b] = p[..] else { return p.last().map(|q| 2.0 * q.phi) };
            let w = b.phi - a.phi;
            // Trials not yet relaxed (the energy fell faster between them than either
            // slope says) fit no cubic: one interval further (R/h = 50's capped trials
            // crept 2°, 0.5°, 0.125° on).
            let mean = (b.energy - a.energy) / w;
            let consistent = mean >= a.slope.min(b.slope) && mean <= a.slope.max(b.slope);
            let m = cubic_minimum(a, b).filter(|_| consistent).unwrap_or(b.phi + w);
            Some(((m - b.phi) / w).clamp(0.25, 3.0) * w + b.phi)
        }
    }
}

/// Whether the turn search stops rather than try `next`: it lies within TURN_PRECISION_DEG
/// of a point tried, or beyond TURN_EXTENT times the first trial `first` (signed) on its side.
fn turn_search_ends(points: &[TurnPoint], next: f64, first: f64) -> bool {
    let nearest = points.iter().map(|q| (q.phi - next).abs()).fold(f64::INFINITY, f64::min);
    nearest < TURN_PRECISION_DEG.to_radians() || next * first.signum() > TURN_EXTENT * first.abs()
}

/// v ← v − ⟨v, r⟩ r for a unit r (the whole sheet's inner product): the rotation about the
/// axis taken out of a step or a direction.
fn remove_along(h: &SystemHessian, v: &mut [f64], r: &[f64]) {
    let k = h.dot(v, r);
    v.iter_mut().zip(r).for_each(|(a, b)| *a -= k * b);
}

/// What one Newton iteration did.
enum Step {
    /// A step with the exact Hessian (true) or the Gauss–Newton one.
    Newton(bool),
    /// A step along the negative mode of a saddle (the positions it left).
    Escape(Vec<f64>),
    Failed,
}

/// A relaxed trial of the pattern turn.
struct Trial {
    phi: f64,
    energy: f64,
    /// dE/dφ along the turn at the relaxed trial.
    slope: f64,
    /// Whether the relaxation settled within TURN_RELAX steps.
    relaxed: bool,
    x: Vec<f64>,
    g: Vec<f64>,
    last: Eval,
    progress: Progress,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct NewtonScalars {
    pub iteration: u64,
    pub evaluations: u64,
    /// The shift the next iteration tries first, and how many iterations in a row it
    /// sufficed at the first try (the shift is lowered after LOWER_AFTER of them).
    pub mu: f64,
    #[serde(default)]
    pub streak: u32,
    /// Gauss–Newton steps in a row (the exact H indefinite at each).
    #[serde(default)]
    pub gn_streak: u32,
    /// Free exact steps in a row that were mostly the pattern turn, all turning the same
    /// way (negative: towards −φ), for TURN_CRAWL.
    #[serde(default)]
    pub turn_streak: i32,
    pub stats: FactorStats,
    /// Each pattern turn's trials, for summary.json (`turn_search`).
    #[serde(default)]
    pub turns: Vec<super::TurnRecord>,
    /// Every iteration's step, for steps.csv (kept in the checkpoint, so that a resumed
    /// run's file is the uninterrupted run's).
    #[serde(default)]
    pub steps: Vec<super::StepRecord>,
}

pub struct NewtonState {
    pub s: NewtonScalars,
    pub x: Vector,
    pub g: Vector,
    pub d: Vector,
    pub xt: Vector,
    pub gt: Vector,
    /// Whether exact steps go on along a curve (`curve.rs`): on a symmetric reduction.
    curved: bool,
    /// The whole sheet's mirror: there the curve is used while the state is symmetric.
    mirror: Option<std::sync::Arc<crate::model::symmetry::Symmetry>>,
    /// The whole sheet's exact H, or on a symmetric reduction K = PᵀHP.
    hessian: SystemHessian,
    /// Storage for an iteration's exact H and, on a Gauss–Newton step, its Gauss–Newton H,
    /// kept across iterations (`iterate`).
    values: [Vec<f64>; 2],
    factor: SparseFactor,
    max_move: f64,
    fresh: bool,
    last: Eval,
    failure: Option<String>,
    /// The collective move along the fold's azimuth, where the scene has that symmetry.
    turn: Option<super::turn::PatternTurn>,
    /// A direction of negative curvature of the last indefinite exact H (`update_probe`);
    /// it only lets an iteration skip a factorization that would fail, so the path, and a
    /// resumed run's, does not depend on it.
    probe: Option<Vec<f64>>,
    /// While a pattern-turn trial relaxes: the turn's tangent at the trial (rotation-free,
    /// unit), along which its steps may not move (`direction`).
    hold_turn: Option<Vec<f64>>,
    /// While a pattern-turn trial relaxes: its angle from the turn's start (radians).
    trial_at: Option<f64>,
}

impl NewtonState {
    pub fn new<B: Backend>(
        b: &mut B,
        x: Vector,
        max_move: f64,
        turn: Option<super::turn::PatternTurn>,
        mirror: Option<std::sync::Arc<crate::model::symmetry::Symmetry>>,
    ) -> Result<NewtonState, String> {
        let hessian = SystemHessian::new(b.model(), HessianKind::Exact, b.symmetry());
        let factor = hessian.factor()?;
        let stats = FactorStats { nnz: hessian.nnz(), factor_nnz: factor.factor_nnz(), ..Default::default() };
        Ok(NewtonState {
            s: NewtonScalars {
                iteration: 0,
                evaluations: 0,
                mu: MU_MIN,
                streak: 0,
                gn_streak: 0,
                turn_streak: 0,
                stats,
                turns: Vec::new(),
                steps: Vec::new(),
            },
            x,
            g: b.alloc(),
            d: b.alloc(),
            xt: b.alloc(),
            gt: b.alloc(),
            curved: b.symmetry().is_some(),
            mirror,
            hessian,
            values: [Vec::new(), Vec::new()],
            factor,
            max_move,
            fresh: false,
            last: Eval::default(),
            failure: None,
            turn,
            probe: None,
            hold_turn: None,
            trial_at: None,
        })
    }

    /// Factor H + μD for the smallest μ ≥ `mu` (×10 steps, at most `limit`); the μ used.
    fn factor_shifted(&mut self, h: &[f64], diag: &[f64], mut mu: f64, limit: f64) -> Option<f64> {
        let t = Instant::now();
        let mut shift = vec![0.0; diag.len()];
        loop {
            for (s, d) in shift.iter_mut().zip(diag) {
                *s = mu * d;
            }
            let attempt = Instant::now();
            if self.factor.factor(h, &shift) {
                break;
            }
            self.s.stats.failed_factorizations += 1;
            self.s.stats.failed_factor_seconds += attempt.elapsed().as_secs_f64();
            if mu >= limit {
                self.s.stats.factor_seconds += t.elapsed().as_secs_f64();
                return None;
            }
            mu = (mu * 10.0).min(limit);
        }
        self.s.stats.factorizations += 1;
        self.s.stats.factor_seconds += t.elapsed().as_secs_f64();
        self.s.stats.max_shift = self.s.stats.max_shift.max(mu);
        self.s.stats.last_shift = mu;
        Some(mu)
    }

    /// Whether H + μD is certainly not definite for every exact shift μ ≤ MU_EXACT, shown by
    /// the probe (`update_probe`): vᵀ(H + MU_EXACT·D)v < 0 clearly (twice the shift's share).
    /// Then the exact factorization would fail, and a failure costs about two thirds of a
    /// factorization (`failed_factor_seconds`, measured on the paper sheet and the main job).
    fn indefinite_by_probe(&self, h: &[f64], diag: &[f64]) -> bool {
        let Some(v) = &self.probe else { return false };
        let vdv: f64 = v.iter().zip(diag).map(|(a, w)| w * a * a).sum();
        let q: f64 = self.hessian.multiply(h, v).iter().zip(v).map(|(a, b)| a * b).sum();
        vdv > 0.0 && q.is_finite() && q < -2.0 * MU_EXACT * vdv
    }

    /// After the exact H failed to factor and the Gauss–Newton G did (`self.factor` holds
    /// G + its shift, `g_shift` that shift per row): the direction of lowest curvature of H
    /// relative to G in a small Krylov space of G⁻¹H, started from the last probe (or
    /// G⁻¹g), kept as the next iteration's probe. G differs from H only by the terms it
    /// drops (compressed edges, the hinge angles' second derivatives, the wall's tangential
    /// part), so G⁻¹H is near the identity but for a few outliers — the softening modes
    /// of a buckling sheet — which a Krylov space of PROBE_KRYLOV vectors finds.
    fn update_probe(&mut self, g: &[f64], exact: &[f64], gn: &[f64], g_shift: &[f64], krylov: usize) {
        let t = Instant::now();
        let start = match self.probe.take() {
            Some(v) => v,
            None => {
                let mut v = g.to_vec();
                self.hessian.weight_rhs(&mut v);
                self.factor.solve(&mut v);
                self.s.stats.solves += 1;
                v
            }
        };
        let mut basis: Vec<Vec<f64>> = Vec::with_capacity(krylov);
        let mut hv: Vec<Vec<f64>> = Vec::with_capacity(krylov);
        let mut next = start;
        for k in 0..krylov {
            // Orthonormalize (twice, in the plain inner product) against the basis so far.
            for _ in 0..2 {
                for b in &basis {
                    let c: f64 = next.iter().zip(b).map(|(a, b)| a * b).sum();
                    next.iter_mut().zip(b).for_each(|(a, b)| *a -= c * b);
                }
            }
            let norm = next.iter().map(|a| a * a).sum::<f64>().sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                break;
            }
            next.iter_mut().for_each(|a| *a /= norm);
            let h_next = self.hessian.multiply(exact, &next);
            basis.push(std::mem::take(&mut next));
            if k + 1 < krylov {
                next = h_next.clone();
                self.factor.solve(&mut next);
                self.s.stats.solves += 1;
            }
            hv.push(h_next);
        }
        let m = basis.len();
        if m == 0 {
            return;
        }
        // Rayleigh–Ritz on the pencil: A y = θ B y with A = VᵀHV, B = Vᵀ(G + shift)V.
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let a = nalgebra::DMatrix::from_fn(m, m, |i, j| 0.5 * (dot(&basis[i], &hv[j]) + dot(&basis[j], &hv[i])));
        let gv: Vec<Vec<f64>> = basis
            .iter()
            .map(|v| {
                let mut y = self.hessian.multiply(gn, v);
                y.iter_mut().zip(v).zip(g_shift).for_each(|((y, v), s)| *y += s * v);
                y
            })
            .collect();
        let bm = nalgebra::DMatrix::from_fn(m, m, |i, j| 0.5 * (dot(&basis[i], &gv[j]) + dot(&basis[j], &gv[i])));
        self.s.stats.solve_seconds += t.elapsed().as_secs_f64();
        let Some(chol) = bm.cholesky() else { return };
        let l_inv = chol.l().try_inverse().expect("a Cholesky factor is invertible");
        let c = &l_inv * &a * l_inv.transpose();
        let eig = nalgebra::SymmetricEigen::new(0.5 * (&c + c.transpose()));
        let lowest = eig.eigenvalues.argmin().0;
        let y = l_inv.transpose() * eig.eigenvectors.column(lowest);
        let mut v = vec![0.0; basis[0].len()];
        for (b, c) in basis.iter().zip(y.iter()) {
            v.iter_mut().zip(b).for_each(|(v, b)| *v += c * b);
        }
        if v.iter().all(|a| a.is_finite()) {
            self.probe = Some(v);
        }
    }

    /// d ← −(H + μD)⁻¹ g with the current factorization, without its component along the
    /// rotation about the axis where that is an exact zero mode: (H + μD)⁻¹ amplifies the
    /// rounding-level torque in g by 1/μ, and the step would spin the sheet.
    fn direction<B: Backend>(&mut self, b: &mut B, rotation: Option<&[f64]>) {
        let t = Instant::now();
        let mut v = b.download(self.g);
        self.hessian.weight_rhs(&mut v);
        self.factor.solve(&mut v);
        v.iter_mut().for_each(|c| *c = -*c);
        let unrotate = |v: &mut Vec<f64>| {
            if let Some(r) = rotation {
                remove_along(&self.hessian, v, r);
            }
        };
        unrotate(&mut v);
        if let Some(c) = &self.hold_turn {
            // The quadratic model's minimum on the plane c·Δ = 0: Δ = v − (c·v / c·w) w,
            // w = H⁻¹c (the Lagrange condition HΔ = −g + λc).
            let mut w = c.clone();
            self.hessian.weight_rhs(&mut w);
            self.factor.solve(&mut w);
            self.s.stats.solves += 1;
            unrotate(&mut w);
            let (cv, cw) = (self.hessian.dot(c, &v), self.hessian.dot(c, &w));
            if cw.abs() > 0.0 && (cv / cw).is_finite() {
                v.iter_mut().zip(&w).for_each(|(a, b)| *a -= cv / cw * b);
            }
        }
        b.upload(self.d, &v);
        self.s.stats.solves += 1;
        self.s.stats.solve_seconds += t.elapsed().as_secs_f64();
    }
}

impl NewtonState {
    /// Near a stationary point where the exact Hessian is indefinite: the lowest mode by the
    /// certificate's shift-invert Lanczos on this solver's factor, and a line search along it
    /// (signed downhill), which runs on until φ′ turns positive — off the saddle. None where
    /// H is not indefinite after all or no step is found.
    fn negative_curvature_step<B: Backend>(
        &mut self,
        b: &mut B,
        xh: &[f64],
        h: &[f64],
    ) -> Option<super::line_search::Accepted> {
        // On a reduction the negative modes that matter break the symmetry: the whole
        // sheet's certificate at the end finds them.
        if self.hessian.is_reduced() {
            return None;
        }
        let cert = crate::certificate::certify_with(b.model(), xh, h, &self.hessian.pattern, &mut self.factor).ok()?;
        self.s.stats.factorizations += 1;
        let mode = cert.negative_mode?;
        self.s.stats.negative_curvature_steps += 1;
        b.upload(self.d, &mode);
        let mut slope0 = b.dot(self.g, self.d);
        if slope0 > 0.0 {
            b.axpby(0.0, self.d, -1.0, self.d);
            slope0 = -slope0;
        }
        // Flat along the mode to rounding: start it downhill with a tiny slope so that the
        // search, driven by the growing |φ′|, can begin.
        let slope0 = slope0.min(-f64::MIN_POSITIVE);
        let ls = LineSearch { c: 0.9, max_evals: 30 };
        // The mode has max point norm 1: trials from 0.1 to 30 caps, never through the wall.
        let wall = b.model().wall_step_limit(xh, &mode);
        let alpha_max = (30.0 * self.max_move).min(wall);
        ls.search(b, self.x, self.d, self.xt, self.gt, slope0, (0.1 * self.max_move).min(alpha_max), alpha_max)
    }
}

impl NewtonState {
    /// After an escape from a saddle or a crawl along the turn: turn the pattern by a few
    /// angles φ (`turn.rs`), relax each trial by Newton steps with the turn held
    /// (`turn_trial`), and keep the trial of lowest energy if it lies below the present
    /// energy (true then; the caller releases it with one free step). The first angle
    /// `first` (signed: TURN_PROBE_DEG to the escape's side, TURN_CRAWL_PROBE_DEG to the
    /// crawl's), the next ones from the energies and slopes along the turn, g·∂x/∂φ, of the
    /// start and the relaxed trials (`next_turn_angle`: a line search's cubic, bracketed),
    /// until an angle lies within TURN_PRECISION_DEG of one tried or beyond TURN_EXTENT
    /// first trials. Each trial starts from the relaxed trial nearest in angle. Every
    /// relaxation step counts as an iteration; `pattern_turns` in summary.json lists the
    /// trials.
    fn turn_search<B: Backend>(&mut self, b: &mut B, tol: (f64, f64), p: &mut Progress, first: f64) -> bool {
        let Some(turn) = self.turn.take() else { return false };
        let x0 = b.download(self.x);
        let g0 = b.download(self.g);
        let (e0, last0, p0) = (self.last.energy.total(), self.last, *p);
        let held = b.model().held.clone();
        let side = first.signum();
        // The valley's bottom along the turn, from the energies and slopes of the start and
        // the relaxed trials (`next_turn_angle`).
        let start = TurnPoint {
            phi: 0.0,
            energy: e0,
            slope: turn.tangent(&x0, &held).iter().zip(&g0).map(|(t, g)| t * g).sum(),
        };
        let mut trials: Vec<Trial> = Vec::new();
        let mut phi = first;
        let mut start_bracketed = false;
        for _ in 0..TURN_TRIALS {
            // From the relaxed trial nearest in angle, turned by the difference (or the start).
            let (base, base_phi) =
                match trials.iter().min_by(|a, c| (a.phi - phi).abs().total_cmp(&(c.phi - phi).abs())) {
                    Some(t) if (t.phi - phi).abs() < phi.abs() => (t.x.clone(), t.phi),
                    _ => (x0.clone(), 0.0),
                };
            self.trial_at = Some(phi);
            let trial = self.turn_trial(b, &turn, &base, phi - base_phi, tol, e0);
            self.trial_at = None;
            let Some(mut t) = trial else { break };
            t.phi = phi;
            let relaxed = t.relaxed;
            trials.push(t);
            // A trial that did not settle tells no slope to trust (`dcone.toml` at R/h = 50:
            // every trial ran into the cap, and the search wandered over 8° to 24°).
            if !relaxed {
                break;
            }
            let points: Vec<TurnPoint> = std::iter::once(start)
                .chain(trials.iter().map(|t| TurnPoint { phi: t.phi, energy: t.energy, slope: t.slope }))
                .collect();
            let next = match next_turn_angle(&points, side, &mut start_bracketed) {
                Some(next) => next,
                // The start ascends towards the side already and so does the nearest trial:
                // halve twice in any case (the paper lattice's 4° turn at R/h = 1732
                // had its 8° trial above the start's energy), then only while the nearest
                // trial lies below the start (measured 2026-12-20, before the cubic:
                // `dcone-force.toml` 162 iterations with eight halvings to 0.06°, 102 so).
                None => {
                    let near = trials.iter().min_by(|a, c| a.phi.abs().total_cmp(&c.phi.abs())).unwrap();
                    if near.energy < e0 || trials.len() < 3 {
                        0.5 * near.phi
                    } else {
                        break;
                    }
                }
            };
            if turn_search_ends(&points, next, first) {
                break;
            }
            phi = next;
        }
        let record = trials
            .iter()
            .map(|t| super::TurnTrialRecord {
                degrees: t.phi.to_degrees(),
                energy: t.energy,
                slope: t.slope,
                steps: t.progress.steps,
            })
            .collect();
        let best = trials.into_iter().filter(|t| t.energy < e0).min_by(|a, c| a.energy.total_cmp(&c.energy));
        let kept = best.is_some();
        self.s.turns.push(super::TurnRecord {
            start_energy: e0,
            start_slope: start.slope,
            trials: record,
            kept_degrees: best.as_ref().map(|t| t.phi.to_degrees()),
        });
        match best {
            Some(t) => {
                b.upload_positions(self.x, &t.x);
                b.upload(self.g, &t.g);
                self.last = t.last;
                let steps = p.steps;
                *p = t.progress;
                p.steps += steps;
            }
            None => {
                b.upload_positions(self.x, &x0);
                b.upload(self.g, &g0);
                self.last = last0;
                let steps = p.steps;
                *p = p0;
                p.steps = steps;
            }
        }
        self.turn = Some(turn);
        kept
    }

    /// Inside a held trial where H itself is indefinite: whether H is definite on the plane
    /// the hold leaves (c·Δ = 0), so that the held Newton step is a descent step and
    /// converges as on a minimum. Factors H + MU_EXACT·D as LDLᵀ (kept for the step) and
    /// reads it by the inertia of the bordered matrix [H c; cᵀ 0], which is H's inertia
    /// plus that of −cᵀH⁻¹c (Haynsworth): the plane is definite exactly when H has no
    /// negative eigenvalue with cᵀH⁻¹c > 0, or one with cᵀH⁻¹c < 0. Near a symmetric saddle
    /// the one negative mode of H is the turn itself, which the hold removes.
    fn held_definite(&mut self, h: &[f64], diag: &[f64]) -> bool {
        let Some(c) = self.hold_turn.clone() else { return false };
        let shift: Vec<f64> = diag.iter().map(|d| MU_EXACT * d).collect();
        let t = Instant::now();
        let negative = self.factor.factor_ldlt(h, &shift);
        self.s.stats.factor_seconds += t.elapsed().as_secs_f64();
        self.s.stats.factorizations += 1;
        self.s.stats.ldlt_factorizations += 1;
        let Some(negative) = negative else { return false };
        let mut w = c.clone();
        self.hessian.weight_rhs(&mut w);
        self.factor.solve(&mut w);
        self.s.stats.solves += 1;
        let cw = self.hessian.dot(&c, &w);
        match negative {
            0 => cw > 0.0,
            1 => cw < 0.0,
            _ => false,
        }
    }

    /// The turn's tangent at the present state, without its rotation component, unit.
    fn turn_constraint<B: Backend>(
        &self,
        b: &mut B,
        turn: &super::turn::PatternTurn,
        held: &[bool],
    ) -> Option<Vec<f64>> {
        let x = b.download(self.x);
        let mut c = turn.tangent(&x, held);
        if let Some(r) = self.hessian.rotation(b.model(), &x) {
            remove_along(&self.hessian, &mut c, &r);
        }
        let n = self.hessian.dot(&c, &c).sqrt();
        (n > 0.0 && n.is_finite()).then(|| c.iter().map(|a| a / n).collect())
    }

    /// The side to turn after an escape from `saddle`: the escape's step projected on the
    /// turn's tangent at the saddle.
    fn escape_side<B: Backend>(&self, b: &mut B, saddle: &[f64]) -> f64 {
        let Some(turn) = &self.turn else { return 1.0 };
        let x = b.download(self.x);
        let t = turn.tangent(saddle, &b.model().held);
        let along: f64 = x.iter().zip(saddle).zip(&t).map(|((a, s), t)| (a - s) * t).sum();
        if along < 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// After a free Newton step that took the max force from `before` to `after`: the side
    /// to turn where this step completes TURN_CRAWL crawling steps in a row (TURN_CRAWL_AGAIN
    /// after a turn). A crawling step is exact, its direction d mostly the turn — cos² of d with the turn's tangent t at x,
    /// both without the rotation about the axis, at least TURN_CRAWL_SHARE — and it left
    /// the force above TURN_CRAWL_RATE of what it was; the side is the sign of t·d.
    fn crawl_side<B: Backend>(&mut self, b: &mut B, exact: bool, before: f64, after: f64) -> Option<f64> {
        let side = match (&self.turn, exact && after >= TURN_CRAWL_RATE * before) {
            (Some(turn), true) => {
                let held = b.model().held.clone();
                let c = self.turn_constraint(b, turn, &held);
                let x = b.download(self.x);
                let mut d = b.download(self.d);
                if let Some(r) = self.hessian.rotation(b.model(), &x) {
                    remove_along(&self.hessian, &mut d, &r);
                }
                let h = &self.hessian;
                let (cd, dd) = (c.map(|c| h.dot(&c, &d)), h.dot(&d, &d));
                if let (Some(cd), Some(last)) = (cd, self.s.steps.last_mut()) {
                    last.turn_share = Some(cd * cd / dd).filter(|s| s.is_finite());
                }
                match cd {
                    Some(cd) if cd * cd >= TURN_CRAWL_SHARE * dd => cd.signum() as i32,
                    _ => 0,
                }
            }
            _ => 0,
        };
        let streak = self.s.turn_streak;
        self.s.turn_streak = if side != 0 && streak.signum() == side { streak + side } else { side };
        let needed = if self.s.turns.is_empty() { TURN_CRAWL } else { TURN_CRAWL_AGAIN };
        if self.s.turn_streak.unsigned_abs() < needed {
            return None;
        }
        self.s.turn_streak = 0;
        Some(side as f64)
    }

    /// The pattern of x0 turned by φ and relaxed (e0: the energy the turn started from);
    /// None where the energy is not finite or a Newton step fails (the trial is dropped, not
    /// the run).
    fn turn_trial<B: Backend>(
        &mut self,
        b: &mut B,
        turn: &super::turn::PatternTurn,
        x0: &[f64],
        phi: f64,
        tol: (f64, f64),
        e0: f64,
    ) -> Option<Trial> {
        let held = b.model().held.clone();
        let held = &held[..];
        b.upload_positions(self.x, &turn.turned(x0, phi, held));
        self.last = b.evaluate(self.x, self.g);
        self.s.evaluations += 1;
        if !self.last.energy.total().is_finite() {
            return None;
        }
        let mut q = Progress::measured(b, self.last, self.g);
        // Relax with the turn held (the trial's angle is what it measures; free, the steps
        // crawl along the valley towards its bottom, b/70 each).
        self.hold_turn = self.turn_constraint(b, turn, held);
        // Relax until a step gains less than TURN_SETTLED of what the relaxation has gained
        // and of the trial's distance in energy from the start: on a thin sheet the turn's
        // interpolation costs far more than the turn gains (R/h = 1732: ~10⁻¹² against
        // 6·10⁻¹⁶), and relaxed only against the former, the trials' slopes were noise.
        // The step that shows it is rarely needed: the gains fall at least geometrically, so
        // the next one is predicted from the last two (gain²/previous gain).
        let start = self.last.energy.total();
        let floor = 1e-12 * e0.abs();
        let mut previous = f64::INFINITY;
        let mut relaxed = false;
        for _ in 0..TURN_RELAX {
            if q.meets(tol) {
                relaxed = true;
                break;
            }
            let before = self.last.energy.total();
            if let Step::Failed = self.iterate(b, tol, &mut q, false) {
                self.failure = None;
                self.hold_turn = None;
                return None;
            }
            let now = self.last.energy.total();
            let gain = before - now;
            let settled = TURN_SETTLED * (start - now).min((now - e0).abs().max(floor));
            if gain < settled || (previous.is_finite() && gain < previous && gain * gain / previous < settled) {
                relaxed = true;
                break;
            }
            previous = gain;
        }
        self.hold_turn = None;
        let energy = self.last.energy.total();
        let (x, g) = (b.download(self.x), b.download(self.g));
        let slope = turn.tangent(&x, held).iter().zip(&g).map(|(t, g)| t * g).sum();
        energy.is_finite().then_some(Trial { phi, energy, slope, relaxed, x, g, last: self.last, progress: q })
    }
}

impl NewtonState {
    /// One Newton iteration from (x, g), `p` its progress; `escape`: step along the negative
    /// mode where a saddle is near (off inside a turn's relaxations).
    fn iterate<B: Backend>(&mut self, b: &mut B, tol: (f64, f64), p: &mut Progress, escape: bool) -> Step {
        let [mut h, mut other] = std::mem::take(&mut self.values);
        let step = self.iterate_in(b, tol, p, escape, &mut h, &mut other);
        self.values = [h, other];
        step
    }

    /// `iterate` with the storage of the two Hessians it may assemble.
    fn iterate_in<B: Backend>(
        &mut self,
        b: &mut B,
        tol: (f64, f64),
        p: &mut Progress,
        escape: bool,
        h: &mut Vec<f64>,
        other: &mut Vec<f64>,
    ) -> Step {
        let (energy_before, evaluations_before) = (self.last.energy.total(), self.s.evaluations);
        let curve_before = self.s.stats.curve_steps;
        let t = Instant::now();
        let xh = b.download(self.x);
        self.hessian.assemble_into(b.model(), &xh, HessianKind::Exact, h);
        self.s.stats.assembly_seconds += t.elapsed().as_secs_f64();
        if h.iter().any(|v| !v.is_finite()) {
            self.failure =
                Some(format!("Newton: the Hessian has non-finite entries at iteration {}", self.s.iteration));
            p.failed = true;
            return Step::Failed;
        }
        let rotation = self.hessian.rotation(b.model(), &xh);
        let mut diag: Vec<f64> = self.factor.diagonal_slots().map(|s| h[s].abs().max(f64::MIN_POSITIVE)).collect();
        let crawling = self.s.gn_streak >= GN_CRAWL;
        let near_saddle = |f: f64| f <= SADDLE_FORCE * tol.0 || crawling;
        let first = self.s.mu.clamp(MU_MIN, MU_EXACT);
        let probed = self.indefinite_by_probe(h, &diag);
        let mut mu = if probed {
            self.s.stats.indefinite_by_probe += 1;
            None
        } else {
            self.factor_shifted(h, &diag, first, MU_EXACT)
        };
        if mu.is_none() && self.hold_turn.is_some() && self.held_definite(h, &diag) {
            mu = Some(MU_EXACT);
        }
        let gauss_newton = mu.is_none();
        if gauss_newton && escape && near_saddle(p.max_force) {
            if let Some(acc) = self.negative_curvature_step(b, &xh, h) {
                self.s.evaluations += acc.evals as u64;
                std::mem::swap(&mut self.x, &mut self.xt);
                std::mem::swap(&mut self.g, &mut self.gt);
                self.s.iteration += 1;
                self.last = acc.eval;
                let steps = p.steps + 1;
                *p = Progress::measured(b, acc.eval, self.g);
                p.steps = steps;
                self.record(
                    StepKind::NegativeCurvature,
                    (None, acc.alpha, None),
                    (energy_before, evaluations_before),
                    p,
                );
                return Step::Escape(xh);
            }
        }
        if gauss_newton {
            // Indefinite: step with the Gauss–Newton Hessian this iteration.
            let t = Instant::now();
            self.hessian.assemble_into(b.model(), &xh, HessianKind::GaussNewton, other);
            std::mem::swap(h, other);
            let exact_h = &*other;
            self.s.stats.assembly_seconds += t.elapsed().as_secs_f64();
            diag = self.factor.diagonal_slots().map(|s| h[s].abs().max(f64::MIN_POSITIVE)).collect();
            self.s.stats.gauss_newton_steps += 1;
            mu = self.factor_shifted(h, &diag, MU_GN, MU_MAX);
            if let Some(m) = mu {
                let g_shift: Vec<f64> = diag.iter().map(|d| m * d).collect();
                let g = b.download(self.g);
                // A probe that still shows negative curvature needs only a nudge.
                let krylov = if probed { PROBE_KRYLOV_KEPT } else { PROBE_KRYLOV };
                self.update_probe(&g, exact_h, h, &g_shift, krylov);
            }
        }
        let mut tried = mu.unwrap_or(MU_MAX);
        let accepted = loop {
            let Some(m) = mu else {
                break None;
            };
            tried = m;
            self.direction(b, rotation.as_deref());
            let slope0 = b.dot(self.g, self.d);
            let (dmax, _) = b.point_norms(self.d);
            #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as "not descent"
            if dmax > 0.0 && slope0 < 0.0 {
                // A Gauss–Newton step overestimates the curvature along the directions
                // that are softening, so let the line search stretch it further.
                let reach = if gauss_newton { GN_REACH } else { 1.0 };
                let dh = b.download(self.d);
                let wall = b.model().wall_step_limit(&self.hessian.whole(&xh), &self.hessian.whole(&dh));
                let alpha_max = (reach * self.max_move / dmax).max(1.0).min(wall);
                let alpha0 = 1.0f64.min(self.max_move / dmax).min(alpha_max);
                // A Gauss–Newton step cut to the move cap says nothing about where its line
                // minimum lies: search it as nearly exactly as an exact step's.
                let c = if gauss_newton && alpha0 >= 1.0 { GN_CURVATURE } else { EXACT_CURVATURE };
                let ls = LineSearch { c, max_evals: 30 };
                if let Some(acc) = ls.search(b, self.x, self.d, self.xt, self.gt, slope0, alpha0, alpha_max) {
                    break Some((acc, m, slope0));
                }
            }
            // No acceptable step along this direction: lean towards the gradient.
            if m >= MU_MAX {
                break None;
            }
            mu = self.factor_shifted(h, &diag, (m * 100.0).min(MU_MAX), MU_MAX);
        };
        let Some((acc, mu, slope0)) = accepted else {
            self.failure = Some(format!(
                "Newton: no descent step at iteration {} (shift raised to {tried:.1e} × diag|H|)",
                self.s.iteration
            ));
            p.failed = true;
            return Step::Failed;
        };
        self.s.evaluations += acc.evals as u64;
        std::mem::swap(&mut self.x, &mut self.xt);
        std::mem::swap(&mut self.g, &mut self.gt);
        // Keep the shift that worked; lower it only after LOWER_AFTER first-try successes: a
        // failed factorization costs two thirds of one, and near a minimum the smallest
        // shift that works stays the same from one iteration to the next.
        self.s.gn_streak = if gauss_newton { self.s.gn_streak + 1 } else { 0 };
        if gauss_newton || mu != first {
            self.s.streak = 0;
            self.s.mu = if gauss_newton { MU_EXACT } else { mu };
        } else {
            self.s.streak += 1;
            self.s.mu = mu;
            if self.s.streak >= LOWER_AFTER {
                self.s.streak = 0;
                self.s.mu = (mu * 0.1).max(MU_MIN);
            }
        }
        self.s.iteration += 1;
        self.last = acc.eval;
        let steps = p.steps + 1;
        *p = Progress::measured(b, acc.eval, self.g);
        p.steps = steps;
        // The symmetry test (O(N), a pure function of x₀, so a resumed run decides alike) only
        // where a curve could follow.
        if escape && !gauss_newton && (self.curved || curve::symmetric(self.mirror.as_deref(), &xh)) {
            self.curve(b, tol, p, (&xh, rotation.as_deref()), acc.alpha);
        }
        let kind = if gauss_newton { StepKind::GaussNewton } else { StepKind::Exact };
        self.record(kind, (Some(mu), acc.alpha, Some(slope0)), (energy_before, evaluations_before), p);
        if let Some(last) = self.s.steps.last_mut() {
            last.curve_steps = self.s.stats.curve_steps - curve_before;
        }
        Step::Newton(!gauss_newton)
    }
}

impl NewtonState {
    /// steps.csv's row for the iteration just made: (shift, α, slope g·d) of its step, the
    /// energy and evaluation count before it, `p` the progress after it.
    fn record(
        &mut self,
        kind: StepKind,
        (shift, alpha, slope): (Option<f64>, f64, Option<f64>),
        (energy_before, evaluations_before): (f64, u64),
        p: &Progress,
    ) {
        let energy = self.last.energy.total();
        self.s.steps.push(super::StepRecord {
            iteration: self.s.iteration,
            kind,
            trial_degrees: self.trial_at.map(f64::to_degrees),
            shift,
            alpha,
            slope,
            evaluations: self.s.evaluations - evaluations_before,
            energy,
            energy_change: energy - energy_before,
            max_force: p.max_force,
            curve_steps: 0,
            turn_share: None,
        });
    }
}

impl<B: Backend> super::Solver<B> for NewtonState {
    fn label(&self) -> String {
        "newton".into()
    }

    fn steps(&mut self, b: &mut B, n: usize, tol: (f64, f64)) -> Progress {
        let mut p = super::progress_at(b, (self.x, self.g), &mut self.fresh, &mut self.last, &mut self.s.evaluations);
        for _ in 0..n {
            if p.meets(tol) {
                break;
            }
            let force = p.max_force;
            let first = match self.iterate(b, tol, &mut p, true) {
                Step::Failed => break,
                _ if self.turn.is_none() => None,
                Step::Escape(saddle) if may_turn(self.s.turns.len(), true) => {
                    Some(self.escape_side(b, &saddle) * TURN_PROBE_DEG.to_radians())
                }
                Step::Newton(exact) if may_turn(self.s.turns.len(), false) => {
                    self.crawl_side(b, exact, force, p.max_force).map(|side| side * TURN_CRAWL_PROBE_DEG.to_radians())
                }
                _ => None,
            };
            // The trial kept was relaxed with the turn held; however small its forces, one
            // free step releases it to the minimum itself.
            if let Some(first) = first {
                if self.turn_search(b, tol, &mut p, first) {
                    if let Step::Failed = self.iterate(b, tol, &mut p, true) {
                        break;
                    }
                }
            }
        }
        p.meets(tol);
        p
    }

    /// One iteration per look: each costs an assembly and at least one factorization.
    fn batch(&self) -> usize {
        1
    }
    fn position(&self) -> super::Position {
        super::Position { x: self.x, g: self.g, iterations: self.s.iteration, evaluations: self.s.evaluations }
    }
    fn save(&self, b: &mut B) -> Saved {
        Saved { vectors: vec![("x".into(), b.download(self.x))], scalars: serde_json::json!({ "newton": self.s }) }
    }
    fn restore(&mut self, b: &mut B, vector: super::VectorLookup, scalars: &serde_json::Value) -> Result<(), String> {
        self.s = super::scalars_of(scalars, "newton")?;
        b.upload_positions(self.x, &vector("x")?);
        self.last = b.evaluate(self.x, self.g);
        self.fresh = true;
        Ok(())
    }
    fn factor_stats(&self) -> Option<FactorStats> {
        Some(self.s.stats)
    }
    fn turns(&self) -> Vec<super::TurnRecord> {
        self.s.turns.clone()
    }
    fn step_records(&self) -> Vec<super::StepRecord> {
        self.s.steps.clone()
    }
    fn failure(&self) -> Option<String> {
        self.failure.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::cpu::CpuBackend;
    use crate::config::SceneConfig;
    use crate::scene::Scene;

    #[test]
    fn a_saddle_gets_the_first_turn_only_and_crawls_get_up_to_max_turns() {
        assert!(may_turn(0, true) && may_turn(0, false));
        assert!(!may_turn(1, true), "a second saddle turned again (dcone-force.toml: 112 iterations, not 78)");
        assert!(may_turn(1, false) && may_turn(MAX_TURNS - 1, false), "a crawl after a turn may turn again");
        assert!(!may_turn(MAX_TURNS, false) && !may_turn(MAX_TURNS, true));
    }

    #[test]
    fn a_turn_search_reaches_past_the_next_mirror_line_but_not_far_beyond() {
        let deg = f64::to_radians;
        let tried: Vec<TurnPoint> =
            [0.0, 4.0, 10.3, 15.0].iter().map(|&d| TurnPoint { phi: -deg(d), energy: 0.0, slope: 0.0 }).collect();
        // The paper lattice at R/h = 3464 from the cone: its valley's bottom at 28°, 4° first.
        assert!(!turn_search_ends(&tried, -deg(16.6), -deg(4.0)), "stopped at 16°, 4× the first trial");
        assert!(!turn_search_ends(&tried, -deg(28.3), -deg(4.0)));
        assert!(turn_search_ends(&tried, -deg(33.0), -deg(4.0)), "a crawl's search went past 32°");
        assert!(turn_search_ends(&tried, -deg(15.03), -deg(4.0)), "a point within 0.05° of a trial");
        assert!(!turn_search_ends(&tried, deg(2.0), -deg(4.0)), "the far side is the start's, not bounded");
    }

    /// E(φ) = (φ − m)² (φ + 1) + 5 and its slope, a cubic with its local minimum at m (for m
    /// > −1/3).
    fn cubic_point(phi: f64, m: f64) -> TurnPoint {
        let (d, e) = (phi - m, phi + 1.0);
        TurnPoint { phi, energy: d * d * e + 5.0, slope: 2.0 * d * e + d * d }
    }

    /// The cubic through two points' energies and slopes is the energy itself where that is
    /// a cubic: its minimum from any two points, inside their interval or beyond it, on
    /// either side; a concave energy (slopes growing apart) has none.
    #[test]
    fn the_cubic_through_two_points_finds_a_cubics_minimum() {
        for (a, b) in [(0.0, 0.5), (0.5, 0.0), (0.05, 0.1), (0.4, 0.8), (-0.2, 0.1)] {
            let m = cubic_minimum(cubic_point(a, 0.3), cubic_point(b, 0.3)).unwrap();
            assert!((m - 0.3).abs() < 1e-12, "from {a} and {b}: {m}");
        }
        let concave = |phi: f64| TurnPoint { phi, energy: -phi * phi, slope: -2.0 * phi };
        assert_eq!(cubic_minimum(concave(0.1), concave(0.2)), None);
    }

    /// The search's next angle: inside a bracket the cubic's minimum, but a midpoint once
    /// the start bounds a bracket the second time; beyond the farthest trial while all
    /// descend, between a quarter and three times the last interval further; on the
    /// negative side the same; a start that ascends is left out, and with it the nearest
    /// trial ascending nothing is proposed (the caller halves).
    #[test]
    fn the_next_turn_angle_is_bracketed_and_safeguarded() {
        let p = |phi: f64| cubic_point(phi, 0.3);
        let mut used = false;
        let m = next_turn_angle(&[p(0.0), p(0.5)], 1.0, &mut used).unwrap();
        assert!((m - 0.3).abs() < 1e-12 && used, "{m}, {used}");
        // A bracket of two trials: the cubic.
        let m = next_turn_angle(&[p(0.0), p(0.2), p(0.4), p(0.5)], 1.0, &mut used).unwrap();
        assert!((m - 0.3).abs() < 1e-12, "{m}");
        // The start bounds the bracket again: the midpoint.
        let m = next_turn_angle(&[p(0.0), p(0.5), p(0.45)], 1.0, &mut used).unwrap();
        assert!((m - 0.225).abs() < 1e-15, "{m}");
        // All descend: the cubic's minimum beyond (0.3), clamped to [0.25, 3] intervals.
        let mut last = false;
        let m = next_turn_angle(&[p(0.0), p(0.1)], 1.0, &mut last).unwrap();
        assert!((m - 0.3).abs() < 1e-12, "{m}");
        let m = next_turn_angle(&[p(0.0), p(0.2), p(0.28)], 1.0, &mut last).unwrap();
        assert!((m - 0.3).abs() < 1e-12, "{m}");
        let far = |phi: f64| cubic_point(phi, 2.0);
        let m = next_turn_angle(&[far(0.5), far(0.6)], 1.0, &mut last).unwrap();
        assert!((m - 0.9).abs() < 1e-12, "three intervals at most: {m}");
        // Mirrored: the energy E(−φ) searched on the negative side.
        let q = |phi: f64| {
            let t = cubic_point(-phi, 0.3);
            TurnPoint { phi, energy: t.energy, slope: -t.slope }
        };
        let mut last = false;
        let m = next_turn_angle(&[q(0.0), q(-0.5)], -1.0, &mut last).unwrap();
        assert!((m + 0.3).abs() < 1e-12, "{m}");
        // A start that ascends (here at −0.5, below the maximum at −1/3) is left out: the
        // two trials beyond it descend, towards the minimum at 1.
        let r = |phi: f64| cubic_point(phi, 1.0);
        let m = next_turn_angle(&[r(-0.5), r(0.0), r(0.5)], 1.0, &mut last).unwrap();
        assert!((m - 1.0).abs() < 1e-12, "{m}");
        assert_eq!(next_turn_angle(&[r(-0.5), r(0.25)], 1.0, &mut last), Some(0.5), "one trial: twice its angle");
        // Past the bottom: the start ascends and so does the trial.
        let t = |phi: f64| cubic_point(phi, -0.1);
        assert_eq!(next_turn_angle(&[t(0.0), t(0.5)], 1.0, &mut last), None);
    }

    /// The probe lets Newton skip only factorizations that fail. At the main job's one-fold
    /// start the exact H is indefinite (it does not factor at MU_EXACT). Its lowest mode, by
    /// the certificate, shows that as a probe; a Krylov update started from it keeps showing
    /// it (the Ritz vector's curvature is at most the start's); and along the Gauss–Newton
    /// Hessian, definite, the same test says nothing.
    #[test]
    fn the_probe_shows_only_an_indefinite_hessian() {
        let scene = Scene::build(&SceneConfig::from_toml(crate::config::DEFAULT_SCENE, "default").unwrap()).unwrap();
        let mut b = CpuBackend::new(scene.model.clone());
        let x = b.alloc();
        b.upload_positions(x, &scene.loaded(scene.initial.clone()));
        let mut s = NewtonState::new(&mut b, x, 0.1, None, None).unwrap();
        s.last = b.evaluate(s.x, s.g);
        let xh = b.download(s.x);
        let diag_of = |s: &NewtonState, h: &[f64]| -> Vec<f64> {
            s.factor.diagonal_slots().map(|k| h[k].abs().max(f64::MIN_POSITIVE)).collect()
        };
        let h = s.hessian.assemble(b.model(), &xh);
        let diag = diag_of(&s, &h);
        assert!(!s.indefinite_by_probe(&h, &diag), "no probe yet");
        assert!(s.factor_shifted(&h, &diag, MU_EXACT, MU_EXACT).is_none(), "the start's exact H is indefinite");
        let cert = crate::certificate::certify_with(b.model(), &xh, &h, &s.hessian.pattern, &mut s.factor).unwrap();
        s.probe = Some(cert.negative_mode.expect("the certificate finds the negative mode"));
        assert!(s.indefinite_by_probe(&h, &diag), "the lowest mode shows the negative curvature");
        let gn = s.hessian.assemble_as(b.model(), &xh, HessianKind::GaussNewton);
        let gdiag = diag_of(&s, &gn);
        let mu = s.factor_shifted(&gn, &gdiag, MU_GN, MU_MAX).expect("the Gauss–Newton Hessian factors");
        let shift: Vec<f64> = gdiag.iter().map(|d| mu * d).collect();
        let g = b.download(s.g);
        s.update_probe(&g, &h, &gn, &shift, PROBE_KRYLOV);
        assert!(s.indefinite_by_probe(&h, &diag), "the updated probe still shows it");
        assert!(!s.indefinite_by_probe(&gn, &gdiag), "a definite matrix shows none");
    }
}
