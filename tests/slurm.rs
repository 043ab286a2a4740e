//! `thinsheet sweep --slurm` against a real scheduler: a single-node SLURM (controller,
//! node daemon, munge) started by tests/slurm/start.sh on this machine, a job array
//! submitted, its tasks run by slurmd, the results collected; the daemons this test started
//! are stopped by their process ids. `.ci/run` installs the Debian packages slurm-wlm and
//! munge; without them the test fails and says how to get them.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const HOW: &str = "this test needs a SLURM installation to start a single-node cluster: as root on Debian, \
    `apt-get install -y slurm-wlm munge` (.ci/run does it), then rerun; tests/slurm/start.sh starts the daemons";

/// Daemons this test started (name, pid); stopped when dropped, also when the test fails.
struct Cluster(Vec<(String, u32)>);

impl Drop for Cluster {
    fn drop(&mut self) {
        for (name, pid) in self.0.iter().rev() {
            let _ = Command::new("kill").arg(pid.to_string()).status();
            eprintln!("stopped {name} ({pid})");
        }
    }
}

fn start_cluster() -> Cluster {
    for tool in ["sbatch", "squeue", "slurmctld", "slurmd", "munged"] {
        let found = Command::new("sh").args(["-c", &format!("command -v {tool} || test -x /usr/sbin/{tool}")]).output();
        assert!(found.map(|o| o.status.success()).unwrap_or(false), "{tool} not found: {HOW}");
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/slurm/start.sh");
    let out = Command::new("sh").arg(&script).output().expect("sh runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let started = text
        .lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            Some((w.next()?.to_string(), w.next()?.parse().ok()?))
        })
        .collect();
    let cluster = Cluster(started);
    assert!(
        out.status.success(),
        "{} failed: {}{} — {HOW}",
        script.display(),
        text,
        String::from_utf8_lossy(&out.stderr)
    );
    cluster
}

fn squeue_has(job: &str) -> bool {
    let o = Command::new("squeue").args(["-h", "-j", job, "-o", "%i %T"]).output().unwrap();
    !String::from_utf8_lossy(&o.stdout).trim().is_empty()
}

#[test]
fn a_study_runs_as_a_slurm_job_array_and_its_results_are_collected() {
    let _cluster = start_cluster();
    let dir = tempfile::tempdir().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let study = dir.path().join("slurm-study.toml");
    std::fs::write(
        &study,
        format!(
            "name = \"slurm-study\"\nscene = \"{}\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33, 40, 50]\n\
             [run]\nmethod = \"lbfgs\"\npreconditioner = \"gauss-newton\"\n",
            root.join("configs/dcone.toml").display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let bin = env!("CARGO_BIN_EXE_thinsheet");
    let sub = Command::new(bin)
        .args(["sweep", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--slurm", "--cpus-per-task", "1"])
        .args(["--time", "10:00", "--sbatch-arg=--job-name=thinsheet-test"])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&sub.stdout).to_string();
    assert_eq!(sub.status.code(), Some(0), "{said}{}", String::from_utf8_lossy(&sub.stderr));
    let job = said.split_whitespace().nth(3).expect("submitted job array ID").to_string();
    assert!(job.chars().all(|c| c.is_ascii_digit()), "job id {job:?} in {said:?}");
    let script = std::fs::read_to_string(out.join("slurm/array.sh")).unwrap();
    assert!(script.contains("#SBATCH --array=0-2") && script.contains("#SBATCH --time=10:00"), "{script}");

    // While the tasks run, --collect reports them pending; the sweep itself is not blocked.
    let t = Instant::now();
    while squeue_has(&job) {
        assert!(t.elapsed() < Duration::from_secs(600), "job {job} still queued after 10 min");
        std::thread::sleep(Duration::from_millis(500));
    }
    let col = Command::new(bin).args(["sweep", "--collect", out.to_str().unwrap()]).output().unwrap();
    let said = String::from_utf8_lossy(&col.stdout);
    assert_eq!(col.status.code(), Some(0), "{said}{}", String::from_utf8_lossy(&col.stderr));
    assert!(said.contains("3 converged"), "{said}");
    let rows: Vec<serde_json::Map<String, Value>> =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    for r in &rows {
        assert_eq!(r["state"], "converged", "{r:?}");
        let case = out.join("cases").join(r["dir"].as_str().unwrap());
        assert_eq!(std::fs::read_to_string(case.join("exit_status")).unwrap().trim(), "0");
        assert!(case.join("rim.json").exists() && case.join("state.vtu").exists());
        assert_eq!(r["method"], "lbfgs/gauss-newton");
    }
    // Each task wrote its scheduler log; a second submission finds nothing left to run.
    let logs = std::fs::read_dir(out.join("slurm"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "log"))
        .count();
    assert_eq!(logs, 3, "one log per array task");
    let again = Command::new(bin)
        .args(["sweep", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--slurm", "--resume"])
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(0));
    assert!(!String::from_utf8_lossy(&again.stdout).contains("submitted"), "nothing to submit");
}

#[test]
fn sweep_slurm_without_sbatch_says_how_to_get_it() {
    let dir = tempfile::tempdir().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let study = dir.path().join("s.toml");
    std::fs::write(
        &study,
        format!(
            "scene = \"{}\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33]\n",
            root.join("configs/dcone.toml").display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let st = Command::new(env!("CARGO_BIN_EXE_thinsheet"))
        .args(["sweep", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--slurm"])
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&st.stderr).contains("sbatch was not found on PATH"));
}
