//! One relaxation: scene + backend + minimizer + checkpoints + outputs.

use crate::backend::cpu::CpuBackend;
use crate::backend::{Backend, BackendInfo, Eval, Vector};
use crate::config::{LoadingMode, SceneConfig};
use crate::io::checkpoint::{fnv1a, write_atomic, Checkpoint, Header};
use crate::io::state::write_state;
use crate::minimize::precond::{FactorStats, GaussNewton, PreconditionerKind};
use crate::minimize::{fire, Method, Minimizer, Progress};
use crate::model::Energy;
use crate::scene::{Resolved, Scene};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// Iterations between refactorizations of the Gauss–Newton preconditioner.
pub const DEFAULT_REFRESH_ITERS: u64 = 10;

#[derive(Debug, Clone)]
pub enum BackendChoice {
    Cpu,
    Gpu { adapter: Option<String>, precision: crate::backend::Precision },
}

#[derive(Debug, Clone)]
pub struct RunOptions {
    pub method: Method,
    /// L-BFGS's preconditioner and, for Gauss–Newton, its refactorization interval.
    pub preconditioner: PreconditionerKind,
    pub refresh_iters: u64,
    pub backend: BackendChoice,
    pub out: PathBuf,
    pub resume: bool,
    pub quiet: bool,
    /// FIRE Δt₀ override and the per-step displacement cap in local spacings.
    pub dt0: Option<f64>,
    pub max_step: f64,
    /// Start from these positions instead of the scene's initial state.
    pub start: Option<Vec<f64>>,
    /// Write outputs (state.vtu, summary.json, convergence.csv, checkpoints).
    pub write: bool,
}

impl RunOptions {
    /// The defaults, with the method, preconditioner and refresh interval the scene's
    /// `[solver]` table asks for (FIRE when it names none).
    pub fn for_scene(out: PathBuf, solver: &crate::config::SolverConfig) -> RunOptions {
        let mut o = RunOptions::new(out);
        o.method = solver.method.unwrap_or(Method::Fire);
        o.preconditioner = solver.preconditioner;
        o.refresh_iters = solver.refresh_iters as u64;
        o
    }

    pub fn new(out: PathBuf) -> RunOptions {
        RunOptions {
            method: Method::Fire,
            preconditioner: PreconditionerKind::Diagonal,
            refresh_iters: DEFAULT_REFRESH_ITERS,
            backend: BackendChoice::Cpu,
            out,
            resume: false,
            quiet: true,
            dt0: None,
            max_step: 0.1,
            start: None,
            write: true,
        }
    }
}

/// One row of convergence.csv.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct HistoryRow {
    pub iteration: u64,
    pub evaluations: u64,
    pub seconds: f64,
    pub energy: f64,
    pub max_force: f64,
    pub rms_force: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    Converged,
    NotConverged,
    Diverged,
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub thinsheet_version: String,
    pub scene: String,
    pub status: Status,
    pub converged: bool,
    pub stop_reason: String,
    pub method: String,
    /// Cost of the Gauss–Newton preconditioner (absent for the diagonal one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preconditioner: Option<FactorStats>,
    pub backend: BackendInfo,
    pub iterations: u64,
    pub evaluations: u64,
    pub host_device_syncs: u64,
    pub wall_seconds: f64,
    pub energy: Energy,
    pub energy_total: f64,
    pub max_force: f64,
    pub rms_force: f64,
    /// Force tolerances in absolute units and the force scale they are relative to.
    pub force_scale: f64,
    pub max_force_tol: f64,
    pub rms_force_tol: f64,
    /// Deflection ε = z_centre/R of the final state.
    pub deflection: f64,
    /// Pushing force F (force control) or the holder's reaction ∂E/∂z_centre (deflection).
    pub pushing_force: Option<f64>,
    pub reaction_force: Option<f64>,
    pub resolved: Resolved,
    pub config: SceneConfig,
}

pub struct RunResult {
    pub summary: Summary,
    pub positions: Vec<f64>,
    pub gradient: Vec<f64>,
    pub history: Vec<HistoryRow>,
}

#[derive(Debug)]
pub struct RunError(pub String);
impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for RunError {}

/// Hash of everything that defines the physics (not the solver's limits).
pub fn scene_hash(cfg: &SceneConfig) -> String {
    let v = serde_json::json!([cfg.lattice, cfg.material, cfg.container, cfg.loading, cfg.initial]);
    format!("{:016x}", fnv1a(v.to_string().as_bytes()))
}

pub fn run(scene: &Scene, scene_name: &str, opts: &RunOptions) -> Result<RunResult, RunError> {
    match &opts.backend {
        BackendChoice::Cpu => {
            let mut b = CpuBackend::new(scene.model.clone());
            run_with(&mut b, scene, scene_name, opts)
        }
        BackendChoice::Gpu { adapter, precision } => {
            let gopts = crate::backend::gpu::GpuOptions {
                adapter: adapter.clone(),
                precision: *precision,
                ..Default::default()
            };
            let mut b = crate::backend::gpu::GpuBackend::new(scene.model.clone(), &gopts)
                .map_err(|e| RunError(e.to_string()))?;
            if !opts.quiet {
                eprintln!("GPU adapter: {}", b.adapter_description());
            }
            run_with(&mut b, scene, scene_name, opts)
        }
    }
}

/// Names of the vectors a checkpoint stores per method (the rest is recomputed from x).
fn stored_vectors(m: &Minimizer) -> Vec<(String, Vector)> {
    match m {
        Minimizer::Fire(s) => vec![("x".into(), s.x), ("v".into(), s.v)],
        Minimizer::Cg(s) => vec![("x".into(), s.x), ("d".into(), s.d)],
        Minimizer::Lbfgs(s) => {
            let mut v = vec![("x".into(), s.x)];
            for i in 0..s.s.rho.len() {
                v.push((format!("s{i}"), s.sv[i]));
                v.push((format!("y{i}"), s.yv[i]));
            }
            v
        }
    }
}

fn scalars_json(m: &Minimizer) -> serde_json::Value {
    match m {
        Minimizer::Fire(s) => serde_json::json!({"fire": s.s, "params": s.params}),
        Minimizer::Cg(s) => serde_json::json!({"cg": s.s}),
        Minimizer::Lbfgs(s) => serde_json::json!({
            "lbfgs": s.s,
            "gauss_newton": m.gauss_newton().map(|gn| serde_json::json!({"at_iteration": gn.at_iteration, "stats": gn.stats})),
        }),
    }
}

#[derive(Serialize, Deserialize)]
struct RunBook {
    elapsed: f64,
    history: Vec<HistoryRow>,
}

fn restore<B: Backend>(b: &mut B, m: &mut Minimizer, ck: &Checkpoint, path: &Path) -> Result<(), RunError> {
    let bad = |w: &str| RunError(format!("checkpoint {}: {w}", path.display()));
    let get = |name: &str| ck.vector(name).ok_or_else(|| bad(&format!("lacks vector `{name}`")));
    let sc = &ck.header.scalars;
    match m {
        Minimizer::Fire(s) => {
            s.s = serde_json::from_value(sc["fire"].clone()).map_err(|e| bad(&e.to_string()))?;
            s.params = serde_json::from_value(sc["params"].clone()).map_err(|e| bad(&e.to_string()))?;
            b.upload(s.x, get("x")?);
            b.upload(s.v, get("v")?);
            s.last = b.evaluate(s.x, s.g);
            s.fresh = true;
        }
        Minimizer::Cg(s) => {
            s.s = serde_json::from_value(sc["cg"].clone()).map_err(|e| bad(&e.to_string()))?;
            b.upload(s.x, get("x")?);
            b.upload(s.d, get("d")?);
            s.last = b.evaluate(s.x, s.g);
            crate::minimize::cg::precondition(b, s.w, s.g, s.z);
            s.s.gz = b.dot(s.g, s.z);
            s.fresh = true;
        }
        Minimizer::Lbfgs(s) => {
            s.s = serde_json::from_value(sc["lbfgs"].clone()).map_err(|e| bad(&e.to_string()))?;
            b.upload(s.x, get("x")?);
            for i in 0..s.s.rho.len() {
                b.upload(s.sv[i], get(&format!("s{i}"))?);
                b.upload(s.yv[i], get(&format!("y{i}"))?);
            }
            s.last = b.evaluate(s.x, s.g);
            s.fresh = true;
        }
    }
    if let Some(gn) = m.gauss_newton_mut() {
        let g = &sc["gauss_newton"];
        if let Some(it) = g["at_iteration"].as_u64() {
            gn.factor(b.model(), get("x_pre")?, it).map_err(|e| bad(&e))?;
        }
        // The rebuild is not counted: the stats continue the interrupted run's.
        gn.stats = serde_json::from_value(g["stats"].clone()).map_err(|e| bad(&e.to_string()))?;
    }
    Ok(())
}

pub fn write_history(path: &Path, rows: &[HistoryRow]) -> std::io::Result<()> {
    let mut s = String::from("iteration,evaluations,seconds,energy,max_force,rms_force\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{:.6},{:e},{:e},{:e}\n",
            r.iteration, r.evaluations, r.seconds, r.energy, r.max_force, r.rms_force
        ));
    }
    write_atomic(path, s.as_bytes())
}

pub fn run_with<B: Backend>(
    b: &mut B,
    scene: &Scene,
    scene_name: &str,
    opts: &RunOptions,
) -> Result<RunResult, RunError> {
    let cfg = &scene.config;
    let sol = &cfg.solver;
    // The backend was built from this scene's model; read the host copy, not the backend's.
    let model = &scene.model;
    let n = b.len();
    if opts.write {
        std::fs::create_dir_all(&opts.out)
            .map_err(|e| RunError(format!("{}: cannot create output directory: {e}", opts.out.display())))?;
    }
    let ck_path = opts.out.join(CHECKPOINT_FILE);

    // Preconditioner / masses and displacement caps, per component.
    let spacing = model.local_spacing();
    let stiff = model.diagonal_stiffness();
    let w: Vec<f64> = stiff.iter().flat_map(|&k| [1.0 / k; 3]).collect();
    let cap: Vec<f64> = spacing.iter().flat_map(|&s| [opts.max_step * s; 3]).collect();
    let min_spacing = spacing.iter().cloned().fold(f64::INFINITY, f64::min);
    let (wv, capv, xv) = (b.alloc(), b.alloc(), b.alloc());
    b.upload(wv, &w);
    b.upload(capv, &cap);
    let start = scene.loaded(opts.start.clone().unwrap_or_else(|| scene.initial.clone()));
    assert_eq!(start.len(), n);
    b.upload(xv, &start);

    let tol = (sol.force_tol * scene.resolved.force_scale, sol.rms_tol * scene.resolved.force_scale);
    let gauss_newton = match (opts.preconditioner, opts.method) {
        (PreconditionerKind::Diagonal, _) => None,
        (PreconditionerKind::GaussNewton, Method::Lbfgs) => Some(Box::new(GaussNewton::new(model, opts.refresh_iters))),
        (k, m) => {
            return Err(RunError(format!("preconditioner `{}` works with method lbfgs, not `{}`", k.name(), m.name())))
        }
    };
    let mut m = Minimizer::new(b, opts.method, xv, wv, capv, opts.max_step * min_spacing, tol, gauss_newton);
    let label = m.label();
    if let (Minimizer::Fire(s), Some(dt0)) = (&mut m, opts.dt0) {
        s.params.dt0 = dt0;
        s.s.dt = dt0;
    }
    let hash = scene_hash(cfg);
    let mut book = RunBook { elapsed: 0.0, history: Vec::new() };
    if opts.resume {
        if ck_path.exists() {
            let ck = Checkpoint::read(&ck_path).map_err(|e| RunError(e.to_string()))?;
            if ck.header.scene_hash != hash {
                return Err(RunError(format!(
                    "checkpoint {}: was written for a different scene (hash {} ≠ {hash}); use another --out directory or drop --resume",
                    ck_path.display(),
                    ck.header.scene_hash
                )));
            }
            if ck.header.method != label {
                return Err(RunError(format!(
                    "checkpoint {}: was written by method `{}`, not `{label}`",
                    ck_path.display(),
                    ck.header.method,
                )));
            }
            if ck.header.n_values != n {
                return Err(RunError(format!(
                    "checkpoint {}: holds {} values, the scene needs {n}",
                    ck_path.display(),
                    ck.header.n_values
                )));
            }
            restore(b, &mut m, &ck, &ck_path)?;
            book = serde_json::from_value(ck.header.run.clone())
                .map_err(|e| RunError(format!("checkpoint {}: {e}", ck_path.display())))?;
        } else if !opts.quiet {
            eprintln!("no checkpoint in {}: starting from the initial state", opts.out.display());
        }
    }

    let batch = match opts.method {
        Method::Fire => 200,
        _ => 20,
    };
    let t0 = Instant::now();
    let elapsed0 = book.elapsed;
    let secs = |t0: &Instant| elapsed0 + t0.elapsed().as_secs_f64();
    let bar = progress_bar(opts.quiet, sol.max_iters as u64);
    let it0 = m.iterations();
    let mut last_ck_iter = it0;
    let mut last_ck_time = Instant::now();
    let mut p: Progress;
    let stop_reason;
    loop {
        let left = sol.max_iters.saturating_sub(m.iterations() as usize);
        p = m.steps(b, batch.min(left.max(1)), tol);
        let it = m.iterations();
        let row = HistoryRow {
            iteration: it,
            evaluations: m.evaluations(),
            seconds: secs(&t0),
            energy: p.eval.energy.total(),
            max_force: p.max_force,
            rms_force: p.rms_force,
        };
        if row.energy.is_finite() && row.max_force.is_finite() {
            book.history.push(row);
        }
        if let Some(bar) = &bar {
            bar.set_position(it);
            let rate = (it - it0) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
            bar.set_message(format!(
                "E {:.9e}  max|F|/scale {:.2e}  {:.0} it/s",
                row.energy,
                p.max_force / scene.resolved.force_scale,
                rate
            ));
        }
        if let Err(e) = b.health() {
            return Err(RunError(format!(
                "{e}; the last checkpoint in {} stays valid: rerun with --resume",
                opts.out.display()
            )));
        }
        if p.failed || !p.eval.energy.is_finite() {
            stop_reason = if p.eval.energy.is_finite() {
                m.gauss_newton()
                    .and_then(|gn| gn.failure.clone())
                    .unwrap_or_else(|| "minimizer failed: no descent step found / persistent uphill motion".to_string())
            } else {
                "diverged: the energy became non-finite (time step too large?)".to_string()
            };
            break;
        }
        if p.converged {
            stop_reason =
                format!("converged: max force ≤ {:e} and RMS force ≤ {:e} (× force scale)", sol.force_tol, sol.rms_tol);
            break;
        }
        if it as usize >= sol.max_iters {
            stop_reason = format!("iteration limit {} reached", sol.max_iters);
            break;
        }
        if m.evaluations() as usize >= sol.max_evals {
            stop_reason = format!("evaluation limit {} reached", sol.max_evals);
            break;
        }
        if sol.max_seconds > 0.0 && secs(&t0) >= sol.max_seconds {
            stop_reason = format!("time limit {} s reached", sol.max_seconds);
            break;
        }
        let due_iter = sol.checkpoint_iters > 0 && it - last_ck_iter >= sol.checkpoint_iters as u64;
        let due_time = last_ck_time.elapsed().as_secs_f64() >= sol.checkpoint_seconds;
        if opts.write && (due_iter || due_time) {
            book.elapsed = secs(&t0);
            write_checkpoint(b, &m, &hash, &book, &ck_path)?;
            write_history(&opts.out.join("convergence.csv"), &book.history).map_err(|e| RunError(e.to_string()))?;
            last_ck_iter = it;
            last_ck_time = Instant::now();
        }
    }
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let diverged = !p.eval.energy.is_finite() || !p.max_force.is_finite();
    let status = if diverged {
        Status::Diverged
    } else if p.converged {
        Status::Converged
    } else {
        Status::NotConverged
    };
    book.elapsed = secs(&t0);
    let positions = b.download(m.x());
    let gradient = b.download(m.g());
    let rim = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
    let c = model.center;
    let finite = |v: f64| if v.is_finite() { v } else { f64::NAN };
    let reaction = p.eval.reaction;
    let summary = Summary {
        thinsheet_version: env!("CARGO_PKG_VERSION").into(),
        scene: scene_name.into(),
        status,
        converged: status == Status::Converged,
        stop_reason,
        method: label.clone(),
        preconditioner: m.gauss_newton().map(|gn| gn.stats),
        backend: b.info(),
        iterations: m.iterations(),
        evaluations: m.evaluations(),
        host_device_syncs: b.syncs(),
        wall_seconds: book.elapsed,
        energy: p.eval.energy,
        energy_total: finite(p.eval.energy.total()),
        max_force: finite(p.max_force),
        rms_force: finite(p.rms_force),
        force_scale: scene.resolved.force_scale,
        max_force_tol: tol.0,
        rms_force_tol: tol.1,
        deflection: finite(positions[3 * c + 2] / rim),
        pushing_force: cfg.loading.force,
        reaction_force: (cfg.loading.mode == LoadingMode::Deflection).then_some(reaction),
        resolved: scene.resolved.clone(),
        config: cfg.clone(),
    };
    if opts.write {
        // Only finite states are written: a diverged run keeps its last good checkpoint.
        if !diverged {
            write_checkpoint(b, &m, &hash, &book, &ck_path)?;
            let extra = crate::analysis::cell_fields(scene, &positions);
            write_state(&opts.out.join("state.vtu"), &scene.lattice, model, &positions, Some(&gradient), &extra)
                .map_err(|e| RunError(e.to_string()))?;
        }
        write_history(&opts.out.join("convergence.csv"), &book.history).map_err(|e| RunError(e.to_string()))?;
        let js = serde_json::to_string_pretty(&summary).expect("summary serializes");
        write_atomic(&opts.out.join("summary.json"), js.as_bytes()).map_err(|e| RunError(e.to_string()))?;
    }
    Ok(RunResult { summary, positions, gradient, history: book.history })
}

fn write_checkpoint<B: Backend>(
    b: &mut B,
    m: &Minimizer,
    hash: &str,
    book: &RunBook,
    path: &Path,
) -> Result<(), RunError> {
    let vecs = stored_vectors(m);
    let mut names: Vec<String> = vecs.iter().map(|(n, _)| n.clone()).collect();
    let mut data: Vec<Vec<f64>> = vecs.iter().map(|(_, v)| b.download(*v)).collect();
    // The Gauss–Newton factor is rebuilt on resume from the positions it was assembled at.
    if let Some(gn) = m.gauss_newton().filter(|gn| !gn.at_x.is_empty()) {
        names.push("x_pre".into());
        data.push(gn.at_x.clone());
    }
    if data.iter().any(|v| v.iter().any(|x| !x.is_finite())) {
        return Ok(()); // never checkpoint a non-finite state
    }
    let ck = Checkpoint {
        header: Header {
            version: env!("CARGO_PKG_VERSION").into(),
            scene_hash: hash.into(),
            method: m.label(),
            n_values: b.len(),
            vectors: names,
            scalars: scalars_json(m),
            run: serde_json::to_value(book).expect("serializes"),
        },
        vectors: data,
    };
    ck.write(path).map_err(|e| RunError(format!("checkpoint {}: cannot be written: {e}", path.display())))
}

fn progress_bar(quiet: bool, total: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] it {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    Some(bar)
}

/// Evaluate one state on the CPU: energy parts and gradient norms.
pub fn evaluate_state(scene: &Scene, x: &[f64]) -> (Eval, f64, f64, Vec<f64>) {
    let mut b = CpuBackend::new(scene.model.clone());
    let (xv, gv) = (b.alloc(), b.alloc());
    b.upload(xv, x);
    let e = b.evaluate(xv, gv);
    let (mx, rms) = b.point_norms(gv);
    (e, mx, rms, b.download(gv))
}

pub use fire::FireParams;
