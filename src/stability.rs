//! The paper's stability checks (§II): re-minimize from a randomly displaced minimum, and
//! relax one scene from several initial states; report how far apart the minima are.

use crate::run::{run, RunOptions, RunResult};
use crate::scene::{perturb, Scene};
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct Comparison {
    pub label: String,
    pub converged: bool,
    /// Largest and RMS per-point distance to the reference minimum (units of R).
    pub max_distance: f64,
    pub rms_distance: f64,
    /// Energy minus the reference energy, and relative to it.
    pub energy_change: f64,
    pub relative_energy_change: f64,
}

pub fn compare(label: &str, reference: &RunResult, other: &RunResult) -> Comparison {
    let (mut mx, mut s) = (0.0f64, 0.0);
    let n = reference.positions.len() / 3;
    for (a, b) in reference.positions.chunks(3).zip(other.positions.chunks(3)) {
        let d2 = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2);
        mx = mx.max(d2);
        s += d2;
    }
    let e0 = reference.summary.energy_total;
    let de = other.summary.energy_total - e0;
    Comparison {
        label: label.into(),
        converged: other.summary.converged,
        max_distance: mx.sqrt(),
        rms_distance: (s / n as f64).sqrt(),
        energy_change: de,
        relative_energy_change: de / e0.abs().max(f64::MIN_POSITIVE),
    }
}

/// Run the requested checks after a converged run and write OUT/stability.json.
pub fn after_run(
    scene: &Scene,
    name: &str,
    opts: &RunOptions,
    reference: &RunResult,
    amplitude: Option<f64>,
    seed: u64,
    starts: usize,
) -> Result<(), String> {
    if amplitude.is_none() && starts == 0 {
        return Ok(());
    }
    let mut sub = opts.clone();
    sub.write = false;
    sub.resume = false;
    sub.quiet = true;
    // A perturbation is a test of symmetry breaking too: after a reduced run the
    // re-minimizations run on the whole sheet (a reduction would average it away).
    let whole;
    let scene = match scene.symmetry {
        Some(_) => {
            whole = Scene { symmetry: None, ..scene.clone() };
            &whole
        }
        None => scene,
    };
    let spacing = scene.model.local_spacing();
    let mut results = Vec::new();
    if let Some(a) = amplitude {
        check_amplitude(a)?;
        let mut x = reference.positions.clone();
        perturb(&mut x, &scene.model.held, &spacing, a, seed);
        sub.start = Some(x);
        let r = run(scene, name, &sub).map_err(|e| e.to_string())?;
        results.push(compare(
            &format!("re-minimized after a random displacement of {a} local spacings (seed {seed})"),
            reference,
            &r,
        ));
    }
    for k in 0..starts {
        let mut x = scene.initial.clone();
        perturb(&mut x, &scene.model.held, &spacing, 0.05, seed + 1 + k as u64);
        sub.start = Some(x);
        let r = run(scene, name, &sub).map_err(|e| e.to_string())?;
        results.push(compare(
            &format!("initial state perturbed by 0.05 local spacings (seed {})", seed + 1 + k as u64),
            reference,
            &r,
        ));
    }
    for c in &results {
        println!(
            "  stability: {}: {} — max distance {:.3e} R, RMS {:.3e} R, ΔE/E {:.3e}",
            c.label,
            if c.converged { "converged" } else { "NOT converged" },
            c.max_distance,
            c.rms_distance,
            c.relative_energy_change
        );
    }
    let js = serde_json::to_string_pretty(&results).unwrap();
    crate::io::atomic::write_atomic(&opts.out.join("stability.json"), js.as_bytes()).map_err(|e| e.to_string())
}

/// `--perturb`'s rule: a displacement of at most half a local spacing, so that the
/// perturbed state keeps its triangles (checked by `run` before it relaxes anything).
pub fn check_amplitude(a: f64) -> Result<(), String> {
    if a.is_finite() && a > 0.0 && a < 0.5 {
        Ok(())
    } else {
        Err("--perturb: must lie in (0, 0.5) local spacings".into())
    }
}
