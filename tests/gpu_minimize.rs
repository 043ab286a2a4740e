//! Minimization on the GPU backend (on lavapipe in CI: WGPU_BACKEND=vulkan): the device
//! FIRE batch against the host reference FIRE, stop conditions inside a batch, and full
//! relaxations (FIRE batches, CG through the generic Backend operations, L-BFGS with the
//! host-side Gauss–Newton factor) reaching the CPU minimum. A test that finds no adapter fails with the how-to message.

use thinsheet::backend::cpu::CpuBackend;
use thinsheet::backend::gpu::{GpuBackend, GpuOptions, Precision};
use thinsheet::backend::{Backend, Vector};
use thinsheet::config::SceneConfig;
use thinsheet::minimize::fire::{reference_steps, FireBatch, FireParams, FireState};
use thinsheet::minimize::Method;
use thinsheet::minimize::PreconditionerKind;
use thinsheet::run::{run_with, RunOptions, Status};
use thinsheet::scene::Scene;

fn scene(text: &str) -> Scene {
    Scene::build(&SceneConfig::from_toml(text, "test.toml").unwrap_or_else(|e| panic!("{e}")))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn open(s: &Scene, p: Precision) -> GpuBackend {
    let opts = GpuOptions { precision: p, ..Default::default() };
    let b = GpuBackend::new(s.model.clone(), &opts).unwrap_or_else(|e| panic!("GPU backend unavailable: {e}"));
    println!("{}", b.describe());
    b
}

fn dcone(rings: usize, h: f64, solver: &str) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.1\n\
         [initial]\nshape = \"cone\"\ndepth = 0.1\nperturb = 0.01\n{solver}"
    )
}

fn ccone_force(rings: usize, h: f64) -> String {
    format!(
        "[lattice]\nkind = \"cone\"\nrings = {rings}\nside = 1.5\nhalf_angle_deg = 84.29\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"force\"\nforce = 1e-5\n[initial]\nshape = \"cone\"\nperturb = 0.005\n"
    )
}

/// FIRE state as run.rs sets it up: masses from the diagonal stiffness, caps of 0.1 local
/// spacing.
fn fire_setup<B: Backend>(b: &mut B, s: &Scene) -> FireState {
    let m = &s.model;
    let w: Vec<f64> = m.diagonal_stiffness().iter().flat_map(|&k| [1.0 / k; 3]).collect();
    let cap: Vec<f64> = m.local_spacing().iter().flat_map(|&sp| [0.1 * sp; 3]).collect();
    let (x, v, g, wv, cv) = (b.alloc(), b.alloc(), b.alloc(), b.alloc(), b.alloc());
    b.upload(x, &s.initial);
    b.upload(wv, &w);
    b.upload(cv, &cap);
    FireState::new(FireParams::default(), x, v, g, wv, cv)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn compare(tag: &str, gb: &FireBatch, cb: &FireBatch, gs: &FireState, cs: &FireState) {
    assert_eq!(gb.steps, cb.steps, "{tag}: steps");
    assert_eq!((gb.converged, gb.failed), (cb.converged, cb.failed), "{tag}: flags");
    assert_eq!((gs.s.n_pos, gs.s.n_neg, gs.s.iteration), (cs.s.n_pos, cs.s.n_neg, cs.s.iteration), "{tag}: counters");
    assert!(
        rel(gs.s.dt, cs.s.dt) <= 1e-12 && rel(gs.s.alpha, cs.s.alpha) <= 1e-12,
        "{tag}: dt/alpha {:?} vs {:?}",
        gs.s,
        cs.s
    );
    let e = rel(gb.eval.energy.total(), cb.eval.energy.total());
    assert!(e <= 1e-10, "{tag}: energy GPU {} vs CPU {} (rel {e:e})", gb.eval.energy.total(), cb.eval.energy.total());
    assert!(rel(gb.max_force, cb.max_force) <= 1e-8, "{tag}: max force {} vs {}", gb.max_force, cb.max_force);
    assert!(rel(gb.rms_force, cb.rms_force) <= 1e-8, "{tag}: rms force {} vs {}", gb.rms_force, cb.rms_force);
}

/// Runs batches of `sizes` on both backends, comparing after each; returns the GPU state.
fn mirror(s: &Scene, sizes: &[usize]) -> (GpuBackend, FireState) {
    let mut gpu = open(s, Precision::F64);
    let mut cpu = CpuBackend::new(s.model.clone());
    let mut gs = fire_setup(&mut gpu, s);
    let mut cs = fire_setup(&mut cpu, s);
    let syncs0 = gpu.syncs();
    for (i, &n) in sizes.iter().enumerate() {
        let gb = gpu.fire_steps(&mut gs, n).expect("the GPU backend runs FIRE on the device");
        let cb = reference_steps(&mut cpu, &mut cs, n);
        println!(
            "batch {i}: {n} steps, E GPU {:.15e} CPU {:.15e}, max|F| {:.3e}, dt {:.4} α {:.4} n+ {} n− {}",
            gb.eval.energy.total(),
            cb.eval.energy.total(),
            gb.max_force,
            gs.s.dt,
            gs.s.alpha,
            gs.s.n_pos,
            gs.s.n_neg
        );
        compare(&format!("batch {i}"), &gb, &cb, &gs, &cs);
    }
    assert_eq!(gpu.syncs() - syncs0, sizes.len() as u64, "one host read per FIRE batch");
    let xg = gpu.download(gs.x);
    let xc = cpu.download(cs.x);
    let d = max_diff(&xg, &xc);
    println!("positions after {} iterations: max |GPU − CPU| = {d:.2e}", gs.s.iteration);
    assert!(d <= 1e-10, "positions differ by {d:e}");
    (gpu, gs)
}

#[test]
fn gpu_fire_batches_follow_the_cpu_reference() {
    // Deflection control (held centre, wall).
    let s = scene(&dcone(6, 0.03, ""));
    let (mut gpu, gs) = mirror(&s, &[1, 49, 150, 100]);
    let xg = gpu.download(gs.x);
    // Batch boundaries do not change the arithmetic: one batch of 300 gives the same bits.
    let mut gpu2 = open(&s, Precision::F64);
    let mut gs2 = fire_setup(&mut gpu2, &s);
    let b2 = gpu2.fire_steps(&mut gs2, 300).expect("the GPU backend runs FIRE on the device");
    assert_eq!(b2.steps, 300);
    let x2 = gpu2.download(gs2.x);
    assert!(
        x2.iter().zip(&xg).all(|(a, b)| a.to_bits() == b.to_bits()),
        "one batch of 300 differs from batches 1+49+150+100"
    );
    assert_eq!(gs2.s, gs.s);
    // Force control on a c-cone (push potential, seam).
    mirror(&scene(&ccone_force(6, 0.03)), &[120, 80]);
}

#[test]
fn stop_conditions_inside_a_batch_make_the_rest_of_it_a_no_op() {
    let s = scene(&dcone(6, 0.03, ""));
    // Where does the reference converge for a loose tolerance?
    let mut cpu = CpuBackend::new(s.model.clone());
    let mut cs = fire_setup(&mut cpu, &s);
    let first = reference_steps(&mut cpu, &mut cs, 0);
    cs.tol_max = 0.05 * first.max_force;
    cs.tol_rms = 0.05 * first.rms_force;
    let cb = reference_steps(&mut cpu, &mut cs, 2000);
    assert!(cb.converged && cb.steps > 10, "reference did not converge: {cb:?}");
    println!("reference converged after {} iterations", cb.steps);

    let mut gpu = open(&s, Precision::F64);
    let mut gs = fire_setup(&mut gpu, &s);
    gs.tol_max = cs.tol_max;
    gs.tol_rms = cs.tol_rms;
    let gb = gpu.fire_steps(&mut gs, cb.steps as usize + 300).expect("the GPU backend runs FIRE on the device");
    compare("converged batch", &gb, &cb, &gs, &cs);
    let x1 = gpu.download(gs.x);
    let again = gpu.fire_steps(&mut gs, 100).expect("the GPU backend runs FIRE on the device");
    assert!(again.converged && again.steps == 0, "{again:?}");
    assert_eq!(gpu.download(gs.x), x1, "a converged batch moved the points");

    // Failure: n_neg_max = 0 fails at the first uphill step (v = 0 at the start).
    let mut st = fire_setup(&mut cpu, &s);
    st.params.n_neg_max = 0;
    let rc = reference_steps(&mut cpu, &mut st, 50);
    let mut st = fire_setup(&mut gpu, &s);
    st.params.n_neg_max = 0;
    let rg = gpu.fire_steps(&mut st, 50).expect("the GPU backend runs FIRE on the device");
    for (name, r) in [("cpu", rc), ("gpu", rg)] {
        assert!(r.failed && !r.converged && r.steps == 0, "{name}: {r:?}");
    }
}

fn vec_of<B: Backend>(b: &mut B, v: Vector) -> Vec<f64> {
    b.download(v)
}

#[test]
fn gpu_f32_fire_descends() {
    let s = scene(&dcone(6, 0.03, ""));
    let mut gpu = open(&s, Precision::F32);
    let mut gs = fire_setup(&mut gpu, &s);
    let b0 = gpu.fire_steps(&mut gs, 0).expect("the GPU backend runs FIRE on the device");
    let b1 = gpu.fire_steps(&mut gs, 400).expect("the GPU backend runs FIRE on the device");
    println!(
        "f32 FIRE: E {:.6e} → {:.6e}, max|F| {:.3e} → {:.3e}",
        b0.eval.energy.total(),
        b1.eval.energy.total(),
        b0.max_force,
        b1.max_force
    );
    assert!(!b1.failed && b1.steps == 400);
    assert!(b1.eval.energy.total() < b0.eval.energy.total() && b1.max_force < b0.max_force);
    assert!(vec_of(&mut gpu, gs.x).iter().all(|v| v.is_finite()));
}

fn relax<B: Backend>(b: &mut B, s: &Scene, method: Method) -> thinsheet::run::RunResult {
    relax_with(b, s, method, PreconditionerKind::Diagonal)
}

fn relax_with<B: Backend>(b: &mut B, s: &Scene, method: Method, pre: PreconditionerKind) -> thinsheet::run::RunResult {
    let mut o = RunOptions::new(std::path::PathBuf::new());
    o.method = method;
    o.preconditioner = pre;
    o.write = false;
    let t0 = std::time::Instant::now();
    let r = run_with(b, s, "test", &o).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "{} on {}: {:?} after {} iterations, {} evaluations, {} syncs, {:.2} s; E = {:.15e}",
        r.summary.method,
        r.summary.backend.kind,
        r.summary.status,
        r.summary.iterations,
        r.summary.evaluations,
        r.summary.host_device_syncs,
        t0.elapsed().as_secs_f64(),
        r.summary.energy_total
    );
    r
}

#[test]
fn gpu_fire_reaches_the_cpu_minimum() {
    let s = scene(&dcone(7, 0.03, "[solver]\nforce_tol = 1e-9\nrms_tol = 1e-10\nmax_iters = 100000\n"));
    let mut cpu = CpuBackend::new(s.model.clone());
    let rc = relax(&mut cpu, &s, Method::Fire);
    let mut gpu = open(&s, Precision::F64);
    let rg = relax(&mut gpu, &s, Method::Fire);
    assert_eq!(rc.summary.status, Status::Converged, "{}", rc.summary.stop_reason);
    assert_eq!(rg.summary.status, Status::Converged, "{}", rg.summary.stop_reason);
    let e = rel(rg.summary.energy_total, rc.summary.energy_total);
    println!("FIRE minimum: GPU vs CPU relative {e:.2e}");
    assert!(e <= 1e-8, "GPU FIRE minimum {} vs CPU {} (rel {e:e})", rg.summary.energy_total, rc.summary.energy_total);
    assert!(rg.summary.host_device_syncs < rg.summary.iterations / 20, "FIRE on the GPU read back too often");
}

#[test]
fn gpu_cg_through_the_generic_operations_reaches_the_cpu_minimum() {
    // Small: CG reads a scalar back at every line-search step (about 9 syncs per
    // iteration), which costs about half a millisecond each on lavapipe.
    for text in [dcone(5, 0.03, "[solver]\nforce_tol = 1e-8\nrms_tol = 1e-9\nmax_iters = 100000\n")] {
        let s = scene(&text);
        let mut cpu = CpuBackend::new(s.model.clone());
        let rc = relax(&mut cpu, &s, Method::Cg);
        let mut gpu = open(&s, Precision::F64);
        let rg = relax(&mut gpu, &s, Method::Cg);
        assert_eq!(rc.summary.status, Status::Converged, "{}", rc.summary.stop_reason);
        assert_eq!(rg.summary.status, Status::Converged, "{}", rg.summary.stop_reason);
        let e = rel(rg.summary.energy_total, rc.summary.energy_total);
        println!("CG minimum: GPU vs CPU relative {e:.2e}");
        assert!(e <= 1e-8, "GPU CG minimum {} vs CPU {} (rel {e:e})", rg.summary.energy_total, rc.summary.energy_total);
    }
}

#[test]
fn gpu_lbfgs_with_the_host_gauss_newton_factor_follows_the_cpu_run() {
    // The factor lives on the host: each iteration downloads the gradient and uploads the
    // direction. In f64 the device and host evaluations agree to rounding, so the runs take
    // the same number of iterations to the same minimum.
    let s = scene(&dcone(7, 0.01, "[solver]\nforce_tol = 1e-9\nrms_tol = 1e-10\n"));
    let mut cpu = CpuBackend::new(s.model.clone());
    let rc = relax_with(&mut cpu, &s, Method::Lbfgs, PreconditionerKind::GaussNewton);
    let mut gpu = open(&s, Precision::F64);
    let rg = relax_with(&mut gpu, &s, Method::Lbfgs, PreconditionerKind::GaussNewton);
    assert_eq!(rc.summary.status, Status::Converged, "{}", rc.summary.stop_reason);
    assert_eq!(rg.summary.status, Status::Converged, "{}", rg.summary.stop_reason);
    let e = rel(rg.summary.energy_total, rc.summary.energy_total);
    assert!(e <= 1e-10, "GPU minimum {} vs CPU {} (rel {e:e})", rg.summary.energy_total, rc.summary.energy_total);
    let (ic, ig) = (rc.summary.iterations as f64, rg.summary.iterations as f64);
    assert!((ig - ic).abs() <= 0.1 * ic, "iterations: GPU {ig} vs CPU {ic}");
}
