//! `thinsheet bench`: energy-and-gradient evaluations per second on the CPU (a bench
//! command, not a timed test). Lattices are uniform d-cones of the given ring counts.

use crate::backend::cpu::CpuBackend;
use crate::backend::Backend;
use crate::config::SceneConfig;
use crate::scene::Scene;
use std::time::Instant;

pub use crate::scene::uniform_dcone as dcone_scene;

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

/// Iterations, evaluations and wall time to converge the small d-cone (`configs/dcone.toml`) with each
/// method, at the given thicknesses (the README's table).
pub fn convergence_table(thicknesses: &[f64]) {
    use crate::run::{run, RunOptions};
    println!("| R/h | method | converged | iterations | evaluations | seconds | energy |");
    println!("|---:|---|---|---:|---:|---:|---:|");
    for &h in thicknesses {
        let mut cfg = SceneConfig::small_dcone();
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

/// The direct factor's growth (issue 15): for uniform d-cones of the given ring counts at
/// R/h = 866, the Gauss–Newton Hessian's factor under faer's AMD ordering and under the
/// lattice's geometric nested dissection (`sparse::nested_dissection`): nonzeros of L, the
/// symbolic analysis's seconds and, with `numeric`, one numeric factorization's seconds.
pub fn ordering_table(rings: &[usize], numeric: bool) {
    use crate::model::hessian::{HessianKind, HessianPattern};
    use crate::sparse::{coupled_points, expand_order, nested_dissection, SparseFactor};
    println!("| points | unknowns | nnz(H) lower | ordering | nnz(L) | L / (n log₂ n) | symbolic s | numeric s |");
    println!("|---:|---:|---:|---|---:|---:|---:|---:|");
    for &n in rings {
        let scene = dcone_scene(n, 1.0 / 866.0);
        let m = &scene.model;
        let p = HessianPattern::new(m, HessianKind::GaussNewton);
        let values = numeric.then(|| p.assemble(m, &scene.initial));
        let t = Instant::now();
        let coupled = coupled_points(m.n_points, 3, &p.col_ptr, &p.row_idx);
        let order = expand_order(&nested_dissection(&scene.lattice.rest, &coupled, 64), 3);
        let nd_seconds = t.elapsed().as_secs_f64();
        for (name, ord) in [("amd", None), ("nested dissection", Some(order.as_slice()))] {
            let t = Instant::now();
            let mut f = match SparseFactor::with_order(p.dim, p.col_ptr.clone(), p.row_idx.clone(), ord) {
                Ok(f) => f,
                Err(e) => {
                    println!("| {} | {} | {} | {name} | failed: {e} | | | |", m.n_points, p.dim, p.nnz());
                    continue;
                }
            };
            let symbolic = t.elapsed().as_secs_f64() + if ord.is_some() { nd_seconds } else { 0.0 };
            let numeric_s = values.as_ref().map(|v| {
                // A shift of 1e-12 of the largest diagonal entry, for the sheet's free rotation.
                let dmax = f.diagonal_slots().map(|k| v[k].abs()).fold(0.0, f64::max);
                let t = Instant::now();
                let ok = f.factor(v, &vec![1e-12 * dmax; p.dim]);
                (t.elapsed().as_secs_f64(), ok)
            });
            let dim = p.dim as f64;
            println!(
                "| {} | {} | {} | {name} | {} | {:.1} | {:.2} | {} |",
                m.n_points,
                p.dim,
                p.nnz(),
                f.factor_nnz(),
                f.factor_nnz() as f64 / (dim * dim.log2()),
                symbolic,
                numeric_s
                    .map(|(s, ok)| format!("{s:.2}{}", if ok { "" } else { " (not definite)" }))
                    .unwrap_or("-".into())
            );
        }
    }
}

/// The direct factor against the multigrid hierarchy (issue 15): L-BFGS with each
/// preconditioner, side by side in one process, on uniform d-cones of the given rings (or
/// on the scene of `config`, rings ignored) at each R/h. Prints a table and returns the
/// rows as CSV. The direct factor is left out where its estimate does not fit the memory.
pub fn preconditioner_table(config: Option<&SceneConfig>, rings: &[usize], r_over_h: &[f64]) -> String {
    use crate::config::{Method, PreconditionerKind};
    use crate::run::{run, MemoryEstimate, MemoryLimit, RunOptions};
    println!(
        "| points | R/h | preconditioner | converged | iterations | evaluations | seconds | setup s | apply s | preconditioner MiB | energy |"
    );
    println!("|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|");
    let mut csv = String::from(
        "points,r_over_h,preconditioner,converged,iterations,evaluations,seconds,setup_seconds,apply_seconds,preconditioner_bytes,energy\n",
    );
    let scenes: Vec<SceneConfig> = match config {
        Some(c) => vec![c.clone()],
        None => rings.iter().map(|&n| dcone_scene(n, 0.01).config).collect(),
    };
    let limit = MemoryLimit::available();
    for base in &scenes {
        for &rh in r_over_h {
            let mut cfg = base.clone();
            cfg.material.thickness = cfg.container.as_ref().map_or(1.0, |c| c.radius) / rh;
            cfg.solver.method = Some(Method::Lbfgs);
            let scene = match Scene::build(&cfg) {
                Ok(s) => s,
                Err(e) => {
                    println!("| | {rh} | | scene refused: {e} | | | | | | | |");
                    continue;
                }
            };
            for pre in [PreconditionerKind::GaussNewton, PreconditionerKind::Multigrid] {
                let mut o = RunOptions::for_scene(Default::default(), &cfg.solver);
                (o.method, o.preconditioner, o.write, o.certify) = (Method::Lbfgs, pre, false, false);
                if let Err(e) = MemoryEstimate::for_run(&cfg, &o).check(&limit) {
                    println!("| {} | {rh} | {} | not run: {e} | | | | | | | |", scene.resolved.n_points, pre.name());
                    continue;
                }
                match run(&scene, "bench", &o) {
                    Ok(r) => {
                        let s = &r.summary;
                        let f = s.preconditioner.unwrap_or_default();
                        // (table cell, CSV field) per column.
                        let cells = [
                            (scene.resolved.n_points.to_string(), scene.resolved.n_points.to_string()),
                            (rh.to_string(), rh.to_string()),
                            (pre.name().to_string(), pre.name().to_string()),
                            (s.converged.to_string(), s.converged.to_string()),
                            (s.iterations.to_string(), s.iterations.to_string()),
                            (s.evaluations.to_string(), s.evaluations.to_string()),
                            (format!("{:.1}", s.wall_seconds), format!("{:.3}", s.wall_seconds)),
                            (
                                format!("{:.1}", f.assembly_seconds + f.factor_seconds),
                                format!("{:.3}", f.assembly_seconds + f.factor_seconds),
                            ),
                            (format!("{:.1}", f.solve_seconds), format!("{:.3}", f.solve_seconds)),
                            (format!("{:.0}", f.bytes as f64 / (1u64 << 20) as f64), f.bytes.to_string()),
                            (format!("{:.10e}", s.energy_total), format!("{:.15e}", s.energy_total)),
                        ];
                        let (table, fields): (Vec<String>, Vec<String>) = cells.into_iter().unzip();
                        println!("| {} |", table.join(" | "));
                        csv += &(fields.join(",") + "\n");
                    }
                    Err(e) => {
                        println!("| {} | {rh} | {} | error: {e} | | | | | | | |", scene.resolved.n_points, pre.name())
                    }
                }
            }
        }
    }
    csv
}
