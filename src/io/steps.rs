//! steps.csv: one row per Newton iteration (`minimize::StepRecord`) — the step's kind,
//! shift and length, its slope, evaluations and gain, the force after it, and where it was
//! measured, the share of the pattern turn in it. No clock column, so that a run cut and
//! resumed writes the uninterrupted run's file byte for byte.

use super::atomic::write_atomic;
use crate::minimize::StepRecord;
use std::path::Path;

const HEADER: &str =
    "iteration,kind,trial_degrees,shift,alpha,slope,evaluations,energy,energy_change,max_force,curve_steps,turn_share";

pub fn write_steps(path: &Path, rows: &[StepRecord]) -> std::io::Result<()> {
    let opt = |v: Option<f64>| v.map(|v| format!("{v:e}")).unwrap_or_default();
    let mut s = format!("{HEADER}\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{:e},{},{},{:e},{:e},{:e},{},{}\n",
            r.iteration,
            r.kind.label(),
            opt(r.trial_degrees),
            opt(r.shift),
            r.alpha,
            opt(r.slope),
            r.evaluations,
            r.energy,
            r.energy_change,
            r.max_force,
            r.curve_steps,
            opt(r.turn_share),
        ));
    }
    write_atomic(path, s.as_bytes())
}
