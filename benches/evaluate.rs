//! Criterion benchmarks of one CPU energy-and-gradient evaluation and of the Gauss–Newton
//! preconditioner's assembly + numeric factorization and solve (`cargo bench`).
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
        group.bench_function(format!("factor_{n}_points"), |bench| {
            bench.iter(|| gn.factor(&scene.model, &x, 0).expect("finite state"))
        });
        let mut v: Vec<f64> = (0..3 * n).map(|i| ((i % 7) as f64 - 3.0) * 1e-3).collect();
        group.bench_function(format!("solve_{n}_points"), |bench| bench.iter(|| gn.solve(&mut v)));
    }
    group.finish();
}

criterion_group!(benches, evaluate, gauss_newton);
criterion_main!(benches);
