//! `thinsheet frontier`: what a user trades — seconds against the error of the numbers they
//! publish — for each solver configuration on a small set of scenes, how far the lattice
//! itself is from the continuum, and where each method stops being right (the stability
//! map). README, "Speed against accuracy".
//!
//! ```text
//! DIR/SCENE/reference.json       the reference state's observables and how it was obtained
//! DIR/SCENE/trajectories.csv     per configuration, snapshots along the run: counters, clock
//!                                (observation time excluded), observables, their errors
//! DIR/SCENE/runs.csv             per configuration, how the run ended (the map's rules)
//! DIR/SCENE/lattices.csv         the observables at several lattice resolutions
//! DIR/SCENE/error-OBS.{svg,png}  error against seconds, one curve per configuration
//! DIR/map.{md,csv}, map.{svg,png}, f32-floor.csv   the stability map
//! DIR/frontier.json              all of it
//! ```

pub mod charts;
pub mod configuration;
pub mod extrapolate;
pub mod map;
pub mod observe;
pub mod resolution;

use crate::config::SceneConfig;
use crate::io::atomic::write_atomic;
use crate::run::{run, RunOptions, SharedObserver, StopReason};
use crate::scene::Scene;
pub use configuration::Configuration;
use observe::{Observables, Snapshot, Trajectory};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The shipped scenes `thinsheet frontier` runs when given none: a thick d-cone (R/h = 33),
/// a thin one (R/h = 866, 10,981 points) and a c-cone at the paper's thickness.
pub const DEFAULT_SCENES: &[(&str, &str)] = &[
    ("configs/dcone.toml", include_str!("../../configs/dcone.toml")),
    ("configs/dcone-thin.toml", include_str!("../../configs/dcone-thin.toml")),
    ("configs/ccone.toml", include_str!("../../configs/ccone.toml")),
];

/// The reference is relaxed this much below the default force tolerance where rounding
/// allows; where it does not, the smallest residual reached is recorded.
pub const REFERENCE_TIGHTENING: f64 = 1e-2;

#[derive(Clone)]
pub struct FrontierOptions {
    /// (name, config) of each scene.
    pub scenes: Vec<(String, SceneConfig)>,
    pub configurations: Vec<Configuration>,
    pub adapter: Option<String>,
    pub out: PathBuf,
    /// Wall-clock limit of each configuration's run (the reference gets four times as long).
    pub max_seconds: f64,
    /// Ring-count factors of the lattice series (empty: none); the largest is the finest.
    pub lattice_levels: Vec<f64>,
    pub map: Option<map::MapOptions>,
    pub quiet: bool,
}

/// How the reference state of a scene was obtained, and its observables.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    pub how: String,
    /// Max force of the reference state, in units of the force scale.
    pub max_force: f64,
    pub seconds: f64,
    pub iterations: u64,
    pub points: usize,
    pub stability: Option<String>,
    pub observables: Observables,
    /// The reference state (positions), for runs that start from it.
    #[serde(skip)]
    pub state: Vec<f64>,
}

/// One configuration's run on one scene.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    pub configuration: String,
    pub stop: String,
    /// Converged / stalled / … by the map's rules (map::Outcome).
    pub outcome: map::Outcome,
    pub seconds: f64,
    pub iterations: u64,
    pub evaluations: u64,
    /// Smallest max force of the whole run (the floor), in units of the force scale.
    pub min_max_force: f64,
    /// Seconds and errors (NAMES order) at the first snapshot that met the default tolerance.
    pub seconds_at_default_tol: Option<f64>,
    pub errors_at_default_tol: Option<[f64; 4]>,
    /// Smallest error of each observable over the snapshots.
    pub best_errors: [f64; 4],
    #[serde(skip)]
    pub snapshots: Vec<Snapshot>,
    #[serde(skip)]
    pub default_tol_index: Option<usize>,
}

/// The observables of one lattice resolution of a scene.
#[derive(Debug, Clone, Serialize)]
pub struct LatticeLevel {
    pub rings: usize,
    pub points: usize,
    pub seconds: f64,
    pub max_force: f64,
    pub observables: Observables,
    /// Relative error of each observable against the finest level.
    pub errors: [f64; 4],
}

#[derive(Debug, Clone, Serialize)]
pub struct SceneReport {
    pub name: String,
    pub dir: String,
    pub points: usize,
    pub r_over_h: f64,
    pub reference: Reference,
    pub runs: Vec<RunRecord>,
    pub lattices: Vec<LatticeLevel>,
    /// The scene's own lattice against the finest one (NAMES order): the discretization
    /// error a solver tolerance should be matched to.
    pub lattice_errors: Option<[f64; 4]>,
}

#[derive(Debug, Serialize)]
pub struct FrontierReport {
    pub machine: String,
    pub scenes: Vec<SceneReport>,
    pub map: Option<map::MapReport>,
    pub files: Vec<String>,
}

/// The scene's config with the solver's force tolerances scaled and a time limit.
fn with_solver(cfg: &SceneConfig, tighten: f64, max_seconds: f64) -> SceneConfig {
    let mut c = cfg.clone();
    c.solver.force_tol *= tighten;
    c.solver.rms_tol *= tighten;
    c.solver.max_seconds = max_seconds;
    c.solver.max_iters = c.solver.max_iters.max(1_000_000);
    c.solver.max_evals = c.solver.max_evals.max(4_000_000);
    c
}

fn build(cfg: &SceneConfig, name: &str) -> Result<Scene, String> {
    Scene::build(cfg).map_err(|e| e.in_file(name).to_string())
}

fn r_over_h(cfg: &SceneConfig) -> f64 {
    cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0) / cfg.material.thickness
}

/// The reference state: L-BFGS + Gauss–Newton relaxed to [`REFERENCE_TIGHTENING`] × the
/// default tolerance; where rounding stops it first, its state is kept if it meets the
/// default tolerance, else Newton continues from it. Fails only if neither meets the default
/// tolerance in the time given.
pub fn reference(cfg: &SceneConfig, name: &str, max_seconds: f64) -> Result<Reference, String> {
    let tight = with_solver(cfg, REFERENCE_TIGHTENING, max_seconds);
    let scene = Arc::new(build(&tight, name)?);
    let scale = scene.resolved.force_scale;
    let tol = (cfg.solver.force_tol * scale, cfg.solver.rms_tol * scale);
    let mut tries = Vec::new();
    let mut start = None;
    let mut elapsed = 0.0;
    let mut iterations = 0;
    for c in ["lbfgs-gn", "newton"] {
        let c = Configuration::parse(c)?;
        let mut o = RunOptions::new(PathBuf::new());
        (o.method, o.preconditioner, o.write, o.start) = (c.method, c.preconditioner, false, start.take());
        // Where rounding stops it above the tight tolerance, it ends as long again past the
        // default one (the trajectory's rule) instead of at the time limit.
        o.observer = Some(SharedObserver(Arc::new(Mutex::new(Trajectory::new(scene.clone(), tol)))));
        let r = run(&scene, name, &o).map_err(|e| format!("{name}: reference run ({}): {e}", c.name()))?;
        elapsed += r.summary.wall_seconds;
        iterations += r.summary.iterations;
        let s = &r.summary;
        let met = s.max_force <= cfg.solver.force_tol * scale && s.rms_force <= cfg.solver.rms_tol * scale;
        tries.push(format!("{} {} iterations, max force {:.2e}", c.name(), s.iterations, s.max_force / scale));
        if s.converged || met {
            let how = if s.converged {
                format!(
                    "{} to {:e} × the force scale",
                    tries.join(", then "),
                    cfg.solver.force_tol * REFERENCE_TIGHTENING
                )
            } else {
                format!(
                    "{} (rounding kept it from the tight tolerance, {:e} × the force scale in max and a tenth of it in RMS: it ran as long again past the default tolerance)",
                    tries.join(", then "),
                    cfg.solver.force_tol * REFERENCE_TIGHTENING
                )
            };
            let stability = s.certificate.as_ref().map(|c| format!("{:?}", c.stability).to_lowercase());
            return Ok(Reference {
                how,
                max_force: s.max_force / scale,
                seconds: elapsed,
                iterations,
                points: scene.resolved.n_points,
                stability,
                observables: Observables::of(&scene, &r.positions, s.energy_total),
                state: r.positions,
            });
        }
        start = Some(r.positions);
    }
    Err(format!("{name}: no reference state: {} — none met the default tolerance in {max_seconds} s", tries.join("; ")))
}

/// Run configuration `c` on a scene to [`REFERENCE_TIGHTENING`] × the default tolerance (or
/// twice the iterations it took to meet the default one), recording snapshots.
/// `start`: the run's initial state (default: the scene's).
pub fn trajectory(
    cfg: &SceneConfig,
    name: &str,
    c: &Configuration,
    tighten: f64,
    opts: &FrontierOptions,
    start: Option<Vec<f64>>,
) -> Result<RunRecord, String> {
    let scene = Arc::new(build(&with_solver(cfg, tighten, opts.max_seconds), name)?);
    let scale = scene.resolved.force_scale;
    let tol = (cfg.solver.force_tol * scale, cfg.solver.rms_tol * scale);
    let watch = Arc::new(Mutex::new(Trajectory::new(scene.clone(), tol)));
    let mut o = RunOptions::new(PathBuf::new());
    (o.method, o.preconditioner, o.write, o.start) = (c.method, c.preconditioner, false, start);
    o.backend = c.backend(opts.adapter.clone());
    o.observer = Some(SharedObserver(watch.clone()));
    let r = run(&scene, name, &o).map_err(|e| format!("{name}: {}: {e}", c.name()))?;
    let t = std::mem::replace(&mut *watch.lock().unwrap(), Trajectory::new(scene.clone(), tol));
    let s = &r.summary;
    let min_max_force = r.history.iter().map(|h| h.max_force).fold(s.max_force, f64::min) / scale;
    let stability = s.certificate.as_ref().map(|c| c.stability);
    let outcome =
        map::Outcome::of(&s.stop, t.at_default_tol.map(|i| t.snapshots[i].seconds), s.max_force / scale, stability);
    Ok(RunRecord {
        configuration: c.name(),
        stop: s.stop_reason.clone(),
        outcome,
        seconds: s.wall_seconds,
        iterations: s.iterations,
        evaluations: s.evaluations,
        min_max_force,
        seconds_at_default_tol: t.at_default_tol.map(|i| t.snapshots[i].seconds),
        errors_at_default_tol: None,
        best_errors: [f64::NAN; 4],
        snapshots: t.snapshots,
        default_tol_index: t.at_default_tol,
    })
}

impl RunRecord {
    /// Fill in the errors against the reference, and call a converged run whose energy is
    /// not the reference's another minimum.
    pub fn compare(&mut self, reference: &Observables) {
        let errs: Vec<[f64; 4]> = self.snapshots.iter().map(|s| s.observables.errors(reference)).collect();
        self.best_errors =
            std::array::from_fn(|k| errs.iter().map(|e| e[k]).filter(|e| e.is_finite()).fold(f64::NAN, f64::min));
        self.errors_at_default_tol = self.default_tol_index.map(|i| errs[i]);
        if let (map::Outcome::Converged { .. }, Some(i)) = (&self.outcome, self.default_tol_index) {
            let de = (self.snapshots[i].observables.energy - reference.energy) / reference.energy.abs();
            if de.abs() > map::OTHER_MINIMUM {
                self.outcome = map::Outcome::OtherMinimum { relative_energy: de };
            }
        }
    }
}

/// The observables of the scene at each lattice level (ring counts scaled), each from its
/// own reference relaxation, with the errors against the finest.
fn lattice_series(cfg: &SceneConfig, name: &str, opts: &FrontierOptions) -> Vec<Result<LatticeLevel, String>> {
    let mut levels: Vec<Result<LatticeLevel, String>> = opts
        .lattice_levels
        .iter()
        .map(|&f| {
            let mut c = cfg.clone();
            c.lattice.rings = ((cfg.lattice.rings as f64 * f).round() as usize).max(2);
            c.validate(name).map_err(|e| e.to_string())?;
            let r = reference(&c, name, 4.0 * opts.max_seconds)?;
            if !opts.quiet {
                eprintln!("  lattice {} rings ({} points): {:.1} s", c.lattice.rings, r.points, r.seconds);
            }
            Ok(LatticeLevel {
                rings: c.lattice.rings,
                points: r.points,
                seconds: r.seconds,
                max_force: r.max_force,
                observables: r.observables,
                errors: [f64::NAN; 4],
            })
        })
        .collect();
    let finest = levels.iter().filter_map(|l| l.as_ref().ok()).max_by_key(|l| l.points).map(|l| l.observables);
    if let Some(f) = finest {
        for l in levels.iter_mut().flatten() {
            l.errors = l.observables.errors(&f);
        }
    }
    levels
}

fn scene_dir(name: &str) -> String {
    Path::new(name).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into())
}

pub fn machine_description() -> String {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    format!("{cpu}, {cores} cores available, {} threads", rayon::current_num_threads())
}

/// Everything `thinsheet frontier` does.
pub fn frontier(opts: &FrontierOptions) -> Result<FrontierReport, String> {
    std::fs::create_dir_all(&opts.out).map_err(|e| format!("{}: cannot create: {e}", opts.out.display()))?;
    let mut files = Vec::new();
    let mut scenes = Vec::new();
    for (name, cfg) in &opts.scenes {
        let dir = scene_dir(name);
        let sdir = opts.out.join(&dir);
        std::fs::create_dir_all(&sdir).map_err(|e| format!("{}: cannot create: {e}", sdir.display()))?;
        if !opts.quiet {
            eprintln!("frontier {name}: reference …");
        }
        let reference = reference(cfg, name, 4.0 * opts.max_seconds)?;
        if !opts.quiet {
            eprintln!("  reference: {} ({:.1} s)", reference.how, reference.seconds);
        }
        let mut runs = Vec::new();
        for c in &opts.configurations {
            let mut r = match trajectory(cfg, name, c, REFERENCE_TIGHTENING, opts, None) {
                Ok(r) => r,
                Err(e) => RunRecord::error(c, e),
            };
            r.compare(&reference.observables);
            if !opts.quiet {
                eprintln!("  {}: {} — {}", r.configuration, r.outcome, r.stop);
            }
            runs.push(r);
        }
        let levels = lattice_series(cfg, name, opts);
        let own = levels
            .iter()
            .flatten()
            .find(|l| l.rings == cfg.lattice.rings)
            .filter(|_| levels.iter().flatten().any(|l| l.rings > cfg.lattice.rings))
            .map(|l| l.errors);
        let lattices: Vec<LatticeLevel> = levels.iter().filter_map(|l| l.as_ref().ok().cloned()).collect();
        for e in levels.iter().filter_map(|l| l.as_ref().err()) {
            eprintln!("  lattice level skipped: {e}");
        }
        let rep = SceneReport {
            name: name.clone(),
            dir: dir.clone(),
            points: reference.points,
            r_over_h: r_over_h(cfg),
            reference,
            runs,
            lattices,
            lattice_errors: own,
        };
        files.extend(write_scene(&sdir, &rep)?);
        files.extend(charts::draw(&sdir, &rep)?);
        scenes.push(rep);
    }
    let map = match &opts.map {
        Some(m) => {
            let rep = map::run_map(m, opts)?;
            files.extend(map::write(&opts.out, &rep)?);
            Some(rep)
        }
        None => None,
    };
    let report = FrontierReport { machine: machine_description(), scenes, map, files };
    let p = opts.out.join("frontier.json");
    write_atomic(&p, serde_json::to_string_pretty(&report).unwrap().as_bytes())
        .map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(report)
}

impl RunRecord {
    fn error(c: &Configuration, e: String) -> RunRecord {
        RunRecord {
            configuration: c.name(),
            stop: e.clone(),
            outcome: map::Outcome::Error { reason: e },
            seconds: f64::NAN,
            iterations: 0,
            evaluations: 0,
            min_max_force: f64::NAN,
            seconds_at_default_tol: None,
            errors_at_default_tol: None,
            best_errors: [f64::NAN; 4],
            snapshots: Vec::new(),
            default_tol_index: None,
        }
    }
}

/// One CSV line of already formatted cells.
pub fn csv_row(cells: impl IntoIterator<Item = String>) -> String {
    cells.into_iter().collect::<Vec<_>>().join(",") + "\n"
}

/// A number for a CSV cell (empty when not finite).
pub fn cell(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.9e}")
    } else {
        String::new()
    }
}

fn save(p: &Path, text: &str) -> Result<String, String> {
    write_atomic(p, text.as_bytes()).map_err(|e| format!("{}: cannot be written: {e}", p.display()))?;
    Ok(p.display().to_string())
}

fn write_scene(dir: &Path, rep: &SceneReport) -> Result<Vec<String>, String> {
    let mut files = Vec::new();
    let js = serde_json::to_string_pretty(&rep.reference).unwrap();
    files.push(save(&dir.join("reference.json"), &js)?);
    let names = observe::NAMES;
    let mut t = format!(
        "configuration,iteration,evaluations,seconds,max_force,rms_force,{},{},met_default_tol\n",
        names.join(","),
        names.map(|n| format!("error_{n}")).join(",")
    );
    for r in &rep.runs {
        for (i, s) in r.snapshots.iter().enumerate() {
            let e = s.observables.errors(&rep.reference.observables);
            t += &format!(
                "{},{},{},{},{},{},{},{},{}\n",
                r.configuration,
                s.iteration,
                s.evaluations,
                cell(s.seconds),
                cell(s.max_force),
                cell(s.rms_force),
                s.observables.values().map(cell).join(","),
                e.map(cell).join(","),
                r.default_tol_index.is_some_and(|d| i >= d)
            );
        }
    }
    files.push(save(&dir.join("trajectories.csv"), &t)?);
    let mut t = format!(
        "configuration,outcome,stop,seconds,iterations,evaluations,min_max_force,seconds_at_default_tol,{},{}\n",
        names.map(|n| format!("error_{n}_at_default_tol")).join(","),
        names.map(|n| format!("best_error_{n}")).join(",")
    );
    for r in &rep.runs {
        let at = r.errors_at_default_tol.unwrap_or([f64::NAN; 4]);
        t += &format!(
            "{},\"{}\",\"{}\",{},{},{},{},{},{},{}\n",
            r.configuration,
            r.outcome,
            r.stop.replace('"', "'"),
            cell(r.seconds),
            r.iterations,
            r.evaluations,
            cell(r.min_max_force),
            cell(r.seconds_at_default_tol.unwrap_or(f64::NAN)),
            at.map(cell).join(","),
            r.best_errors.map(cell).join(",")
        );
    }
    files.push(save(&dir.join("runs.csv"), &t)?);
    if !rep.lattices.is_empty() {
        let mut t = format!(
            "rings,points,seconds,max_force,{},{}\n",
            names.join(","),
            names.map(|n| format!("error_{n}_vs_finest")).join(",")
        );
        for l in &rep.lattices {
            let head = [l.rings.to_string(), l.points.to_string(), cell(l.seconds), cell(l.max_force)];
            t += &csv_row(head.into_iter().chain(l.observables.values().map(cell)).chain(l.errors.map(cell)));
        }
        files.push(save(&dir.join("lattices.csv"), &t)?);
    }
    Ok(files)
}

/// A stop that is not the run's own failure (used by the map's rules).
pub fn stalled(stop: &StopReason) -> bool {
    matches!(stop, StopReason::IterationLimit(_) | StopReason::EvaluationLimit(_) | StopReason::TimeLimit(_))
}
