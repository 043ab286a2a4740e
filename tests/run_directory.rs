//! What `thinsheet run` promises about its output directory: runs killed with SIGKILL at
//! random moments and resumed reach the uninterrupted minimum bit for bit; damaged
//! checkpoints are refused naming the file; one live run per directory (the lock, never
//! stale after SIGKILL); `--resume` without a checkpoint starts afresh and says so; a
//! checkpoint that cannot be written leaves the previous one intact and ends the run.

mod common;
use common::*;
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// The seed of the kill moments and of the checkpoint damage.
const SEED: u64 = 14;

fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn summary(out: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    serde_json::from_str(&s).unwrap()
}

/// The minimum a run reached, exactly: iterations, energy parts, and the bits of every
/// coordinate of state.vtu.
fn minimum(out: &Path) -> (u64, Vec<u64>, Vec<u64>) {
    let js = summary(out);
    let e = &js["energy"];
    let energies = ["stretching", "bending_mean", "bending_gauss", "rim", "push"]
        .iter()
        .map(|k| e[*k].as_f64().unwrap().to_bits())
        .chain([js["energy_total"].as_f64().unwrap().to_bits()])
        .collect();
    let vtu = thinsheet::io::vtu::read_vtu(&out.join("state.vtu")).unwrap();
    let bits = vtu.points.iter().flatten().map(|v| v.to_bits()).collect();
    (js["iterations"].as_u64().unwrap(), energies, bits)
}

/// Small scenes that converge in a few seconds, FIRE and L-BFGS with the Gauss–Newton
/// preconditioner (refactorized every 7 iterations, so that kills fall between
/// refactorizations), checkpointing after every batch of iterations.
fn kill_scenes() -> Vec<(&'static str, String)> {
    let solver = |s: &str| format!("\n[solver]\ncheckpoint_iters = 20\n{s}\n");
    let gn = "method = \"lbfgs\"\npreconditioner = \"gauss-newton\"\nrefresh_iters = 7";
    let other_start = |t: String| t.replace("perturb = 0.01", "perturb = 0.02\nseed = 7");
    vec![
        ("fire", format!("{}{}", dcone(8, 0.03, ""), solver(""))),
        ("fire, another start", format!("{}{}", other_start(dcone(8, 0.03, "")), solver(""))),
        ("lbfgs + gauss-newton", format!("{}{}", dcone(10, 0.01, ""), solver(gn))),
        ("lbfgs + gauss-newton, another start", format!("{}{}", other_start(dcone(10, 0.01, "")), solver(gn))),
        (
            "fire, 9 rings",
            format!("{}{}", dcone(9, 0.04, "").replace("perturb = 0.01", "perturb = 0.03\nseed = 11"), solver("")),
        ),
        ("lbfgs + gauss-newton, h = R/200", format!("{}{}", dcone(10, 0.005, ""), solver(gn))),
    ]
}

#[test]
fn runs_killed_at_random_moments_resume_to_the_uninterrupted_minimum_bit_for_bit() {
    const KILLS: usize = 3;
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(SEED);
    let (mut survived, mut with_checkpoint) = (0, 0);
    for (k, (label, text)) in kill_scenes().into_iter().enumerate() {
        let cfg = write_scene(dir.path(), &format!("scene-{k}.toml"), &text);
        let reference = dir.path().join(format!("reference-{k}"));
        let t0 = Instant::now();
        let st = run_command(&cfg, &reference).stdout(Stdio::null()).status().unwrap();
        let full = t0.elapsed();
        assert_eq!(st.code(), Some(0), "{label}: the uninterrupted run converges");
        let want = minimum(&reference);

        // Kill it KILLS times, each after a random 5–35% of the uninterrupted run's duration
        // (a scheduler always passes --resume, also on the first start), then let it finish.
        let out = dir.path().join(format!("killed-{k}"));
        let mut moments = Vec::new();
        for _ in 0..KILLS {
            let ms = (rng.gen_range(0.05..0.35) * full.as_millis() as f64) as u64;
            let mut child = run_command(&cfg, &out).arg("--resume").stdout(Stdio::null()).spawn().unwrap();
            std::thread::sleep(Duration::from_millis(ms));
            let finished = child.try_wait().unwrap().is_some();
            child.kill().ok(); // SIGKILL
            child.wait().unwrap();
            moments.push(if finished { format!("{ms} ms (had finished)") } else { format!("{ms} ms") });
            if !finished {
                survived += 1;
            }
            let ck = out.join("checkpoint.bin");
            if ck.exists() {
                with_checkpoint += 1;
                thinsheet::io::checkpoint::Checkpoint::read(&ck)
                    .unwrap_or_else(|e| panic!("{label}: killed at {ms} ms: checkpoint torn: {e}"));
            }
        }
        let o = run_command(&cfg, &out).arg("--resume").output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{label}: {}", String::from_utf8_lossy(&o.stderr));
        let got = minimum(&out);
        assert_eq!(got.0, want.0, "{label}, killed at {moments:?}: iterations differ");
        assert_eq!(got.1, want.1, "{label}, killed at {moments:?}: energies differ");
        assert!(got.2 == want.2, "{label}, killed at {moments:?}: final positions differ");
        let leftovers: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "{label}: temporary files left behind: {leftovers:?}");
        println!(
            "{label}: uninterrupted {:.2} s; killed at {moments:?}; resumed to the same minimum",
            full.as_secs_f64()
        );
    }
    let scenes = kill_scenes().len();
    println!(
        "{survived} of {} kills hit a live run ({with_checkpoint} left a checkpoint to resume from); every run resumed to its uninterrupted minimum",
        scenes * KILLS
    );
    assert!(survived >= scenes * KILLS / 2, "too few kills landed while the run was alive ({survived})");
}

#[test]
fn truncated_or_bit_flipped_checkpoints_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write_scene(dir.path(), "scene.toml", &dcone(6, 0.03, ""));
    let st = run_command(&cfg, &out).args(["--max-iters", "50"]).status().unwrap();
    assert_eq!(st.code(), Some(3));
    let ck = out.join("checkpoint.bin");
    let good = std::fs::read(&ck).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(SEED);
    let mut cases: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), Vec::new()),
        ("magic only".into(), good[..15].to_vec()),
        ("last byte dropped".into(), good[..good.len() - 1].to_vec()),
    ];
    for _ in 0..8 {
        let n = rng.gen_range(0..good.len());
        cases.push((format!("truncated to {n} bytes"), good[..n].to_vec()));
    }
    for _ in 0..12 {
        let mut b = good.clone();
        let flips: Vec<usize> = (0..rng.gen_range(1..4)).map(|_| rng.gen_range(0..b.len())).collect();
        for &i in &flips {
            b[i] ^= 1 << rng.gen_range(0..8);
        }
        cases.push((format!("bits flipped at bytes {flips:?}"), b));
    }
    for (what, bytes) in &cases {
        std::fs::write(&ck, bytes).unwrap();
        let o = run_command(&cfg, &out).arg("--resume").output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert!(err.contains(&ck.display().to_string()), "{what}: the message does not name the file: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert_eq!(&std::fs::read(&ck).unwrap(), bytes, "{what}: the refused checkpoint was overwritten");
    }
    println!("{} damaged checkpoints refused", cases.len());
}

/// Wait until `out/.lock` names `pid` (the run took the lock).
fn wait_for_lock(out: &Path, pid: u32) {
    let t0 = Instant::now();
    while std::fs::read_to_string(out.join(".lock")).ok().and_then(|s| s.trim().parse::<u32>().ok()) != Some(pid) {
        assert!(t0.elapsed() < Duration::from_secs(20), "the run never took the lock");
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_second_live_run_on_the_same_directory_is_refused_and_sigkill_leaves_no_stale_lock() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // Long enough to be alive while the second one starts.
    let cfg =
        write_scene(dir.path(), "scene.toml", &format!("{}\n[solver]\ncheckpoint_iters = 20\n", dcone(16, 0.01, "")));
    let mut first = run_command(&cfg, &out).arg("--resume").stdout(Stdio::null()).spawn().unwrap();
    wait_for_lock(&out, first.id());
    let o = run_command(&cfg, &out).arg("--resume").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("process id {}", first.id())) && err.contains("--out"), "{err}");
    assert!(first.try_wait().unwrap().is_none(), "the first run must not be disturbed");
    first.kill().unwrap(); // SIGKILL: the kernel drops the lock with the process
    first.wait().unwrap();
    // The lock file stays, naming a dead process, but it no longer counts.
    assert!(out.join(".lock").exists());
    let mut next =
        run_command(&cfg, &out).args(["--resume", "--max-iters", "30"]).stdout(Stdio::null()).spawn().unwrap();
    let pid = next.id();
    let st = next.wait().unwrap();
    assert_eq!(st.code(), Some(3), "after SIGKILL the directory is free again");
    assert_eq!(std::fs::read_to_string(out.join(".lock")).unwrap().trim(), pid.to_string());
    // Another directory is independent.
    let st = run_command(&cfg, &dir.path().join("other")).args(["--max-iters", "30"]).status().unwrap();
    assert_eq!(st.code(), Some(3));
}

#[test]
fn resume_without_a_checkpoint_starts_from_the_initial_state_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_scene(dir.path(), "scene.toml", &dcone(6, 0.03, ""));
    let plain = dir.path().join("plain");
    let st = run_command(&cfg, &plain).args(["--max-iters", "60"]).stdout(Stdio::null()).status().unwrap();
    assert_eq!(st.code(), Some(3));
    // Without --quiet, so the notice is printed (stderr is not a terminal: no progress bar).
    for out in [dir.path().join("fresh"), {
        let p = dir.path().join("empty");
        std::fs::create_dir(&p).unwrap();
        p
    }] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_thinsheet"))
            .args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume", "--max-iters", "60"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(err.contains(&format!("no checkpoint in {}: starting from the initial state", out.display())), "{err}");
        assert_eq!(minimum(&out), minimum(&plain), "a resume without checkpoint must be a plain run");
    }
}

#[test]
fn a_checkpoint_that_cannot_be_written_keeps_the_previous_one_and_ends_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg =
        write_scene(dir.path(), "scene.toml", &format!("{}\n[solver]\ncheckpoint_iters = 20\n", dcone(10, 0.03, "")));
    let st = run_command(&cfg, &out).args(["--max-iters", "200"]).stdout(Stdio::null()).status().unwrap();
    assert_eq!(st.code(), Some(3));
    let ck = out.join("checkpoint.bin");
    let before = std::fs::read(&ck).unwrap();
    assert!(before.len() > 8192, "the checkpoint ({} bytes) must exceed the file-size limit", before.len());
    // A file-size limit of 4 blocks (2 KiB in dash's 512-byte blocks, 4 KiB in bash's) with
    // SIGXFSZ ignored, so writes past it fail with EFBIG as on a full disk.
    let o = std::process::Command::new("sh")
        .args(["-c", "ulimit -f 4 && trap '' XFSZ && exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_thinsheet"))
        .args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&ck.display().to_string())
            && err.contains("cannot be written")
            && err.contains("the previous file is left unchanged"),
        "{err}"
    );
    assert_eq!(std::fs::read(&ck).unwrap(), before, "the previous checkpoint was damaged");
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert!(!names.iter().any(|n| n.ends_with(".tmp")), "temporary file left behind: {names:?}");
    // Without the limit the run resumes from that checkpoint and converges.
    let st = run_command(&cfg, &out).arg("--resume").stdout(Stdio::null()).status().unwrap();
    assert_eq!(st.code(), Some(0));
}
