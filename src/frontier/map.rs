//! The stability map: each configuration on one scene over a range of thicknesses, every
//! cell classified by the rules of [`Outcome::of`] and [`super::RunRecord::compare`], and the
//! f32 floor — the smallest residual and the best rim-ratio error f32 reaches against R/h.
//!
//! A cold f32 run can end in another state of a multistable sheet for reasons that are not
//! its precision (rounding sends it down another valley); so the floor is also measured
//! from the reference: each f32 configuration restarted at the f64 reference state, where
//! what it keeps of the answer is what f32 can represent ("held" columns).

use super::{cell, csv_row, reference, save, trajectory, FrontierOptions, Reference, RunRecord};
use crate::analysis::plots::{write_chart, Chart, Series, Style};
use crate::certificate::Stability;
use crate::config::SceneConfig;
use crate::run::StopReason;
use serde::Serialize;
use std::path::Path;

/// A converged run whose energy differs from the reference's by more than this (relative)
/// is in another minimum. The default tolerance leaves the energy of one minimum uncertain
/// by far less (≈ (F_tol)²/stiffness), while the nearest distinct states measured on the
/// shipped lattices differ by 2·10⁻⁴ (the paper sheet's two fold azimuths).
pub const OTHER_MINIMUM: f64 = 1e-6;

/// The rim ratio must be within this relative error for the f32 floor's "gives the ratio".
pub const RATIO_ACCURACY: f64 = 0.01;

/// Share of a cell's time limit given to an f32 configuration restarted at the reference.
const HELD_SHARE: f64 = 0.25;

#[derive(Clone)]
pub struct MapOptions {
    pub scene: (String, SceneConfig),
    pub r_over_h: Vec<f64>,
    /// Wall-clock limit of each cell.
    pub max_seconds: f64,
}

/// What happened to one run, by rules that read only its stop, its residuals and energy.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Outcome {
    /// Met the default tolerance, after this many seconds, in the reference's minimum.
    Converged { seconds: f64 },
    /// Ran into a limit (time, iterations, evaluations) with this max force left (× scale).
    Stalled { residual: f64 },
    /// The energy became non-finite.
    Diverged,
    /// The method stopped itself (line-search failure, factorization failure…).
    Failed { reason: String },
    /// Met the default tolerance in another state: (E − E_ref)/|E_ref|.
    OtherMinimum { relative_energy: f64 },
    /// Met the default tolerance at a saddle (the certificate found a negative mode).
    Saddle,
    /// The run could not be made (no adapter, a scene it cannot build…).
    Error { reason: String },
}

impl Outcome {
    /// Meeting the default tolerance wins over how the run ended later; a converged state
    /// with a negative mode is a saddle; a limit is a stall at the residual left.
    pub fn of(stop: &StopReason, seconds_at_tol: Option<f64>, residual: f64, stability: Option<Stability>) -> Outcome {
        match (seconds_at_tol, stop) {
            (Some(_), _) if stability == Some(Stability::Saddle) => Outcome::Saddle,
            (Some(seconds), _) => Outcome::Converged { seconds },
            (None, StopReason::Diverged) => Outcome::Diverged,
            (None, StopReason::Failed(r)) => Outcome::Failed { reason: r.clone() },
            (None, StopReason::WriteFailed(r)) => Outcome::Error { reason: r.clone() },
            (None, _) => Outcome::Stalled { residual },
        }
    }

    pub fn converged_seconds(&self) -> Option<f64> {
        match self {
            Outcome::Converged { seconds } => Some(*seconds),
            _ => None,
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Converged { seconds } => write!(f, "converged {seconds:.3} s"),
            Outcome::Stalled { residual } => write!(f, "stalled at {residual:.1e}"),
            Outcome::Diverged => f.write_str("diverged"),
            Outcome::Failed { reason } => write!(f, "failed: {reason}"),
            Outcome::OtherMinimum { relative_energy } => write!(f, "other minimum (ΔE/E {relative_energy:+.1e})"),
            Outcome::Saddle => f.write_str("saddle"),
            Outcome::Error { reason } => write!(f, "error: {reason}"),
        }
    }
}

#[derive(Debug, Serialize)]
pub struct FloorRow {
    pub configuration: String,
    pub r_over_h: f64,
    /// From the scene's start (the map's cell).
    pub min_max_force: f64,
    pub best_ratio_error: f64,
    /// Restarted at the f64 reference: the smallest max force, and the rim ratio's and the
    /// energy's errors where the run ended (NaN without a reference).
    pub held_min_max_force: f64,
    pub held_ratio_error: f64,
    pub held_energy_error: f64,
}

#[derive(Debug, Serialize)]
pub struct MapReport {
    pub scene: String,
    pub r_over_h: Vec<f64>,
    pub max_seconds: f64,
    /// Per column, the reference (or why there is none).
    pub references: Vec<Result<Reference, String>>,
    pub configurations: Vec<String>,
    /// cells[row][column].
    pub cells: Vec<Vec<RunRecord>>,
    pub f32_floor: Vec<FloorRow>,
    /// Per f32 configuration, the smallest R/h at which, restarted at the reference, its rim
    /// ratio ends more than [`RATIO_ACCURACY`] off (None: it holds the ratio at every
    /// thickness of the map).
    pub f32_ratio_limit: Vec<(String, Option<f64>)>,
}

pub fn run_map(m: &MapOptions, opts: &FrontierOptions) -> Result<MapReport, String> {
    let (name, base) = &m.scene;
    let radius = base
        .container
        .as_ref()
        .map(|c| c.radius)
        .ok_or_else(|| format!("{name}: the map's scene needs a container (a rim)"))?;
    let mut references = Vec::new();
    let mut cells: Vec<Vec<RunRecord>> = vec![Vec::new(); opts.configurations.len()];
    let cell_opts = FrontierOptions { max_seconds: m.max_seconds, map: None, ..opts.clone() };
    for &rh in &m.r_over_h {
        let mut cfg = base.clone();
        cfg.material.thickness = radius / rh;
        let col = format!("{name} at R/h = {rh}");
        if !opts.quiet {
            eprintln!("map {col}: reference …");
        }
        let r = reference(&cfg, &col, 4.0 * m.max_seconds);
        for (row, c) in opts.configurations.iter().enumerate() {
            let mut rec = trajectory(&cfg, &col, c, 1.0, &cell_opts, None).unwrap_or_else(|e| RunRecord::error(c, e));
            if let Ok(r) = &r {
                rec.compare(&r.observables);
            }
            if !opts.quiet {
                eprintln!("  {}: {}", rec.configuration, rec.outcome);
            }
            cells[row].push(rec);
        }
        references.push(r);
    }
    let mut f32_floor = Vec::new();
    let mut f32_ratio_limit = Vec::new();
    let held_opts = FrontierOptions { max_seconds: HELD_SHARE * m.max_seconds, ..cell_opts.clone() };
    for (row, c) in opts.configurations.iter().enumerate() {
        if c.is_f64() {
            continue;
        }
        let mut limit = None;
        for (col, rec) in cells[row].iter().enumerate() {
            let rh = m.r_over_h[col];
            let mut cfg = base.clone();
            cfg.material.thickness = radius / rh;
            let col_name = format!("{name} at R/h = {rh} (held)");
            let held = references[col].as_ref().ok().map(|r| {
                trajectory(&cfg, &col_name, c, 1.0, &held_opts, Some(r.state.clone())).map(|mut h| {
                    h.compare(&r.observables);
                    let last = h.snapshots.last().map(|s| s.observables.errors(&r.observables));
                    (h.min_max_force, last.unwrap_or([f64::NAN; 4]))
                })
            });
            let (held_force, held_err) = match held {
                Some(Ok(h)) => h,
                Some(Err(e)) => {
                    if !opts.quiet {
                        eprintln!("  {} held at the reference: {e}", c.name());
                    }
                    (f64::NAN, [f64::NAN; 4])
                }
                None => (f64::NAN, [f64::NAN; 4]),
            };
            if !opts.quiet {
                eprintln!(
                    "  {} held at the reference R/h = {rh}: max force {held_force:.1e}, ratio error {:.1e}",
                    c.name(),
                    held_err[1]
                );
            }
            if limit.is_none() && !(held_err[1] <= RATIO_ACCURACY) {
                limit = Some(rh);
            }
            f32_floor.push(FloorRow {
                configuration: c.name(),
                r_over_h: rh,
                min_max_force: rec.min_max_force,
                best_ratio_error: rec.best_errors[1],
                held_min_max_force: held_force,
                held_ratio_error: held_err[1],
                held_energy_error: held_err[0],
            });
        }
        f32_ratio_limit.push((c.name(), limit));
    }
    Ok(MapReport {
        scene: name.clone(),
        r_over_h: m.r_over_h.clone(),
        max_seconds: m.max_seconds,
        references,
        configurations: opts.configurations.iter().map(|c| c.name()).collect(),
        cells,
        f32_floor,
        f32_ratio_limit,
    })
}

/// The map as a markdown table (README), CSV, and two charts: seconds to converge against
/// R/h (converged cells only) and the residual floor against R/h.
pub fn write(out: &Path, rep: &MapReport) -> Result<Vec<String>, String> {
    let mut files = Vec::new();
    let mut md = format!(
        "| configuration | {} |\n|---|{}\n",
        rep.r_over_h.iter().map(|r| format!("R/h = {r:.0}")).collect::<Vec<_>>().join(" | "),
        "---|".repeat(rep.r_over_h.len())
    );
    let mut csv =
        String::from("configuration,r_over_h,outcome,seconds_at_default_tol,min_max_force,best_ratio_error,stop\n");
    for (row, name) in rep.configurations.iter().enumerate() {
        let cells: Vec<String> = rep.cells[row].iter().map(|c| c.outcome.to_string()).collect();
        md += &format!("| {name} | {} |\n", cells.join(" | "));
        for (col, c) in rep.cells[row].iter().enumerate() {
            csv += &format!(
                "{name},{},\"{}\",{},{},{},\"{}\"\n",
                rep.r_over_h[col],
                c.outcome,
                cell(c.seconds_at_default_tol.unwrap_or(f64::NAN)),
                cell(c.min_max_force),
                cell(c.best_errors[1]),
                c.stop.replace('"', "'")
            );
        }
    }
    md += &format!(
        "\nCells: time to the default tolerance, or how the run ended (limit {} s per cell).\n",
        rep.max_seconds
    );
    for (name, limit) in &rep.f32_ratio_limit {
        md += &match limit {
            Some(rh) => format!(
                "- {name}: restarted at the f64 reference, the rim ratio ends more than {}% off first at R/h = {rh:.0}\n",
                RATIO_ACCURACY * 100.0
            ),
            None => format!(
                "- {name}: restarted at the f64 reference, the rim ratio stays within {}% at every R/h of the map\n",
                RATIO_ACCURACY * 100.0
            ),
        };
    }
    files.push(save(&out.join("map.md"), &md)?);
    files.push(save(&out.join("map.csv"), &csv)?);
    let mut floor = String::from(
        "configuration,r_over_h,min_max_force,best_ratio_error,held_min_max_force,held_ratio_error,held_energy_error\n",
    );
    for f in &rep.f32_floor {
        let values =
            [f.min_max_force, f.best_ratio_error, f.held_min_max_force, f.held_ratio_error, f.held_energy_error];
        floor += &csv_row([f.configuration.to_string(), f.r_over_h.to_string()].into_iter().chain(values.map(cell)));
    }
    files.push(save(&out.join("f32-floor.csv"), &floor)?);

    let mut speed = Chart::new(format!("Seconds to the default tolerance: {}", rep.scene), "R/h", "seconds");
    let mut resid = Chart::new(format!("Smallest max force reached: {}", rep.scene), "R/h", "max force / force scale");
    for chart in [&mut speed, &mut resid] {
        chart.log_x = true;
        chart.log_y = true;
    }
    for (row, name) in rep.configurations.iter().enumerate() {
        let pts = |f: &dyn Fn(&RunRecord) -> Option<f64>| -> Vec<(f64, f64)> {
            rep.cells[row].iter().zip(&rep.r_over_h).filter_map(|(c, &rh)| f(c).map(|v| (rh, v))).collect()
        };
        speed
            .series
            .push(Series::new(name.clone(), pts(&|c| c.outcome.converged_seconds()), Style::LinePoints).colored(row));
        resid.series.push(Series::new(name.clone(), pts(&|c| Some(c.min_max_force)), Style::LinePoints).colored(row));
    }
    for (chart, stem) in [(&speed, "map"), (&resid, "residual-floor")] {
        let written = write_chart(chart, &out.join(stem)).map_err(|e| e.to_string())?;
        files.extend(written.iter().map(|p| p.display().to_string()));
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rules_put_meeting_the_tolerance_first_and_a_negative_mode_before_it() {
        let conv = StopReason::Converged { force_tol: 1e-6, rms_tol: 1e-7 };
        assert_eq!(Outcome::of(&conv, Some(2.0), 1e-7, Some(Stability::Minimum)), Outcome::Converged { seconds: 2.0 });
        assert_eq!(Outcome::of(&conv, Some(2.0), 1e-7, Some(Stability::Saddle)), Outcome::Saddle);
        // Met the tolerance, then the line search failed while going further: converged.
        assert!(matches!(
            Outcome::of(&StopReason::Failed("x".into()), Some(1.0), 1e-7, None),
            Outcome::Converged { .. }
        ));
        assert_eq!(Outcome::of(&StopReason::TimeLimit(5.0), None, 3e-2, None), Outcome::Stalled { residual: 3e-2 });
        assert_eq!(Outcome::of(&StopReason::IterationLimit(9), None, 1.0, None), Outcome::Stalled { residual: 1.0 });
        assert_eq!(Outcome::of(&StopReason::Diverged, None, f64::NAN, None), Outcome::Diverged);
        assert_eq!(
            Outcome::of(&StopReason::Failed("line search".into()), None, 1.0, None),
            Outcome::Failed { reason: "line search".into() }
        );
    }
}
