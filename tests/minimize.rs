//! Minimizers and end-to-end runs: agreement of FIRE, CG and L-BFGS, a known minimum, the
//! perturbation check telling a minimum from a saddle,
//! checkpoint/resume, damaged checkpoints, divergence detection. Runs killed with SIGKILL
//! and resumed, and more damaged checkpoints: tests/run_directory.rs.

mod common;
use common::*;
use thinsheet::minimize::Method;
use thinsheet::minimize::PreconditionerKind;
use thinsheet::run::{run, RunOptions, Status};

use thinsheet::minimize::ALL_SOLVERS as SOLVERS;

fn tight(text: &str) -> String {
    format!("{text}\n[solver]\nforce_tol = 1e-9\nrms_tol = 1e-10\nmax_iters = 100000\n")
}

fn relax(text: &str, solver: (Method, PreconditionerKind), out: Option<&std::path::Path>) -> thinsheet::run::RunResult {
    let s = scene(text);
    let mut o = RunOptions::new(out.map(|p| p.to_path_buf()).unwrap_or_default());
    (o.method, o.preconditioner) = solver;
    o.write = out.is_some();
    run(&s, "test", &o).unwrap()
}

#[test]
fn fire_cg_and_lbfgs_reach_the_same_dcone_minimum() {
    // h = 0.05: at h = 0.03 this 217-point d-cone is bistable (FIRE and L-BFGS settle in
    // minima 0.57% apart in energy), and the test is about the minimizers, not the physics.
    let text = tight(&dcone(8, 0.05, ""));
    let runs: Vec<_> = SOLVERS.iter().map(|&m| relax(&text, m, None)).collect();
    for r in &runs {
        assert_eq!(
            r.summary.status,
            Status::Converged,
            "{} did not converge: {}",
            r.summary.method,
            r.summary.stop_reason
        );
    }
    let e0 = runs[0].summary.energy_total;
    for r in &runs[1..] {
        let rel = (r.summary.energy_total - e0).abs() / e0;
        assert!(rel <= 1e-8, "{}: energy differs from FIRE's by {rel:e}", r.summary.method);
        // The d-cone may settle at any rotation about the axis (an exact symmetry of the
        // scene): compare after the best such rotation.
        let d = distance_modulo_axial_rotation(&r.positions, &runs[0].positions);
        assert!(d <= 1e-6, "{}: positions differ from FIRE's by {d:e} R", r.summary.method);
    }
}

#[test]
fn every_minimizer_solves_the_clamped_plate_to_the_uniform_strain() {
    let text = tight(&std::fs::read_to_string("configs/plate.toml").unwrap());
    let s = scene(&text);
    let m = s.model.material;
    let e = s.config.initial.strain.unwrap();
    let area: f64 = s.model.area.iter().sum();
    let tr = e[0] + e[1];
    let exact = area * m.stretch * (tr * tr + 2.0 * (m.poisson - 1.0) * (e[0] * e[1] - e[2] * e[2]));
    for method in SOLVERS {
        let r = relax(&text, method, None);
        assert_eq!(r.summary.status, Status::Converged, "{method:?}: {}", r.summary.stop_reason);
        let rel = (r.summary.energy_total - exact).abs() / exact;
        assert!(rel < 1e-8, "{method:?}: energy {} vs continuum {exact} (rel {rel:e})", r.summary.energy_total);
    }
}

#[test]
fn a_run_stopped_and_resumed_reaches_the_uninterrupted_state() {
    let text = dcone(8, 0.03, "");
    for method in SOLVERS {
        let full = relax(&text, method, None);
        let dir = tempfile::tempdir().unwrap();
        let s = scene(&text);
        let mut cfg = s.config.clone();
        // Stop mid-way, and for Gauss–Newton between two refactorizations (every 10), so the
        // resumed run must rebuild the factor from the checkpointed positions.
        cfg.solver.max_iters = (full.summary.iterations as usize / 2).min(150) / 10 * 10 + 7;
        let short = thinsheet::scene::Scene::build(&cfg).unwrap();
        let mut o = RunOptions::new(dir.path().to_path_buf());
        (o.method, o.preconditioner) = method;
        let first = run(&short, "test", &o).unwrap();
        assert_eq!(first.summary.status, Status::NotConverged);
        o.resume = true;
        let resumed = run(&s, "test", &o).unwrap();
        assert_eq!(resumed.summary.status, Status::Converged);
        assert_eq!(resumed.summary.iterations, full.summary.iterations, "{method:?}");
        assert_eq!(resumed.positions, full.positions, "{method:?}: resumed state differs from the uninterrupted one");
        // Newton's steps.csv: one row per iteration, the resumed run's the uninterrupted
        // run's (kept in the checkpoint); no other method writes one.
        assert_eq!(resumed.steps, full.steps, "{method:?}: resumed steps differ");
        let file = std::fs::read_to_string(dir.path().join("steps.csv"));
        if method.0 == Method::Newton {
            assert_eq!(full.steps.len() as u64, full.summary.iterations, "one row per iteration");
            let rows: Vec<u64> = full.steps.iter().map(|r| r.iteration).collect();
            assert_eq!(rows, (1..=full.summary.iterations).collect::<Vec<_>>());
            let file = file.expect("a Newton run writes steps.csv");
            assert_eq!(file.lines().count() as u64, full.summary.iterations + 1, "a header and a row per iteration");
        } else {
            assert!(full.steps.is_empty() && file.is_err(), "{method:?} writes no steps.csv");
        }
    }
}

fn write_scene(dir: &std::path::Path, text: &str) -> std::path::PathBuf {
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn damaged_or_foreign_checkpoints_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write_scene(dir.path(), &dcone(6, 0.03, ""));
    let st = run_command(&cfg, &out).args(["--max-iters", "50"]).status().unwrap();
    assert_eq!(st.code(), Some(3), "a run stopped by its iteration limit exits 3 (not converged)");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"converged\": false") && summary.contains("not-converged"));
    let ck = out.join("checkpoint.bin");
    let mut bytes = std::fs::read(&ck).unwrap();
    // Another scene: a different thickness.
    let other = write_scene(dir.path(), &dcone(6, 0.02, ""));
    let o = run_command(&other, &out).args(["--resume"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different scene"), "{}", String::from_utf8_lossy(&o.stderr));
    // Crafted with a valid checksum: a header length near u64::MAX (once wrapped past the
    // bounds test into a panic), and a NaN in every stored vector.
    let magic = b"THINSHEETCKPT1\n".len();
    let sealed = |mut body: Vec<u8>| {
        body.truncate(body.len() - 8);
        let sum = thinsheet::io::checkpoint::fnv1a(&body);
        body.extend_from_slice(&sum.to_le_bytes());
        body
    };
    let cfg = write_scene(dir.path(), &dcone(6, 0.03, ""));
    let mut long = bytes.clone();
    long[magic..magic + 8].copy_from_slice(&u64::MAX.to_le_bytes());
    let hl = u64::from_le_bytes(bytes[magic..magic + 8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[magic + 8..magic + 8 + hl]).unwrap();
    let (n, vectors) = (header["n_values"].as_u64().unwrap() as usize, header["vectors"].as_array().unwrap().len());
    let mut nan = bytes.clone();
    for k in 0..vectors {
        let at = magic + 8 + hl + 8 * k * n;
        nan[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    }
    // A header rewritten with an elapsed time below zero.
    let mut edited = header.clone();
    edited["run"]["elapsed"] = serde_json::json!(-5.0);
    let text = serde_json::to_vec(&edited).unwrap();
    let mut negative = bytes[..magic].to_vec();
    negative.extend_from_slice(&(text.len() as u64).to_le_bytes());
    negative.extend_from_slice(&text);
    negative.extend_from_slice(&bytes[magic + 8 + hl..]);
    for (crafted, what) in [(long, "header length"), (nan, "non-finite"), (negative, "elapsed time of -5")] {
        std::fs::write(&ck, sealed(crafted)).unwrap();
        let o = run_command(&cfg, &out).args(["--resume"]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert!(err.contains(what) && err.contains("checkpoint.bin") && !err.contains("panicked"), "{err}");
    }
    // A flipped byte.
    let k = bytes.len() / 2;
    bytes[k] ^= 0x5a;
    std::fs::write(&ck, &bytes).unwrap();
    let cfg = write_scene(dir.path(), &dcone(6, 0.03, ""));
    let o = run_command(&cfg, &out).args(["--resume"]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("damaged") && !err.contains("panicked"), "{err}");
}

#[test]
fn an_absurd_time_step_is_reported_as_divergence_without_nan_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write_scene(dir.path(), &dcone(6, 0.03, ""));
    let o = run_command(&cfg, &out).args(["--method", "fire", "--dt0", "1e12", "--max-step", "1e12"]).output().unwrap();
    assert_eq!(o.status.code(), Some(4), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(String::from_utf8_lossy(&o.stdout).contains("DIVERGED"));
    for f in std::fs::read_dir(&out).unwrap() {
        let p = f.unwrap().path();
        if p.extension().map(|e| e != "bin").unwrap_or(true) {
            let text = std::fs::read_to_string(&p).unwrap();
            assert!(
                !text.to_lowercase().contains("nan") && !text.contains("inf"),
                "{} contains a non-finite number",
                p.display()
            );
        }
    }
    assert!(!out.join("state.vtu").exists(), "a diverged state must not be written");
}

/// A clamped plate held flat at a uniform biaxial Green strain −e (tests/newton.rs): flat
/// and in equilibrium for any e; a minimum below the buckling strain (≈ 2.7e-5 to 1.25e-4
/// at h = 0.01, Timoshenko & Gere) and a saddle above it.
fn compressed_plate(e: f64) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = 12\nside = 1.0\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
         [loading]\nmode = \"clamp-boundary\"\n[initial]\nshape = \"stretched\"\nstrain = [{e}, {e}, 0.0]\n"
    )
}

/// `run --perturb 0.05` on the plate: exit status and the one row of stability.json.
fn perturbed_plate(e: f64) -> (Option<i32>, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write_scene(dir.path(), &compressed_plate(e));
    let st = run_command(&cfg, &out)
        .args(["--method", "lbfgs", "--preconditioner", "gauss-newton", "--perturb", "0.05", "--seed", "3"])
        .status()
        .unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stability.json")).unwrap()).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 1, "one perturbed re-minimization: {v}");
    (st.code(), rows[0].clone())
}

#[test]
fn the_perturbation_check_tells_a_minimum_from_a_saddle() {
    // The displacement is 0.05 local spacings (1/12 R here), i.e. ≈ 4e-3 R.
    let kick = 0.05 / 12.0;
    // Below buckling: the flat plate is a minimum; perturbed, it relaxes back to it. The
    // forces converge to 1e-6 κ/R, so the state returns to far below the kick (1%) and the
    // energy to its rounding.
    let (code, r) = perturbed_plate(-5e-6);
    assert_eq!(code, Some(0), "a minimum exits 0: {r}");
    assert!(r["converged"].as_bool().unwrap(), "{r}");
    let d = r["max_distance"].as_f64().unwrap();
    assert!(d < 0.01 * kick, "the minimum was not recovered: max distance {d:e} R after a kick of {kick:e} R");
    assert!(r["relative_energy_change"].as_f64().unwrap().abs() < 1e-6, "{r}");
    // Above buckling: the flat plate is a saddle (exit 5); perturbed, it falls off it into a
    // buckled state of strictly lower energy, farther away than the kick itself.
    let (code, r) = perturbed_plate(-1e-3);
    assert_eq!(code, Some(5), "the certificate calls the flat plate a saddle: {r}");
    assert!(r["converged"].as_bool().unwrap(), "{r}");
    let d = r["max_distance"].as_f64().unwrap();
    assert!(d > 2.0 * kick, "the saddle was not left: max distance {d:e} R after a kick of {kick:e} R");
    assert!(r["energy_change"].as_f64().unwrap() < 0.0, "buckling lowers the energy: {r}");
}

#[test]
fn force_control_at_the_reaction_force_reproduces_the_held_deflection() {
    let held = relax(&dcone(8, 0.03, ""), (Method::Lbfgs, PreconditionerKind::Diagonal), None);
    assert_eq!(held.summary.status, Status::Converged);
    let f = held.summary.reaction_force.unwrap();
    assert!(f > 0.0);
    // The same wall in both (the automatic C_p depends on the expected force).
    let cp = held.summary.resolved.wall_cp.unwrap();
    let pushed_text = dcone(8, 0.03, "")
        .replace("mode = \"deflection\"\ndeflection = 0.1", &format!("mode = \"force\"\nforce = {f:e}"))
        .replace("radius = 1.0\n", &format!("radius = 1.0\nwall = {cp:e}\n"));
    let pushed = relax(&pushed_text, (Method::Lbfgs, PreconditionerKind::Diagonal), None);
    assert_eq!(pushed.summary.status, Status::Converged);
    // The push potential's G(x, y) and offset a shift the balance slightly; 2% in ε.
    assert!((pushed.summary.deflection - 0.1).abs() < 0.002, "ε = {} under F = {f:e}", pushed.summary.deflection);
}
