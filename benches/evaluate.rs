//! Criterion benchmark of one CPU energy-and-gradient evaluation (`cargo bench`).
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

criterion_group!(benches, evaluate);
criterion_main!(benches);
