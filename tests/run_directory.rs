//! What `thinsheet run` promises about its output directory: runs killed with SIGKILL at
//! random moments, or inside a checkpoint write, and resumed reach the uninterrupted
//! minimum bit for bit; damaged checkpoints are refused naming the file; one live writer per
//! directory (the lock, never stale after SIGKILL; `analyze` takes it too); `--resume`
//! without a checkpoint starts afresh and says so, also under `--quiet`; a checkpoint that
//! cannot be written leaves the previous one intact, ends the run and says why in
//! summary.json; a run whose estimated memory exceeds `--memory-limit` is refused before it
//! builds anything; summary.json records whether the analysis of the final state
//! succeeded, and `analyze` exits 1 or 2 when it cannot produce the observables.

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
    // A kill before the first checkpoint only tests a fresh start: most must resume from one.
    assert!(
        with_checkpoint >= scenes * KILLS / 2,
        "only {with_checkpoint} kills left a checkpoint: the resumes were mostly fresh starts"
    );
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

/// Poll `cond` every 2 ms, for at most a minute.
fn wait_for(what: &str, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(t0.elapsed() < Duration::from_secs(60), "{what}: never happened");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Wait until `out/.lock` names `pid` (the run took the lock).
fn wait_for_lock(out: &Path, pid: u32) {
    let locked = || std::fs::read_to_string(out.join(".lock")).ok().and_then(|s| s.trim().parse::<u32>().ok());
    wait_for("the run takes the lock", || locked() == Some(pid));
}

fn temporaries(out: &Path) -> Vec<String> {
    std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn a_run_killed_inside_a_checkpoint_write_keeps_the_old_checkpoint_and_resumes_to_the_same_minimum() {
    use thinsheet::io::checkpoint::{Checkpoint, TEST_CHECKPOINT_DELAY_ENV};
    let dir = tempfile::tempdir().unwrap();
    let (label, text) = kill_scenes().swap_remove(2); // L-BFGS + Gauss–Newton: most state to save
    let cfg = write_scene(dir.path(), "scene.toml", &text);
    let reference = dir.path().join("reference");
    assert_eq!(run_command(&cfg, &reference).stdout(Stdio::null()).status().unwrap().code(), Some(0), "{label}");
    let out = dir.path().join("killed");
    let ck = out.join("checkpoint.bin");
    // Kill inside the first write (no checkpoint yet), then inside the second write of the
    // resumed run (an old checkpoint to keep). The hook holds each write for 3 s between its
    // complete temporary file and the rename; the kill lands 100 ms after the temporary file
    // appears, so before the rename: the checkpoint must be the old one, whole.
    for k in 0..2 {
        let mut child = run_command(&cfg, &out)
            .arg("--resume")
            .env(TEST_CHECKPOINT_DELAY_ENV, "3000")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let tmp = out.join(format!(".checkpoint.bin.{}.tmp", child.id()));
        if k == 1 {
            // The rename of the first write makes checkpoint.bin appear and the temporary
            // file vanish at once; the next temporary file is the second write.
            wait_for("the first write of the resumed run", || ck.exists());
        }
        wait_for(&format!("kill {k}: a checkpoint write"), || tmp.exists());
        let old = std::fs::read(&ck).ok();
        std::thread::sleep(Duration::from_millis(100));
        child.kill().unwrap(); // SIGKILL, inside the write
        child.wait().unwrap();
        assert!(tmp.exists(), "kill {k}: the kill missed the write");
        assert_eq!(old.is_some(), k == 1, "kill {k}: an old checkpoint exactly when one was written");
        assert!(std::fs::read(&ck).ok() == old, "kill {k}: the checkpoint is not the old one");
        if k == 1 {
            Checkpoint::read(&ck).unwrap_or_else(|e| panic!("kill {k}: checkpoint torn: {e}"));
        }
    }
    let leftovers = temporaries(&out);
    assert_eq!(leftovers.len(), 1, "the second kill's temporary file: {leftovers:?}");
    let o = run_command(&cfg, &out).arg("--resume").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{label}: {}", String::from_utf8_lossy(&o.stderr));
    assert!(minimum(&out) == minimum(&reference), "{label}: the resumed run's minimum differs");
    assert!(temporaries(&out).is_empty(), "the next run left the temporary file: {:?}", temporaries(&out));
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
    // `analyze` writes rim.json in the directory: it waits its turn too.
    let o = thinsheet().args(["analyze", out.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("process id {}", first.id())), "{err}");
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
    // Under --quiet (run_command) too: a scheduler's log should say a run started afresh.
    for out in [dir.path().join("fresh"), {
        let p = dir.path().join("empty");
        std::fs::create_dir(&p).unwrap();
        p
    }] {
        let o = run_command(&cfg, &out).args(["--resume", "--max-iters", "60"]).output().unwrap();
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
        write_scene(dir.path(), "scene.toml", &format!("{}\n[solver]\ncheckpoint_iters = 20\n", dcone(14, 0.03, "")));
    let st = run_command(&cfg, &out).args(["--max-iters", "200"]).stdout(Stdio::null()).status().unwrap();
    assert_eq!(st.code(), Some(3));
    let ck = out.join("checkpoint.bin");
    let before = std::fs::read(&ck).unwrap();
    assert!(before.len() > 16384, "the checkpoint ({} bytes) must exceed the file-size limit", before.len());
    assert!(std::fs::metadata(out.join("summary.json")).unwrap().len() < 6000, "summary.json must fit under it");
    // A file-size limit of 16 blocks (8 KiB in dash's 512-byte blocks, 16 KiB in bash's):
    // summary.json fits, the checkpoint does not. SIGXFSZ is ignored, so writes past the
    // limit fail with EFBIG as on a full disk.
    let o = std::process::Command::new("sh")
        .args(["-c", "ulimit -f 16 && trap '' XFSZ && exec \"$0\" \"$@\""])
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
    // summary.json says why the run ended, for a sweep's table.
    let js = summary(&out);
    assert_eq!(js["stop"]["kind"], "write-failed", "{js}");
    let why = js["stop"]["detail"].as_str().unwrap();
    assert!(why.contains(&ck.display().to_string()) && why.contains("cannot be written"), "{why}");
    assert_eq!(js["stop_reason"].as_str(), Some(why));
    assert_eq!(js["converged"], false);
    assert!(js["iterations"].as_u64().unwrap() > 200, "the summary is of the resumed run: {js}");
    // Without the limit the run resumes from that checkpoint and converges.
    let st = run_command(&cfg, &out).arg("--resume").stdout(Stdio::null()).status().unwrap();
    assert_eq!(st.code(), Some(0));
}

/// `thinsheet` with the GPU backend as in `run_command`.
fn thinsheet() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_thinsheet"));
    c.env("WGPU_BACKEND", std::env::var("WGPU_BACKEND").unwrap_or_else(|_| "vulkan".into()));
    c
}

#[test]
fn a_run_whose_estimated_memory_exceeds_the_limit_is_refused_before_it_builds_anything() {
    let dir = tempfile::tempdir().unwrap();
    // 1,261 points: 2.4 MiB for lattice and model alone.
    let cfg = write_scene(dir.path(), "scene.toml", &dcone(20, 0.03, ""));
    let out = dir.path().join("out");
    let o = run_command(&cfg, &out).args(["--memory-limit", "1M"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("estimated peak memory") && err.contains("more than the --memory-limit of 1.0 MiB"), "{err}");
    assert!(!out.exists(), "a refused run must not create its output directory");
    let o = thinsheet().args(["eval", cfg.to_str().unwrap(), "--memory-limit", "1M"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("more than the --memory-limit of 1.0 MiB"), "{err}");
    let o = run_command(&cfg, &out).args(["--memory-limit", "lots"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));

    // A generous limit runs, and summary.json has the estimate beside the measured peak.
    let st = run_command(&cfg, &out)
        .args(["--method", "fire", "--memory-limit", "8G", "--max-iters", "30"])
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(3));
    let js = summary(&out);
    let est = &js["memory_estimate"];
    let bytes = |k: &str| est[k].as_u64().unwrap_or_else(|| panic!("memory_estimate.{k}: {est}"));
    assert_eq!(bytes("lattice_model_bytes"), 1261 * thinsheet::config::BYTES_PER_POINT);
    assert_eq!(bytes("solver_factor_bytes"), 0, "FIRE has no factor");
    assert!(bytes("certificate_factor_bytes") > 0);
    assert_eq!(bytes("total_bytes"), bytes("lattice_model_bytes") + bytes("certificate_factor_bytes"));
    assert!(js["peak_memory_bytes"].as_u64().unwrap() > 0);
    // A limit that holds the relaxation but not the certificate's factor drops the certificate.
    let st = run_command(&cfg, &out)
        .args(["--method", "fire", "--memory-limit", "10M", "--max-iters", "30"])
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(3));
    let est = &summary(&out)["memory_estimate"];
    assert_eq!(est["certificate_factor_bytes"], 0, "{est}");
}

#[test]
fn summary_json_records_whether_the_analysis_of_the_final_state_succeeded() {
    let dir = tempfile::tempdir().unwrap();
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let analysis = |out: &Path| {
        let js = summary(out);
        (js["analysis"]["status"].as_str().unwrap().to_string(), js["analysis"]["reason"].as_str().map(String::from))
    };
    // The small d-cone (1,261 points) analyzes, also when stopped on a limit.
    let ok = dir.path().join("ok");
    let st = run_command(&configs.join("dcone.toml"), &ok)
        .args(["--method", "fire", "--max-iters", "100"])
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(3));
    assert_eq!(analysis(&ok), ("ok".to_string(), None));
    assert!(ok.join("rim.json").exists() && ok.join("profile.csv").exists());
    // Six rings: no triangle in the 0.05-rad profile sector. The run still exits with the
    // relaxation's status (3), says why on the terminal, and records it.
    let coarse = dir.path().join("coarse");
    let cfg = write_scene(dir.path(), "coarse.toml", &dcone(6, 0.03, ""));
    let o = run_command(&cfg, &coarse).args(["--method", "fire", "--max-iters", "60"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let (status, reason) = analysis(&coarse);
    let reason = reason.unwrap_or_default();
    assert_eq!(status, "failed");
    assert!(reason.contains("triangles in a profile sector"), "{reason}");
    assert!(err.contains(&format!("analysis failed: {reason}")), "{err}");
    assert!(!coarse.join("rim.json").exists());
    // A scene without a container has no rim to analyze.
    let plate = dir.path().join("plate");
    let st = run_command(&configs.join("plate.toml"), &plate)
        .args(["--method", "fire", "--max-iters", "20"])
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(3));
    let (status, reason) = analysis(&plate);
    assert_eq!(status, "skipped");
    assert!(reason.unwrap_or_default().contains("no container"));
}

#[test]
fn analyze_exits_1_when_it_cannot_produce_the_observables_and_2_on_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dcone.toml");
    assert_eq!(
        run_command(&cfg, &out).args(["--method", "fire", "--max-iters", "100"]).status().unwrap().code(),
        Some(3)
    );
    let analyze = |dir: &Path, args: &[&str]| {
        let o = thinsheet().arg("analyze").arg(dir).args(args).output().unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    assert_eq!(analyze(&out, &[]).0, Some(0));
    // A valid sector too narrow for the lattice: the observables cannot be extracted.
    let (code, err) = analyze(&out, &["--sector-width", "1e-4"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("analysis failed: only 0 triangles in a profile sector"), "{err}");
    // Bad input: an option out of range, a directory that is no run's, a damaged summary.
    let (code, err) = analyze(&out, &["--sector-width", "5"]);
    assert_eq!((code, err.contains("--sector-width")), (Some(2), true), "{err}");
    let (code, err) = analyze(dir.path(), &[]);
    assert_eq!((code, err.contains("not a run directory")), (Some(2), true), "{err}");
    assert!(!dir.path().join(".lock").exists(), "analyze locked a directory that is no run's");
    std::fs::write(out.join("summary.json"), "{").unwrap();
    let (code, err) = analyze(&out, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains(&out.join("summary.json").display().to_string()), "{err}");
}
