//! The smaller commands and the run's limits, through the binary: `theory ccone` (its
//! numbers against the library's solution, bad input exits 2), `lattice` (a .vtu that reads
//! back with the scene's points), `eval --json` of the initial state and `--state` of a
//! run's output, `run --start` with a state of another lattice, a checkpoint from another
//! method or with a bad magic, and the `max_evals`, `max_seconds` and `checkpoint_seconds`
//! limits. (Truncated and bit-flipped checkpoints, another scene's checkpoint and the kill
//! tests: tests/run_directory.rs and tests/minimize.rs.)

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn thinsheet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_thinsheet"))
}

fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `thinsheet resolution SCENE --levels LEVELS --quiet [EXTRA]` into `out`, which must
/// succeed; its resolution.json.
fn resolution_report(scene: &Path, out: &Path, levels: &str, extra: &[&str]) -> serde_json::Value {
    let o = thinsheet()
        .args(["resolution", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--levels", levels, "--quiet"])
        .args(extra)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(out.join("resolution.json")).unwrap()).unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn theory_ccone_prints_the_librarys_profile_and_peak() {
    use thinsheet::analysis::ccone_theory::{CconeParams, CconeSolution};
    let o = thinsheet().args(["theory", "ccone", "--h", "0.01", "--force", "2e-6"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = String::from_utf8(o.stdout.clone()).unwrap();
    let rows: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let (r, c) = l.split_once(',').unwrap();
            (r.parse().unwrap(), c.parse().unwrap())
        })
        .collect();
    assert_eq!(csv.lines().next(), Some("r,c_rr"));
    assert_eq!(rows.len(), 801, "801 samples around the rim");
    // The same solution through the library (tested against the ODE and §IV elsewhere):
    // the CLI must print its values, to the digits it prints (`{:e}` is round-trip exact).
    let p =
        CconeParams { thickness: 0.01, rim_radius: 1.0, young: 1.0, poisson: 0.3, theta0: 10f64.atan(), force: 2e-6 };
    let sol = CconeSolution::new(&p).unwrap();
    for &(r, c) in rows.iter().step_by(50) {
        let want = sol.crr(r);
        assert_eq!(c, want, "C_rr({r}) printed {c:e}, the library gives {want:e}");
    }
    let pk = sol.rim_peak().unwrap();
    let printed_max = rows.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    assert!(
        (printed_max - pk.crr_peak.abs()).abs() <= 0.01 * pk.crr_peak.abs(),
        "sampled peak {printed_max:e} vs {:e}",
        pk.crr_peak
    );
    assert!(stderr(&o).contains(&format!("C_rr peak {:.6e}", pk.crr_peak)), "{}", stderr(&o));
}

#[test]
fn theory_ccone_refuses_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let disk = write_scene(dir.path(), "disk.toml", &dcone(6, 0.03, ""));
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--h", "0.01"], "--force"),
        (vec!["--force", "1e-6"], "--h"),
        (vec!["--config", disk.to_str().unwrap(), "--force", "1e-6"], "lattice.kind"),
        (vec!["--h=-0.01", "--force", "1e-6"], "--h: must be > 0"),
        (vec!["--h", "nan", "--force", "1e-6"], "--h: must be finite"),
        // Each error in the words of the flags, not of the library's parameters.
        (vec!["--h", "0.01", "--force", "0"], "--force: must be > 0"),
        (vec!["--h", "0.01", "--force=-1e-6"], "--force: must be > 0"),
        (vec!["--h", "0.01", "--force", "1e-6", "--poisson", "0.6"], "--poisson"),
        (vec!["--h", "0.01", "--force", "1e-6", "--half-angle-deg", "90"], "--half-angle-deg"),
    ];
    for (args, names) in cases {
        let o = thinsheet().args(["theory", "ccone"]).args(&args).output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(names) && !err.contains("panicked"), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}: printed a profile");
    }
}

#[test]
fn an_auto_lattice_is_the_papers_at_866_follows_the_thickness_and_refuses_fixed_rings() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("configs/dcone-auto.toml").unwrap();
    let f = dir.path().join("lattice.vtu");
    let lattice = |name: &str, text: &str| {
        let cfg = write_scene(dir.path(), name, text);
        thinsheet().args(["lattice", cfg.to_str().unwrap(), "--out", f.to_str().unwrap()]).output().unwrap()
    };
    // At R/h = 866 and 5.8 spacings per b: the paper's 150 rings.
    let o = lattice("auto.toml", &text);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(out.contains("67951 points") && out.contains("= 5.8 rim spacings"), "{out}");
    // Four times thinner: b halves, the lattice follows with about four times the points.
    let thin = text.replace("thickness = 0.0011547005383792516", "thickness = 0.00028867513459481287");
    let o = lattice("thin.toml", &thin);
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let points: usize = out.split(": ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!((3.5 * 67951.0..4.3 * 67951.0).contains(&(points as f64)) && out.contains("= 5.8 rim spacings"), "{out}");
    // Rings and resolve together, resolve without a container: exit 2 naming the field.
    for (name, bad, field) in [
        ("rings.toml", text.replace("side = 1.77", "side = 1.77\nrings = 100"), "lattice.rings"),
        ("nocontainer.toml", text.replace("[container]\nradius = 1.0\n", ""), "lattice.resolve"),
        (
            "zero.toml",
            text.replace("rim_spacings_per_b = 5.8", "rim_spacings_per_b = 0"),
            "lattice.resolve.rim_spacings_per_b",
        ),
    ] {
        let o = lattice(name, &bad);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(name) && stderr(&o).contains(field), "{name}: {}", stderr(&o));
    }
}

#[test]
fn lattice_writes_a_vtu_with_the_scenes_points() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("lattice.vtu");
    let o = thinsheet().args(["lattice", "configs/dcone.toml", "--out", f.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("1261 points"));
    let s = thinsheet::scene::Scene::build(&thinsheet::config::SceneConfig::small_dcone()).unwrap();
    let vtu = thinsheet::io::vtu::read_vtu(&f).unwrap();
    assert_eq!(vtu.points.len(), 1261);
    assert_eq!(vtu.points.len(), s.model.n_points);
    let initial: Vec<f64> = vtu.points.iter().flatten().copied().collect();
    assert_eq!(initial, s.initial, "the lattice file holds the initial positions");
}

fn eval_json(args: &[&str]) -> serde_json::Value {
    let o = thinsheet().arg("eval").args(args).arg("--json").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("eval --json: {e}"))
}

#[test]
fn eval_json_of_the_initial_state_and_of_a_runs_state() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_scene(dir.path(), "scene.toml", &dcone(8, 0.03, ""));
    // The initial state: the library's evaluation, term by term.
    let v = eval_json(&[cfg.to_str().unwrap()]);
    let s = scene(&dcone(8, 0.03, ""));
    let (e, _) = eval(&s.model, &s.initial);
    assert_eq!(v["n_points"].as_u64(), Some(s.model.n_points as u64));
    assert_eq!(v["state"], "initial");
    for (k, want) in
        [("stretching", e.energy.stretching), ("bending_mean", e.energy.bending_mean), ("total", e.energy.total())]
    {
        assert_eq!(v["energy"][k].as_f64(), Some(want), "energy.{k}");
    }
    // A converged run's state.vtu: eval finds the run's energy and forces below its tolerance.
    let out = dir.path().join("out");
    let st = run_command(&cfg, &out).args(["--method", "lbfgs", "--preconditioner", "gauss-newton"]).status().unwrap();
    assert_eq!(st.code(), Some(0));
    let sm = summary(&out);
    let state = out.join("state.vtu");
    let v = eval_json(&[cfg.to_str().unwrap(), "--state", state.to_str().unwrap()]);
    assert_eq!(v["state"], state.display().to_string());
    let (got, want) = (v["energy"]["total"].as_f64().unwrap(), sm["energy_total"].as_f64().unwrap());
    assert!((got - want).abs() <= 1e-12 * want.abs(), "eval {got:e} vs run {want:e}");
    let g = v["gradient_max_norm"].as_f64().unwrap();
    assert!(g > 0.0 && g <= sm["max_force_tol"].as_f64().unwrap(), "max |∇E| {g:e} at a converged state");
}

/// A state relaxed on a coarser lattice of the same sheet starts a finer one: its
/// displacement is interpolated (the coarse points, which are fine points of a uniform
/// lattice, keep their positions exactly), and the run converges to the cold run's minimum.
#[test]
fn a_state_of_a_coarser_lattice_starts_a_finer_one_interpolated() {
    let dir = tempfile::tempdir().unwrap();
    let (coarse, fine) = (
        write_scene(dir.path(), "coarse.toml", &dcone(6, 0.08, "")),
        write_scene(dir.path(), "fine.toml", &dcone(12, 0.08, "")),
    );
    let gn = ["--method", "lbfgs", "--preconditioner", "gauss-newton"];
    let (c_out, cold, warm) = (dir.path().join("coarse"), dir.path().join("cold"), dir.path().join("warm"));
    for (cfg, out) in [(&coarse, &c_out), (&fine, &cold)] {
        assert_eq!(run_command(cfg, out).args(gn).status().unwrap().code(), Some(0));
    }
    let state = c_out.join("state.vtu");
    let o = run_command(&fine, &warm).args(gn).args(["--start", state.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (c, w) = (summary(&cold), summary(&warm));
    let (ec, ew) = (c["energy_total"].as_f64().unwrap(), w["energy_total"].as_f64().unwrap());
    assert!((ec - ew).abs() <= 1e-9 * ec.abs(), "from the coarse state {ew:e}, cold {ec:e}");
    // The interpolation itself: a coarse point (I, J) is the fine point (2I, 2J).
    let fine_scene = scene(&dcone(12, 0.08, ""));
    let start = thinsheet::io::state::read_start(&state, &fine_scene.lattice).unwrap();
    assert_eq!(start.interpolated_from, Some(scene(&dcone(6, 0.08, "")).model.n_points));
    let d = thinsheet::io::vtu::read_vtu(&state).unwrap();
    let mut matched = 0;
    let (_, rest) = d.point_field("rest_position").unwrap();
    for (k, p) in d.points.iter().enumerate() {
        let r = [rest[3 * k], rest[3 * k + 1]];
        if let Some(v) = fine_scene.lattice.rest.iter().position(|q| (q[0] - r[0]).hypot(q[1] - r[1]) < 1e-12) {
            for a in 0..3 {
                assert!((start.x[3 * v + a] - p[a]).abs() < 1e-12, "coarse point {k} moved in the transfer");
            }
            matched += 1;
        }
    }
    assert_eq!(matched, d.points.len(), "every coarse point is a fine point");
}

/// A state file of another lattice that cannot be interpolated onto the scene's is refused
/// (exit 2) naming the file and the field: one without rest positions, one of a smaller
/// sheet, and any other lattice's state for a cone (whose material plane differs).
#[test]
fn a_start_or_eval_state_that_cannot_be_interpolated_is_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small.vtu");
    let st = thinsheet().args(["lattice", "configs/plate.toml", "--out", small.to_str().unwrap()]).output().unwrap();
    assert_eq!(st.status.code(), Some(0));
    let bare = dir.path().join("bare.vtu");
    let d = thinsheet::io::vtu::read_vtu(&small).unwrap();
    thinsheet::io::vtu::write_vtu(&bare, &d.points, &d.triangles, &[], &[]).unwrap();
    let dcone_cfg = write_scene(dir.path(), "scene.toml", &dcone(8, 0.03, ""));
    let cone_cfg = write_scene(dir.path(), "cone.toml", &ccone(8, 0.03, 1e-5));
    for (cfg, state, field, why) in [
        (&dcone_cfg, &small, "rest_position", "does not cover"),
        (&dcone_cfg, &bare, "rest_position", "without rest positions"),
        (&cone_cfg, &small, "Points", "cone"),
    ] {
        let out = dir.path().join("out");
        let o = run_command(cfg, &out).args(["--start", state.to_str().unwrap()]).output().unwrap();
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(&state.display().to_string()) && err.contains(field) && err.contains(why), "{err}");
        assert!(!out.join("summary.json").exists(), "nothing was run");
        let o = thinsheet().args(["eval", cfg.to_str().unwrap(), "--state", state.to_str().unwrap()]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    }
}

#[test]
fn a_checkpoint_from_another_method_or_with_a_bad_magic_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_scene(dir.path(), "scene.toml", &dcone(6, 0.03, ""));
    let out = dir.path().join("out");
    let st = run_command(&cfg, &out).args(["--method", "fire", "--max-iters", "50"]).status().unwrap();
    assert_eq!(st.code(), Some(3));
    let ck = out.join("checkpoint.bin");
    let o = run_command(&cfg, &out).args(["--method", "lbfgs", "--resume"]).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&ck.display().to_string()) && err.contains("method `fire`"), "{err}");
    let mut bytes = std::fs::read(&ck).unwrap();
    bytes[..9].copy_from_slice(b"NOTACKPT!");
    std::fs::write(&ck, &bytes).unwrap();
    let o = run_command(&cfg, &out).args(["--method", "fire", "--resume"]).output().unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&ck.display().to_string()) && err.contains("bad magic"), "{err}");
}

/// A 20-ring d-cone with FIRE takes thousands of iterations (tens of seconds): long enough
/// for every limit below to end it first.
fn slow_scene(dir: &Path, solver: &str) -> PathBuf {
    write_scene(dir, "slow.toml", &format!("{}\n[solver]\nmethod = \"fire\"\n{solver}\n", dcone(20, 0.01, "")))
}

fn stop(out: &Path) -> (String, serde_json::Value) {
    let s = summary(out);
    (s["stop"]["kind"].as_str().unwrap().to_string(), s)
}

#[test]
fn max_evals_and_max_seconds_stop_a_run_with_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("evals");
    let st = run_command(&slow_scene(dir.path(), "max_evals = 40"), &out).status().unwrap();
    assert_eq!(st.code(), Some(3));
    let (kind, s) = stop(&out);
    assert_eq!(kind, "evaluation-limit", "{s}");
    // FIRE evaluates once per iteration (plus the initial evaluation): the limit is checked
    // after each iteration, so the run stops exactly at it.
    assert_eq!(s["evaluations"].as_u64(), Some(40), "{s}");
    assert_eq!(s["converged"], false);

    let out = dir.path().join("seconds");
    let t0 = Instant::now();
    let st = run_command(&slow_scene(dir.path(), "max_seconds = 1.0"), &out).status().unwrap();
    let wall = t0.elapsed().as_secs_f64();
    assert_eq!(st.code(), Some(3));
    let (kind, s) = stop(&out);
    assert_eq!(kind, "time-limit", "{s}");
    // Checked after every batch (convergence.csv has a row per batch): the run stops at
    // the first check past the limit, whatever the load on the machine.
    let csv = std::fs::read_to_string(out.join("convergence.csv")).unwrap();
    let t: Vec<f64> = csv.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    let (last, before) = (t[t.len() - 1], t[..t.len() - 1].iter().cloned().fold(0.0, f64::max));
    assert!(before < 1.0 && last >= 1.0, "stopped at {last} s, the check before at {before} s, of a 1 s limit");
    let wall_s = s["wall_seconds"].as_f64().unwrap();
    assert!((wall_s - last).abs() < 0.05, "summary {wall_s} s, last check {last} s");
    assert!(wall < 20.0, "the process took {wall} s");
}

/// Whether a checkpoint appears within `within` while the run is still going; the run is
/// then killed (it is not needed further).
fn checkpoint_appears_while_running(cfg: &Path, out: &Path, within: Duration) -> bool {
    let mut child = run_command(cfg, out).stdout(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    let mut seen = false;
    while t0.elapsed() < within && child.try_wait().unwrap().is_none() {
        if out.join("checkpoint.bin").exists() {
            seen = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let alive = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().unwrap();
    assert!(alive || seen, "the run ended before the test could watch it");
    seen
}

#[test]
fn checkpoint_seconds_writes_checkpoints_by_time_alone() {
    let dir = tempfile::tempdir().unwrap();
    // Iteration-driven checkpoints off in effect (one per 10⁹ iterations): only the clock
    // can write one while the run goes on.
    let timed = slow_scene(dir.path(), "checkpoint_iters = 1000000000\ncheckpoint_seconds = 0.5");
    assert!(
        checkpoint_appears_while_running(&timed, &dir.path().join("timed"), Duration::from_secs(8)),
        "no checkpoint within 8 s at checkpoint_seconds = 0.5"
    );
    let never = slow_scene(dir.path(), "checkpoint_iters = 1000000000\ncheckpoint_seconds = 1e6");
    assert!(
        !checkpoint_appears_while_running(&never, &dir.path().join("never"), Duration::from_secs(3)),
        "a checkpoint appeared although neither limit was due"
    );
}

#[test]
fn resolution_relaxes_two_lattices_and_reports_how_far_the_observables_move() {
    // The small d-cone (R/h = 33) on its 20 rings and refined to 28 (on 14 rings it has no
    // rim values at all: "cannot tell").
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("res");
    let rep = resolution_report(Path::new("configs/dcone.toml"), &out, "1,1.41", &[]);
    let levels = rep["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 2);
    assert_eq!((levels[0]["rings"].as_u64(), levels[1]["rings"].as_u64()), (Some(20), Some(28)));
    assert!(levels.iter().all(|l| l["converged"] == true));
    // The finest level is the reference; the coarser one differs (the default lattice is
    // 1–45% from its refinement in energy, README "Speed against accuracy").
    assert!(levels[1]["change"].as_array().unwrap().iter().all(|c| c.as_f64() == Some(0.0)));
    let de = levels[0]["change"][0].as_f64().unwrap();
    assert!(de > 1e-3 && de < 1.0, "energy change {de}");
    let rc = rep["ratio_change"].as_f64().unwrap();
    assert_eq!(rep["resolved"].as_bool(), Some(rc <= 0.02));
    assert!(levels[1]["b_over_spacing"].as_f64().unwrap() > 1.0);
    let md = std::fs::read_to_string(out.join("resolution.md")).unwrap();
    assert!(md.contains("| 28 |") && md.contains("criterion 2%"), "{md}");
    assert!(rep.get("extrapolation").is_none() && !md.contains("Extrapolated"), "two levels extrapolate nothing");
    // This sheet stays axisymmetric (no buckled region): no back of the ring to average.
    assert!(levels.iter().all(|l| l["back_ratio"].is_null() && l["back_sectors"] == 0), "{rep}");
    assert_eq!(rep["back_resolved"].as_bool(), Some(false));
    assert!(md.contains("the back sectors' mean: cannot tell"), "{md}");
    // Under the nominal deflection the wall's stand-off shrinks with the spacing: each level
    // stands deeper than ε = 0.1 above the ring's reaction, the coarser one deeper, and the
    // report says that part of the change is the cushion's.
    let eff: Vec<f64> = levels.iter().map(|l| l["effective_deflection"].as_f64().unwrap()).collect();
    assert!(eff[0] > eff[1] && eff[1] > 0.1, "effective deflections {eff:?}");
    let note = rep["cushion_note"].as_str().expect("a cushion note under a nominal deflection");
    assert!(note.contains("hold = \"effective\""), "{note}");
    assert!(md.contains("Note: the effective deflection moved"), "{md}");
    // Held at the effective deflection, both levels stand 0.1 above the reaction and no note.
    let held = write_scene(
        dir.path(),
        "held.toml",
        &std::fs::read_to_string("configs/dcone.toml")
            .unwrap()
            .replace("deflection = 0.1\n", "deflection = 0.1\nhold = \"effective\"\n"),
    );
    let rep = resolution_report(&held, &dir.path().join("res-held"), "1,1.41", &[]);
    for l in rep["levels"].as_array().unwrap() {
        let e = l["effective_deflection"].as_f64().unwrap();
        assert!((e - 0.1).abs() <= 1e-4 * 0.1 * 1.01, "held effective deflection {e}");
    }
    assert!(rep.get("cushion_note").is_none(), "{rep}");
    // Factors must be positive.
    let bad = thinsheet()
        .args(["resolution", "configs/dcone.toml", "--out", out.to_str().unwrap(), "--levels", "0,1"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    assert!(stderr(&bad).contains("--levels"), "{}", stderr(&bad));
}

/// A buckled sheet's check reads the back of the ring too: the mean ratio of the 17 sectors
/// facing away from the fold (every 7.5°), its change and its own verdict beside the one
/// sector's (which carries the lattice's phase, README).
#[test]
fn resolution_of_a_buckled_sheet_reports_the_back_sectors_mean() {
    let dir = tempfile::tempdir().unwrap();
    // The small d-cone at R/h = 100 from a one-fold start, on 20, 28 and 40 rings (6 s).
    let text = std::fs::read_to_string("configs/dcone.toml")
        .unwrap()
        .replace("thickness = 0.03", "thickness = 0.01")
        .replace("perturb = 0.01", "perturb = 0.01\nfold = 0.2");
    let scene = write_scene(dir.path(), "fold.toml", &text);
    let out = dir.path().join("res");
    let rep = resolution_report(&scene, &out, "1,1.41,2", &["--chain"]);
    let levels = rep["levels"].as_array().unwrap();
    let back: Vec<f64> = levels.iter().map(|l| l["back_ratio"].as_f64().unwrap()).collect();
    assert!(levels.iter().all(|l| l["back_sectors"] == 17), "{rep}");
    assert!(back.iter().all(|b| (0.3..10.0).contains(b)), "back ratios {back:?}");
    let change = rep["back_ratio_change"].as_f64().unwrap();
    assert!((change - ((back[1] - back[2]) / back[2]).abs()).abs() < 1e-12);
    assert_eq!(rep["back_resolved"].as_bool(), Some(change <= 0.02));
    // One sector and the mean of seventeen are different readings of the same rim.
    assert_ne!(rep["back_ratio_change"], rep["ratio_change"]);
    let md = std::fs::read_to_string(out.join("resolution.md")).unwrap();
    assert!(md.contains(" (17) (") && md.contains("the back sectors' mean: "), "{md}");
    // Three levels: each observable extrapolated from them, or said not to converge.
    let ex = rep["extrapolation"].as_array().expect("an extrapolation with three levels");
    let names: Vec<&str> = ex.iter().map(|e| e["observable"].as_str().unwrap()).collect();
    assert_eq!(names, ["energy", "ratio", "c_rr", "width_b", "back_ratio"]);
    for (k, e) in ex.iter().enumerate() {
        let last = if k < 4 { levels[1]["change"][k].as_f64() } else { levels[1]["back_ratio_change"].as_f64() };
        assert!((e["last_change"].as_f64().unwrap() - last.unwrap()).abs() < 1e-12, "{e}");
        match e["behaviour"].as_str().unwrap() {
            "converging" => assert!(e["order"].as_f64().unwrap() > 0.0 && e["gci_fine"].as_f64().unwrap() > 0.0, "{e}"),
            "oscillating" | "not_shrinking" => assert!(e["order"].is_null() && e["extrapolated"].is_null(), "{e}"),
            "slow" => assert!(e["order"].as_f64().unwrap() < 0.5 && e["extrapolated"].is_null(), "{e}"),
            other => panic!("{other}: every level has every value here"),
        }
    }
    assert!(md.contains("Extrapolated from the three finest levels"), "{md}");
}

/// `resolution --chain`: the finer level starts from the coarser one's relaxed state
/// (interpolated) and reaches the cold start's minimum (the small d-cone is axisymmetric, one
/// minimum); a cone's lattices cannot pass a state between them (exit 2, naming --chain).
#[test]
fn resolution_chain_starts_each_level_from_the_one_before() {
    let dir = tempfile::tempdir().unwrap();
    let report = |out: &Path, extra: &[&str]| resolution_report(Path::new("configs/dcone.toml"), out, "1,1.41", extra);
    let (cold, chained) = (report(&dir.path().join("cold"), &[]), report(&dir.path().join("chain"), &["--chain"]));
    assert_eq!((cold["chained"].as_bool(), chained["chained"].as_bool()), (Some(false), Some(true)));
    let energy = |r: &serde_json::Value, k: usize| r["levels"][k]["observables"]["energy"].as_f64().unwrap();
    // The coarsest level starts cold either way: the same bits.
    assert_eq!(energy(&cold, 0), energy(&chained, 0));
    let (ec, ew) = (energy(&cold, 1), energy(&chained, 1));
    assert!((ec - ew).abs() <= 1e-8 * ec, "finer level: chained {ew:e}, cold {ec:e}");
    assert_eq!(chained["levels"][1]["converged"].as_bool(), Some(true));
    let md = std::fs::read_to_string(dir.path().join("chain/resolution.md")).unwrap();
    assert!(md.contains("started from the one before it"), "{md}");
    let cone = write_scene(dir.path(), "cone.toml", &ccone(8, 0.03, 1e-5));
    let o =
        thinsheet().args(["resolution", cone.to_str().unwrap(), "--out", "/nonexistent", "--chain"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--chain") && stderr(&o).contains("cone"), "{}", stderr(&o));
}

/// Each level of a check is a run directory (DIR/rings-N/, with its state and checkpoint),
/// so a long check survives being stopped: a chained check whose coarse level runs out of
/// time stops there (exit 3, naming --resume) before any finer level starts from the
/// unrelaxed state, and `--resume` goes on from the checkpoints to the report an
/// uninterrupted check writes, bit for bit.
#[test]
fn a_stopped_resolution_check_resumes_to_the_uninterrupted_report() {
    let dir = tempfile::tempdir().unwrap();
    let check = |scene: &Path, out: &Path, extra: &[&str]| {
        thinsheet()
            .args(["resolution", scene.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .args(["--levels", "1,1.41", "--chain", "--quiet"])
            .args(extra)
            .output()
            .unwrap()
    };
    let read = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("resolution.json")).unwrap()).unwrap()
    };
    let scene = Path::new("configs/dcone.toml");
    let whole = dir.path().join("whole");
    let o = check(scene, &whole, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(whole.join("rings-20/state.vtu").exists() && whole.join("rings-28/summary.json").exists());
    // Cut by the clock (its coarse level takes about 0.5 s here): wherever the cut falls, a
    // resumed run goes on bit for bit from its last checkpoint.
    let out = dir.path().join("resumed");
    let o = check(scene, &out, &["--max-seconds", "0.02"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume") && stderr(&o).contains("20 rings"), "{}", stderr(&o));
    assert!(out.join("rings-20/checkpoint.bin").exists());
    assert!(!out.join("rings-28").exists(), "the finer level started from an unrelaxed state");
    let o = check(scene, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (a, b) = (read(&whole), read(&out));
    for k in 0..2 {
        let (la, lb) = (&a["levels"][k], &b["levels"][k]);
        assert_eq!(la["iterations"], lb["iterations"], "level {k}");
        assert_eq!(la["observables"], lb["observables"], "level {k}: the resumed observables differ");
    }
}

#[test]
fn numbers_that_would_panic_hang_or_write_nan_are_refused_before_any_work() {
    // Found by an audit (2026-12-21): `bench --rings 0` panicked, `--starts 10⁹`,
    // `analyze --sectors 10⁸` and `bench --seconds inf` ran on without end, a bad
    // `--perturb` was refused only after the whole relaxation, and one-level resolution
    // checks and degenerate states wrote NaN with exit 0. Each now exits 2 naming the
    // option, and no run begins (no state.vtu).
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_scene(dir.path(), "d.toml", &dcone(6, 0.03, ""));
    let c = cfg.to_str().unwrap();
    let out = dir.path().join("never");
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &str); 15] = [
        (&["bench", "--rings", "0"], "--rings 0: lattice.rings"),
        // h = R/2 is no thin sheet: refused before the map's first run, not in its column.
        (&["frontier", "--out", o, "--map-r-over-h", "33,2"], "--map-r-over-h 2: material.thickness"),
        (&["bench", "--rings", "5", "--seconds", "inf"], "--seconds"),
        (&["bench", "--converge", "1e-12"], "--converge"),
        (&["bench", "--preconditioners", "--r-over-h", "0.001"], "--r-over-h"),
        (&["run", c, "--out", o, "--starts", "1000000000"], "--starts"),
        (&["run", c, "--out", o, "--perturb=-0.1"], "--perturb"),
        (&["run", c, "--out", o, "--method", "fire", "--preconditioner", "multigrid"], "--preconditioner multigrid"),
        (&["analyze", o, "--sectors", "100000000"], "--sectors"),
        (&["resolution", c, "--out", o, "--levels", "0.01"], "two lattices"),
        // Options that another one makes meaningless, once ignored without a word.
        (&["run", c, "--out", o, "--no-certify", "--escape", "5"], "--no-certify"),
        (&["run", c, "--out", o, "--precision", "f32"], "--precision f32"),
        (&["run", c, "--out", o, "--adapter", "foo"], "--backend gpu"),
        (&["bench", "--numeric"], "--orderings"),
        (&["theory", "ccone", "--config", c, "--h", "0.5", "--force", "1e-6"], "cannot be used with"),
    ];
    for (args, what) in cases {
        let r = thinsheet().args(args).output().unwrap();
        let err = stderr(&r);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(what) && !err.contains("panicked"), "{args:?}: {err}");
        assert!(!out.join("state.vtu").exists(), "{args:?} ran");
    }
    // A run directory whose state collapsed to a point: `analyze` refuses it, naming the
    // file, and leaves no NaN in rim.json or profile.csv.
    let run = dir.path().join("run");
    let fine = write_scene(dir.path(), "f.toml", &dcone(20, 0.03, ""));
    let st = run_command(&fine, &run).args(["--max-iters", "2"]).status().unwrap();
    assert_eq!(st.code(), Some(3));
    // The state's points (the ascii Points array) all moved to the origin, as another tool
    // might write them; thinsheet itself refuses to write such a state.
    let path = run.join("state.vtu");
    let vtu = std::fs::read_to_string(&path).unwrap();
    let points = vtu.find("<Points>").unwrap();
    let start = points + vtu[points..].find('>').unwrap() + 1;
    let start = start + vtu[start..].find('>').unwrap() + 1;
    let end = start + vtu[start..].find("</DataArray>").unwrap();
    let n = vtu[start..end].split_whitespace().count() / 3;
    std::fs::write(&path, format!("{}{}{}", &vtu[..start], "0 0 0\n".repeat(n), &vtu[end..])).unwrap();
    let r = thinsheet().args(["analyze", run.to_str().unwrap()]).output().unwrap();
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("state.vtu") && err.contains("degenerate"), "{err}");
    // The same file as a start, with one point far off the sheet (10¹⁵⁴ R: its energy
    // overflows): refused naming the file, not reported as a divergence.
    let mut xyz: Vec<String> = vtu[start..end].split_whitespace().map(str::to_string).collect();
    xyz[5] = "1e154".into(); // point 1's height (point 0, the centre, is held)
    let far = format!("{}{}\n{}", &vtu[..start], xyz.join(" "), &vtu[end..]);
    let far_path = dir.path().join("far.vtu");
    std::fs::write(&far_path, far).unwrap();
    let r = run_command(&fine, &dir.path().join("far")).args(["--start", far_path.to_str().unwrap()]).output().unwrap();
    let err = stderr(&r);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("far.vtu") && err.contains("not finite"), "{err}");
    let profile = std::fs::read_to_string(run.join("profile.csv")).unwrap();
    assert!(!profile.to_lowercase().contains("nan"), "{profile}");
    let rim: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("rim.json")).unwrap()).unwrap();
    for k in ["c_rr_rim", "c_tt_rim", "ratio"] {
        assert!(rim[k].as_f64().is_some_and(f64::is_finite), "rim.json {k}: {}", rim[k]);
    }
}

#[test]
fn a_run_resumed_past_its_iteration_limit_stops_where_it_stands() {
    // A scheduler that resubmits a job stopped by its limit must not move it: before
    // 2026-12-21 each such resume made one more iteration.
    let dir = tempfile::tempdir().unwrap();
    let cfg = write_scene(dir.path(), "d.toml", &dcone(6, 0.03, ""));
    let out = dir.path().join("out");
    let st = run_command(&cfg, &out).args(["--max-iters", "8"]).status().unwrap();
    assert_eq!(st.code(), Some(3));
    let state = std::fs::read(out.join("state.vtu")).unwrap();
    let st = run_command(&cfg, &out).args(["--max-iters", "2", "--resume"]).status().unwrap();
    assert_eq!(st.code(), Some(3), "still stopped on its limit");
    assert_eq!(summary(&out)["iterations"], 8);
    assert_eq!(std::fs::read(out.join("state.vtu")).unwrap(), state, "the state did not move");
    let st = run_command(&cfg, &out).args(["--max-iters", "12", "--resume"]).status().unwrap();
    assert_eq!(st.code(), Some(3));
    assert_eq!(summary(&out)["iterations"], 12, "a larger limit goes on");
}
