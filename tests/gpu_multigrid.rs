//! The multigrid preconditioner on the GPU (issue 15, item 3; on lavapipe in CI:
//! WGPU_BACKEND=vulkan): the device V-cycle (shaders/mg_*.wgsl driven by
//! `multigrid::cycle`) against the host one, one synchronisation per cycle, values
//! refreshed after a rebuild, and L-BFGS runs with it on the device reaching the CPU run's
//! minimum — resumed bit for bit. A test that finds no adapter fails with the how-to message.

mod common;
use common::*;
use thinsheet::backend::gpu::{GpuBackend, GpuOptions, Precision};
use thinsheet::backend::Backend;
use thinsheet::config::{MultigridConfig, PreconditionerKind};
use thinsheet::model::hessian::{HessianKind, HessianPattern};
use thinsheet::multigrid::Multigrid;
use thinsheet::run::{run_with, RunOptions, Status};

fn open(s: &thinsheet::scene::Scene, p: Precision) -> GpuBackend {
    let opts = GpuOptions { precision: p, ..Default::default() };
    let b = GpuBackend::new(s.model.clone(), &opts).unwrap_or_else(|e| panic!("GPU backend unavailable: {e}"));
    println!("{}", b.describe());
    b
}

fn random(n: usize, seed: u64) -> Vec<f64> {
    let mut r = Lcg(seed);
    (0..n).map(|_| r.next()).collect()
}

/// max |a − b| / max |b|.
fn rel_max(a: &[f64], b: &[f64]) -> f64 {
    let err = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    err / b.iter().map(|y| y.abs()).fold(0.0, f64::max)
}

/// The device cycle against the host cycle on a hierarchy of four levels (14 → 7 → 4 → 2
/// rings), at two states in turn (the second a rebuild: new values on the device's
/// patterns), for one and for two cycles per application.
fn device_against_host(p: Precision, cycles: usize) -> f64 {
    let s = scene(&dcone(14, 0.01, ""));
    let hp = HessianPattern::new(&s.model, HessianKind::GaussNewton);
    let params = MultigridConfig { coarse_points: 40, cycles, ..Default::default() };
    let mut mg = Multigrid::new(&s.model.held, &hp.col_ptr, &hp.row_idx, params).unwrap();
    assert!(mg.levels().len() >= 4, "{} levels", mg.levels().len());
    let mut b = open(&s, p);
    let (q, r) = (b.alloc(), b.alloc());
    let mut worst: f64 = 0.0;
    for seed in [3, 4] {
        let x = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.3, seed);
        assert!(mg.setup(&hp.col_ptr, &hp.row_idx, &hp.assemble(&s.model, &x), 1e-8));
        let v = random(hp.dim, seed + 10);
        let mut host = v.clone();
        mg.apply(&mut host);
        b.upload(q, &v);
        let syncs = b.syncs();
        assert!(b.multigrid_apply(&mut mg, q, r), "the cycle did not run on the device");
        // The coarsest right-hand side is the only readback: one per cycle.
        assert_eq!(b.syncs() - syncs, cycles as u64, "host–device synchronisations of one application");
        let device = b.download(r);
        assert!(rel_max(&b.download(q), &v) <= 1e-7, "the cycle changed its input");
        let e = rel_max(&device, &host);
        println!("{p:?}, {cycles} cycle(s), state {seed}: device vs host {e:.2e}");
        worst = worst.max(e);
    }
    b.health().unwrap();
    worst
}

#[test]
fn the_device_v_cycle_is_the_host_one_in_f64() {
    // The same operations in the same order on the same numbers: they can differ only
    // where the device contracts a·b + c into one rounding, by a few units of 2⁻⁵³ per
    // operation, carried through the ~40 operations of a cycle. Bound: 1e-12 of the
    // largest component (measured 2026-12-17 on lavapipe, which does not contract: 0, bit
    // for bit).
    for cycles in [1, 2] {
        let e = device_against_host(Precision::F64, cycles);
        assert!(e <= 1e-12, "f64 device cycle off the host one by {e:e} ({cycles} cycles)");
    }
}

#[test]
fn the_device_v_cycle_in_f32_is_the_host_one_to_single_precision() {
    // f32 rounds every operation at 2⁻²⁴ ≈ 6e-8. The residual b − Ax of a thin sheet
    // cancels: stretching stiffness is (R/h)² = 10⁴ times bending, so the smoother's
    // residuals lose up to four digits of their f32 operands: 6e-8 · 10⁴ ≈ 6e-4, bound 1e-3
    // of the largest component (measured 1.2e-6 and 5.4e-6, 2026-12-17 on lavapipe). A wrong
    // kernel, transfer or coarse solve is off by O(1).
    let e = device_against_host(Precision::F32, 1);
    assert!(e <= 1e-3, "f32 device cycle off the host one by {e:e}");
}

#[test]
fn a_hierarchy_too_large_for_the_device_is_applied_on_the_host() {
    // A binding limit that the lattice's own buffers fit (the largest, ∂θ/∂x, is 12 reals
    // per edge: 176 kB here) and the fine operator's 3×3 blocks do not (≈ 19 per point:
    // 0.9 MB): the backend says so by returning false, and the result is the host's.
    let s = scene(&dcone(14, 0.01, ""));
    let hp = HessianPattern::new(&s.model, HessianKind::GaussNewton);
    let params = MultigridConfig { coarse_points: 40, ..Default::default() };
    let mut mg = Multigrid::new(&s.model.held, &hp.col_ptr, &hp.row_idx, params).unwrap();
    let x = jiggle(&s.model, &s.loaded(s.initial.clone()), 0.3, 3);
    assert!(mg.setup(&hp.col_ptr, &hp.row_idx, &hp.assemble(&s.model, &x), 1e-8));
    let opts = GpuOptions { max_binding_size: Some(400_000), ..Default::default() };
    let mut b = GpuBackend::new(s.model.clone(), &opts).unwrap_or_else(|e| panic!("GPU backend unavailable: {e}"));
    let (q, r) = (b.alloc(), b.alloc());
    let v = random(hp.dim, 13);
    b.upload(q, &v);
    assert!(!b.multigrid_apply(&mut mg, q, r), "a 0.9 MB operator ran under a 400 kB binding limit");
    let mut host = v.clone();
    mg.apply(&mut host);
    assert_eq!(b.download(r), host);
}

/// The R/h = 100 d-cone of tests/multigrid.rs (three levels: 20, 10 and 5 rings).
fn thin_scene() -> String {
    format!(
        "{}[solver]\nmethod = \"lbfgs\"\npreconditioner = \"multigrid\"\nmultigrid = {{ coarse_points = 100 }}\n",
        dcone(20, 0.01, "")
    )
}

#[test]
fn lbfgs_with_the_device_multigrid_follows_the_cpu_run() {
    let s = scene(&thin_scene());
    let relax = |b: &mut dyn FnMut(&RunOptions) -> thinsheet::run::RunResult| {
        let mut o = RunOptions::for_scene(std::path::PathBuf::new(), &s.config.solver);
        o.write = false;
        o.quiet = true;
        b(&o)
    };
    let mut cpu = thinsheet::backend::cpu::CpuBackend::new(s.model.clone());
    let rc = relax(&mut |o| run_with(&mut cpu, &s, "test", o).unwrap());
    let mut gpu = open(&s, Precision::F64);
    let rg = relax(&mut |o| run_with(&mut gpu, &s, "test", o).unwrap());
    for (name, r) in [("CPU", &rc), ("GPU", &rg)] {
        assert_eq!(r.summary.status, Status::Converged, "{name}: {}", r.summary.stop_reason);
        assert_eq!(r.summary.method, "lbfgs/multigrid");
        println!(
            "{name}: {} iterations, E = {:.15e}, {} syncs",
            r.summary.iterations, r.summary.energy_total, r.summary.host_device_syncs
        );
    }
    let (pc, pg) = (rc.summary.preconditioner.unwrap(), rg.summary.preconditioner.unwrap());
    assert_eq!(pc.device_solves, 0, "the CPU backend has no device");
    assert!(
        pg.solves > 0 && pg.device_solves == pg.solves,
        "{} of {} applications on the device",
        pg.device_solves,
        pg.solves
    );
    // Same minimum (both at max force 1e-6 κ/R), in about the same iterations: the device
    // cycle differs from the host one by rounding only.
    let (ec, eg) = (rc.summary.energy_total, rg.summary.energy_total);
    assert!((ec - eg).abs() <= 1e-10 * ec, "GPU minimum {eg:e} vs CPU {ec:e}");
    let (ic, ig) = (rc.summary.iterations as f64, rg.summary.iterations as f64);
    assert!((ig - ic).abs() <= 0.1 * ic, "iterations: GPU {ig} vs CPU {ic}");
    assert_eq!(PreconditionerKind::Multigrid.name(), "multigrid");
}

#[test]
fn a_gpu_multigrid_run_cut_and_resumed_ends_bit_for_bit_where_an_uninterrupted_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("scene.toml");
    std::fs::write(&cfg, thin_scene()).unwrap();
    assert_cut_and_resumed_run_is_bit_exact_with(&cfg, dir.path(), 40, &["--backend", "gpu"]);
}
