//! The multigrid preconditioner (issue 15): its Galerkin operators are PᵀAP, one V-cycle is
//! a symmetric positive definite operator on deformed d-cones and c-cones (what L-BFGS
//! needs of its initial inverse Hessian), it approximates H⁻¹ well enough to solve with, and
//! a run with it reaches the direct factor's minimum — resumed bit for bit.

mod common;
use common::*;
use thinsheet::config::MultigridConfig;
use thinsheet::model::hessian::{HessianKind, HessianPattern};
use thinsheet::multigrid::block::BlockMatrix;
use thinsheet::multigrid::prolongation::loop_subdivision;
use thinsheet::multigrid::Multigrid;
use thinsheet::run::{run, RunOptions};

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn random(n: usize, seed: u64) -> Vec<f64> {
    let mut r = Lcg(seed);
    (0..n).map(|_| r.next()).collect()
}

/// A hierarchy of several levels on a deformed sheet (coarse_points small enough that the
/// 14-ring sheet has three levels), with the Hessian it was set up from.
fn hierarchy(text: &str, seed: u64) -> (Multigrid, HessianPattern, Vec<f64>, Vec<bool>) {
    let s = scene(text);
    let x = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.3, seed);
    let p = HessianPattern::new(&s.model, HessianKind::GaussNewton);
    let h = p.assemble(&s.model, &x);
    let params = MultigridConfig { coarse_points: 40, ..Default::default() };
    let mut mg = Multigrid::new(&s.model.held, &p.col_ptr, &p.row_idx, params).unwrap();
    assert!(mg.setup(&p.col_ptr, &p.row_idx, &h, 1e-8));
    (mg, p, h, s.model.held.clone())
}

#[test]
fn the_coarse_operator_is_pt_a_p() {
    // Pᵀ(A(P x)) against the Galerkin matrix's own product, on a sheet of odd rings
    // (the coarse hexagon reaches beyond the sheet).
    let s = scene(&dcone(11, 0.02, ""));
    let x = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.3, 2);
    let p = HessianPattern::new(&s.model, HessianKind::GaussNewton);
    let h = p.assemble(&s.model, &x);
    let a = BlockMatrix::from_lower(s.model.n_points, &p.col_ptr, &p.row_idx, &h);
    // The whole matrix reproduces the lower triangle's product.
    let v = random(3 * s.model.n_points, 9);
    let mut av = vec![0.0; v.len()];
    a.multiply(&v, &mut av);
    let reference = p.multiply(&h, &v);
    let err = av.iter().zip(&reference).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let scale = reference.iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(err <= 1e-13 * scale, "block product off by {err:e} (scale {scale:e})");
    // Back to the lower triangle (the coarsest level's factor reads it): the pattern and
    // the values come back exactly, and the values-only refill gives the same numbers.
    let (col_ptr, row_idx, val) = a.to_lower();
    assert_eq!((&col_ptr, &row_idx), (&p.col_ptr, &p.row_idx));
    assert_eq!(val, h);
    let mut refill = vec![1.0; 3];
    a.lower_values_into(&mut refill);
    assert_eq!(refill, h);
    let pr = loop_subdivision(11);
    let ac = a.galerkin(&pr);
    let xc = random(3 * pr.n_coarse, 4);
    let mut fine = vec![0.0; 3 * pr.n_fine];
    pr.interpolate_add(&xc, &mut fine);
    let mut afine = vec![0.0; fine.len()];
    a.multiply(&fine, &mut afine);
    let mut direct = vec![0.0; xc.len()];
    let pt = pr.transpose();
    for c in 0..pr.n_coarse {
        for (f, w) in pt.row(c) {
            for k in 0..3 {
                direct[3 * c + k] += w * afine[3 * f + k];
            }
        }
    }
    let mut galerkin = vec![0.0; xc.len()];
    ac.multiply(&xc, &mut galerkin);
    let err = galerkin.iter().zip(&direct).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let scale = direct.iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(err <= 1e-12 * scale, "PᵀAP off by {err:e} (scale {scale:e})");
}

#[test]
fn one_v_cycle_is_symmetric_positive_definite() {
    for (label, text) in [("d-cone", dcone(14, 0.01, "")), ("c-cone", ccone(14, 0.005, 1e-4))] {
        let (mut mg, _, _, held) = hierarchy(&text, 3);
        assert!(mg.levels().len() >= 3, "{label}: {} levels", mg.levels().len());
        let n = 3 * held.len();
        let apply = |mg: &mut Multigrid, v: &[f64]| {
            let mut w = v.to_vec();
            mg.apply(&mut w);
            w
        };
        for seed in 1..6 {
            let (u, v) = (random(n, seed), random(n, 100 + seed));
            let (bu, bv) = (apply(&mut mg, &u), apply(&mut mg, &v));
            let (ubv, vbu) = (dot(&u, &bv), dot(&v, &bu));
            // Rounding of a few dozen sparse products on numbers of this size.
            let scale = (dot(&u, &bu) * dot(&v, &bv)).sqrt();
            assert!((ubv - vbu).abs() <= 1e-10 * scale, "{label}: ⟨u, Bv⟩ = {ubv:e}, ⟨Bu, v⟩ = {vbu:e}");
            assert!(dot(&v, &bv) > 0.0, "{label}: ⟨v, Bv⟩ = {:e} ≤ 0", dot(&v, &bv));
        }
    }
}

#[test]
fn v_cycles_converge_as_a_solver() {
    // x ← x + B(b − A x) contracts the error on a thin sheet (h/R = 0.005 on a 14-ring
    // lattice: the bending/stretching gap the preconditioner is for), from a rough state
    // (points jiggled by 0.3 spacings). Regression bounds, measured 2026-12-17: one cycle
    // leaves 0.42 of the residual, later cycles contract by 0.65 each (four levels, degree 3)
    // — a modest solver, but as L-BFGS's H₀ it matches the exact factor's iteration count
    // (README); a bug in a smoother, a transfer or the coarse solve stalls it near 1.
    let (mut mg, p, mut h, _) = hierarchy(&ccone(14, 0.005, 1e-4), 5);
    for c in 0..p.dim {
        h[p.col_ptr[c]] += 1e-8 * h[p.col_ptr[c]].abs() + f64::MIN_POSITIVE;
    }
    let b = random(p.dim, 7);
    let mut x = vec![0.0; p.dim];
    let mut first = 0.0;
    let mut rels = Vec::new();
    for k in 0..20 {
        let ax = p.multiply(&h, &x);
        let mut r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
        let rel = dot(&r, &r).sqrt() / dot(&b, &b).sqrt();
        if k == 1 {
            first = rel;
        }
        rels.push(rel);
        mg.apply(&mut r);
        x.iter_mut().zip(&r).for_each(|(x, d)| *x += d);
    }
    let rate = (rels[19] / rels[9]).powf(0.1);
    assert!(first < 0.5, "one V-cycle leaves |r|/|b| = {first:e}");
    assert!(rate < 0.75, "V-cycles contract the residual by {rate:.3} each (from {first:.3} after one)");
}

/// The R/h = 100 d-cone of the regression test (every method reaches one minimum there,
/// README), with a hierarchy of three levels (20, 10 and 5 rings).
fn thin_scene(extra_solver: &str) -> String {
    format!(
        "{}[solver]\nmethod = \"lbfgs\"\n{extra_solver}\nmultigrid = {{ coarse_points = 100 }}\n",
        dcone(20, 0.01, "")
    )
}

#[test]
fn a_run_with_multigrid_reaches_the_direct_factors_minimum() {
    let s = scene(&thin_scene(""));
    let result = |pre: &str| {
        let dir = tempfile::tempdir().unwrap();
        let mut o = RunOptions::for_scene(dir.path().to_path_buf(), &s.config.solver);
        o.preconditioner = match pre {
            "multigrid" => thinsheet::config::PreconditionerKind::Multigrid,
            _ => thinsheet::config::PreconditionerKind::GaussNewton,
        };
        o.write = false;
        o.quiet = true;
        run(&s, "test", &o).unwrap()
    };
    let (gn, mg) = (result("gauss-newton"), result("multigrid"));
    assert!(gn.summary.converged && mg.summary.converged);
    let (eg, em) = (gn.summary.energy_total, mg.summary.energy_total);
    // Both converge to max force 1e-6 κ/R: their energies agree far below it.
    assert!((eg - em).abs() <= 1e-9 * eg, "energies {eg:e} (direct) and {em:e} (multigrid)");
    // The same state up to a symmetry: the two runs' lobes may point different ways.
    let (d, dr) = (
        distance_as_point_sets(&gn.positions, &mg.positions),
        distance_modulo_axial_rotation(&gn.positions, &mg.positions),
    );
    assert!(d < 1e-6, "the minima are {d:e} apart as point sets ({dr:e} modulo a rotation)");
    assert_eq!(mg.summary.method, "lbfgs/multigrid");
}

#[test]
fn a_multigrid_run_cut_and_resumed_ends_bit_for_bit_where_an_uninterrupted_one_does() {
    // The hierarchy is rebuilt on resume from the positions it was set up at; everything in
    // it (Lanczos start, row sums, Galerkin products) has a fixed order of operations.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("mg.toml");
    std::fs::write(&cfg, thin_scene("preconditioner = \"multigrid\"")).unwrap();
    assert_cut_and_resumed_run_is_bit_exact(&cfg, dir.path(), 37);
}

#[test]
fn nonsense_combinations_are_refused_naming_the_field() {
    let refuse = |text: String, field: &str, part: &str| {
        let e = thinsheet::config::SceneConfig::from_toml(&text, "mg.toml").expect_err("should be refused");
        assert!(e.field == field && e.rule.contains(part), "{e}");
    };
    let base = dcone(8, 0.01, "");
    refuse(
        format!("{base}[solver]\nmethod = \"cg\"\npreconditioner = \"multigrid\"\n"),
        "solver.preconditioner",
        "lbfgs",
    );
    refuse(
        format!("{}[solver]\npreconditioner = \"multigrid\"\n", dcone(8, 0.01, "symmetry = \"mirror\"")),
        "solver.preconditioner",
        "whole sheet",
    );
    refuse(format!("{base}[solver]\nmultigrid = {{ degree = 0 }}\n"), "solver.multigrid.degree", "1..=20");
    refuse(
        format!("{base}[solver]\nmultigrid = {{ smoothing_range = 0.5 }}\n"),
        "solver.multigrid.smoothing_range",
        "> 1",
    );
    // The flag on a reduced scene: refused by the run, with the reason.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("mirror.toml");
    std::fs::write(&cfg, dcone(8, 0.01, "symmetry = \"mirror\"")).unwrap();
    let o = run_command(&cfg, &dir.path().join("out"))
        .args(["--method", "lbfgs", "--preconditioner", "multigrid"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("whole sheet"), "{err}");
}
