//! Draws the README's scaling charts (issue 15) from `docs/measurements/multigrid/scaling.csv`:
//! the preconditioner's memory and the time to convergence against the points, for the
//! Gauss–Newton factor and the multigrid hierarchy.
//!
//! `cargo run --release --example scaling_chart [CSV] [OUT_DIR]`

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thinsheet::analysis::plots::{write_chart, Chart, Series, Style};

/// (points, preconditioner, estimated?, bytes, peak RSS, seconds) of one CSV row.
struct Row {
    points: f64,
    method: String,
    estimated: bool,
    bytes: f64,
    peak: Option<f64>,
    seconds: Option<f64>,
}

/// A positive number from a CSV field, None for an empty one; errors name the file, the
/// line and the column.
fn number(path: &Path, line: usize, field: &str, what: &str) -> Result<Option<f64>, String> {
    if field.is_empty() {
        return Ok(None);
    }
    match field.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(Some(v)),
        _ => Err(format!("{}: line {line}: {what} must be a positive number, got `{field}`", path.display())),
    }
}

/// The same for a column that must not be empty.
fn required(path: &Path, line: usize, field: &str, what: &str) -> Result<f64, String> {
    number(path, line, field, what)?.ok_or_else(|| format!("{}: line {line}: {what} is empty", path.display()))
}

fn read(path: &Path) -> Result<Vec<Row>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let n = i + 1;
        let f: Vec<&str> = line.splitn(8, ',').collect();
        if f.len() < 8 {
            return Err(format!("{}: line {n}: expected 8 comma-separated fields", path.display()));
        }
        rows.push(Row {
            points: required(path, n, f[0], "points")?,
            method: f[1].to_string(),
            estimated: f[2] == "estimated",
            bytes: required(path, n, f[3], "preconditioner_bytes")?,
            peak: number(path, n, f[4], "peak_rss_bytes")?,
            seconds: number(path, n, f[6], "seconds")?,
        });
    }
    Ok(rows)
}

/// One palette colour per preconditioner, the same on both charts.
fn color(method: &str) -> usize {
    if method == "multigrid" {
        1
    } else {
        0
    }
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let csv = PathBuf::from(args.first().map(String::as_str).unwrap_or("docs/measurements/multigrid/scaling.csv"));
    let out = PathBuf::from(args.get(1).map(String::as_str).unwrap_or("docs/measurements/multigrid"));
    let rows = read(&csv)?;
    let gib = 1024f64.powi(3);
    let mut by: BTreeMap<(String, &str), Vec<(f64, f64)>> = BTreeMap::new();
    let mut time: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for r in &rows {
        let kind = if r.estimated { "factor values, from the symbolic analysis" } else { "measured" };
        by.entry((r.method.clone(), kind)).or_default().push((r.points, r.bytes / gib));
        if let Some(p) = r.peak {
            by.entry((r.method.clone(), "peak resident memory of the run")).or_default().push((r.points, p / gib));
        }
        if let Some(s) = r.seconds {
            time.entry(r.method.clone()).or_default().push((r.points, s));
        }
    }
    let mut memory = Chart::new("Preconditioner memory against lattice size", "points", "GiB");
    memory.log_x = true;
    memory.log_y = true;
    for ((method, kind), pts) in by {
        let style = if kind == "measured" { Style::LinePoints } else { Style::Points };
        memory.series.push(Series::new(format!("{method}: {kind}"), pts, style).colored(color(&method)));
    }
    let span = (
        rows.iter().map(|r| r.points).fold(f64::INFINITY, f64::min),
        rows.iter().map(|r| r.points).fold(0.0, f64::max),
    );
    let target = 8e9 / gib;
    memory.series.push(
        Series::new("issue 15's target, 8 GB", vec![(span.0, target), (span.1, target)], Style::Dashed).colored(3),
    );
    let mut seconds =
        Chart::new("L-BFGS to the default tolerance, uniform d-cones at R/h = 866", "points", "wall seconds");
    seconds.log_x = true;
    seconds.log_y = true;
    for (method, pts) in time {
        let k = color(&method);
        seconds.series.push(Series::new(method, pts, Style::LinePoints).colored(k));
    }
    for (chart, stem) in [(memory, "scaling-memory"), (seconds, "scaling-time")] {
        for p in write_chart(&chart, &out.join(stem)).map_err(|e| e.to_string())? {
            println!("{}", p.display());
        }
    }
    Ok(())
}
