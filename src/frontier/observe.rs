//! What a user publishes from a relaxed sheet — total energy, the rim ratio |C_rr/C_θθ|, the
//! rim's C_rr and the peak width b (§II, rim.json) — and the observer that records them
//! along a run at log-spaced iterations.

use crate::analysis::rim::{report, RimSettings};
use crate::run::{Observation, Observer};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The observables of one state (NaN where the rim analysis cannot be made, e.g. before a
/// d-cone has lifted off the ring).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observables {
    pub energy: f64,
    pub ratio: f64,
    pub c_rr: f64,
    pub width_b: f64,
}

/// The observables' names, in the order of [`Observables::values`] (file names and columns).
pub const NAMES: [&str; 4] = ["energy", "ratio", "c_rr", "width_b"];
/// How each observable is written on a chart.
pub const LABELS: [&str; 4] = ["total energy", "rim ratio |C_rr/C_θθ|", "rim C_rr", "peak width b"];

impl Observables {
    pub fn of(scene: &Scene, x: &[f64], energy: f64) -> Observables {
        match report(scene, x, RimSettings::default(), None, None) {
            Ok((r, _)) => Observables { energy, ratio: r.ratio, c_rr: r.c_rr_rim, width_b: r.width_b },
            Err(_) => Observables { energy, ratio: f64::NAN, c_rr: f64::NAN, width_b: f64::NAN },
        }
    }

    pub fn values(&self) -> [f64; 4] {
        [self.energy, self.ratio, self.c_rr, self.width_b]
    }

    /// Relative error of each observable against `reference` (NaN where either is missing).
    pub fn errors(&self, reference: &Observables) -> [f64; 4] {
        let (a, b) = (self.values(), reference.values());
        std::array::from_fn(|k| ((a[k] - b[k]) / b[k]).abs())
    }
}

/// One snapshot along a run. Forces are in units of the scene's force scale.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Snapshot {
    pub iteration: u64,
    pub evaluations: u64,
    pub seconds: f64,
    pub max_force: f64,
    pub rms_force: f64,
    pub observables: Observables,
}

/// Records snapshots at iterations growing by `GROWTH` (about 13 per decade) and at the end;
/// marks the first batch at which the default tolerance (`tol`, absolute) is met, and ends
/// the run once it has gone on as long again past that point (the tail beyond the default
/// tolerance is what the chart shows; running to rounding would only cost time).
pub struct Trajectory {
    scene: Arc<Scene>,
    tol: (f64, f64),
    next: u64,
    pub snapshots: Vec<Snapshot>,
    /// Index into `snapshots` of the first one that met the default tolerance.
    pub at_default_tol: Option<usize>,
}

const GROWTH: f64 = 1.2;

impl Trajectory {
    pub fn new(scene: Arc<Scene>, tol: (f64, f64)) -> Trajectory {
        Trajectory { scene, tol, next: 0, snapshots: Vec::new(), at_default_tol: None }
    }

    fn meets_tol(&self, max_force: f64, rms_force: f64) -> bool {
        max_force <= self.tol.0 && rms_force <= self.tol.1
    }
}

impl Observer for Trajectory {
    fn due(&self, iteration: u64, max_force: f64, rms_force: f64) -> bool {
        iteration >= self.next || (self.at_default_tol.is_none() && self.meets_tol(max_force, rms_force))
    }

    fn observe(&mut self, o: &Observation) -> Option<String> {
        let (o, x) = (&o.row, o.x);
        let scale = self.scene.resolved.force_scale;
        self.snapshots.push(Snapshot {
            iteration: o.iteration,
            evaluations: o.evaluations,
            seconds: o.seconds,
            max_force: o.max_force / scale,
            rms_force: o.rms_force / scale,
            observables: Observables::of(&self.scene, x, o.energy),
        });
        self.next = (o.iteration + 1).max((o.iteration as f64 * GROWTH).ceil() as u64);
        if self.at_default_tol.is_none() && self.meets_tol(o.max_force, o.rms_force) {
            self.at_default_tol = Some(self.snapshots.len() - 1);
        }
        let first = self.at_default_tol.map(|i| self.snapshots[i].iteration)?;
        (o.iteration >= 2 * first + 10)
            .then(|| format!("the default tolerance was met at iteration {first}; ran as long again past it"))
    }
}

/// `run --stop-when-stable TOL`: ends a run once the energy and the rim ratio have each
/// changed by less than TOL (relative) between successive snapshots twice in a row, the
/// snapshots [`GROWTH`]× apart in iterations. Measured on the frontier's d-cones (README):
/// in f64 every run it stopped was within TOL of the reference in both, up to half the
/// iterations of the default tolerance for FIRE, CG and L-BFGS; in f32 it stopped with
/// errors above TOL.
pub struct StableStop {
    scene: Arc<Scene>,
    tol: f64,
    next: u64,
    last: Option<Observables>,
    streak: u32,
}

impl StableStop {
    pub fn new(scene: Arc<Scene>, tol: f64) -> StableStop {
        StableStop { scene, tol, next: 0, last: None, streak: 0 }
    }
}

impl Observer for StableStop {
    fn due(&self, iteration: u64, _: f64, _: f64) -> bool {
        iteration >= self.next
    }

    fn observe(&mut self, o: &Observation) -> Option<String> {
        let now = Observables::of(&self.scene, o.x, o.row.energy);
        self.next = (o.row.iteration + 1).max((o.row.iteration as f64 * GROWTH).ceil() as u64);
        let change = self.last.map(|l| {
            let rel = |a: f64, b: f64| ((a - b) / a).abs();
            rel(now.energy, l.energy).max(rel(now.ratio, l.ratio))
        });
        self.last = Some(now);
        // NaN (no rim ratio yet) is not stable.
        self.streak = if change.is_some_and(|c| c < self.tol) { self.streak + 1 } else { 0 };
        (self.streak >= 2).then(|| {
            format!(
                "energy and rim ratio changed by less than {:e} over two intervals (to iteration {})",
                self.tol, o.row.iteration
            )
        })
    }
}
