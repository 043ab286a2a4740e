//! Criterion benchmarks of one CPU energy-and-gradient evaluation and of the Gauss–Newton
//! preconditioner's assembly + numeric factorization and solve, and of the exact Hessian's
//! assembly, and of the pattern turn that follows Newton's escape from a saddle
//! (`cargo bench`).
//! The README's table comes from `thinsheet bench`, which also reports iterations to
//! convergence per method.

use criterion::{criterion_group, criterion_main, Criterion};
use thinsheet::backend::cpu::CpuBackend;
use thinsheet::backend::Backend;
use thinsheet::bench::dcone_scene;

fn evaluate(c: &mut Criterion) {
    let mut group = c.benchmark_group("cpu_evaluate");
    group.sample_size(10);
    for rings in [58usize, 150] {
        let scene = dcone_scene(rings, 0.01);
        let mut b = CpuBackend::new(scene.model.clone());
        let (x, g) = (b.alloc(), b.alloc());
        b.upload(x, &scene.initial);
        group.bench_function(format!("{}_points", scene.resolved.n_points), |bench| bench.iter(|| b.evaluate(x, g)));
    }
    group.finish();
}

fn gauss_newton(c: &mut Criterion) {
    use thinsheet::minimize::precond::GaussNewton;
    let mut group = c.benchmark_group("gauss_newton");
    group.sample_size(10);
    for rings in [58usize, 150] {
        let scene = dcone_scene(rings, 0.01);
        let x = scene.loaded(scene.initial.clone());
        let mut gn = GaussNewton::new(&scene.model, None, 10, None).unwrap();
        let n = scene.resolved.n_points;
        let mut v: Vec<f64> = (0..3 * n).map(|i| ((i % 7) as f64 - 3.0) * 1e-3).collect();
        // On rayon's pool, as the binary runs (`thinsheet::on_pool`), and called from
        // outside it, as before: side by side, the cost of the thread wake-ups.
        group.bench_function(format!("factor_{n}_points"), |bench| {
            bench.iter(|| thinsheet::on_pool(|| gn.factor(&scene.model, &x, 0).expect("finite state")))
        });
        group.bench_function(format!("solve_{n}_points"), |bench| {
            bench.iter(|| thinsheet::on_pool(|| gn.solve(&mut v)))
        });
        group.bench_function(format!("factor_{n}_points_outside_pool"), |bench| {
            bench.iter(|| gn.factor(&scene.model, &x, 0).expect("finite state"))
        });
        group.bench_function(format!("solve_{n}_points_outside_pool"), |bench| bench.iter(|| gn.solve(&mut v)));
    }
    group.finish();
}

/// Assembly of Newton's exact Hessian and of the Gauss–Newton one on the same pattern (each
/// Newton iteration assembles one, a Gauss–Newton step both).
fn hessian(c: &mut Criterion) {
    use thinsheet::model::hessian::{HessianKind, HessianPattern};
    let mut group = c.benchmark_group("hessian_assembly");
    group.sample_size(10);
    for rings in [58usize, 150] {
        let scene = dcone_scene(rings, 0.01);
        let x = scene.loaded(scene.initial.clone());
        let pattern = HessianPattern::new(&scene.model, HessianKind::Exact);
        let n = scene.resolved.n_points;
        for kind in [HessianKind::Exact, HessianKind::GaussNewton] {
            group.bench_function(format!("{kind:?}_{n}_points").to_lowercase(), |bench| {
                bench.iter(|| pattern.assemble_as(&scene.model, &x, kind))
            });
        }
    }
    group.finish();
}

/// One pattern turn (`minimize::turn`) by 11°, the main job's: the interpolation of every
/// point's displacement, including the hexagon's corners that turn off the lattice.
fn pattern_turn(c: &mut Criterion) {
    use thinsheet::minimize::turn::PatternTurn;
    let mut group = c.benchmark_group("pattern_turn");
    group.sample_size(10);
    for rings in [58usize, 150] {
        let scene = dcone_scene(rings, 0.01);
        let x = scene.loaded(scene.initial.clone());
        let turn = PatternTurn::new(&scene.lattice).expect("a hexagonal lattice");
        let held = vec![false; scene.resolved.n_points];
        group.bench_function(format!("{}_points", scene.resolved.n_points), |bench| {
            bench.iter(|| turn.turned(&x, 11f64.to_radians(), &held))
        });
    }
    group.finish();
}

criterion_group!(benches, evaluate, gauss_newton, hessian, pattern_turn);
criterion_main!(benches);
