//! The figures of a run directory: convergence history, C_rr profile (with the analytic
//! c-cone curve), normalised profiles of two runs on one chart, and the sheet's shape from
//! above and from the side. Each is written as SVG and PNG.

use super::plots::{write_chart, write_scatter_map, Chart, Series, Style};
use crate::io::history::HistoryRow;
use std::path::Path;

pub fn convergence(dir: &Path, rows: &[HistoryRow], force_scale: f64) -> Result<(), String> {
    let mut c = Chart::new("Convergence", "iteration", "max force / force scale");
    c.log_y = true;
    c.series.push(Series::new(
        "max force",
        rows.iter().map(|r| (r.iteration as f64, r.max_force / force_scale)).collect(),
        Style::Line,
    ));
    c.series.push(Series::new(
        "RMS force",
        rows.iter().map(|r| (r.iteration as f64, r.rms_force / force_scale)).collect(),
        Style::Line,
    ));
    write_chart(&c, &dir.join("convergence_iterations")).map_err(|e| e.to_string())?;
    let mut c = Chart::new("Convergence", "wall time (s)", "max force / force scale");
    c.log_y = true;
    c.series.push(Series::new(
        "max force",
        rows.iter().map(|r| (r.seconds, r.max_force / force_scale)).collect(),
        Style::Line,
    ));
    write_chart(&c, &dir.join("convergence_seconds")).map_err(|e| e.to_string())?;
    let e_min = rows.iter().map(|r| r.energy).fold(f64::INFINITY, f64::min);
    let mut c = Chart::new("Energy above its final minimum", "iteration", "E − E_min (Y R³)");
    c.log_y = true;
    c.series.push(Series::new(
        "E − E_min",
        rows.iter().map(|r| (r.iteration as f64, r.energy - e_min)).collect(),
        Style::Line,
    ));
    write_chart(&c, &dir.join("convergence_energy")).map_err(|e| e.to_string())?;
    Ok(())
}

/// C_rr against material radius in the profile sector, with the analytic curve if given.
pub fn profile(dir: &Path, profile: &[[f64; 3]], analytic: Option<&[(f64, f64)]>, title: &str) -> Result<(), String> {
    let mut c = Chart::new(title, "material radius r (R)", "C_rr (1/R)");
    c.series.push(Series::new("simulation", profile.iter().map(|p| (p[0], p[1])).collect(), Style::LinePoints));
    if let Some(a) = analytic {
        c.series.push(Series::new("analytic (linear theory, §IV)", a.to_vec(), Style::Line));
    }
    write_chart(&c, &dir.join("profile")).map(|_| ()).map_err(|e| e.to_string())
}

/// Profiles of several runs, each divided by its peak value (figure 6 of the paper).
pub fn normalized_profiles(stem: &Path, runs: &[(String, Vec<[f64; 3]>)]) -> Result<(), String> {
    let mut c = Chart::new("Normalized radial curvature", "material radius r (R)", "C_rr / peak C_rr");
    for (label, p) in runs {
        let peak = p.iter().filter(|q| (q[0] - 1.0).abs() < 0.25).map(|q| q[1]).fold(0.0f64, |a, v| {
            if v.abs() > a.abs() {
                v
            } else {
                a
            }
        });
        if peak != 0.0 {
            c.series.push(Series::new(
                label.clone(),
                p.iter().map(|q| (q[0], q[1] / peak)).collect(),
                Style::LinePoints,
            ));
        }
    }
    write_chart(&c, stem).map(|_| ()).map_err(|e| e.to_string())
}

/// A d-cone's height above the ring against the angle from its lifted region's centre,
/// beside the inextensible d-cone's at the same effective deflection `eps`.
pub fn lift_profile(
    dir: &Path,
    rows: &[(f64, f64)],
    theory: &super::dcone_theory::InextensibleDcone,
    eps: f64,
) -> Result<(), String> {
    let mut c =
        Chart::new("Height of the sheet above the ring", "angle from the lifted region's centre (°)", "gap / R");
    c.series.push(Series::new(
        "simulation",
        rows.iter().map(|&(t, g)| (t.to_degrees(), g)).collect(),
        Style::LinePoints,
    ));
    let curve = (0..=720).map(|k| {
        let t = -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / 720.0;
        (t.to_degrees(), theory.lift(t, eps))
    });
    c.series.push(Series::new(format!("inextensible d-cone, ε = {eps:.4}"), curve.collect(), Style::Line));
    write_chart(&c, &dir.join("lift_profile")).map(|_| ()).map_err(|e| e.to_string())
}

/// Top view coloured by a chosen per-point field, side view (ρ, z) coloured by material
/// radius.
pub fn shape(dir: &Path, x: &[f64], colour: &[f64], colour_label: &str, rest_radius: &[f64]) -> Result<(), String> {
    let top: Vec<(f64, f64)> = x.chunks(3).map(|p| (p[0], p[1])).collect();
    write_scatter_map("Sheet from above", "x (R)", "y (R)", &top, colour, colour_label, &dir.join("shape_top"))
        .map_err(|e| e.to_string())?;
    let side: Vec<(f64, f64)> = x.chunks(3).map(|p| ((p[0] * p[0] + p[1] * p[1]).sqrt(), p[2])).collect();
    write_scatter_map(
        "Sheet from the side",
        "distance from the axis ρ (R)",
        "height z (R)",
        &side,
        rest_radius,
        "material radius (R)",
        &dir.join("shape_side"),
    )
    .map(|_| ())
    .map_err(|e| e.to_string())
}
