//! The GPU backend through the command line: `run --backend gpu` reaches the CPU answer,
//! resumes from a checkpoint bit for bit (FIRE and L-BFGS, f64 and f32) and
//! reports its host–device synchronisations; `adapters` lists the adapter. On a machine
//! without a GPU these need a software Vulkan driver (`.ci/run` installs lavapipe).

mod common;
use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_thinsheet"));
    c.env("WGPU_BACKEND", std::env::var("WGPU_BACKEND").unwrap_or_else(|_| "vulkan".into()));
    c
}

#[test]
fn adapters_are_listed_with_f64_support_and_limits() {
    let o = bin().arg("adapters").output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "no GPU adapter: {}\ninstall a Vulkan driver (apt-get install mesa-vulkan-drivers for lavapipe) and set WGPU_BACKEND=vulkan",
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{text}");
    assert!(text.contains("f64") && text.contains("max storage binding"));
}

#[test]
fn run_on_the_gpu_in_f64_reaches_the_cpu_answer() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("scene.toml");
    std::fs::write(&cfg, common::dcone(6, 0.05, "")).unwrap();
    let mut energies = Vec::new();
    for backend in ["cpu", "gpu"] {
        let out = dir.path().join(backend);
        let o = common::run_command(&cfg, &out)
            .args(["--method", "fire", "--backend", backend, "--precision", "f64"])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{backend}: {}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(s["backend"]["kind"], backend);
        if backend == "gpu" {
            println!("adapter: {}", s["backend"]["device"]);
            let syncs = s["host_device_syncs"].as_u64().unwrap();
            let iters = s["iterations"].as_u64().unwrap();
            assert!(syncs > 0 && syncs * 50 < iters, "{syncs} syncs for {iters} FIRE iterations");
        }
        energies.push(s["energy_total"].as_f64().unwrap());
    }
    let rel = (energies[1] - energies[0]).abs() / energies[0];
    assert!(rel <= 1e-8, "GPU f64 energy differs from the CPU's by {rel:e}");
}

/// iterations, total energy and the bits of every coordinate of OUT/state.vtu.
fn outcome(out: &std::path::Path) -> (u64, u64, Vec<u64>) {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let vtu = thinsheet::io::vtu::read_vtu(&out.join("state.vtu")).unwrap();
    let bits = vtu.points.iter().flatten().map(|v| v.to_bits()).collect();
    (s["iterations"].as_u64().unwrap(), s["energy_total"].as_f64().unwrap().to_bits(), bits)
}

#[test]
fn a_gpu_run_stopped_and_resumed_reaches_the_uninterrupted_state_bit_for_bit() {
    // FIRE on the device (batches of 200) and L-BFGS through the generic operations: the
    // checkpoint holds the device's vectors and the minimizer's scalars, so a resumed run
    // retraces the uninterrupted one exactly (the GPU's reductions are fixed-order,
    // tests/gpu_consistency.rs). Both runs end on the same iteration limit, well before
    // convergence (thousands of iterations on lavapipe), which keeps the test short; f32
    // could not converge anyway (its gradient's rounding is above the force tolerance).
    // In f32 positions are anchored and the anchor moves every 200 iterations
    // (backend::gpu::anchor): both f32 cuts fall after a move, and the resumed runs move it
    // again, so the checkpoint must carry the anchor and x's offset from it.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("scene.toml");
    std::fs::write(&cfg, common::dcone(6, 0.05, "")).unwrap();
    for (method, precision, cut_at, end) in
        [("fire", "f64", 450, 900), ("lbfgs", "f64", 60, 200), ("fire", "f32", 450, 900), ("lbfgs", "f32", 260, 420)]
    {
        let end = end.to_string();
        let args = ["--backend", "gpu", "--precision", precision, "--method", method];
        let tag = format!("{method} {precision}");
        let full = dir.path().join(format!("full-{method}-{precision}"));
        let o = common::run_command(&cfg, &full).args(args).args(["--max-iters", &end]).output().unwrap();
        let code = o.status.code();
        assert_eq!(code, Some(3), "{tag}: {}", String::from_utf8_lossy(&o.stderr));
        let cut = dir.path().join(format!("cut-{method}-{precision}"));
        let o = common::run_command(&cfg, &cut).args(args).args(["--max-iters", &cut_at.to_string()]).output().unwrap();
        assert_eq!(o.status.code(), Some(3), "{tag}: stops on the limit: {}", String::from_utf8_lossy(&o.stderr));
        let o = common::run_command(&cfg, &cut).args(args).args(["--max-iters", &end, "--resume"]).output().unwrap();
        assert_eq!(o.status.code(), code, "{tag}: {}", String::from_utf8_lossy(&o.stderr));
        let (a, b) = (outcome(&full), outcome(&cut));
        println!("{tag}: {} iterations uninterrupted (exit {code:?}), {} resumed", a.0, b.0);
        assert!(a.0 > cut_at, "{tag}: the cut must fall before the end");
        assert_eq!((a.0, a.1), (b.0, b.1), "{tag}: iterations or energy differ after resume");
        assert!(a.2 == b.2, "{tag}: positions differ after resume");
    }
}

#[test]
fn precision_auto_keeps_f64_at_the_default_tolerance_and_takes_f32_far_above_its_floor() {
    // R/h = 20: the f32 floor (run::f32_floor) is ≈ 2.4e-6 × the force scale, above the
    // default tolerance 1e-6 and far below 1e-3.
    let dir = tempfile::tempdir().unwrap();
    for (tol, want) in [("", "f64"), ("[solver]\nforce_tol = 1e-3\nrms_tol = 1e-4\n", "f32")] {
        let cfg = dir.path().join(format!("scene-{want}.toml"));
        std::fs::write(&cfg, common::dcone(6, 0.05, "") + tol).unwrap();
        let out = dir.path().join(want);
        let o = common::run_command(&cfg, &out).args(["--backend", "gpu"]).output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{want}: {}", String::from_utf8_lossy(&o.stderr));
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(s["backend"]["precision"], want, "precision auto at force_tol {tol:?}");
        assert_eq!(s["converged"], true, "{want}: {}", s["stop_reason"]);
    }
}
