//! A study as a SLURM job array: one array task per unfinished case, each running
//! `thinsheet run CASE/scene.toml --out CASE --resume`, so that a requeued or preempted task
//! continues from its checkpoint. The output directory must be on a file system the compute
//! nodes share; the tasks run the same thinsheet binary (its absolute path) as the submitter.
//! `thinsheet sweep --collect OUT` (or the sweep command with `--resume` once the tasks have
//! ended) builds the results table.

use super::spec::Study;
use super::sweep::{case_args, case_path, case_state, SweepError, EXIT_STATUS_FILE, RUN_LOG};
use crate::io::atomic::write_atomic;
use std::path::{Path, PathBuf};
use std::process::Command;

pub const SLURM_DIR: &str = "slurm";
pub const SCRIPT: &str = "array.sh";
pub const SUBMITTED: &str = "submitted.json";

/// What the submitter asked of the scheduler.
#[derive(Debug, Clone, Default)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// Wall-time limit per task, in any form sbatch takes (`30:00`, `1-00:00:00`).
    pub time: Option<String>,
    pub cpus_per_task: Option<usize>,
    /// Further arguments passed to sbatch as they are.
    pub sbatch_args: Vec<String>,
}

/// The job script for the cases that are not finished; `None` when every case is.
pub fn job_script(study: &Study, out: &Path, binary: &Path, opts: &SlurmOptions) -> Option<(String, Vec<usize>)> {
    let todo: Vec<usize> =
        study.cases.iter().filter(|c| !case_state(&case_path(out, c)).0.finished()).map(|c| c.index).collect();
    if todo.is_empty() {
        return None;
    }
    let quote = |s: &str| format!("'{}'", s.replace('\'', "'\\''"));
    let logs = out.join(SLURM_DIR).join("%A_%a.log");
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!("# thinsheet sweep of study {}: one array task per case (written by thinsheet)\n", study.name));
    s.push_str(&format!("#SBATCH --job-name=thinsheet-{}\n", sanitize(&study.name)));
    s.push_str(&format!("#SBATCH --array={}\n", array_spec(&todo)));
    s.push_str(&format!("#SBATCH --output={}\n", logs.display()));
    s.push_str("#SBATCH --open-mode=append\n#SBATCH --requeue\n");
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &opts.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(c) = opts.cpus_per_task {
        s.push_str(&format!("#SBATCH --cpus-per-task={c}\n"));
    }
    s.push_str("set -u\ncase \"$SLURM_ARRAY_TASK_ID\" in\n");
    for i in &todo {
        let dir = case_path(out, &study.cases[*i]);
        s.push_str(&format!("  {i}) dir={} ;;\n", quote(&dir.display().to_string())));
    }
    s.push_str("  *) echo \"no case for array task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\nesac\n");
    // One thread per allocated CPU; the case's own log and exit status, as the local runner
    // writes them, so that the collector reads both kinds of sweep alike.
    s.push_str("export RAYON_NUM_THREADS=\"${RAYON_NUM_THREADS:-${SLURM_CPUS_PER_TASK:-1}}\"\n");
    let args: Vec<String> = case_args(study, Path::new("@DIR@"))
        .iter()
        .map(|a| if a.contains("@DIR@") { a.replace("@DIR@", "\"$dir\"") } else { quote(a) })
        .collect();
    s.push_str(&format!(
        "{} {} >> \"$dir/{RUN_LOG}\" 2>&1\ncode=$?\necho \"$code\" > \"$dir/{EXIT_STATUS_FILE}\"\nexit \"$code\"\n",
        quote(&binary.display().to_string()),
        args.join(" ")
    ));
    Some((s, todo))
}

/// `0-3,7,9-10`: the array indices, runs collapsed.
fn array_spec(v: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        parts.push(if i == j { v[i].to_string() } else { format!("{}-{}", v[i], v[j]) });
        i = j + 1;
    }
    parts.join(",")
}

fn sanitize(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect()
}

/// How to get sbatch when it is missing.
pub const HOW_TO_GET_SLURM: &str = "sbatch was not found on PATH: run the sweep on a SLURM login node, or \
    install a scheduler (Debian: `apt-get install slurm-wlm munge`; a single-node set-up is in \
    ../shared/slurm-single-node.md and tests/slurm.rs)";

/// Write the job script and submit it; returns the job id.
pub fn submit(study: &Study, out: &Path, binary: &Path, opts: &SlurmOptions) -> Result<Option<String>, SweepError> {
    let err1 = |m: String| SweepError { code: 1, message: m };
    if study.continuation.follows() {
        return Err(SweepError {
            code: 2,
            message: format!(
                "{}: field `continuation`: \"{}\" runs the cases in order, each from its \
                 neighbour's state, which a job array does not; run this study locally or without continuation",
                study.file,
                study.continuation.name()
            ),
        });
    }
    let Some((script, todo)) = job_script(study, out, binary, opts) else { return Ok(None) };
    let dir = out.join(SLURM_DIR);
    std::fs::create_dir_all(&dir).map_err(|e| err1(format!("{}: {e}", dir.display())))?;
    let path = dir.join(SCRIPT);
    write_atomic(&path, script.as_bytes()).map_err(|e| err1(format!("{}: {e}", path.display())))?;
    let output = Command::new("sbatch").arg("--parsable").args(&opts.sbatch_args).arg(&path).output().map_err(|e| {
        match e.kind() {
            std::io::ErrorKind::NotFound => err1(HOW_TO_GET_SLURM.into()),
            _ => err1(format!("sbatch cannot be started: {e}")),
        }
    })?;
    if !output.status.success() {
        return Err(err1(format!(
            "sbatch refused {} ({}): {}",
            path.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    // --parsable prints "jobid" or "jobid;cluster".
    let stdout = String::from_utf8_lossy(&output.stdout);
    let id = stdout.trim().split(';').next().unwrap_or("").to_string();
    let record = serde_json::json!({ "job_id": id, "cases": todo, "script": path, "binary": binary });
    let rp = dir.join(SUBMITTED);
    let mut all: Vec<serde_json::Value> =
        std::fs::read_to_string(&rp).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or_default();
    all.push(record);
    write_atomic(&rp, serde_json::to_string_pretty(&all).unwrap().as_bytes())
        .map_err(|e| err1(format!("{}: {e}", rp.display())))?;
    Ok(Some(id))
}

/// The binary the tasks run: this one, by absolute path.
pub fn this_binary() -> Result<PathBuf, SweepError> {
    std::env::current_exe()
        .map_err(|e| SweepError { code: 1, message: format!("cannot find the thinsheet binary's path: {e}") })
}

#[cfg(test)]
mod tests {
    #[test]
    fn array_indices_collapse_runs() {
        assert_eq!(super::array_spec(&[0, 1, 2, 3, 7, 9, 10]), "0-3,7,9-10");
        assert_eq!(super::array_spec(&[5]), "5");
    }
}
