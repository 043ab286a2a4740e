//! The GPU backend through the command line: `run --backend gpu` reaches the CPU answer and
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
        let o = common::run_command(&cfg, &out).args(["--backend", backend, "--precision", "f64"]).output().unwrap();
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
