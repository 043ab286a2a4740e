//! The geometric nested-dissection ordering of the direct factor (issue 15): a permutation of
//! every unknown, and on a sheet a fill within a few percent of faer's AMD (measured: 9%
//! more at 10k points, 1.3% less at 1M, README "The direct factor's growth").

use thinsheet::model::hessian::{HessianKind, HessianPattern};
use thinsheet::sparse::{coupled_points, expand_order, nested_dissection, SparseFactor};

#[test]
fn nested_dissection_orders_every_unknown_once_and_fills_like_amd() {
    let scene = thinsheet::bench::dcone_scene(30, 1.0 / 866.0);
    let m = &scene.model;
    let p = HessianPattern::new(m, HessianKind::GaussNewton);
    let coupled = coupled_points(m.n_points, 3, &p.col_ptr, &p.row_idx);
    let points = nested_dissection(&scene.lattice.rest, &coupled, 64);
    let mut seen = vec![false; m.n_points];
    for &v in &points {
        assert!(!seen[v], "point {v} ordered twice");
        seen[v] = true;
    }
    assert!(seen.iter().all(|&s| s), "every point ordered");
    let order = expand_order(&points, 3);
    let nd = SparseFactor::with_order(p.dim, p.col_ptr.clone(), p.row_idx.clone(), Some(&order)).unwrap();
    let amd = SparseFactor::new(p.dim, p.col_ptr.clone(), p.row_idx.clone()).unwrap();
    let ratio = nd.factor_nnz() as f64 / amd.factor_nnz() as f64;
    println!("nnz(L): nested dissection {}, AMD {} (ratio {ratio:.3})", nd.factor_nnz(), amd.factor_nnz());
    // A broken dissection (a separator that does not separate, halves ordered badly) shows
    // far above AMD; the natural lattice order fills several times more.
    let natural: Vec<usize> = (0..p.dim).collect();
    let nat = SparseFactor::with_order(p.dim, p.col_ptr.clone(), p.row_idx.clone(), Some(&natural)).unwrap();
    println!("natural order: {}", nat.factor_nnz());
    assert!(ratio < 1.25, "nested dissection fills {ratio:.2}× AMD's");
    assert!(nat.factor_nnz() > 2 * nd.factor_nnz(), "the natural order should fill far more");
    // An order that is not a permutation is refused, not a panic.
    assert!(SparseFactor::with_order(p.dim, p.col_ptr.clone(), p.row_idx.clone(), Some(&order[1..])).is_err());
    let mut twice = order.clone();
    twice[0] = twice[1];
    assert!(SparseFactor::with_order(p.dim, p.col_ptr.clone(), p.row_idx.clone(), Some(&twice)).is_err());
}
