//! convergence.csv: one row per look of the executor at a run (iteration, evaluations,
//! seconds, energy, max and RMS force), written by `run` and read back by `analyze`.

use super::atomic::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::Path;

const HEADER: &str = "iteration,evaluations,seconds,energy,max_force,rms_force";

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct HistoryRow {
    pub iteration: u64,
    pub evaluations: u64,
    pub seconds: f64,
    pub energy: f64,
    pub max_force: f64,
    pub rms_force: f64,
}

pub fn write_history(path: &Path, rows: &[HistoryRow]) -> std::io::Result<()> {
    let mut s = format!("{HEADER}\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{:.6},{:e},{:e},{:e}\n",
            r.iteration, r.evaluations, r.seconds, r.energy, r.max_force, r.rms_force
        ));
    }
    write_atomic(path, s.as_bytes())
}

pub fn read_history(path: &Path) -> Result<Vec<HistoryRow>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{}: line {}: {e}", path.display(), i + 1))?;
        if f.len() != 6 {
            return Err(format!("{}: line {}: expected 6 columns", path.display(), i + 1));
        }
        rows.push(HistoryRow {
            iteration: f[0] as u64,
            evaluations: f[1] as u64,
            seconds: f[2],
            energy: f[3],
            max_force: f[4],
            rms_force: f[5],
        });
    }
    Ok(rows)
}
