//! The exact Hessian term by term against finite differences of the gradient, Newton's
//! method, and the stability certificate on states whose stability is known from theory.

mod common;
use common::*;
use thinsheet::certificate::{certify, Stability};
use thinsheet::minimize::{Method, PreconditionerKind, StepKind};
use thinsheet::model::hessian::{HessianKind, HessianPattern};
use thinsheet::model::Model;
use thinsheet::run::{run, RunOptions, Status};

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// The model with only the named terms switched on.
fn only(m: &Model, term: &str) -> Model {
    let mut m = m.clone();
    let keep = |t: &str| term == t;
    if !keep("stretching") {
        m.material.stretch = 0.0;
    }
    if !keep("bending") {
        m.material.kappa = 0.0;
    }
    if !keep("gaussian") {
        m.material.kappa_g = 0.0;
    }
    if !keep("wall") {
        m.wall = None;
    }
    if !keep("push") {
        m.push = None;
    }
    m
}

/// |H v − (g(x+εv) − g(x−εv))/2ε| / |FD| for random v, over the free components.
fn hessian_error(m: &Model, x: &[f64], seed: u64) -> f64 {
    let p = HessianPattern::new(m, HessianKind::Exact);
    let h = p.assemble(m, x);
    let mut r = Lcg(seed);
    let v: Vec<f64> = (0..x.len()).map(|i| if m.held[i / 3] { 0.0 } else { r.next() }).collect();
    let scale = m.local_spacing().iter().cloned().fold(f64::INFINITY, f64::min);
    let eps = 1e-5 * scale;
    let shifted = |s: f64| {
        let y: Vec<f64> = x.iter().zip(&v).map(|(a, b)| a + s * b).collect();
        eval(m, &y).1
    };
    let (gp, gm) = (shifted(eps), shifted(-eps));
    let fd: Vec<f64> = gp.iter().zip(&gm).map(|(a, b)| (a - b) / (2.0 * eps)).collect();
    let hv = p.multiply(&h, &v);
    let err: Vec<f64> =
        hv.iter().zip(&fd).enumerate().filter(|(i, _)| !m.held[i / 3]).map(|(_, (a, b))| a - b).collect();
    let fdn: Vec<f64> = fd.iter().enumerate().filter(|(i, _)| !m.held[i / 3]).map(|(_, a)| *a).collect();
    norm(&err) / norm(&fdn)
}

#[test]
fn every_term_of_the_exact_hessian_matches_finite_differences() {
    // Deformed states (a cone start jiggled by 0.2 spacings): every term has non-zero first
    // derivatives, so the terms Gauss–Newton drops (∂E/∂Δ ∂²Δ, ∂E/∂θ ∂²θ, U' ∇²s) are
    // tested too. The c-cone crosses its seam; the force-controlled d-cone has the push term
    // and points near the rim.
    let cases = [
        ("d-cone", dcone(8, 0.03, ""), vec!["stretching", "bending", "gaussian", "wall"]),
        ("c-cone", ccone(8, 0.02, 1e-4), vec!["stretching", "bending", "gaussian", "wall", "push"]),
        ("d-cone, force", dcone_force(8, 0.02, 1e-4), vec!["stretching", "bending", "gaussian", "wall", "push"]),
    ];
    for (name, text, terms) in cases {
        let s = scene(&text);
        let x = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.2, 3);
        for term in terms {
            let m = only(&s.model, term);
            // Central differences: O(ε²) truncation plus rounding O(u/ε); 1e-5 spacings
            // leaves both below 1e-6 of |Hv|.
            let rel = hessian_error(&m, &x, 11);
            assert!(rel < 1e-6, "{name}, {term}: |Hv − FD|/|FD| = {rel:e}");
        }
        let rel = hessian_error(&s.model, &x, 12);
        assert!(rel < 1e-6, "{name}, all terms: {rel:e}");
    }
}

/// A clamped plate held at a uniform biaxial Green strain −e: flat and exactly in
/// equilibrium for any e, a minimum below the buckling strain and a saddle above it.
fn compressed_plate(e: f64) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = 12\nside = 1.0\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
         [loading]\nmode = \"clamp-boundary\"\n[initial]\nshape = \"stretched\"\nstrain = [{e}, {e}, 0.0]\n"
    )
}

#[test]
fn the_certificate_tells_a_compressed_plate_below_buckling_from_one_above() {
    // Buckling of a plate under biaxial compression N = Yh e/(1−ν): N_c = k D/a², D =
    // Yh³/(12(1−ν²)), with k = 14.68 clamped and 4.20 simply supported (Timoshenko & Gere,
    // circular plates). The hexagon (inscribed radius 0.87, circumscribed 1) has no bending in
    // its boundary row, so its edge lies between the two: e_c ∈ [4.2/(12·1.3)·h², 14.68/
    // (12·1.3)·h²/0.87²] = [2.7e-5, 1.25e-4] for h = 0.01. Well below and well above:
    for (e, expect) in [(-5e-6, Stability::Minimum), (-1e-3, Stability::Saddle)] {
        let s = scene(&compressed_plate(e));
        let x = s.loaded(s.initial.clone());
        let c = certify(&s.model, &x).unwrap();
        assert_eq!(c.stability, expect, "strain {e}: lowest eigenvalues {:?}", c.lowest_eigenvalues);
        if expect == Stability::Saddle {
            assert!(c.negative_mode.is_some());
        }
    }
}

#[test]
fn newton_escapes_the_flat_saddle_of_a_compressed_plate_to_a_buckled_minimum() {
    let s = scene(&compressed_plate(-1e-3));
    let dir = tempfile::tempdir().unwrap();
    let mut o = RunOptions::new(dir.path().to_path_buf());
    o.method = Method::Newton;
    o.write = false;
    let stay = run(&s, "plate", &o).unwrap();
    assert_eq!(stay.summary.status, Status::Converged);
    assert_eq!(stay.summary.certificate.as_ref().unwrap().stability, Stability::Saddle);
    o.escapes = 3;
    let r = run(&s, "plate", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged, "{}", r.summary.stop_reason);
    let c = r.summary.certificate.as_ref().unwrap();
    assert_eq!(c.stability, Stability::Minimum, "{:?}", c.lowest_eigenvalues);
    assert!(r.summary.escapes >= 1);
    assert!(r.summary.energy_total < stay.summary.energy_total, "buckling must lower the energy");
    let zmax = r.positions.chunks(3).map(|p| p[2].abs()).fold(0.0, f64::max);
    assert!(zmax > 0.01, "the plate must buckle out of its plane (max |z| = {zmax})");
}

#[test]
fn newton_reaches_the_gauss_newton_minimum_of_the_default_dcone_and_certifies_it() {
    // configs/dcone.toml at R/h = 33 (axisymmetric) and 100 (buckled): the README's minima
    // of L-BFGS + Gauss–Newton (4.970130·10⁻⁶ and 3.181973·10⁻⁷ Y R³), to the rounding of a
    // sum of ~10⁴ terms converged to 10⁻⁶ κ/R; certified minima with the rotation about the
    // axis a zero mode. Iterations: ≤ 30 at R/h = 33 (issue 10's target; without `run`'s
    // escapes, as here, measured 25 on 2026-12-15). At R/h = 100 the path from the cone
    // start crosses a buckling instability; the exact counts with escapes (23 and 102, the
    // README's) are tests/regression.rs.
    for (h, energy) in [(0.03, 4.970129792155e-6), (0.01, 3.181973228113e-7)] {
        let text = thinsheet::config::SMALL_DCONE.replace("thickness = 0.03", &format!("thickness = {h}"));
        let s = scene(&text);
        let dir = tempfile::tempdir().unwrap();
        let mut o = RunOptions::new(dir.path().to_path_buf());
        o.write = false;
        (o.method, o.preconditioner) = (Method::Newton, PreconditionerKind::Diagonal);
        let nt = run(&s, "newton", &o).unwrap();
        assert_eq!(nt.summary.status, Status::Converged, "h {h}: {}", nt.summary.stop_reason);
        if h == 0.03 {
            assert!(nt.summary.iterations <= 30, "h {h}: {} Newton iterations", nt.summary.iterations);
        }
        let rel = (nt.summary.energy_total - energy).abs() / energy;
        assert!(rel < 1e-10, "h {h}: energy {} vs {energy}", nt.summary.energy_total);
        let c = nt.summary.certificate.as_ref().unwrap();
        assert_eq!(c.stability, Stability::Minimum, "h {h}: {:?}", c.lowest_eigenvalues);
        assert!(c.rotation_mode.abs() < 1e-9, "the rotation about the axis is a zero mode: {}", c.rotation_mode);
    }
}

#[test]
fn newton_turns_the_main_jobs_fold_to_the_same_minimum_in_fewer_iterations() {
    // configs/dcone-default.toml (the main job): from its one-fold start Newton reaches the
    // symmetric saddle (the fold on the lattice's mirror line) and leaves it along its
    // negative mode; the pattern turn (`minimize::turn`) then carries the fold to the bottom
    // of its valley, about 11° off the line. Without the turn Newton creeps there in short
    // straight steps (measured 2026-12-21: 20 iterations with the turn — its trials relaxed
    // with the turn held, their angles from a cubic through energies and slopes — against the
    // README's 76 without). Both end in the same certified minimum (the README's
    // 1.719570697·10⁻⁷ Y R³).
    let relax = |turn: bool| {
        let text = format!("{}\n[solver]\nturn_pattern = {turn}\n", thinsheet::config::DEFAULT_SCENE);
        let s = scene(&text);
        let dir = tempfile::tempdir().unwrap();
        let mut o = RunOptions::new(dir.path().to_path_buf());
        o.write = false;
        o.escapes = 3;
        (o.method, o.preconditioner) = (Method::Newton, PreconditionerKind::Diagonal);
        run(&s, "newton", &o).unwrap()
    };
    let (with, without) = (relax(true), relax(false));
    for (r, what) in [(&with, "with the turn"), (&without, "without")] {
        assert_eq!(r.summary.status, Status::Converged, "{what}: {}", r.summary.stop_reason);
        let rel = (r.summary.energy_total - 1.719570697e-7).abs() / 1.719570697e-7;
        assert!(rel < 1e-9, "{what}: energy {:e}", r.summary.energy_total);
        assert_eq!(r.summary.certificate.as_ref().unwrap().stability, Stability::Minimum, "{what}");
    }
    let p = with.summary.preconditioner.as_ref().unwrap();
    assert_eq!(with.summary.pattern_turns.len(), 1, "one saddle left, one turn");
    // Inside the held trials the exact H was indefinite but definite on the hold's plane:
    // LDLᵀ steps there instead of Gauss–Newton ones.
    assert!(p.ldlt_factorizations >= 1, "{} LDLᵀ factorizations", p.ldlt_factorizations);
    assert!(with.summary.iterations <= 30, "{} iterations with the turn (issue 10: ≤ 30)", with.summary.iterations);
    // The probe skips only exact factorizations that would fail, so at most one per
    // Gauss–Newton step (since 2026-12-21 it skips none here; its unit test is in newton.rs).
    assert!(p.indefinite_by_probe <= p.gauss_newton_steps, "{} skipped", p.indefinite_by_probe);
    // summary.json lists the turn's trials: the one kept is the lowest, below the start,
    // and every trial was relaxed by at least one held step.
    let [turn] = &with.summary.pattern_turns[..] else { panic!("{:?}", with.summary.pattern_turns) };
    let kept = turn.kept_degrees.expect("a trial kept");
    assert!((9.0..13.0).contains(&kept.abs()), "turned by {kept}°");
    let lowest = turn.trials.iter().min_by(|a, b| a.energy.total_cmp(&b.energy)).unwrap();
    assert_eq!(lowest.degrees, kept);
    assert!(lowest.energy < turn.start_energy);
    assert!(turn.trials.iter().all(|t| t.steps >= 1), "{:?}", turn.trials);
    assert!(without.summary.pattern_turns.is_empty());
    // steps.csv's rows tell the same story as the summary's counts: one per iteration, the
    // Gauss–Newton and negative-mode steps counted, each trial's held steps under its
    // angle, every step downhill, the last one at the run's energy.
    let rows = &with.steps;
    assert_eq!(rows.len() as u64, with.summary.iterations);
    let count = |k: StepKind| rows.iter().filter(|r| r.kind == k).count() as u64;
    assert_eq!(count(StepKind::GaussNewton), p.gauss_newton_steps);
    assert_eq!(count(StepKind::NegativeCurvature), p.negative_curvature_steps);
    assert!(p.negative_curvature_steps >= 1, "the saddle was left along its mode");
    let mut trials: Vec<(f64, u64)> = Vec::new();
    for r in rows.iter().filter_map(|r| r.trial_degrees) {
        match trials.last_mut() {
            Some((d, n)) if *d == r => *n += 1,
            _ => trials.push((r, 1)),
        }
    }
    let recorded: Vec<(f64, u64)> = turn.trials.iter().map(|t| (t.degrees, t.steps)).collect();
    assert_eq!(trials, recorded, "each trial's steps under its angle");
    for r in rows {
        assert!(r.energy_change <= 0.0, "iteration {} went up by {:e}", r.iteration, r.energy_change);
        assert_eq!(r.shift.is_some(), r.kind != StepKind::NegativeCurvature, "iteration {}", r.iteration);
        assert!(r.slope.is_none_or(|s| s < 0.0), "iteration {}: slope {:?}", r.iteration, r.slope);
        assert!(r.turn_share.is_none_or(|c| (0.0..=1.0 + 1e-12).contains(&c)), "{:?}", r.turn_share);
    }
    let last = rows.last().unwrap().energy;
    assert!(
        (last - with.summary.energy_total).abs() <= 1e-12 * last,
        "{last:e} against {:e}",
        with.summary.energy_total
    );
    assert!(
        with.summary.iterations < without.summary.iterations,
        "{} iterations with the turn against {} without",
        with.summary.iterations,
        without.summary.iterations
    );
    let d = common::distance_as_point_sets(&with.positions, &without.positions);
    assert!(d < 1e-4, "the two minima differ by {d:e} R as point sets");
}

#[test]
fn newton_leaves_a_long_gauss_newton_crawl_along_the_negative_mode() {
    // configs/dcone-force.toml (force control): from its cone start the exact H stays
    // indefinite for thousands of iterations with forces far above the saddle test's, so
    // Newton crawled in Gauss–Newton steps (measured 2026-12-19: 4,903 iterations, 4,870 of
    // them Gauss–Newton steps). After GN_CRAWL such steps in a row it looks for the negative
    // mode and steps along it: 78 iterations (2026-12-21; 133 before the held pattern-turn
    // trials), to L-BFGS + Gauss–Newton's minimum.
    let s = scene(&std::fs::read_to_string("configs/dcone-force.toml").unwrap());
    let dir = tempfile::tempdir().unwrap();
    let mut o = RunOptions::new(dir.path().to_path_buf());
    o.write = false;
    o.escapes = 3;
    (o.method, o.preconditioner) = (Method::Newton, PreconditionerKind::Diagonal);
    let r = run(&s, "newton", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged, "{}", r.summary.stop_reason);
    assert!(r.summary.iterations < 300, "{} iterations", r.summary.iterations);
    let p = r.summary.preconditioner.as_ref().unwrap();
    assert!(p.negative_curvature_steps >= 1, "{p:?}");
    let rel = (r.summary.energy_total + 9.8737720934e-6).abs() / 9.8737720934e-6;
    assert!(rel < 1e-9, "energy {:e}", r.summary.energy_total);
    assert_eq!(r.summary.certificate.as_ref().unwrap().stability, Stability::Minimum);
}

#[test]
fn newton_turns_a_fold_that_crawls_along_its_valley_without_a_saddle() {
    // A thickness series started each from the last minimum (`sweep` continuation) begins
    // with the fold a few degrees off the new minimum's: no saddle to leave, and straight
    // Newton steps crawl along the turn's valley (the paper lattice at R/h = 866 from 433's
    // minimum: 30 steps watched, each gaining ~3·10⁻⁶ of the energy). Three crawling steps
    // in a row — mostly the turn, the force not falling (`newton.rs`, TURN_CRAWL) — start
    // the pattern turn instead. Here the start is the main job's minimum turned by 5°
    // (measured 2026-12-21: 20 iterations with the turn, 30 without; 21 with the crawl's
    // first trial at 8°).
    let text = |turn: bool| format!("{}\n[solver]\nturn_pattern = {turn}\n", thinsheet::config::DEFAULT_SCENE);
    let s = scene(&text(true));
    let relax = |s: &thinsheet::scene::Scene, start: Option<Vec<f64>>| {
        let dir = tempfile::tempdir().unwrap();
        let mut o = RunOptions::new(dir.path().to_path_buf());
        o.write = false;
        o.start = start;
        (o.method, o.preconditioner) = (Method::Newton, PreconditionerKind::Diagonal);
        run(s, "newton", &o).unwrap()
    };
    let minimum = relax(&s, None);
    let turn = thinsheet::minimize::turn::PatternTurn::new(&s.lattice).unwrap();
    let start = turn.turned(&minimum.positions, 5f64.to_radians(), &s.model.held);
    let with = relax(&s, Some(start.clone()));
    let without = relax(&scene(&text(false)), Some(start));
    for (r, what) in [(&with, "with the turn"), (&without, "without")] {
        assert_eq!(r.summary.status, Status::Converged, "{what}: {}", r.summary.stop_reason);
        let rel = (r.summary.energy_total - minimum.summary.energy_total).abs() / minimum.summary.energy_total;
        // Converged to the force tolerance, the crawl stops 2·10⁻¹⁰ above the bottom.
        assert!(rel < 1e-9, "{what}: energy {:e} against {:e}", r.summary.energy_total, minimum.summary.energy_total);
    }
    let p = with.summary.preconditioner.as_ref().unwrap();
    assert_eq!(p.negative_curvature_steps, 0, "no saddle on the way");
    let [t] = &with.summary.pattern_turns[..] else { panic!("one turn: {:?}", with.summary.pattern_turns) };
    let kept = t.kept_degrees.expect("a trial kept");
    // Back towards the minimum, after the steps that showed the crawl (measured: −3.6°).
    assert!((-5.5..-2.0).contains(&kept), "turned back by {kept}°");
    println!(
        "from the turned minimum: {} iterations with the turn, {} without",
        with.summary.iterations, without.summary.iterations
    );
    assert!(
        with.summary.iterations < without.summary.iterations,
        "{} iterations with the turn against {} without",
        with.summary.iterations,
        without.summary.iterations
    );
}
