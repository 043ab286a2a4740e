//! One results table per study: `results.csv` and `results.json`, a row per case with its
//! parameters, its state (never dropped: pending, failed and diverged cases are rows too),
//! the run's summary (convergence, energies, cost, stability) and its rim observables —
//! the paper's single sector at 5π/6 from the buckled region (rim.json) and the mean and
//! spread over `[analysis] sectors` sectors (§II's "better approach"; the spread is the
//! sector uncertainty drawn as error bars by `thinsheet figures`), and of d-cones the mean
//! over the back sectors alone, those facing away from the buckled region.

use super::spec::Study;
use super::sweep::{case_path, case_state, CaseState};
use crate::analysis::rim::{report, sector_centers, Buckle, RimSettings};
use crate::io::atomic::write_atomic;
use crate::run::{read_summary, Summary};
use crate::scene::Scene;
use serde_json::{json, Map, Value};
use std::path::Path;

pub const RESULTS_CSV: &str = "results.csv";
pub const RESULTS_JSON: &str = "results.json";
/// Per-case cache of the multi-sector rim values (recomputed when state.vtu is newer).
pub const SECTORS_FILE: &str = "sectors.json";

/// A row: column names and values in table order.
pub type Row = Vec<(String, Value)>;

/// Count of cases per state, for the sweep's last line and exit status.
#[derive(Debug, Default, Clone, Copy)]
pub struct Tally {
    pub converged: usize,
    pub saddle: usize,
    pub not_converged: usize,
    pub diverged: usize,
    pub failed: usize,
    pub pending: usize,
}

impl Tally {
    pub fn all_converged(&self) -> bool {
        self.saddle + self.not_converged + self.diverged + self.failed + self.pending == 0
    }
    pub fn describe(&self) -> String {
        format!(
            "{} converged, {} saddle, {} not converged, {} diverged, {} failed, {} pending",
            self.converged, self.saddle, self.not_converged, self.diverged, self.failed, self.pending
        )
    }
}

/// Build the table from OUT's case directories and write results.csv and results.json.
pub fn collect(study: &Study, out: &Path) -> Result<(Vec<Row>, Tally), String> {
    let mut rows = Vec::with_capacity(study.cases.len());
    let mut tally = Tally::default();
    for case in &study.cases {
        let dir = case_path(out, case);
        let (state, reason) = case_state(&dir);
        match state {
            CaseState::Converged => tally.converged += 1,
            CaseState::Saddle => tally.saddle += 1,
            CaseState::NotConverged => tally.not_converged += 1,
            CaseState::Diverged => tally.diverged += 1,
            CaseState::Failed => tally.failed += 1,
            CaseState::Pending => tally.pending += 1,
        }
        let mut row: Row = vec![("case".into(), json!(case.index)), ("dir".into(), json!(case.dir))];
        for p in &case.params {
            row.push((p.name.clone(), toml_to_json(&p.value)));
        }
        row.push(("state".into(), serde_json::to_value(state).unwrap()));
        let summary = read_summary(&dir).ok();
        let rim = read_json(&dir.join("rim.json"));
        let sectors = match (&summary, state) {
            (Some(s), CaseState::Converged | CaseState::Saddle | CaseState::NotConverged) => {
                sector_values(&dir, s, study.analysis.sectors)
            }
            _ => Err("no relaxed state".into()),
        };
        let note = match (&reason, &sectors) {
            (Some(r), Err(e)) if state.finished() && state != CaseState::Diverged => format!("{r}; sectors: {e}"),
            (Some(r), _) => r.clone(),
            (None, _) => String::new(),
        };
        row.push(("note".into(), json!(note)));
        let started = std::fs::read_to_string(dir.join(super::sweep::STARTED_FROM)).ok().map(|s| s.trim().to_string());
        row.push(("started_from".into(), json!(started)));
        let branch = read_json(&dir.join(super::branch::BRANCH_FILE));
        row.push(("start_symmetrized".into(), json!(branch.as_ref().and_then(|b| b["symmetrized"].as_bool()))));
        summary_columns(&mut row, summary.as_ref());
        rim_columns(&mut row, rim.as_ref());
        sector_columns(&mut row, sectors.ok().as_ref(), study.analysis.sectors, rim.as_ref());
        rows.push(row);
    }
    write_csv(&out.join(RESULTS_CSV), &rows)?;
    let js: Vec<Value> = rows.iter().map(|r| Value::Object(r.iter().cloned().collect::<Map<_, _>>())).collect();
    let p = out.join(RESULTS_JSON);
    write_atomic(&p, serde_json::to_string_pretty(&js).unwrap().as_bytes())
        .map_err(|e| format!("{}: {e}", p.display()))?;
    Ok((rows, tally))
}

fn read_json(p: &Path) -> Option<Value> {
    std::fs::read_to_string(p).ok().and_then(|t| serde_json::from_str(&t).ok())
}

fn toml_to_json(v: &toml::Value) -> Value {
    match v {
        toml::Value::Integer(i) => json!(i),
        toml::Value::Float(f) => json!(f),
        toml::Value::String(s) => json!(s),
        toml::Value::Boolean(b) => json!(b),
        other => json!(other.to_string()),
    }
}

/// Columns from summary.json (null where the case has none).
fn summary_columns(row: &mut Row, s: Option<&Summary>) {
    let names = [
        "scene_kind",
        "loading",
        "n_points",
        "spacing_rim",
        "thickness",
        "radius_over_thickness",
        "young",
        "poisson",
        "radius",
        "deflection",
        "force",
        "pushing_force",
        "reaction_force",
        "method",
        "converged",
        "stop",
        "iterations",
        "evaluations",
        "wall_seconds",
        "peak_memory_bytes",
        "energy_total",
        "energy_stretching",
        "energy_bending_mean",
        "energy_bending_gauss",
        "energy_rim",
        "energy_push",
        "max_force",
        "rms_force",
        "force_scale",
        "stability",
        "lowest_eigenvalue",
        "escapes",
    ];
    let Some(s) = s else {
        row.extend(names.iter().map(|k| (k.to_string(), Value::Null)));
        return;
    };
    let (cfg, e) = (&s.config, &s.energy);
    let radius = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
    let h = cfg.material.thickness;
    let cert = s.certificate.as_ref();
    let values = [
        json!(cfg.lattice.kind),
        json!(cfg.loading.mode),
        json!(s.resolved.n_points),
        json!(s.resolved.spacing_rim),
        json!(h),
        json!(radius / h),
        json!(cfg.material.young),
        json!(cfg.material.poisson),
        json!(radius),
        json!(s.deflection),
        json!(s.pushing_force.or(s.reaction_force)),
        json!(s.pushing_force),
        json!(s.reaction_force),
        json!(s.method),
        json!(s.converged),
        serde_json::to_value(&s.stop).map(|v| v["kind"].clone()).unwrap_or(Value::Null),
        json!(s.iterations),
        json!(s.evaluations),
        json!(s.wall_seconds),
        json!(s.peak_memory_bytes),
        json!(s.energy_total),
        json!(e.stretching),
        json!(e.bending_mean),
        json!(e.bending_gauss),
        json!(e.rim),
        json!(e.push),
        json!(s.max_force),
        json!(s.rms_force),
        json!(s.force_scale),
        json!(cert.map(|c| c.stability)),
        json!(cert.and_then(|c| c.lowest_eigenvalues.first())),
        json!(s.escapes),
    ];
    row.extend(names.iter().zip(values).map(|(k, v)| (k.to_string(), v)));
}

/// Columns from rim.json: the paper's sector (5π/6 from the buckled region).
fn rim_columns(row: &mut Row, r: Option<&Value>) {
    let null = Value::Null;
    let r = r.unwrap_or(&null);
    let cols: Vec<(&str, Value)> = vec![
        ("ratio", r["ratio"].clone()),
        ("c_rr_rim", r["c_rr_rim"].clone()),
        ("c_tt_rim", r["c_tt_rim"].clone()),
        ("width_b", r["width_b"].clone()),
        ("b_over_spacing", ratio_of(&r["width_b"], &row_value(row, "spacing_rim"))),
        ("depth_d", r["depth_d"].clone()),
        ("peak_radius", r["peak_radius"].clone()),
        ("lifted_regions", r["lifted_regions"].clone()),
        ("buckled_center", r["buckled_region"]["center"].clone()),
        ("buckled_width", r["buckled_region"]["width"].clone()),
        ("fold_azimuth", r["buckled_region"]["azimuth"].clone()),
        ("effective_deflection", r["effective_deflection"].clone()),
        ("reaction_deflection", r["reaction_deflection"].clone()),
        ("lift_peak", r["lift"]["peak"].clone()),
        ("lift_peak_inextensible", r["lift"]["peak_inextensible"].clone()),
        ("lifted_width_inextensible", r["lift"]["width_inextensible"].clone()),
        ("analytic_c_rr_peak", r["analytic_c_rr_peak"].clone()),
        ("peak_ratio_to_analytic", r["peak_ratio_to_analytic"].clone()),
    ];
    row.extend(cols.into_iter().map(|(k, v)| (k.to_string(), v)));
}

fn row_value(row: &Row, key: &str) -> Value {
    row.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone()).unwrap_or(Value::Null)
}

/// a/b when both are numbers and b ≠ 0: how many rim spacings span the rim width b, the
/// table's resolution check (issue: a lattice must resolve the rim band of the thinnest sheet).
fn ratio_of(a: &Value, b: &Value) -> Value {
    match (a.as_f64(), b.as_f64()) {
        (Some(a), Some(b)) if b != 0.0 => json!(a / b),
        _ => Value::Null,
    }
}

/// The multi-sector rim values of a case.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SectorValues {
    /// The sectors asked for (the cache's key) and those the rim analysis used.
    #[serde(default)]
    pub asked: usize,
    pub sectors: usize,
    pub ratios: Vec<f64>,
    pub c_rr_rim: f64,
    pub c_tt_rim: f64,
    pub width_b: f64,
}

/// The ratios of the back sectors, from the sector values and rim.json's buckled region
/// (the sectors' centres rebuilt by the rim analysis's own rule); None for a scene without
/// a buckled region (a c-cone, a thick d-cone) or a cache that does not match the rule.
fn back_ratios(s: &SectorValues, rim: Option<&Value>) -> Option<Vec<f64>> {
    use std::f64::consts::TAU;
    let b = &rim?["buckled_region"];
    // The sectors are placed from the run's centre; the fold's azimuth plays no part.
    let center = b["center"].as_f64()?;
    let buckle = Buckle { center, width: b["width"].as_f64()?, azimuth: center };
    if s.asked == 0 {
        return None;
    }
    let centers = sector_centers(Some(&buckle), TAU, &RimSettings { sectors: s.asked, ..Default::default() });
    if centers.len() != s.ratios.len() {
        return None;
    }
    let v = crate::analysis::rim::back_ratios(&centers, &s.ratios, &buckle);
    (!v.is_empty()).then_some(v)
}

fn sector_columns(row: &mut Row, s: Option<&SectorValues>, asked: usize, rim: Option<&Value>) {
    let stats = s.map(|s| mean_spread(&s.ratios));
    let back = s.and_then(|s| back_ratios(s, rim));
    let back_stats = back.as_ref().map(|v| mean_spread(v));
    let cols: Vec<(&str, Value)> = vec![
        ("sectors", json!(s.map(|s| s.sectors).unwrap_or(asked))),
        ("sector_ratio_mean", json!(stats.map(|m| m.0))),
        ("sector_ratio_std", json!(stats.map(|m| m.1))),
        ("sector_ratio_min", json!(s.map(|s| s.ratios.iter().cloned().fold(f64::INFINITY, f64::min)))),
        ("sector_ratio_max", json!(s.map(|s| s.ratios.iter().cloned().fold(f64::NEG_INFINITY, f64::max)))),
        ("sector_c_rr_rim", json!(s.map(|s| s.c_rr_rim))),
        ("sector_c_tt_rim", json!(s.map(|s| s.c_tt_rim))),
        ("sector_width_b", json!(s.map(|s| s.width_b))),
        ("back_sectors", json!(back.as_ref().map(|v| v.len()))),
        ("back_ratio_mean", json!(back_stats.map(|m| m.0))),
        ("back_ratio_std", json!(back_stats.map(|m| m.1))),
    ];
    row.extend(cols.into_iter().map(|(k, v)| (k.to_string(), v)));
}

/// Mean and sample standard deviation (0 for one value).
pub fn mean_spread(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, var.sqrt())
}

/// The rim values over `k` sectors, from the case's state.vtu (cached in sectors.json).
fn sector_values(dir: &Path, summary: &Summary, k: usize) -> Result<SectorValues, String> {
    let state = dir.join("state.vtu");
    let cache = dir.join(SECTORS_FILE);
    // A case kept without its state (a committed study keeps only the small files) uses
    // its cache as it is.
    let fresh = |c: &Path| -> Option<SectorValues> {
        let v: SectorValues = serde_json::from_str(&std::fs::read_to_string(c).ok()?).ok()?;
        let newer = match std::fs::metadata(&state) {
            Ok(ms) => std::fs::metadata(c).ok()?.modified().ok()? >= ms.modified().ok()?,
            Err(_) => true,
        };
        (newer && v.asked == k).then_some(v)
    };
    if let Some(v) = fresh(&cache) {
        return Ok(v);
    }
    let scene = Scene::build(&summary.config).map_err(|e| e.to_string())?;
    let x = crate::io::state::read_positions(&state, scene.resolved.n_points)?;
    let settings = RimSettings { sectors: k, ..Default::default() };
    let (rep, _) = report(&scene, &x, settings, summary.pushing_force, summary.reaction_force)?;
    let v = SectorValues {
        asked: k,
        sectors: rep.sector_ratios.len(),
        ratios: rep.sector_ratios,
        c_rr_rim: rep.c_rr_rim,
        c_tt_rim: rep.c_tt_rim,
        width_b: rep.width_b,
    };
    // A cache that cannot be written costs only the recomputation next time.
    let _ = write_atomic(&cache, serde_json::to_string_pretty(&v).unwrap().as_bytes());
    Ok(v)
}

fn write_csv(path: &Path, rows: &[Row]) -> Result<(), String> {
    let Some(first) = rows.first() else { return Ok(()) };
    let mut out = first.iter().map(|(k, _)| csv_field(k)).collect::<Vec<_>>().join(",");
    out.push('\n');
    for r in rows {
        let cells: Vec<String> = r
            .iter()
            .map(|(_, v)| match v {
                Value::Null => String::new(),
                Value::String(s) => csv_field(s),
                Value::Number(n) => n.to_string(),
                other => csv_field(&other.to_string()),
            })
            .collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    write_atomic(path, out.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// RFC 4180 quoting where a cell needs it.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Read results.json back (for `thinsheet figures`).
pub fn read_rows(out: &Path) -> Result<Vec<Map<String, Value>>, String> {
    let p = out.join(RESULTS_JSON);
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: cannot be read: {e}", p.display()))?;
    let v: Vec<Map<String, Value>> =
        serde_json::from_str(&text).map_err(|e| format!("{}: not a results table: {e}", p.display()))?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(asked: usize, ratios: Vec<f64>) -> SectorValues {
        SectorValues { asked, sectors: ratios.len(), ratios, c_rr_rim: 0.2, c_tt_rim: -0.1, width_b: 0.05 }
    }

    #[test]
    fn the_back_sectors_are_those_facing_away_from_the_fold() {
        // The fig. 3 study's 346-thickness case: buckled region at 15°, 84° wide; of 8
        // sectors from 150° past it, the two within the region are skipped (6 kept: 150°,
        // 195°, 240°, 285°, 60°, 105° from the fold), and the back ones are the first three.
        let rim = json!({ "buckled_region": { "center": 0.26179938779914913, "width": 1.4660765716752366 } });
        let s = values(8, vec![1.86, 1.89, 1.76, 2.20, 7.26, 1.55]);
        assert_eq!(back_ratios(&s, Some(&rim)), Some(vec![1.86, 1.89, 1.76]));
        let mut row = Row::new();
        sector_columns(&mut row, Some(&s), 8, Some(&rim));
        let get = |k: &str| row.iter().find(|(n, _)| n == k).and_then(|(_, v)| v.as_f64()).unwrap();
        assert_eq!(get("back_sectors"), 3.0);
        assert!((get("back_ratio_mean") - (1.86 + 1.89 + 1.76) / 3.0).abs() < 1e-12);
        // A cache that does not match the rule, a scene without a buckled region, an old cache.
        assert_eq!(back_ratios(&values(8, vec![1.0; 5]), Some(&rim)), None);
        assert_eq!(back_ratios(&s, Some(&json!({ "buckled_region": null }))), None);
        assert_eq!(back_ratios(&values(0, vec![1.86, 1.89, 1.76, 2.20, 7.26, 1.55]), Some(&rim)), None);
    }
}
