//! The README's small measured tables as regression tests: iterations of the small d-cone
//! per method at R/h = 33 and 100 (and that all of them reach the same minimum there; CG
//! only at 33), L-BFGS +
//! Gauss–Newton and Newton at R/h = 33, 50 and 100, and the paper-thickness c-cone
//! (R/h = 866). Raw outputs: docs/measurements/ (`docs/measurements/measure.sh`).
//!
//! Why exact iteration counts: the CPU backend reduces in fixed-size chunks in a fixed order
//! (bitwise the same on any thread count, `src/backend/cpu_eval.rs`) and the runs start from
//! a seeded state, so a count changes only when the arithmetic or an algorithm changes. Such
//! a change may be fine, but then the README's tables and docs/measurements/ are stale:
//! rerun `docs/measurements/measure.sh` and update them with these numbers. These are
//! regression values, measured on 2026-12-15 (x86-64 Linux); they are not derived.

mod common;
use common::distance_modulo_axial_rotation;
use thinsheet::certificate::Stability;
use thinsheet::config::SceneConfig;
use thinsheet::minimize::{Method, PreconditionerKind, ALL_SOLVERS};
use thinsheet::run::{run, RunOptions, RunResult, Status};
use thinsheet::scene::Scene;

fn default_scene(h: f64) -> Scene {
    let mut cfg = SceneConfig::small_dcone();
    cfg.material.thickness = h;
    cfg.solver.max_iters = 400_000;
    Scene::build(&cfg).unwrap()
}

fn relax(s: &Scene, (method, pre): (Method, PreconditionerKind)) -> RunResult {
    let mut o = RunOptions::for_scene(Default::default(), &s.config.solver);
    o.write = false;
    (o.method, o.preconditioner) = (method, pre);
    // As `thinsheet run` does: Newton leaves up to 3 saddles along their negative mode.
    o.escapes = if method == Method::Newton { 3 } else { 0 };
    let r = run(s, "regression", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged, "{}: {}", r.summary.method, r.summary.stop_reason);
    r
}

fn label((m, p): (Method, PreconditionerKind)) -> String {
    format!("{} ({p:?})", m.name())
}

#[test]
fn every_method_reaches_the_same_minimum_of_the_default_dcone_at_r_over_h_33() {
    // README "Iterations to converge the small d-cone against thickness", R/h = 33 row
    // (Newton: the Newton section's table).
    let want = [5155, 6595, 4168, 60, 23];
    let s = default_scene(0.03);
    let runs: Vec<RunResult> = ALL_SOLVERS.iter().map(|&m| relax(&s, m)).collect();
    let got: Vec<u64> = runs.iter().map(|r| r.summary.iterations).collect();
    for (m, r) in ALL_SOLVERS.iter().zip(&runs) {
        println!("{}: {} iterations, E = {:.12e}", label(*m), r.summary.iterations, r.summary.energy_total);
    }
    assert_eq!(got, want, "iterations per method (FIRE, CG, L-BFGS, L-BFGS + Gauss–Newton, Newton)");
    // The same minimum: each converged to max force 1e-6 κ/R, so the energies agree to the
    // second order of that residual over the soft modes, far below 1e-10 relative.
    let e0 = runs[0].summary.energy_total;
    for (m, r) in ALL_SOLVERS.iter().zip(&runs).skip(1) {
        let rel = (r.summary.energy_total - e0).abs() / e0;
        assert!(rel < 1e-10, "{}: energy differs from FIRE's by {rel:e}", label(*m));
        let d = distance_modulo_axial_rotation(&r.positions, &runs[0].positions);
        assert!(d < 1e-4, "{}: positions differ from FIRE's by {d:e} R", label(*m));
    }
}

#[test]
fn every_method_reaches_the_same_minimum_of_the_default_dcone_at_r_over_h_100() {
    // README "Iterations to converge the small d-cone against thickness", R/h = 100 row,
    // and its sentence "all four (and Newton) reach the same minimum at R/h = 33 and 100"
    // (issue 16: it was untested). Every method but CG: its 161,103 iterations took 305 of
    // this row's 440 seconds (2026-12-21, beside another run) and pushed the suite past
    // CI's half hour; CG's count stays in the README's table (`docs/measurements/measure.sh`)
    // and its minimum is tested at R/h = 33, where it takes 6,595.
    let solvers: Vec<_> = ALL_SOLVERS.iter().copied().filter(|&(m, _)| m != Method::Cg).collect();
    let want = [66_756, 50_670, 319, 101];
    let s = default_scene(0.01);
    let runs: Vec<RunResult> = solvers.iter().map(|&m| relax(&s, m)).collect();
    for (m, r) in solvers.iter().zip(&runs) {
        println!("{}: {} iterations, E = {:.12e}", label(*m), r.summary.iterations, r.summary.energy_total);
    }
    let got: Vec<u64> = runs.iter().map(|r| r.summary.iterations).collect();
    assert_eq!(got, want, "iterations per method (FIRE, L-BFGS, L-BFGS + Gauss–Newton, Newton)");
    // The README prints ten equal digits, 3.181973228e-7.
    let e0 = runs[0].summary.energy_total;
    assert!((e0 - 3.181973228e-7).abs() < 1e-16, "FIRE's energy {e0:e}");
    for (m, r) in solvers.iter().zip(&runs).skip(1) {
        let rel = (r.summary.energy_total - e0).abs() / e0;
        assert!(rel < 1e-9, "{}: energy differs from FIRE's by {rel:e}", label(*m));
        // Newton ends in the mirror image of FIRE's state (0.29 R apart point by point, the
        // same minimum up to the lattice's mirror): compare the states as point sets.
        let d = common::distance_as_point_sets(&r.positions, &runs[0].positions);
        assert!(d < 1e-4, "{}: positions differ from FIRE's by {d:e} R as point sets", label(*m));
    }
}

#[test]
fn gauss_newton_and_newton_iterations_at_r_over_h_33_50_100() {
    // README, Newton section: (h, L-BFGS + Gauss–Newton, Newton, Newton's Gauss–Newton
    // steps, its steps along a negative mode, its pattern turns). At R/h = 50 Newton leaves
    // the symmetric saddle, turns the fold and ends 0.88% below L-BFGS + Gauss–Newton's
    // minimum (1.935713·10⁻⁶ against 1.952859·10⁻⁶): another minimum, which the straight
    // steps before the turn did not reach (they ended in L-BFGS's). 93 iterations since the
    // turn search ends at a trial that does not settle (2026-12-21; 101 before, 129 before
    // the turn's trials were relaxed with the turn held).
    let want: [(f64, u64, u64, u64, u64, u64); 3] =
        [(0.03, 60, 23, 14, 0, 0), (0.02, 223, 93, 61, 3, 1), (0.01, 319, 101, 29, 0, 0)];
    for (h, gn_it, nt_it, nt_gn, nt_neg, nt_turns) in want {
        let s = default_scene(h);
        let gn = relax(&s, (Method::Lbfgs, PreconditionerKind::GaussNewton));
        let nt = relax(&s, (Method::Newton, PreconditionerKind::Diagonal));
        let p = nt.summary.preconditioner.as_ref().unwrap();
        let (steps, neg, turns) =
            (p.gauss_newton_steps, p.negative_curvature_steps, nt.summary.pattern_turns.len() as u64);
        println!(
            "R/h = {:.0}: Gauss–Newton {} it (E {:.9e}), Newton {} it ({steps}, {neg}; E {:.9e})",
            1.0 / h,
            gn.summary.iterations,
            gn.summary.energy_total,
            nt.summary.iterations,
            nt.summary.energy_total
        );
        assert_eq!(
            (gn.summary.iterations, nt.summary.iterations, steps, neg, turns),
            (gn_it, nt_it, nt_gn, nt_neg, nt_turns),
            "R/h = {:.0}: (Gauss–Newton, Newton, Newton's Gauss–Newton steps, negative-mode steps, turns)",
            1.0 / h
        );
        let rel = (gn.summary.energy_total - nt.summary.energy_total) / nt.summary.energy_total;
        if turns == 0 {
            assert!(rel.abs() < 1e-9, "R/h = {:.0}: the two minima differ in energy by {rel:e}", 1.0 / h);
        } else {
            assert!((rel - 0.008858).abs() < 1e-4, "R/h = {:.0}: Newton's turned minimum lies {rel:e} below", 1.0 / h);
        }
        assert_eq!(nt.summary.certificate.as_ref().unwrap().stability, Stability::Minimum);
    }
}

#[test]
fn the_paper_thickness_ccone_converges_in_37_gauss_newton_and_4_newton_iterations() {
    let cfg = SceneConfig::from_file(std::path::Path::new("configs/ccone.toml")).unwrap();
    let s = Scene::build(&cfg).unwrap();
    let gn = relax(&s, (Method::Lbfgs, PreconditionerKind::GaussNewton));
    let nt = relax(&s, (Method::Newton, PreconditionerKind::Diagonal));
    println!("c-cone R/h = 866: Gauss–Newton {} it, Newton {} it", gn.summary.iterations, nt.summary.iterations);
    assert_eq!((gn.summary.iterations, nt.summary.iterations), (37, 4));
    for r in [&gn, &nt] {
        assert_eq!(r.summary.certificate.as_ref().unwrap().stability, Stability::Minimum, "{}", r.summary.method);
    }
}
