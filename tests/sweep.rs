//! `thinsheet sweep` and `thinsheet figures` on this machine: a shipped study with two jobs,
//! its table checked against the cases' own outputs, resume after SIGKILL bit for bit,
//! cases that stop on a limit kept as rows, and bad study files refused before anything runs.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn thinsheet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_thinsheet"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A case's scene run straight through with `thinsheet run` (no sweep, no kill, a cold
/// start) into `out`; its summary.
fn straight_run(case: &Path, out: &Path, flags: &[&str]) -> Value {
    let st = thinsheet()
        .args(["run", case.join("scene.toml").to_str().unwrap(), "--out", out.to_str().unwrap()])
        .args(["--quiet", "--no-certify"])
        .args(flags)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(0), "{}", String::from_utf8_lossy(&st.stderr));
    json(&out.join("summary.json"))
}

fn results(out: &Path) -> Vec<serde_json::Map<String, Value>> {
    serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap()
}

fn case_summary(out: &Path, row: &serde_json::Map<String, Value>) -> Value {
    let p = out.join("cases").join(row["dir"].as_str().unwrap()).join("summary.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A study file in `dir` over the shipped default scene.
fn study(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    let scene = root().join("configs/dcone.toml");
    std::fs::write(&p, format!("name = \"{name}\"\nscene = \"{}\"\n{body}", scene.display())).unwrap();
    p
}

#[test]
fn the_small_shipped_study_runs_with_two_jobs_and_its_table_matches_the_cases() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("small");
    let file = root().join("studies/dcone-small.toml");
    let st = thinsheet()
        .args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&st.stderr);
    assert_eq!(st.status.code(), Some(0), "{err}");
    let rows = results(&out);
    assert_eq!(rows.len(), 6, "three thicknesses × two deflections");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "header and six rows:\n{csv}");
    let mut r_over_h: Vec<f64> = rows.iter().map(|r| r["r_over_h"].as_f64().unwrap()).collect();
    r_over_h.dedup();
    assert_eq!(r_over_h.len(), 3);
    assert!((r_over_h[1] - (33.0f64 * 100.0).sqrt()).abs() < 1e-6, "log range midpoint: {r_over_h:?}");
    for r in &rows {
        assert_eq!(r["state"], "converged", "{r:?}");
        // The derived parameter set the thickness, the deflection parameter the held ε.
        let h = r["thickness"].as_f64().unwrap();
        assert!((h * r["r_over_h"].as_f64().unwrap() - 1.0).abs() < 1e-12, "{r:?}");
        assert!((r["deflection"].as_f64().unwrap() - r["loading.deflection"].as_f64().unwrap()).abs() < 1e-12);
        // The table reports what the case's own run wrote.
        let s = case_summary(&out, r);
        assert_eq!(r["iterations"], s["iterations"]);
        assert_eq!(r["energy_total"], s["energy_total"]);
        for k in ["ratio", "c_rr_rim", "width_b", "reaction_force", "sector_ratio_mean", "sector_ratio_std"] {
            assert!(r[k].as_f64().is_some_and(f64::is_finite), "{k} of {r:?}");
        }
        // [analysis] sectors = 6, less those that fall on a buckled region.
        assert!((3..=6).contains(&r["sectors"].as_u64().unwrap()), "{r:?}");
        assert_eq!(r["stability"], "minimum");
    }
    // Thinner sheets need a larger force for the same deflection (F_d ∝ κ/R grows slower than κ).
    let f = |i: usize| rows[i]["force"].as_f64().unwrap() / rows[i]["thickness"].as_f64().unwrap().powi(3);
    assert!(f(4) > f(2) && f(2) > f(0), "F_d/(κ/R) grows with R/h");
    for stem in [
        "fig3_ratio_vs_thickness",
        "fig4_ratio_vs_force",
        "fig5_profiles",
        "fig6_depth_vs_force",
        "fig7_width_vs_sqrt_hr",
        "force_vs_thickness",
        "lifted_width_vs_thickness",
    ] {
        for ext in ["svg", "png"] {
            let p = out.join("figures").join(format!("{stem}.{ext}"));
            assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{} missing", p.display());
        }
    }
    let fits: Value = serde_json::from_str(&std::fs::read_to_string(out.join("fits.json")).unwrap()).unwrap();
    let fig3: Vec<&Value> =
        fits["fits"].as_array().unwrap().iter().filter(|f| f["figure"] == "fig3_ratio_vs_thickness").collect();
    assert_eq!(fig3.len(), 2, "one fit per ε: {fits}");
    // Each ε's cases with a rim band of at least one spacing (the 1,261-point lattice does not
    // resolve the thinnest sheet's); the others are named as left out.
    let left_out = fits["left_out"].as_array().unwrap();
    for f in &fig3 {
        let eps = f["series"].as_str().unwrap().trim_start_matches("ε = ").parse::<f64>().unwrap();
        let with_band = rows
            .iter()
            .filter(|r| (r["deflection"].as_f64().unwrap() - eps).abs() < 1e-9)
            .filter(|r| r["b_over_spacing"].as_f64().unwrap() >= 1.0)
            .count();
        assert!(with_band >= 2, "ε {eps}: {with_band} cases with a rim band");
        assert_eq!(f["n"], with_band as u64, "{f}");
        // A standard error needs a third point.
        assert_eq!(f["slope_se"].as_f64().is_some_and(|e| e > 0.0), with_band >= 3, "{f}");
        assert!(f["paper_slope"].as_f64().is_some());
    }
    assert_eq!(fits["force_laws"].as_array().unwrap().len(), 2);
    let narrow = rows.iter().filter(|r| r["b_over_spacing"].as_f64().unwrap() < 1.0).count();
    assert_eq!(left_out.len(), narrow, "{left_out:?}");

    // Resuming a finished sweep runs nothing; a second sweep into the same OUT without
    // --resume, or with another study, is refused.
    let again = thinsheet()
        .args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"])
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&again.stderr).contains("6 finished already, 0 to run"));
    let twice = thinsheet().args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert_eq!(twice.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&twice.stderr).contains("already holds a study; pass --resume"));
    let other = study(dir.path(), "dcone-small", "[[vary]]\nfield = \"r_over_h\"\nvalues = [40]\n");
    let changed = thinsheet()
        .args(["sweep", other.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"])
        .output()
        .unwrap();
    assert_eq!(changed.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&changed.stderr).contains("holds a different study"),
        "{}",
        String::from_utf8_lossy(&changed.stderr)
    );
    // `figures` redraws from the table alone.
    std::fs::remove_dir_all(out.join("figures")).unwrap();
    let fig = thinsheet().args(["figures", out.to_str().unwrap()]).output().unwrap();
    assert_eq!(fig.status.code(), Some(0));
    assert!(out.join("figures/fig3_ratio_vs_thickness.png").exists());
}

fn wait_for(what: &str, limit: Duration, mut ready: impl FnMut() -> bool) {
    let t = Instant::now();
    while !ready() {
        assert!(t.elapsed() < limit, "waited {limit:?} for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_sweep_killed_mid_case_resumes_to_the_results_of_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("killed");
    // FIRE with a checkpoint every 100 iterations: case 1 is killed between checkpoints.
    let file = study(
        dir.path(),
        "fire",
        "[[vary]]\nfield = \"r_over_h\"\nvalues = [40, 33]\n[[vary]]\nfield = \"solver.checkpoint_iters\"\nvalues = [100]\n\
         [run]\nmethod = \"fire\"\ncertify = false\n",
    );
    let mut sweep = thinsheet()
        .args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let case1 = out.join("cases/001-r_over_h=33-checkpoint_iters=100");
    wait_for("case 1's first checkpoint", Duration::from_secs(300), || case1.join("checkpoint.bin").exists());
    sweep.kill().unwrap(); // SIGKILL: the case dies with the sweep (PR_SET_PDEATHSIG)
    sweep.wait().unwrap();
    assert!(out.join("cases/000-r_over_h=40-checkpoint_iters=100/summary.json").exists(), "case 0 had finished");
    assert!(!case1.join("summary.json").exists(), "case 1 was killed before it finished");
    // The killed case's directory is free again within a moment: no orphan holds its lock.
    wait_for("case 1's lock to be released", Duration::from_secs(5), || {
        thinsheet::io::lock::DirLock::acquire(&case1).is_ok()
    });
    let resumed = thinsheet()
        .args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&resumed.stderr);
    assert_eq!(resumed.status.code(), Some(0), "{err}");
    assert!(err.contains("1 finished already, 1 to run"), "{err}");
    // The same case run straight through, without a sweep or a kill.
    let want = straight_run(&case1, &dir.path().join("straight"), &["--method", "fire"]);
    let rows = results(&out);
    assert_eq!(rows[1]["iterations"], want["iterations"], "resumed case: same iterations");
    assert_eq!(rows[1]["energy_total"], want["energy_total"], "resumed case: the same energy, bit for bit");
    assert_eq!(rows.iter().filter(|r| r["state"] == "converged").count(), 2);
}

#[test]
fn cases_that_stop_on_a_limit_are_rows_of_the_table_and_the_sweep_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("limited");
    let file =
        study(dir.path(), "limited", "[[vary]]\nfield = \"r_over_h\"\nvalues = [33, 50]\n[run]\nmax_iters = 3\n");
    let st = thinsheet().args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert_eq!(st.status.code(), Some(3), "not every case converged: exit 3");
    assert!(String::from_utf8_lossy(&st.stdout).contains("0 converged, 0 saddle, 2 not converged"));
    let rows = results(&out);
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(r["state"], "not-converged");
        assert_eq!(r["iterations"], 3);
        assert_eq!(r["stop"], "iteration-limit", "{r:?}");
    }
    let fits: Value = serde_json::from_str(&std::fs::read_to_string(out.join("fits.json")).unwrap()).unwrap();
    assert_eq!(fits["cases_used"], 0, "figures use converged cases only");
    assert_eq!(fits["cases_left_out"], 2);
}

#[test]
fn bad_study_files_are_refused_before_any_case_runs() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[[vary]]\nfield = \"material.thicknes\"\nvalues = [0.01]\n", "vary[0].values[0]", "unknown field"),
        ("[[vary]]\nfield = \"r_over_h\"\nvalues = []\n", "vary[0].values", "empty"),
        ("[[vary]]\nfield = \"material.thickness\"\nvalues = [0.01, 1e9]\n", "vary[0].values[1]", "material.thickness"),
        ("[[vary]]\nfield = \"r_over_h\"\nvalues = [33]\nfrobnicate = 1\n", "vary[0].frobnicate", "unknown field"),
        (
            "[[vary]]\nfield = \"loading.force\"\nvalues = [1e-4]\n",
            "vary[0].values[0]",
            "only allowed when mode = \"force\"",
        ),
    ];
    for (k, (body, field, rule)) in cases.iter().enumerate() {
        let file = study(dir.path(), &format!("bad{k}"), body);
        let out = dir.path().join(format!("out{k}"));
        let st = thinsheet().args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
        let err = String::from_utf8_lossy(&st.stderr);
        assert_eq!(st.status.code(), Some(2), "{body}: {err}");
        assert!(
            err.contains(file.to_str().unwrap()) && err.contains(&format!("field `{field}`")) && err.contains(rule),
            "{body}: {err}"
        );
        assert!(!out.exists(), "nothing is written for a refused study");
    }
    // A name that is a path would put the default output (sweeps/NAME) elsewhere.
    for (k, name) in ["../../escape", "", ".."].iter().enumerate() {
        let scene = root().join("configs/dcone.toml");
        let file = dir.path().join(format!("named{k}.toml"));
        let body = format!(
            "name = \"{name}\"\nscene = \"{}\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33]\n",
            scene.display()
        );
        std::fs::write(&file, body).unwrap();
        let st = thinsheet().current_dir(dir.path()).args(["sweep", file.to_str().unwrap()]).output().unwrap();
        let err = String::from_utf8_lossy(&st.stderr);
        assert_eq!(st.status.code(), Some(2), "{name:?}: {err}");
        assert!(err.contains("field `name`") && err.contains("plain directory name"), "{name:?}: {err}");
        assert!(!dir.path().join("sweeps").exists(), "nothing is written for a refused study");
    }
}

/// Continuation along the lattice's resolution: a flat sheet's finer case starts from the
/// coarser one's state, interpolated onto its lattice, and converges.
#[test]
fn continuation_in_resolution_interpolates_the_coarser_case() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("refined");
    let file = study(
        dir.path(),
        "refined",
        "continuation = \"previous\"\n[[vary]]\nfield = \"lattice.rings\"\nvalues = [14, 20]\n\
         [run]\nmethod = \"lbfgs\"\npreconditioner = \"gauss-newton\"\n",
    );
    let st = thinsheet().args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    assert_eq!(st.status.code(), Some(0), "{}", String::from_utf8_lossy(&st.stderr));
    let rows = results(&out);
    assert_eq!(rows[1]["started_from"].as_str(), Some(rows[0]["dir"].as_str().unwrap()), "20 rings from 14");
    let fine = out.join("cases").join(rows[1]["dir"].as_str().unwrap());
    let cold =
        straight_run(&fine, &dir.path().join("cold"), &["--method", "lbfgs", "--preconditioner", "gauss-newton"]);
    // The run says it interpolated; it ends in a minimum of the same sheet (on this 20-ring
    // sheet not always the cold start's: measured 0.2% above it).
    let log = std::fs::read_to_string(fine.join("run.log")).unwrap();
    assert!(log.contains("interpolated onto the scene's"), "{log}");
    let (e, cold_e) = (rows[1]["energy_total"].as_f64().unwrap(), cold["energy_total"].as_f64().unwrap());
    assert!((e - cold_e).abs() < 1e-2 * cold_e, "continued {e} vs cold {cold_e}");
    assert!(rows.iter().all(|r| r["state"] == "converged"));
}

#[test]
fn branch_continuation_symmetrizes_where_the_tilt_runs_out_and_ends_in_the_same_minimum() {
    // A 14-ring d-cone with a rim-dense map whose fold, continued from R/h = 36, tilts off
    // the mirror line by 0.13, 0.023 and 0.044 R (asymmetry) at R/h = 36, 33 and 25. Under
    // `continuation = "branch"` every continued case writes branch.json: the second has one
    // case before it (no trend), the third the two tilts and the secant of their squares in
    // ln R/h, below zero at 25, so it starts symmetrized (its run.log and the table's column say so). The
    // prediction is wrong — the symmetric state is a saddle there — and the guard holds:
    // Newton leaves the saddle and ends in the minimum that plain continuation finds
    // (measured: 31 iterations against 37).
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("rim-dense.toml");
    std::fs::write(
        &scene,
        "[lattice]\nkind = \"disk\"\nrings = 14\nside = 1.5\n[[lattice.density]]\nr = 1.0\nw = 0.1\ns = -0.004\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.03\n[container]\nradius = 1.0\n\
         [loading]\nmode = \"deflection\"\ndeflection = 0.1\n\
         [initial]\nshape = \"cone\"\ndepth = 0.1\nfold = 0.2\nperturb = 0.01\n[solver]\nmethod = \"newton\"\n",
    )
    .unwrap();
    let sweep = |continuation: &str| {
        let name = format!("chain-{continuation}");
        let file = dir.path().join(format!("{name}.toml"));
        std::fs::write(
            &file,
            format!(
                "name = \"{name}\"\nscene = \"{}\"\ncontinuation = \"{continuation}\"\n\
                 [[vary]]\nfield = \"r_over_h\"\nvalues = [36, 33, 25]\n",
                scene.display()
            ),
        )
        .unwrap();
        let out = dir.path().join(&name);
        let st = thinsheet().args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
        assert_eq!(st.status.code(), Some(0), "{}", String::from_utf8_lossy(&st.stderr));
        let rows = results(&out);
        assert!(rows.iter().all(|r| r["state"] == "converged" && r["stability"] == "minimum"), "{rows:?}");
        (out, rows)
    };
    let (out, rows) = sweep("branch");
    let case = |i: usize| out.join("cases").join(rows[i]["dir"].as_str().unwrap());
    assert!(!case(0).join("branch.json").exists(), "a cold start has no prediction");
    assert_eq!(rows[0]["start_symmetrized"], Value::Null);
    let b1 = json(&case(1).join("branch.json"));
    assert_eq!(b1["symmetrized"], false);
    assert!(b1["why"].as_str().unwrap().contains("one case before"), "{b1}");
    let b2 = json(&case(2).join("branch.json"));
    let a: Vec<f64> = b2["asymmetry"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let p: Vec<f64> = b2["values"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(p, [36.0, 33.0, 25.0]);
    assert!(a[0] > a[1] && a[1] > 1e-3, "a tilt that shrinks: {b2}");
    let (s0, s1) = (a[0] * a[0], a[1] * a[1]);
    let predicted = s1 + (s1 - s0) * (25f64 / 33.0).ln() / (33f64 / 36.0).ln();
    assert!((b2["predicted_square"].as_f64().unwrap() - predicted).abs() <= 1e-12, "{b2}");
    assert!(predicted < 0.0 && b2["symmetrized"] == true, "{b2}");
    assert_eq!(rows[2]["start_symmetrized"], true);
    let log = std::fs::read_to_string(case(2).join("run.log")).unwrap();
    assert!(log.contains("start symmetrized about the mirror"), "{log}");
    let (_, plain) = sweep("previous");
    assert_eq!(plain[2]["start_symmetrized"], Value::Null);
    let (e, e_plain) = (rows[2]["energy_total"].as_f64().unwrap(), plain[2]["energy_total"].as_f64().unwrap());
    assert!(((e - e_plain) / e_plain).abs() < 1e-10, "branch {e:e} vs previous {e_plain:e}");
}

#[test]
fn continuation_starts_each_case_from_its_finished_neighbour() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("continued");
    // Continuation in h along the first [[vary]]; the deflections are separate chains.
    let file = study(
        dir.path(),
        "continued",
        "continuation = \"previous\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33, 50, 70]\n\
         [[vary]]\nfield = \"loading.deflection\"\nvalues = [0.1, 0.12]\n\
         [run]\nmethod = \"lbfgs\"\npreconditioner = \"gauss-newton\"\n",
    );
    let st = thinsheet()
        .args(["sweep", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(0), "{}", String::from_utf8_lossy(&st.stderr));
    let rows = results(&out);
    let from: Vec<Option<&str>> = rows.iter().map(|r| r["started_from"].as_str()).collect();
    assert_eq!(from[0], None);
    assert_eq!(from[1], None);
    assert_eq!(from[2], Some(rows[0]["dir"].as_str().unwrap()), "R/h = 50, ε = 0.10 continues from R/h = 33, ε = 0.10");
    assert_eq!(from[5], Some(rows[3]["dir"].as_str().unwrap()), "R/h = 70, ε = 0.12 continues from R/h = 50, ε = 0.12");
    // A continued case starts near its minimum: at the first recorded row (iteration 20) its
    // max force is orders of magnitude below a cold start's, and it ends in the same minimum
    // (measured: 1.7e-11 against 1.4e-6; 177 against 223 iterations at R/h = 50).
    let case2 = out.join("cases").join(rows[2]["dir"].as_str().unwrap());
    let cold = dir.path().join("cold");
    let cold_summary = straight_run(&case2, &cold, &["--method", "lbfgs", "--preconditioner", "gauss-newton"]);
    let first_force = |d: &Path| {
        let csv = std::fs::read_to_string(d.join("convergence.csv")).unwrap();
        csv.lines().nth(1).unwrap().split(',').nth(4).unwrap().parse::<f64>().unwrap()
    };
    assert!(first_force(&case2) < 1e-2 * first_force(&cold), "{} vs {}", first_force(&case2), first_force(&cold));
    let cold_e = cold_summary["energy_total"].as_f64().unwrap();
    let e = rows[2]["energy_total"].as_f64().unwrap();
    assert!((e - cold_e).abs() < 1e-9 * cold_e, "continued {e} vs cold {cold_e}");
    assert!(rows.iter().all(|r| r["state"] == "converged" && r["stability"] == "minimum"));
    // A job array cannot keep the order: refused.
    let slurm = thinsheet()
        .args(["sweep", file.to_str().unwrap(), "--out", dir.path().join("s").to_str().unwrap(), "--slurm"])
        .output()
        .unwrap();
    assert_eq!(slurm.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&slurm.stderr).contains("field `continuation`"));
}

/// A case without a rim band to read (narrower than one rim spacing) is left out of the
/// figures and fits by rule, and the report names it: the committed resolved fig. 3 table,
/// whose R/h = 3464, ε = 0.15 case settled in a six-lobed state (a certified minimum too).
#[test]
fn figures_leave_out_cases_without_a_rim_band_and_say_so() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy("docs/studies/fig3-dcone-resolved/results.json", dir.path().join("results.json")).unwrap();
    let o =
        Command::new(env!("CARGO_BIN_EXE_thinsheet")).args(["figures", dir.path().to_str().unwrap()]).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("left out: 005-r_over_h=3464.0-deflection=0.15: its rim band spans 0.01"), "{stdout}");
    assert!(stdout.contains("6 lifted regions"), "{stdout}");
    let fits: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("fits.json")).unwrap()).unwrap();
    assert_eq!(fits["left_out"].as_array().unwrap().len(), 1);
    assert_eq!(fits["cases_used"], 5);
    let fig3_15 = fits["fits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["figure"] == "fig3_ratio_vs_thickness" && f["series"] == "ε = 0.15")
        .expect("the ε = 0.15 series is fitted");
    assert_eq!(fig3_15["n"], 2, "{fig3_15}");
    assert!(fig3_15["slope"].as_f64().unwrap() > 0.0, "{fig3_15}");
    // The same cases read with the back sectors' mean (those facing away from the fold),
    // fitted and drawn beside the one sector; at R/h = 3464, ε = 0.10 it is the mean of the
    // sectors 150°, 195° and 240° from the fold.
    let back = fits["fits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["figure"] == "fig3_back_sectors_vs_thickness" && f["series"] == "ε = 0.10")
        .expect("the back sectors' series is fitted");
    assert_eq!(back["n"], 3, "{back}");
    assert!((0.2..0.5).contains(&back["slope"].as_f64().unwrap()), "{back}");
    assert!(dir.path().join("figures/fig3_back_sectors_vs_thickness.png").exists());
    let rows: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("results.json")).unwrap()).unwrap();
    assert_eq!(rows[4]["back_sectors"], 3, "{}", rows[4]);
    assert!((rows[4]["back_ratio_mean"].as_f64().unwrap() - 0.87355).abs() < 1e-4, "{}", rows[4]);
    // An edited table: a ratio that is text and a thickness of zero are left out, each named
    // with its field, not dropped without a word.
    let mut damaged = rows.clone();
    damaged[0]["ratio"] = serde_json::json!("abc");
    damaged[1]["thickness"] = serde_json::json!(0.0);
    std::fs::write(dir.path().join("results.json"), serde_json::to_string(&damaged).unwrap()).unwrap();
    let o =
        Command::new(env!("CARGO_BIN_EXE_thinsheet")).args(["figures", dir.path().to_str().unwrap()]).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}");
    assert!(stdout.contains("`ratio` is \"abc\"") && stdout.contains("`thickness` is 0.0"), "{stdout}");
    let fits: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("fits.json")).unwrap()).unwrap();
    assert_eq!(fits["cases_used"], 3, "{fits}");
}

/// Every shipped study checks (`--dry-run`: every case's scene is built and validated) and
/// lists its cases, so a study that a later change of the scene format breaks fails here,
/// not after an hour of other cases.
#[test]
fn every_shipped_study_checks() {
    let mut n = 0;
    for e in std::fs::read_dir(root().join("studies")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let o = thinsheet().args(["sweep", p.to_str().unwrap(), "--dry-run"]).output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout);
        assert_eq!(o.status.code(), Some(0), "{}: {}{}", p.display(), out, String::from_utf8_lossy(&o.stderr));
        assert!(out.contains("cases, into"), "{}: {out}", p.display());
        n += 1;
    }
    assert!(n >= 5, "only {n} shipped studies found");
}
