//! Running a study's cases: the directory layout, the state of each case, and the local
//! runner (`--jobs N` cases at a time on this machine).
//!
//! ```text
//! OUT/study.json                 the expanded study (the resume check and the collector read it)
//! OUT/cases/NNN-.../scene.toml   each case's whole scene
//! OUT/cases/NNN-.../run.log      what `thinsheet run` printed (appended across resumes)
//! OUT/cases/NNN-.../exit_status  its exit status, written when it ended
//! OUT/cases/NNN-.../…            the run's own outputs (summary.json, rim.json, state.vtu, …)
//! OUT/results.csv, results.json  one row per case (super::results)
//! OUT/slurm/                     the job array script and its logs (super::slurm)
//! ```
//!
//! Every case is a separate `thinsheet run … --resume` process: its peak memory is its own,
//! a crash takes only it down, and the same command runs a case under SLURM. A case counts
//! as finished once its summary.json exists; a killed sweep resumed with `--resume` skips
//! those and continues the others from their checkpoints.

use super::spec::{describe, Case, Continuation, Study};
use crate::io::atomic::write_atomic;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;

pub const STUDY_FILE: &str = "study.json";
pub const CASES_DIR: &str = "cases";
pub const EXIT_STATUS_FILE: &str = "exit_status";
pub const RUN_LOG: &str = "run.log";
/// Under continuation: the directory name of the case whose state this case started from.
pub const STARTED_FROM: &str = "started_from";

/// Where a case stands, read from its directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CaseState {
    /// Not started, or started and interrupted (resumable), or running now.
    Pending,
    Converged,
    /// Converged, but the stability certificate calls the state a saddle.
    Saddle,
    /// Stopped on a limit (iterations, evaluations, seconds).
    NotConverged,
    Diverged,
    /// The run ended without a summary (bad scene, checkpoint error, killed by a signal…):
    /// see its run.log.
    Failed,
}

impl CaseState {
    pub fn finished(&self) -> bool {
        !matches!(self, CaseState::Pending | CaseState::Failed)
    }
}

/// The state of the case in `dir`, and why it failed if it did.
pub fn case_state(dir: &Path) -> (CaseState, Option<String>) {
    if dir.join(crate::run::SUMMARY_FILE).exists() {
        let s = match crate::run::read_summary(dir) {
            Ok(s) => s,
            Err(e) => return (CaseState::Failed, Some(e)),
        };
        use crate::certificate::Stability;
        use crate::run::Status;
        let saddle = s.certificate.as_ref().is_some_and(|c| c.stability == Stability::Saddle);
        let state = match s.status {
            Status::Converged if saddle => CaseState::Saddle,
            Status::Converged => CaseState::Converged,
            Status::NotConverged => CaseState::NotConverged,
            Status::Diverged => CaseState::Diverged,
        };
        return (state, Some(s.stop_reason));
    }
    match std::fs::read_to_string(dir.join(EXIT_STATUS_FILE)) {
        Ok(code) => {
            (CaseState::Failed, Some(format!("exit status {}: {}", code.trim(), last_line(&dir.join(RUN_LOG)))))
        }
        Err(_) => (CaseState::Pending, None),
    }
}

/// The last non-empty line of a log: usually the error a failed run printed.
fn last_line(path: &Path) -> String {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.lines().rev().find(|l| !l.trim().is_empty()).map(str::to_string))
        .unwrap_or_else(|| format!("no {}", path.display()))
}

#[derive(Debug)]
pub struct SweepError {
    /// 1: the file system or a directory in use; 2: the output directory holds another study.
    pub code: i32,
    pub message: String,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SweepError + '_ {
    move |e| SweepError { code: 1, message: format!("{}: {e}", path.display()) }
}

/// Lay out OUT for the study: study.json and every case's scene.toml. An OUT that already
/// holds a study is continued only with `resume`, and only if it is the same study (the
/// same cases with the same scenes), so a changed study file never mixes into old results.
pub fn prepare(study: &Study, out: &Path, resume: bool, quiet: bool) -> Result<(), SweepError> {
    let sp = out.join(STUDY_FILE);
    match std::fs::read_to_string(&sp) {
        Ok(text) => {
            if !resume {
                return Err(SweepError {
                    code: 2,
                    message: format!(
                        "{}: already holds a study; pass --resume to continue it, or choose another --out",
                        out.display()
                    ),
                });
            }
            let old: Study = serde_json::from_str(&text)
                .map_err(|e| SweepError { code: 1, message: format!("{}: cannot be read: {e}", sp.display()) })?;
            if let Some(why) = difference(&old, study) {
                return Err(SweepError {
                    code: 2,
                    message: format!(
                        "{}: holds a different study ({why}); resume it with the study file it was started \
                         from, or choose another --out",
                        out.display()
                    ),
                });
            }
        }
        Err(_) => {
            if resume && !quiet {
                eprintln!("no study in {}: starting it", out.display());
            }
        }
    }
    for case in &study.cases {
        let dir = case_path(out, case);
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        let scene = dir.join("scene.toml");
        let header = format!("# {} case {}: {}\n", study.name, case.index, describe(&case.params));
        write_atomic(&scene, format!("{header}{}", case.scene).as_bytes()).map_err(io_err(&scene))?;
    }
    let js = serde_json::to_string_pretty(study).expect("a study serializes");
    write_atomic(&sp, js.as_bytes()).map_err(io_err(&sp))?;
    Ok(())
}

fn difference(old: &Study, new: &Study) -> Option<String> {
    if old.cases.len() != new.cases.len() {
        return Some(format!("{} cases there, {} in the study file", old.cases.len(), new.cases.len()));
    }
    for (a, b) in old.cases.iter().zip(&new.cases) {
        if a.dir != b.dir || a.scene != b.scene {
            return Some(format!("case {} differs: {} there, {} in the study file", a.index, a.dir, b.dir));
        }
    }
    if old.run != new.run {
        return Some("its [run] settings differ".into());
    }
    if old.continuation != new.continuation {
        return Some("its continuation differs".into());
    }
    None
}

pub fn case_path(out: &Path, case: &Case) -> PathBuf {
    out.join(CASES_DIR).join(&case.dir)
}

/// The study stored in OUT (for `--collect` and `figures`).
pub fn read_study(out: &Path) -> Result<Study, SweepError> {
    let sp = out.join(STUDY_FILE);
    let text = std::fs::read_to_string(&sp).map_err(|e| SweepError {
        code: 2,
        message: format!("{}: cannot be read ({e}): is {} the --out of a sweep?", sp.display(), out.display()),
    })?;
    serde_json::from_str(&text).map_err(|e| SweepError {
        code: 2,
        message: format!("{}: not a study written by thinsheet: {e}", sp.display()),
    })
}

/// The command that runs one case: `thinsheet run SCENE --out DIR --resume --quiet FLAGS`.
pub fn case_args(study: &Study, dir: &Path) -> Vec<String> {
    let mut a = vec![
        "run".to_string(),
        dir.join("scene.toml").display().to_string(),
        "--out".into(),
        dir.display().to_string(),
        "--resume".into(),
        "--quiet".into(),
    ];
    a.extend(study.run.args());
    a
}

/// Run the study's unfinished cases on this machine, `jobs` at a time; returns when all have
/// ended. Each case gets `cores / jobs` threads (RAYON_NUM_THREADS, unless set already).
pub fn run_local(study: &Study, out: &Path, jobs: usize, binary: &Path, quiet: bool) -> Result<(), SweepError> {
    let todo: Vec<&Case> = study.cases.iter().filter(|c| !case_state(&case_path(out, c)).0.finished()).collect();
    let done = study.cases.len() - todo.len();
    // No more workers than cases left: one case left to run gets all the cores. A case that
    // continues from its neighbour waits for it: continuation runs one case at a time.
    let jobs = if study.continuation.follows() { 1 } else { jobs.min(todo.len()).max(1) };
    if !quiet {
        eprintln!(
            "sweep {}: {} cases, {} finished already, {} to run, {jobs} at a time",
            study.name,
            study.cases.len(),
            done,
            todo.len(),
        );
    }
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let threads = (cores / jobs).max(1).to_string();
    let queue = Mutex::new(todo.into_iter());
    let finished = Mutex::new(done);
    let failure: Mutex<Option<SweepError>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let Some(case) = queue.lock().unwrap().next() else { break };
                let dir = case_path(out, case);
                if let Err(e) = run_case(study, out, case, binary, &threads) {
                    failure.lock().unwrap().get_or_insert(e);
                    break;
                }
                let (state, why) = case_state(&dir);
                let mut n = finished.lock().unwrap();
                *n += 1;
                if !quiet {
                    eprintln!(
                        "[{}/{}] {}: {}{}",
                        *n,
                        study.cases.len(),
                        case.dir,
                        serde_json::to_value(state).unwrap().as_str().unwrap_or("?"),
                        why.map(|w| format!(" — {w}")).unwrap_or_default()
                    );
                }
            });
        }
    });
    match failure.into_inner().unwrap() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Where case `case` starts under continuation: its neighbour's relaxed state, recorded in
/// the case's STARTED_FROM file (the table's `started_from` column), and under
/// `continuation = "branch"` whether to symmetrize it (`super::branch`, recorded in the
/// case's branch.json); None for a cold start.
fn start_state(study: &Study, out: &Path, case: &Case) -> Result<Option<(PathBuf, bool)>, SweepError> {
    let Some(prev) = study.neighbour(case.index) else { return Ok(None) };
    let dir = case_path(out, prev);
    let state = dir.join("state.vtu");
    let usable = matches!(case_state(&dir).0, CaseState::Converged | CaseState::Saddle | CaseState::NotConverged);
    if !usable || !state.exists() {
        return Ok(None);
    }
    let p = case_path(out, case).join(STARTED_FROM);
    write_atomic(&p, format!("{}\n", prev.dir).as_bytes()).map_err(io_err(&p))?;
    let mut symmetrize = false;
    if study.continuation == Continuation::Branch {
        let decision = super::branch::decide(study, out, case, prev);
        symmetrize = decision.symmetrized;
        let p = case_path(out, case).join(super::branch::BRANCH_FILE);
        let text = serde_json::to_string_pretty(&decision).unwrap() + "\n";
        write_atomic(&p, text.as_bytes()).map_err(io_err(&p))?;
    }
    Ok(Some((state, symmetrize)))
}

/// One case as a child process, its output appended to run.log, its exit status recorded.
fn run_case(study: &Study, out: &Path, case: &Case, binary: &Path, threads: &str) -> Result<(), SweepError> {
    let dir = case_path(out, case);
    let dir = dir.as_path();
    let log_path = dir.join(RUN_LOG);
    let log = std::fs::OpenOptions::new().create(true).append(true).open(&log_path).map_err(io_err(&log_path))?;
    let log2 = log.try_clone().map_err(io_err(&log_path))?;
    let mut cmd = Command::new(binary);
    cmd.args(case_args(study, dir)).stdin(Stdio::null()).stdout(log).stderr(log2);
    if let Some((start, symmetrize)) = start_state(study, out, case)? {
        cmd.arg("--start").arg(start);
        if symmetrize {
            cmd.arg("--symmetrize-start");
        }
    }
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        cmd.env("RAYON_NUM_THREADS", threads);
    }
    die_with_parent(&mut cmd);
    let status = cmd
        .status()
        .map_err(|e| SweepError { code: 1, message: format!("{}: cannot be started: {e}", binary.display()) })?;
    let code = match status.code() {
        Some(c) => c.to_string(),
        None => format!("killed ({status})"),
    };
    let p = dir.join(EXIT_STATUS_FILE);
    write_atomic(&p, format!("{code}\n").as_bytes()).map_err(io_err(&p))
}

/// A case must not outlive a killed sweep: it would hold its directory's lock, and the resumed
/// sweep would find the case busy. On Linux the kernel sends the child SIGKILL when the
/// thread that started it ends (the worker thread waits for it, so that is the sweep's end).
#[cfg(target_os = "linux")]
fn die_with_parent(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: the closure runs in the forked child before exec and only makes the prctl(2)
    // system call, which is async-signal-safe; it allocates nothing and takes no lock.
    unsafe {
        cmd.pre_exec(|| {
            rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::KILL))
                .map_err(std::io::Error::from)
        });
    }
}

/// Elsewhere a killed sweep leaves its running cases to finish on their own.
#[cfg(not(target_os = "linux"))]
fn die_with_parent(_cmd: &mut Command) {}
