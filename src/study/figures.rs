//! `thinsheet figures STUDY_DIR`: the paper's figures 3–7 from a study's results table, with
//! least-squares power-law fits (slopes and standard errors on the chart and in fits.json)
//! and the paper's slopes for comparison. Only converged cases enter a figure or a fit, and
//! only those with a rim band of at least one rim spacing: a thin d-cone pushed deep can
//! settle in a metastable many-fold state, a certified minimum too, with no rim band to read
//! (the report names each case left out and why). A figure whose data the study does not
//! have is not drawn (and the report says so).
//!
//! - fig3: |C_rr/C_θθ| at the rim of d-cones against h/R, one series per ε (paper: slopes
//!   0.36 at ε = 0.10 and 0.34 at ε = 0.15, lowest ratio 0.76 at h/R = 2.9·10⁻⁴);
//! - fig3_back_sectors: the same with the mean of the back sectors (`analysis::rim::BACK_HALF_WIDTH`),
//!   error bars their spread: one sector alone reads the lattice's phase;
//! - fig4: the ratio against (R/h)^{5/2} F/(YR²), c-cones and d-cones;
//! - fig5: C_rr profiles near the rim, each divided by its peak (no scaling of r);
//! - fig6: the depth d against (R/h)^{3/2} F/(YR) (paper: linear, slope 1);
//! - fig7: the width b against √(hR) (paper: slope 1);
//! - force: the d-cone force F_d against R/h, a power law and a logarithm fitted, and which
//!   the data prefer (beyond the paper);
//! - lifted width: the angular width of the d-cone's region off the ring against h/R, beside
//!   the classical inextensible d-cone's 139° (Cerda & Mahadevan).
//!
//! Error bars are the sector spread (standard deviation over `[analysis] sectors`) of the
//! c-cones; a d-cone's spread over all sectors is physics (it is not axisymmetric), so its
//! points have none, except the back sectors' spread in fig3_back_sectors.

use super::fit::{compare_laws, power_law, Fit, LawComparison};
use super::results::read_rows;
use crate::analysis::plots::{write_chart, Chart, Series, Style};
use serde::Serialize;
use serde_json::{Map, Value};
use std::path::Path;

pub const FIGURES_DIR: &str = "figures";
pub const FITS_FILE: &str = "fits.json";

/// The paper's fig. 3 slopes by deflection, and its thinnest sheet's ratio.
pub const PAPER_FIG3_SLOPES: [(f64, f64); 2] = [(0.10, 0.36), (0.15, 0.34)];
pub const PAPER_THINNEST: (f64, f64) = (2.9e-4, 0.76);

/// One fitted series of one figure.
#[derive(Debug, Clone, Serialize)]
pub struct SeriesFit {
    pub figure: String,
    pub series: String,
    pub x: String,
    pub y: String,
    #[serde(flatten)]
    pub fit: Fit,
    /// The prefactor A of y = A·x^slope.
    pub prefactor: f64,
    pub paper_slope: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Default)]
pub struct FiguresReport {
    pub drawn: Vec<String>,
    pub not_drawn: Vec<String>,
    pub fits: Vec<SeriesFit>,
    /// The d-cone force against R/h, per ε: power law against logarithm.
    pub force_laws: Vec<(String, LawComparison)>,
    pub cases_used: usize,
    pub cases_left_out: usize,
    /// Converged cases left out, with the reason (no rim band to read).
    pub left_out: Vec<String>,
}

type Row = Map<String, Value>;

fn num(r: &Row, k: &str) -> Option<f64> {
    r.get(k).and_then(Value::as_f64).filter(|v| v.is_finite())
}

fn is_dcone(r: &Row) -> bool {
    r.get("scene_kind").and_then(Value::as_str) == Some("disk")
}

fn is_ccone(r: &Row) -> bool {
    r.get("scene_kind").and_then(Value::as_str) == Some("cone")
}

/// A point set with its error bars and label.
struct Points {
    label: String,
    xy: Vec<(f64, f64)>,
    err: Vec<f64>,
}

/// Draw every figure the table has data for into STUDY_DIR/figures and write fits.json.
pub fn draw(out: &Path) -> Result<FiguresReport, String> {
    let all = read_rows(out)?;
    let converged: Vec<&Row> =
        all.iter().filter(|r| r.get("state").and_then(Value::as_str) == Some("converged")).collect();
    // A rim band narrower than one rim spacing is not resolved by any lattice: no rim value
    // of that case is an observable (e.g. a thin d-cone settled in a many-fold state).
    let no_band = |r: &Row| num(r, "b_over_spacing").is_some_and(|b| b < 1.0);
    let dir_of = |r: &Row| r.get("dir").and_then(Value::as_str).unwrap_or("?").to_string();
    // A row the table's writer could not have written (an edited or damaged results.json):
    // a scale that is not a positive number, an observable that is not a number.
    let damaged = |r: &Row| -> Option<String> {
        for k in ["thickness", "radius", "young"] {
            if r.get(k).is_some_and(|v| !v.as_f64().is_some_and(|v| v.is_finite() && v > 0.0)) {
                return Some(format!("{}: `{k}` is {} (must be a number > 0): the row is damaged", dir_of(r), r[k]));
            }
        }
        for k in ["ratio", "back_ratio_mean", "depth_d", "width_b", "force"] {
            if r.get(k).is_some_and(|v| !v.is_null() && !v.as_f64().is_some_and(f64::is_finite)) {
                return Some(format!("{}: `{k}` is {} (must be a number): the row is damaged", dir_of(r), r[k]));
            }
        }
        None
    };
    // Each converged row once: kept, or left out with the reason.
    let why = |r: &Row| {
        damaged(r).or_else(|| {
            no_band(r).then(|| {
                format!(
                    "{}: its rim band spans {:.2} rim spacings (< 1: no rim band to read; {} lifted regions)",
                    dir_of(r),
                    num(r, "b_over_spacing").unwrap_or(0.0),
                    num(r, "lifted_regions").unwrap_or(0.0)
                )
            })
        })
    };
    let mut rows: Vec<&Row> = Vec::new();
    let mut left_out: Vec<String> = Vec::new();
    for r in converged {
        match why(r) {
            Some(w) => left_out.push(w),
            None => rows.push(r),
        }
    }
    let mut rep = FiguresReport {
        cases_used: rows.len(),
        cases_left_out: all.len() - rows.len(),
        left_out,
        ..Default::default()
    };
    let dir = out.join(FIGURES_DIR);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let h_over_r = |r: &Row| Some(num(r, "thickness")? / num(r, "radius")?);
    let r_over_h = |r: &Row| Some(num(r, "radius")? / num(r, "thickness")?);
    let force_scaled = |r: &Row, p: f64, rr: i32| {
        Some(r_over_h(r)?.powf(p) * num(r, "force")?.abs() / (num(r, "young")? * num(r, "radius")?.powi(rr)))
    };

    // Fig. 3: d-cones, one series per ε.
    let mut fig3 = Vec::new();
    for eps in deflections(&rows) {
        let sel = dcones_at(&rows, eps);
        // No error bars: a d-cone is not axisymmetric, and its sector spread is physics
        // (sectors near the buckled region), not the uncertainty of the 5π/6 sector.
        fig3.push(points(&format!("ε = {eps:.2}"), &sel, h_over_r, |r| num(r, "ratio"), ""));
    }
    let paper = |eps: f64| PAPER_FIG3_SLOPES.iter().find(|(e, _)| (e - eps).abs() < 5e-3).map(|p| p.1);
    figure(
        &mut rep,
        &dir,
        "fig3_ratio_vs_thickness",
        "Rim |C_rr/C_θθ| of d-cones against thickness (paper fig. 3)",
        ("h/R", "|C_rr/C_θθ| at the rim"),
        fig3,
        &|label| label.strip_prefix("ε = ").and_then(|e| e.parse().ok()).and_then(paper),
        Some(PAPER_THINNEST),
    )?;

    // Fig. 3 with the back sectors' mean, their spread as error bars.
    let back: Vec<Points> = deflections(&rows)
        .into_iter()
        .map(|eps| {
            let sel = dcones_at(&rows, eps);
            points(&format!("ε = {eps:.2}"), &sel, h_over_r, |r| num(r, "back_ratio_mean"), "back_ratio_std")
        })
        .collect();
    figure(
        &mut rep,
        &dir,
        "fig3_back_sectors_vs_thickness",
        "Rim |C_rr/C_θθ| of d-cones, mean of the back sectors, against thickness",
        ("h/R", "|C_rr/C_θθ| at the rim, back sectors"),
        back,
        &|label| label.strip_prefix("ε = ").and_then(|e| e.parse().ok()).and_then(paper),
        Some(PAPER_THINNEST),
    )?;

    // Fig. 4: the collapse of c-cones and d-cones.
    let kinds: [(&str, fn(&Row) -> bool); 2] = [("d-cones", is_dcone), ("c-cones", is_ccone)];
    let by_kind = |x: &dyn Fn(&Row) -> Option<f64>, y: &dyn Fn(&Row) -> Option<f64>, err: &str| -> Vec<Points> {
        kinds
            .iter()
            .map(|(name, keep)| {
                let sel: Vec<&Row> = rows.iter().copied().filter(|r| keep(r)).collect();
                // The sector spread is an uncertainty for axisymmetric c-cones only (fig. 3).
                points(name, &sel, x, y, if *name == "c-cones" { err } else { "" })
            })
            .collect()
    };
    // Figs. 4, 6, 7: one series per kind, the paper's slope 1 for each.
    let collapses = [
        (
            "fig4_ratio_vs_force",
            "Rim |C_rr/C_θθ| against (R/h)^5/2 F/(YR²) (paper fig. 4)",
            ("(R/h)^5/2 F/(YR²)", "|C_rr/C_θθ| at the rim"),
            by_kind(&|r| force_scaled(r, 2.5, 2), &|r| num(r, "ratio"), "sector_ratio_std"),
        ),
        (
            "fig6_depth_vs_force",
            "Rim depth d against (R/h)^3/2 F/(YR) (paper fig. 6)",
            ("(R/h)^3/2 F/(YR)", "d / R"),
            by_kind(&|r| force_scaled(r, 1.5, 1), &|r| Some(num(r, "depth_d")? / num(r, "radius")?), ""),
        ),
        (
            "fig7_width_vs_sqrt_hr",
            "Rim width b (FWHM of C_rr) against √(hR) (paper fig. 7)",
            ("√(hR) / R", "b / R"),
            by_kind(
                &|r| Some((num(r, "thickness")? * num(r, "radius")?).sqrt() / num(r, "radius")?),
                &|r| Some(num(r, "width_b")? / num(r, "radius")?),
                "",
            ),
        ),
    ];
    for (stem, title, labels, sets) in collapses {
        figure(&mut rep, &dir, stem, title, labels, sets, &|_| Some(1.0), None)?;
    }
    profiles(&mut rep, out, &dir, &rows)?;
    force_laws(&mut rep, &dir, &rows)?;
    lifted_width(&mut rep, out, &dir, &rows)?;
    let fp = out.join(FITS_FILE);
    crate::io::atomic::write_atomic(&fp, serde_json::to_string_pretty(&rep).unwrap().as_bytes())
        .map_err(|e| format!("{}: {e}", fp.display()))?;
    Ok(rep)
}

/// The d-cone rows at deflection `eps` (to the 3 decimals of [`deflections`]).
fn dcones_at<'a>(rows: &[&'a Row], eps: f64) -> Vec<&'a Row> {
    rows.iter()
        .copied()
        .filter(|r| is_dcone(r) && num(r, "deflection").is_some_and(|d| (d - eps).abs() < 5e-4))
        .collect()
}

/// Write a chart as DIR/STEM.svg and .png and list it as drawn.
fn save(rep: &mut FiguresReport, dir: &Path, chart: &Chart, stem: &str) -> Result<(), String> {
    write_chart(chart, &dir.join(stem)).map_err(|e| e.to_string())?;
    rep.drawn.push(stem.into());
    Ok(())
}

/// The distinct deflections of the d-cone rows, to 3 decimals.
fn deflections(rows: &[&Row]) -> Vec<f64> {
    let mut v: Vec<f64> = rows
        .iter()
        .filter(|r| is_dcone(r))
        .filter_map(|r| num(r, "deflection"))
        .map(|d| (d * 1e3).round() / 1e3)
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

fn points(
    label: &str,
    rows: &[&Row],
    x: impl Fn(&Row) -> Option<f64>,
    y: impl Fn(&Row) -> Option<f64>,
    err: &str,
) -> Points {
    let mut v: Vec<(f64, f64, f64)> = rows
        .iter()
        .filter_map(|r| Some((x(r)?, y(r)?, if err.is_empty() { f64::NAN } else { num(r, err).unwrap_or(f64::NAN) })))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    Points { label: label.into(), xy: v.iter().map(|p| (p.0, p.1)).collect(), err: v.iter().map(|p| p.2).collect() }
}

/// A log–log figure: each point set, its power-law fit as a line, the paper's slope dashed
/// through the fit's centre, and an optional marked point of the paper.
#[allow(clippy::too_many_arguments)]
fn figure(
    rep: &mut FiguresReport,
    dir: &Path,
    stem: &str,
    title: &str,
    (xl, yl): (&str, &str),
    sets: Vec<Points>,
    paper_slope: &dyn Fn(&str) -> Option<f64>,
    paper_point: Option<(f64, f64)>,
) -> Result<(), String> {
    let sets: Vec<Points> = sets.into_iter().filter(|s| !s.xy.is_empty()).collect();
    if sets.is_empty() {
        rep.not_drawn.push(format!("{stem}: no converged case has the data it needs"));
        return Ok(());
    }
    let mut chart = Chart::new(title, xl, yl);
    chart.log_x = true;
    chart.log_y = true;
    for (k, s) in sets.iter().enumerate() {
        let (xs, ys): (Vec<f64>, Vec<f64>) = s.xy.iter().cloned().unzip();
        let fit = power_law(&xs, &ys);
        let paper = paper_slope(&s.label);
        let fit_label = match &fit {
            Some(f) => format!(
                "{}: slope {:.3}{}",
                s.label,
                f.slope,
                f.slope_se.map(|e| format!(" ± {e:.3}")).unwrap_or_default()
            ),
            None => s.label.clone(),
        };
        chart.series.push(Series::new(fit_label, s.xy.clone(), Style::Points).with_errors(s.err.clone()).colored(k));
        if let Some(f) = fit {
            let (lo, hi) = (xs[0], xs[xs.len() - 1]);
            let line = |slope: f64, at: f64| {
                let (cx, cy) = centre(&xs, &ys);
                [(lo, cy * (lo / cx).powf(slope)), (hi, cy * (hi / cx).powf(slope))].map(|p| (p.0, p.1 * at)).to_vec()
            };
            chart.series.push(Series::new("", line(f.slope, 1.0), Style::Line).colored(k));
            if let Some(p) = paper.filter(|_| lo < hi) {
                chart.series.push(Series::new(format!("paper's slope {p}"), line(p, 1.0), Style::Dashed).colored(k));
            }
            rep.fits.push(SeriesFit {
                figure: stem.into(),
                series: s.label.clone(),
                x: xl.into(),
                y: yl.into(),
                fit: f,
                prefactor: f.intercept.exp(),
                paper_slope: paper,
            });
        }
    }
    if let Some(p) = paper_point {
        chart.series.push(
            Series::new(format!("paper: {} at h/R = {:e}", p.1, p.0), vec![p], Style::Points).colored(sets.len()),
        );
    }
    save(rep, dir, &chart, stem)
}

/// The geometric centre of a log–log point set (where a fitted line passes).
fn centre(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    ((x.iter().map(|v| v.ln()).sum::<f64>() / n).exp(), (y.iter().map(|v| v.ln()).sum::<f64>() / n).exp())
}

/// Fig. 5: normalized C_rr profiles near the rim (at most 10 cases, thinnest first).
fn profiles(rep: &mut FiguresReport, out: &Path, dir: &Path, rows: &[&Row]) -> Result<(), String> {
    let mut chart = Chart::new("C_rr near the rim, divided by its peak (paper fig. 5)", "r / R", "C_rr / peak C_rr");
    let mut sel: Vec<&&Row> = rows.iter().filter(|r| num(r, "thickness").is_some()).collect();
    sel.sort_by(|a, b| num(a, "thickness").unwrap().total_cmp(&num(b, "thickness").unwrap()));
    for r in sel.into_iter().take(10) {
        let Some(case_dir) = r.get("dir").and_then(Value::as_str) else { continue };
        let Ok(profile) = crate::analysis::rim::read_profile(&out.join(super::sweep::CASES_DIR).join(case_dir)) else {
            continue;
        };
        let (rp, b) = (num(r, "peak_radius").unwrap_or(1.0), num(r, "width_b").unwrap_or(0.1));
        // The rim peak, not the profile's maximum: C_rr rises again at a free outer edge.
        let peak = profile.iter().filter(|p| (p[0] - rp).abs() <= b).map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        if !(peak > 0.0) {
            continue;
        }
        let pts: Vec<(f64, f64)> =
            profile.iter().filter(|p| (p[0] - rp).abs() <= 4.0 * b).map(|p| (p[0], p[1] / peak)).collect();
        let kind = if is_ccone(r) { "c-cone" } else { "d-cone" };
        let kappa = |r: &Row| {
            Some(
                crate::config::bending_rigidity(num(r, "young")?, num(r, "poisson")?, num(r, "thickness")?)
                    / num(r, "radius")?,
            )
        };
        let f = num(r, "force").zip(kappa(r)).map(|(f, k)| format!(", F = {:.0} κ/R", f.abs() / k)).unwrap_or_default();
        let label = format!("{kind}, R/h = {:.0}{f}", num(r, "radius_over_thickness").unwrap_or(f64::NAN));
        chart.series.push(Series::new(label, pts, Style::Line));
    }
    if chart.series.is_empty() {
        rep.not_drawn.push("fig5_profiles: no converged case has a profile.csv".into());
        return Ok(());
    }
    save(rep, dir, &chart, "fig5_profiles")
}

/// The angular width of the d-cones' region off the ring against h/R, beside the classical
/// inextensible d-cone's 2θ₁ ≈ 139° (analysis::dcone_theory).
fn lifted_width(rep: &mut FiguresReport, out: &Path, dir: &Path, rows: &[&Row]) -> Result<(), String> {
    let mut chart = Chart::new("Width of the region off the ring (d-cones)", "h/R", "lifted width (degrees)");
    chart.log_x = true;
    let mut lo_hi: Option<(f64, f64)> = None;
    for (k, eps) in deflections(rows).into_iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = dcones_at(rows, eps)
            .into_iter()
            .filter_map(|r| Some((num(r, "thickness")? / num(r, "radius")?, num(r, "buckled_width")?.to_degrees())))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        for p in &pts {
            lo_hi = Some(lo_hi.map_or((p.0, p.0), |(a, b)| (a.min(p.0), b.max(p.0))));
        }
        chart.series.push(Series::new(format!("ε = {eps:.2}"), pts, Style::LinePoints).colored(k));
        // The inextensible d-cone read by the same contact rule (rim::LiftOff).
        let mut like: Vec<(f64, f64)> = dcones_at(rows, eps)
            .into_iter()
            .filter(|r| num(r, "buckled_width").is_some())
            .filter_map(|r| {
                Some((num(r, "thickness")? / num(r, "radius")?, num(r, "lifted_width_inextensible")?.to_degrees()))
            })
            .collect();
        like.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !like.is_empty() {
            chart.series.push(
                Series::new(format!("inextensible, by the same contact rule, ε = {eps:.2}"), like, Style::Dashed)
                    .colored(k),
            );
        }
    }
    let Some((lo, hi)) = lo_hi else {
        rep.not_drawn.push("lifted_width_vs_thickness: no converged d-cone with a buckled region".into());
        return Ok(());
    };
    let w = crate::analysis::dcone_theory::solve().lifted_width().to_degrees();
    let n = deflections(rows).len();
    chart.series.push(
        Series::new(
            format!("inextensible d-cone, small ε: {w:.1}°"),
            vec![(lo, w), (hi.max(lo * 1.01), w)],
            Style::Dashed,
        )
        .colored(n),
    );
    save(rep, dir, &chart, "lifted_width_vs_thickness")?;
    lift_profiles(rep, out, dir, rows)
}

/// The d-cones' height above the ring divided by their effective deflection, against the
/// angle from the lifted region's centre (each case's lift.csv), thinnest last, beside the
/// inextensible d-cone's ψ/ε − 1 (the same for every ε).
fn lift_profiles(rep: &mut FiguresReport, out: &Path, dir: &Path, rows: &[&Row]) -> Result<(), String> {
    let mut chart =
        Chart::new("d-cones: height above the ring ÷ εR", "angle from the lifted region's centre (°)", "gap / (εR)");
    let mut sel: Vec<&&Row> = rows.iter().filter(|r| is_dcone(r) && num(r, "effective_deflection").is_some()).collect();
    sel.sort_by(|a, b| num(b, "thickness").unwrap_or(0.0).total_cmp(&num(a, "thickness").unwrap_or(0.0)));
    for r in sel {
        let (Some(case_dir), Some(eps)) = (r.get("dir").and_then(Value::as_str), num(r, "effective_deflection")) else {
            continue;
        };
        let Ok(text) = std::fs::read_to_string(out.join(super::sweep::CASES_DIR).join(case_dir).join("lift.csv"))
        else {
            continue;
        };
        let pts: Vec<(f64, f64)> = text
            .lines()
            .skip(1)
            .filter_map(|l| {
                let mut f = l.split(',').map(|v| v.trim().parse::<f64>().ok());
                Some((f.next()??, f.next()?? / eps))
            })
            .collect();
        let label = format!(
            "R/h = {:.0}, ε = {:.2}",
            num(r, "radius_over_thickness").unwrap_or(f64::NAN),
            num(r, "deflection").unwrap_or(f64::NAN)
        );
        chart.series.push(Series::new(label, pts, Style::Line));
    }
    if chart.series.is_empty() {
        rep.not_drawn.push("lift_profiles: no converged d-cone has a lift.csv".into());
        return Ok(());
    }
    let theory = crate::analysis::dcone_theory::solve();
    let curve = (0..=720).map(|k| {
        let t = -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / 720.0;
        (t.to_degrees(), theory.lift(t, 1.0))
    });
    chart.series.push(Series::new("inextensible d-cone, small ε", curve.collect(), Style::Dashed));
    save(rep, dir, &chart, "lift_profiles")
}

/// The d-cone force F_d against R/h per ε: power law against logarithm.
fn force_laws(rep: &mut FiguresReport, dir: &Path, rows: &[&Row]) -> Result<(), String> {
    let mut chart = Chart::new("d-cone force F_d against R/h", "R/h", "F_d / (κ/R)");
    chart.log_x = true;
    for eps in deflections(rows) {
        let mut pts: Vec<(f64, f64)> = dcones_at(rows, eps)
            .into_iter()
            .filter(|r| r.get("loading").and_then(Value::as_str) == Some("deflection"))
            .filter_map(|r| {
                let (y, h, rad, f) = (num(r, "young")?, num(r, "thickness")?, num(r, "radius")?, num(r, "force")?);
                let kappa = crate::config::bending_rigidity(y, num(r, "poisson").unwrap_or(0.3), h);
                Some((rad / h, f.abs() / (kappa / rad)))
            })
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        if pts.len() < 2 {
            continue;
        }
        let (xs, ys): (Vec<f64>, Vec<f64>) = pts.iter().cloned().unzip();
        let label = format!("ε = {eps:.2}");
        let k = rep.force_laws.len();
        chart.series.push(Series::new(label.clone(), pts.clone(), Style::Points).colored(k));
        if let Some(c) = compare_laws(&xs, &ys) {
            let grid: Vec<f64> = (0..=40).map(|k| xs[0] * (xs[xs.len() - 1] / xs[0]).powf(k as f64 / 40.0)).collect();
            let p = c.power_law;
            let l = c.log_law;
            chart.series.push(
                Series::new(
                    format!("power law, exponent {:.3}", p.slope),
                    grid.iter().map(|x| (*x, (p.intercept + p.slope * x.ln()).exp())).collect(),
                    Style::Line,
                )
                .colored(k),
            );
            chart.series.push(
                Series::new(
                    format!("{:.2} + {:.2} ln(R/h)", l.intercept, l.slope),
                    grid.iter().map(|x| (*x, l.intercept + l.slope * x.ln())).collect(),
                    Style::Dashed,
                )
                .colored(k),
            );
            rep.force_laws.push((label, c));
        }
    }
    if chart.series.is_empty() {
        rep.not_drawn.push("force_vs_thickness: fewer than two converged d-cones in deflection control per ε".into());
        return Ok(());
    }
    save(rep, dir, &chart, "force_vs_thickness")
}
