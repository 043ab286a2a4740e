//! The Gauss–Newton Hessian behind L-BFGS's sparse preconditioner: exact where the
//! neglected terms vanish (a stress-free flat sheet), positive semi-definite everywhere, the
//! wall's normal stiffness right, and a factor that actually solves P y = r.

mod common;
use common::*;
use thinsheet::minimize::precond::GaussNewton;
use thinsheet::model::hessian::{HessianKind, HessianPattern};
use thinsheet::model::Model;

fn random_vector(m: &Model, seed: u64) -> Vec<f64> {
    let mut r = Lcg(seed);
    (0..3 * m.n_points).map(|i| if m.held[i / 3] { 0.0 } else { r.next() }).collect()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// Central difference of the gradient along v: the exact Hessian times v, to O(h²).
fn hessian_times_fd(m: &Model, x: &[f64], v: &[f64], h: f64) -> Vec<f64> {
    let shifted = |s: f64| {
        let y: Vec<f64> = x.iter().zip(v).map(|(a, b)| a + s * b).collect();
        eval(m, &y).1
    };
    let (gp, gm) = (shifted(h), shifted(-h));
    gp.iter().zip(&gm).map(|(a, b)| (a - b) / (2.0 * h)).collect()
}

#[test]
fn gauss_newton_is_the_exact_hessian_of_a_stress_free_flat_sheet() {
    // At rest ∂E/∂Δ = ∂E/∂θ = 0, so the terms Gauss–Newton drops vanish: H must match the
    // finite-difference Hessian of the full model, stretching and bending both (h = 0.01 on
    // a lattice spacing ~0.1 makes them comparable), on a variable-density lattice.
    let s = scene(
        "[lattice]\nkind = \"disk\"\nrings = 10\nside = 1.5\n[[lattice.density]]\nr = 0.5\nw = 0.2\ns = -0.02\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.05\n[loading]\nmode = \"none\"\n[initial]\nshape = \"flat\"\n",
    );
    let p = HessianPattern::new(&s.model, HessianKind::GaussNewton);
    let h = p.assemble(&s.model, &s.initial);
    for seed in 1..4 {
        let v = random_vector(&s.model, seed);
        let hv = p.multiply(&h, &v);
        // Out-of-plane components only see bending at rest; in-plane ones only stretching.
        for (label, mask) in [("in-plane", [1.0, 1.0, 0.0]), ("normal", [0.0, 0.0, 1.0])] {
            let vm: Vec<f64> = v.iter().enumerate().map(|(i, a)| a * mask[i % 3]).collect();
            let hv = p.multiply(&h, &vm);
            let fd = hessian_times_fd(&s.model, &s.initial, &vm, 1e-5);
            let err: Vec<f64> = hv.iter().zip(&fd).map(|(a, b)| a - b).collect();
            let rel = norm(&err) / norm(&fd);
            assert!(rel < 1e-6, "{label} seed {seed}: |Hv − FD| / |FD| = {rel:e}");
        }
        assert!(norm(&hv) > 0.0);
    }
}

#[test]
fn gauss_newton_hessian_is_positive_semidefinite_on_deformed_sheets() {
    for text in [dcone(8, 0.03, ""), ccone(8, 0.01, 1e-4), dcone_force(8, 0.01, 1e-4)] {
        let s = scene(&text);
        let x = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.3, 7);
        let p = HessianPattern::new(&s.model, HessianKind::GaussNewton);
        let h = p.assemble(&s.model, &x);
        assert!(h.iter().all(|v| v.is_finite()));
        for seed in 1..20 {
            let v = random_vector(&s.model, seed);
            let q: f64 = p.multiply(&h, &v).iter().zip(&v).map(|(a, b)| a * b).sum();
            assert!(q >= 0.0, "vᵀHv = {q:e} < 0 (seed {seed})");
        }
    }
}

#[test]
fn wall_normal_stiffness_is_the_second_derivative_along_the_distance_gradient() {
    // Along ∇s the distance s grows linearly, so d²U/dt² = U''(s) = nᵀHn exactly.
    let s = scene(&ccone(8, 0.01, 1e-4));
    let wall = s.model.wall.expect("the c-cone has a rim wall");
    for x in [[1.01f64, 0.02, -0.015], [0.97, -0.1, -0.02], [0.3, 0.95, -0.03]] {
        let rho = (x[0] * x[0] + x[1] * x[1]).sqrt();
        let d = [(rho - 1.0) * x[0] / rho, (rho - 1.0) * x[1] / rho, x[2]];
        let dn = norm(&d);
        let n = [d[0] / dn, d[1] / dn, d[2] / dn];
        let h = wall.normal_hessian(x);
        let nhn: f64 = (0..3).map(|a| (0..3).map(|b| n[a] * h[a][b] * n[b]).sum::<f64>()).sum();
        let u = |t: f64| wall.point([x[0] + t * n[0], x[1] + t * n[1], x[2] + t * n[2]]).0;
        let dt = 1e-4 * dn;
        let fd = (u(dt) - 2.0 * u(0.0) + u(-dt)) / (dt * dt);
        assert!((nhn - fd).abs() <= 1e-5 * fd.abs(), "at {x:?}: nᵀHn = {nhn:e}, FD {fd:e}");
    }
}

#[test]
fn the_factor_solves_the_shifted_system() {
    let s = scene(&dcone(8, 0.03, ""));
    let x = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.3, 3);
    let mut gn = GaussNewton::new(&s.model, None, 10, None).unwrap();
    gn.factor(&s.model, &x, 0).unwrap();
    let p = HessianPattern::new(&s.model, HessianKind::GaussNewton);
    let mut h = p.assemble(&s.model, &x);
    // P = H + μ diag(H) (the diagonal entry leads each column of the lower triangle).
    let mu = gn.stats.max_shift;
    for c in 0..p.dim {
        h[p.col_ptr[c]] *= 1.0 + mu;
    }
    let r = random_vector(&s.model, 5);
    let mut y = r.clone();
    gn.solve(&mut y);
    let py = p.multiply(&h, &y);
    let err: Vec<f64> = py.iter().zip(&r).map(|(a, b)| a - b).collect();
    let rel = norm(&err) / norm(&r);
    assert!(rel < 1e-6, "|P P⁻¹ r − r| / |r| = {rel:e}");
    assert_eq!(gn.stats.factorizations, 1);
}

#[test]
fn a_non_finite_state_fails_the_factorization_with_a_reason_not_a_panic() {
    let s = scene(&dcone(6, 0.03, ""));
    let mut x = s.loaded(s.initial.clone());
    x[3 * 5 + 2] = f64::NAN;
    let mut gn = GaussNewton::new(&s.model, None, 10, None).unwrap();
    let e = gn.factor(&s.model, &x, 40).unwrap_err();
    assert!(e.contains("iteration 40") && e.contains("non-finite"), "{e}");
    assert_eq!(gn.failure.as_deref(), Some(e.as_str()));
}

#[test]
fn a_refactorization_in_reused_storage_solves_as_a_fresh_factor_does() {
    // The preconditioner keeps H's values, the shift and the factor's storage across
    // refreshes: nothing of the first state may leak into the second one's solve.
    let s = scene(&dcone(8, 0.03, ""));
    let first = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.3, 3);
    let second = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.5, 11);
    let mut reused = GaussNewton::new(&s.model, None, 10, None).unwrap();
    reused.factor(&s.model, &first, 0).unwrap();
    reused.factor(&s.model, &second, 10).unwrap();
    let mut fresh = GaussNewton::new(&s.model, None, 10, None).unwrap();
    fresh.factor(&s.model, &second, 10).unwrap();
    let r = random_vector(&s.model, 5);
    let (mut a, mut b) = (r.clone(), r);
    reused.solve(&mut a);
    fresh.solve(&mut b);
    assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()), "the solves differ");
    assert_eq!(reused.at_x, second);
    // And an assembly into a buffer of stale values of the wrong length is a fresh one.
    let p = thinsheet::model::symmetry::SystemHessian::new(&s.model, HessianKind::GaussNewton, None);
    let mut stale = vec![f64::NAN; p.nnz() + 7];
    p.assemble_into(&s.model, &second, HessianKind::GaussNewton, &mut stale);
    assert_eq!(stale, p.assemble(&s.model, &second));
}
