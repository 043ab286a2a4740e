//! Minimizers and end-to-end runs: agreement of FIRE, CG and L-BFGS, a known minimum,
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
    let o = run_command(&cfg, &out).args(["--dt0", "1e12", "--max-step", "1e12"]).output().unwrap();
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

#[test]
fn stability_checks_report_the_distance_between_minima() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let cfg = write_scene(dir.path(), &dcone(6, 0.03, ""));
    let st = run_command(&cfg, &out)
        .args(["--method", "lbfgs", "--perturb", "0.05", "--seed", "3", "--starts", "1"])
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(0));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stability.json")).unwrap()).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        assert!(r["converged"].as_bool().unwrap());
        let d = r["max_distance"].as_f64().unwrap();
        assert!(d.is_finite() && d >= 0.0);
        assert!(r["relative_energy_change"].as_f64().unwrap().abs() < 0.05);
    }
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
