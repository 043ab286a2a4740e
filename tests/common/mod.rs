//! Scenes and helpers shared by the integration tests.
#![allow(dead_code)]

use thinsheet::backend::cpu::CpuBackend;
use thinsheet::backend::{Backend, Eval};
use thinsheet::config::SceneConfig;
use thinsheet::model::Model;
use thinsheet::scene::Scene;

/// `thinsheet run CONFIG --out OUT --quiet`, ready for more arguments; the GPU backend is
/// Vulkan unless WGPU_BACKEND says otherwise (lavapipe in CI).
pub fn run_command(cfg: &std::path::Path, out: &std::path::Path) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_thinsheet"));
    c.env("WGPU_BACKEND", std::env::var("WGPU_BACKEND").unwrap_or_else(|_| "vulkan".into()));
    c.args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    c
}

pub fn scene(text: &str) -> Scene {
    Scene::build(&SceneConfig::from_toml(text, "test.toml").unwrap_or_else(|e| panic!("{e}")))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A small uniform d-cone (deflection control) of `rings` rings and thickness h.
pub fn dcone(rings: usize, h: f64, extra_lattice: &str) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\n{extra_lattice}\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.1\n[initial]\nshape = \"cone\"\ndepth = 0.1\nperturb = 0.01\n"
    )
}

/// A variable-density d-cone in force control.
pub fn dcone_force(rings: usize, h: f64, force: f64) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\n\
         [[lattice.density]]\nr = 0.0\nw = 0.2\ns = -0.01\n[[lattice.density]]\nr = 1.0\nw = 0.1\ns = -0.004\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"force\"\nforce = {force}\n[initial]\nshape = \"cone\"\ndepth = 0.08\nperturb = 0.02\n"
    )
}

/// A c-cone (half-angle 84.29°, ε = 0.1) in force control.
pub fn ccone(rings: usize, h: f64, force: f64) -> String {
    format!(
        "[lattice]\nkind = \"cone\"\nrings = {rings}\nside = 1.5\nhalf_angle_deg = 84.29\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"force\"\nforce = {force}\n[initial]\nshape = \"cone\"\n"
    )
}

pub fn eval(model: &Model, x: &[f64]) -> (Eval, Vec<f64>) {
    let mut b = CpuBackend::new(model.clone());
    let (xv, gv) = (b.alloc(), b.alloc());
    b.upload(xv, x);
    let e = b.evaluate(xv, gv);
    (e, b.download(gv))
}

/// Deterministic pseudo-random numbers in [-1, 1).
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// x displaced by amp × spacing × random, for every free point.
pub fn jiggle(model: &Model, x: &[f64], amp: f64, seed: u64) -> Vec<f64> {
    let s = model.local_spacing();
    let mut r = Lcg(seed);
    let mut y = x.to_vec();
    for v in 0..model.n_points {
        for k in 0..3 {
            let d = amp * s[v] * r.next();
            if !model.held[v] {
                y[3 * v + k] += d;
            }
        }
    }
    y
}

/// How far two states are apart as sets of points, whatever the labels: the largest
/// difference of their sorted radii ρ and of their sorted heights z. Zero for states that
/// are images of each other under a symmetry of the lattice (a turn by 60°, a mirror) and a
/// rotation about the axis, which `distance_modulo_axial_rotation` does not see.
pub fn distance_as_point_sets(a: &[f64], b: &[f64]) -> f64 {
    let sorted = |x: &[f64], f: &dyn Fn(&[f64]) -> f64| {
        let mut v: Vec<f64> = x.chunks(3).map(f).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let mut d: f64 = 0.0;
    for f in [&(|p: &[f64]| p[0].hypot(p[1])) as &dyn Fn(&[f64]) -> f64, &|p: &[f64]| p[2]] {
        for (u, w) in sorted(a, f).iter().zip(sorted(b, f)) {
            d = d.max((u - w).abs());
        }
    }
    d
}

/// Largest per-point distance between two states after the best rotation of `a` about the
/// z axis (a symmetry of every scene with a circular rim and the centre on the axis).
pub fn distance_modulo_axial_rotation(a: &[f64], b: &[f64]) -> f64 {
    let (mut c, mut s) = (0.0, 0.0);
    for (p, q) in a.chunks(3).zip(b.chunks(3)) {
        c += p[0] * q[0] + p[1] * q[1];
        s += p[0] * q[1] - p[1] * q[0];
    }
    let phi = s.atan2(c);
    let (sn, cs) = phi.sin_cos();
    a.chunks(3)
        .zip(b.chunks(3))
        .map(|(p, q)| {
            let x = cs * p[0] - sn * p[1];
            let y = sn * p[0] + cs * p[1];
            ((x - q[0]).powi(2) + (y - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// Run `cfg` whole, and cut by `--max-iters CUT` then resumed, in `dir`; assert both end with
/// the same iteration count, energy and positions, bit for bit.
pub fn assert_cut_and_resumed_run_is_bit_exact(cfg: &std::path::Path, dir: &std::path::Path, cut_at: u64) {
    assert_cut_and_resumed_run_is_bit_exact_with(cfg, dir, cut_at, &[])
}

/// The same, with `extra` arguments to every run (e.g. `--backend gpu`).
pub fn assert_cut_and_resumed_run_is_bit_exact_with(
    cfg: &std::path::Path,
    dir: &std::path::Path,
    cut_at: u64,
    extra: &[&str],
) {
    let (whole, cut) = (dir.join("whole"), dir.join("cut"));
    let o = run_command(cfg, &whole).args(extra).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_command(cfg, &cut).args(extra).args(["--max-iters", &cut_at.to_string()]).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "stopped by --max-iters: {}", String::from_utf8_lossy(&o.stderr));
    assert!(cut.join("checkpoint.bin").exists());
    let o = run_command(cfg, &cut).args(extra).arg("--resume").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && !err.contains("no checkpoint"), "{err}");
    let read = |d: &std::path::Path| {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
        let n = s["resolved"]["n_points"].as_u64().unwrap() as usize;
        (
            s["iterations"].clone(),
            s["energy_total"].clone(),
            thinsheet::io::state::read_positions(&d.join("state.vtu"), n).unwrap(),
        )
    };
    let (a, b) = (read(&whole), read(&cut));
    assert_eq!((&a.0, &a.1), (&b.0, &b.1));
    assert!(a.2 == b.2, "positions differ after the resume");
}
