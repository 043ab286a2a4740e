//! The frontier charts: for each observable, its error against the reference against wall
//! seconds (and against evaluations), log–log, one curve per configuration, with the Pareto
//! front over all of them, the point where each run met the default tolerance, and the
//! lattice's own error as a horizontal line.

use super::observe::{LABELS, NAMES};
use super::SceneReport;
use crate::analysis::plots::{write_chart, Chart, Series, Style};
use std::path::Path;

/// Points not dominated by a faster one: sorted by x, each with an error below every point
/// before it (a step line through them).
pub fn pareto_front(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.retain(|p| p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0);
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for p in pts {
        if front.last().is_none_or(|l| p.1 < l.1) {
            if let Some(&l) = front.last() {
                front.push((p.0, l.1));
            }
            front.push(p);
        }
    }
    front
}

pub fn draw(dir: &Path, rep: &SceneReport) -> Result<Vec<String>, String> {
    let mut files = Vec::new();
    for (k, (name, label)) in NAMES.iter().zip(LABELS).enumerate() {
        for (axis, x_label, suffix) in
            [(0, "wall seconds (observation excluded)", ""), (1, "energy-and-gradient evaluations", "-evaluations")]
        {
            let mut chart = Chart::new(
                format!("{}: error of the {label} against the reference", rep.name),
                x_label,
                format!("relative error of the {label}"),
            );
            (chart.log_x, chart.log_y) = (true, true);
            let mut all = Vec::new();
            let mut marks = Vec::new();
            let mut x_max: f64 = 0.0;
            for (i, r) in rep.runs.iter().enumerate() {
                let pts: Vec<(f64, f64)> = r
                    .snapshots
                    .iter()
                    .map(|s| {
                        let x = if axis == 0 { s.seconds } else { s.evaluations as f64 };
                        (x, s.observables.errors(&rep.reference.observables)[k])
                    })
                    .collect();
                if let Some(d) = r.default_tol_index {
                    marks.push(pts[d]);
                }
                x_max = pts.iter().map(|p| p.0).filter(|x| x.is_finite()).fold(x_max, f64::max);
                all.extend(pts.iter().copied());
                chart.series.push(Series::new(r.configuration.clone(), pts, Style::Line).colored(i));
            }
            chart.series.push(Series::new("Pareto front", pareto_front(all.clone()), Style::Dashed).colored(9));
            chart.series.push(Series::new("default tolerance met", marks, Style::Points).colored(7));
            if let Some(e) = rep.lattice_errors.map(|e| e[k]).filter(|e| e.is_finite() && *e > 0.0) {
                let x_min = all.iter().map(|p| p.0).filter(|x| *x > 0.0).fold(f64::INFINITY, f64::min);
                if x_min.is_finite() {
                    let finest = rep.lattices.iter().map(|l| l.points).max().unwrap_or(0);
                    chart.series.push(
                        Series::new(
                            format!("lattice error (vs {finest} points)"),
                            vec![(x_min, e), (x_max, e)],
                            Style::Dashed,
                        )
                        .colored(8),
                    );
                }
            }
            let stem = dir.join(format!("error-{name}{suffix}"));
            let written = write_chart(&chart, &stem).map_err(|e| e.to_string())?;
            files.extend(written.iter().map(|p| p.display().to_string()));
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_front_keeps_only_points_no_faster_point_beats() {
        let f = pareto_front(vec![(2.0, 0.5), (1.0, 1.0), (3.0, 0.7), (4.0, 0.1), (0.0, 0.01), (5.0, f64::NAN)]);
        let corners: Vec<_> = f.iter().filter(|p| [(1.0, 1.0), (2.0, 0.5), (4.0, 0.1)].contains(p)).collect();
        assert_eq!(corners.len(), 3);
        assert!(!f.contains(&(3.0, 0.7)));
        assert!(f.windows(2).all(|w| w[1].0 >= w[0].0 && w[1].1 <= w[0].1));
    }
}
