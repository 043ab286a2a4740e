//! `thinsheet bench`: energy-and-gradient evaluations per second on the CPU (a bench
//! command, not a timed test). Lattices are uniform d-cones of the given ring counts.

use crate::backend::cpu::CpuBackend;
use crate::backend::Backend;
use crate::config::SceneConfig;
use crate::scene::Scene;
use std::time::Instant;

/// A uniform d-cone of n rings (3n(n+1)+1 points) with the rim at R = 1.
pub fn dcone_scene(rings: usize, thickness: f64) -> Scene {
    let text = format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = {thickness}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.1\n[initial]\nshape = \"cone\"\ndepth = 0.1\nperturb = 0.01\n"
    );
    Scene::build(&SceneConfig::from_toml(&text, "bench").expect("bench scene")).expect("bench scene builds")
}

/// Evaluations per second of the CPU backend.
pub fn cpu_evals_per_second(scene: &Scene, seconds: f64) -> f64 {
    let mut b = CpuBackend::new(scene.model.clone());
    let (x, g) = (b.alloc(), b.alloc());
    b.upload_positions(x, &scene.initial);
    b.evaluate(x, g);
    let t = Instant::now();
    let mut n = 0;
    while t.elapsed().as_secs_f64() < seconds || n < 3 {
        b.evaluate(x, g);
        n += 1;
    }
    n as f64 / t.elapsed().as_secs_f64()
}

pub fn cpu_table(rings: &[usize], seconds: f64) {
    println!("| points | triangles | backend | evaluations/s | ns per point |");
    println!("|---:|---:|---|---:|---:|");
    for &n in rings {
        let scene = dcone_scene(n, 0.01);
        let r = cpu_evals_per_second(&scene, seconds);
        println!(
            "| {} | {} | cpu f64, {} threads | {:.1} | {:.0} |",
            scene.resolved.n_points,
            scene.resolved.n_triangles,
            rayon::current_num_threads(),
            r,
            1e9 / (r * scene.resolved.n_points as f64)
        );
    }
}

/// Iterations, evaluations and wall time to converge the embedded default d-cone with each
/// method, at the given thicknesses (the README's table).
pub fn convergence_table(thicknesses: &[f64]) {
    use crate::run::{run, RunOptions};
    println!("| R/h | method | converged | iterations | evaluations | seconds | energy |");
    println!("|---:|---|---|---:|---:|---:|---:|");
    for &h in thicknesses {
        let mut cfg = SceneConfig::default_scene();
        cfg.material.thickness = h;
        cfg.solver.max_iters = 400_000;
        let scene = Scene::build(&cfg).expect("the default scene builds at any thickness");
        for (m, pre) in crate::minimize::ALL_SOLVERS {
            let mut o = RunOptions::new(Default::default());
            o.write = false;
            (o.method, o.preconditioner) = (m, pre);
            match run(&scene, "default", &o) {
                Ok(r) => println!(
                    "| {:.0} | {} | {} | {} | {} | {:.1} | {:.9e} |",
                    1.0 / h,
                    r.summary.method,
                    r.summary.converged,
                    r.summary.iterations,
                    r.summary.evaluations,
                    r.summary.wall_seconds,
                    r.summary.energy_total
                ),
                Err(e) => println!("| {:.0} | {} | error: {e} | | | | |", 1.0 / h, m.name()),
            }
        }
    }
}
