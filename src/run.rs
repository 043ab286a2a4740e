//! One relaxation: scene + backend + minimizer + checkpoints + outputs.

use crate::backend::cpu::CpuBackend;
use crate::backend::symmetric::SymmetricBackend;
use crate::backend::{Backend, BackendInfo, Eval};
use crate::config::{DeflectionHold, LoadingMode, SceneConfig};
use crate::config::{Method, PreconditionerKind, DEFAULT_REFRESH_ITERS};
use crate::io::atomic::write_atomic;
use crate::io::checkpoint::{fnv1a, Checkpoint, Header};
use crate::io::history::{write_history, HistoryRow};
use crate::io::state::write_state;
use crate::minimize::{FactorStats, Progress, Setup, Solver};
use crate::model::Energy;
use crate::scene::{Resolved, Scene};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

#[derive(Debug, Clone)]
pub enum BackendChoice {
    Cpu,
    /// `absolute_f32`: f32 positions stored as they are, not anchored (for comparison).
    Gpu {
        adapter: Option<String>,
        precision: crate::backend::Precision,
        absolute_f32: bool,
    },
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
    /// Certify a converged state (lowest eigenvalues of the exact Hessian), and how many
    /// times to step along a negative mode and re-minimize when it is a saddle.
    pub certify: bool,
    pub escapes: u32,
    /// Watches the run between batches (frontier snapshots, `--stop-when`); its time is
    /// kept out of the run's clock.
    pub observer: Option<SharedObserver>,
}

/// What an [`Observer`] sees between batches of iterations.
pub struct Observation<'a> {
    /// Counters, energy and force norms after the batch; its seconds exclude the time spent
    /// observing.
    pub row: HistoryRow,
    /// Whether the run ends after this batch anyway (converged, failed, at a limit).
    pub last: bool,
    pub x: &'a [f64],
}

/// Watches a relaxation: `due` says whether the state after a batch (its iteration count
/// and force norms) is worth downloading the positions for; `observe` sees them and may end
/// the run, saying why ([`StopReason::Stable`]).
pub trait Observer: Send {
    fn due(&self, iteration: u64, max_force: f64, rms_force: f64) -> bool;
    fn observe(&mut self, o: &Observation) -> Option<String>;
}

/// An observer shared between the caller (who reads what it gathered) and the run.
#[derive(Clone)]
pub struct SharedObserver(pub std::sync::Arc<std::sync::Mutex<dyn Observer>>);

impl std::fmt::Debug for SharedObserver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SharedObserver")
    }
}

impl RunOptions {
    /// The defaults, with the method, preconditioner and refresh interval the scene's
    /// `[solver]` table asks for ("auto" when it names none).
    pub fn for_scene(out: PathBuf, solver: &crate::config::SolverConfig) -> RunOptions {
        let mut o = RunOptions::new(out);
        o.method = solver.method.unwrap_or(Method::Auto);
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
            certify: true,
            escapes: 0,
            observer: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    Converged,
    NotConverged,
    Diverged,
}

/// summary.json: written by `run` (`write_summary`), read back by `analyze`, `sweep` and its
/// table (`read_summary`) — one schema both ways. Fields added after the first studies were
/// committed default when an older file lacks them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    pub thinsheet_version: String,
    pub scene: String,
    pub status: Status,
    pub converged: bool,
    pub stop_reason: String,
    pub stop: StopReason,
    pub method: String,
    /// Cost of the sparse factorizations (Gauss–Newton preconditioner, Newton).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preconditioner: Option<FactorStats>,
    /// Newton's pattern turns with their trials (`[solver] turn_pattern`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pattern_turns: Vec<crate::minimize::TurnRecord>,
    /// The stability certificate of the final state (converged runs; `--no-certify` skips it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificate: Option<crate::certificate::Certificate>,
    /// Saddles left along their negative mode and re-minimized.
    pub escapes: u32,
    /// Peak resident memory of the process (VmHWM), bytes, and the estimate made before the
    /// lattice was built.
    pub peak_memory_bytes: Option<u64>,
    pub memory_estimate: MemoryEstimate,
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
    /// `loading.hold = "effective"`: the passes that moved the centre until it stood
    /// `loading.deflection`·R above the contact line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deflection_hold: Option<crate::deflection_hold::DeflectionHoldReport>,
    pub resolved: Resolved,
    /// Whether the rim observables (rim.json, profile.csv) of this state were produced.
    pub analysis: AnalysisRecord,
    pub config: SceneConfig,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AnalysisStatus {
    Ok,
    Failed,
    Skipped,
}

/// The analysis of a run's final state: `thinsheet run` fills it in after the relaxation;
/// its failure does not change the run's exit status (that is the relaxation's).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AnalysisRecord {
    pub status: AnalysisStatus,
    pub reason: Option<String>,
    /// The centre's height above the ring's contact line ÷ R (rim.json's
    /// `effective_deflection`): the deflection the wall's cushion makes of the nominal one.
    pub effective_deflection: Option<f64>,
}

impl AnalysisRecord {
    pub fn skipped(reason: &str) -> AnalysisRecord {
        AnalysisRecord { status: AnalysisStatus::Skipped, reason: Some(reason.into()), effective_deflection: None }
    }
}

/// summary.json's `analysis` until `thinsheet run` has analyzed the state.
pub const ANALYSIS_NOT_RUN: &str =
    "not run yet: `thinsheet run` analyzes after the relaxation (or run `thinsheet analyze OUT`)";

/// Why the final state of a run is not analyzed, where it is not: a diverged run wrote no
/// state, and the rim observables need a container.
pub fn analysis_skip_reason(status: Status, cfg: &SceneConfig) -> Option<&'static str> {
    if status == Status::Diverged {
        Some("the run diverged: no state was written to analyze")
    } else if cfg.container.is_none() {
        Some("the scene has no container: there is no rim to analyze")
    } else {
        None
    }
}

/// Bytes per point of the multigrid preconditioner beyond the lattice and model: the
/// Gauss–Newton pattern and one assembled copy of its values, the whole fine operator in
/// 3×3 blocks, the coarse levels and transfers: the 1,000,519-point d-cone peaked at
/// 7.48 GB with 2,000 bytes a point estimated for lattice and model (README, "A million
/// points"), so 5,600 here keeps the estimate above that peak.
pub const MULTIGRID_BYTES_PER_POINT: u64 = 5_600;

/// Peak host memory a run or an evaluation is estimated to need, from the scene file alone,
/// so that it can be refused before the lattice is built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemoryEstimate {
    /// Lattice, model and the minimizer's vectors (`config::BYTES_PER_POINT` per point).
    pub lattice_model_bytes: u64,
    /// The method's sparse factor (Gauss–Newton preconditioner, Newton), estimated as the
    /// factor's own check does before its symbolic analysis; or the multigrid hierarchy
    /// (`MULTIGRID_BYTES_PER_POINT`).
    pub solver_factor_bytes: u64,
    /// "sparse factor" or "multigrid hierarchy", for messages (absent from summaries
    /// written before the multigrid preconditioner).
    #[serde(default)]
    pub solver_factor_kind: std::borrow::Cow<'static, str>,
    /// The stability certificate's factor of the exact Hessian, held beside the solver's.
    pub certificate_factor_bytes: u64,
    pub total_bytes: u64,
}

impl MemoryEstimate {
    pub fn new(cfg: &SceneConfig, solver_factor: bool, certificate: bool) -> MemoryEstimate {
        let n = cfg.n_points();
        let lattice_model_bytes = n as u64 * crate::config::BYTES_PER_POINT;
        // The solver factors the reduced system of a symmetric reduction; the certificate
        // always the whole sheet's Hessian.
        let solver_factor_bytes =
            if solver_factor { crate::sparse::estimated_factor_bytes(3 * cfg.solved_points()) } else { 0 };
        let certificate_factor_bytes = if certificate { crate::sparse::estimated_factor_bytes(3 * n) } else { 0 };
        MemoryEstimate {
            lattice_model_bytes,
            solver_factor_bytes,
            solver_factor_kind: "sparse factor".into(),
            certificate_factor_bytes,
            total_bytes: lattice_model_bytes + solver_factor_bytes + certificate_factor_bytes,
        }
    }

    /// The estimate of a run with these options.
    pub fn for_run(cfg: &SceneConfig, opts: &RunOptions) -> MemoryEstimate {
        let factor = opts.method == Method::Newton || opts.preconditioner == PreconditionerKind::GaussNewton;
        let mut e = MemoryEstimate::new(cfg, factor, opts.certify);
        if opts.method != Method::Newton && opts.preconditioner == PreconditionerKind::Multigrid {
            e.solver_factor_bytes = cfg.n_points() as u64 * MULTIGRID_BYTES_PER_POINT;
            e.solver_factor_kind = "multigrid hierarchy".into();
            e.total_bytes += e.solver_factor_bytes;
        }
        e
    }

    /// One line for the terminal.
    pub fn describe(&self) -> String {
        let mib = |b: u64| format!("{:.1} MiB", b as f64 / (1u64 << 20) as f64);
        let mut parts = vec![format!("lattice and model {}", mib(self.lattice_model_bytes))];
        if self.solver_factor_bytes > 0 {
            parts.push(format!("{} {}", self.solver_factor_kind, mib(self.solver_factor_bytes)));
        }
        if self.certificate_factor_bytes > 0 {
            parts.push(format!("certificate factor {}", mib(self.certificate_factor_bytes)));
        }
        format!("estimated peak memory {} ({})", mib(self.total_bytes), parts.join(", "))
    }

    /// The estimate within the limit, for the terminal; above it, the refusal naming both
    /// and what would make it fit.
    pub fn check(&self, limit: &MemoryLimit) -> Result<String, String> {
        if self.total_bytes <= limit.bytes {
            return Ok(format!("{}, within the {}", self.describe(), limit.describe()));
        }
        let mut fixes = vec!["a coarser lattice"];
        if self.solver_factor_bytes > 0 {
            fixes.push(if self.solver_factor_kind == "sparse factor" {
                "preconditioner multigrid (memory linear in the points) or a method without a sparse factor (fire, cg, lbfgs with the diagonal preconditioner)"
            } else {
                "a method without a preconditioner hierarchy (fire, cg, lbfgs with the diagonal preconditioner)"
            });
        }
        if self.certificate_factor_bytes > 0 {
            fixes.push("no stability certificate");
        }
        Err(format!("{}, more than the {}; use {}", self.describe(), limit.describe(), fixes.join(" or ")))
    }
}

/// Check a run's estimate against the limit before anything is built: a relaxation that
/// would not fit is refused; where only the stability certificate's factor would not, the
/// certificate is dropped, saying so (as it is when its own factor check fails later).
/// Returns the line to print.
/// `method = "auto"`, resolved by the frontier's measurements (README, "Speed against
/// accuracy"): L-BFGS + Gauss–Newton was the fastest configuration to every accuracy on every
/// measured scene, so it is the choice wherever the run's estimate with its factor fits
/// `limit`; where it does not, L-BFGS with the multigrid hierarchy (whole sheets), and past
/// that L-BFGS with the diagonal preconditioner, the fastest method without either. Returns what was chosen and why; other methods pass unchanged.
pub fn resolve_auto(cfg: &SceneConfig, opts: &mut RunOptions, limit: &MemoryLimit) -> Option<String> {
    if opts.method != Method::Auto {
        return None;
    }
    (opts.method, opts.preconditioner) = (Method::Lbfgs, PreconditionerKind::GaussNewton);
    let mut lean = opts.clone();
    lean.certify = false;
    let e = match MemoryEstimate::for_run(cfg, &lean).check(limit) {
        Ok(_) => return Some("method auto: lbfgs + gauss-newton (its factor fits the memory)".into()),
        Err(e) => e,
    };
    // The hierarchy's iteration counts match the factor's (README, "A million points"),
    // at memory linear in the points; it needs the whole sheet.
    lean.preconditioner = PreconditionerKind::Multigrid;
    if cfg.lattice.symmetry.is_none() && MemoryEstimate::for_run(cfg, &lean).check(limit).is_ok() {
        opts.preconditioner = PreconditionerKind::Multigrid;
        return Some(format!("method auto: lbfgs + multigrid — the Gauss–Newton factor does not fit ({e})"));
    }
    opts.preconditioner = PreconditionerKind::Diagonal;
    Some(format!("method auto: lbfgs with the diagonal preconditioner — neither the Gauss–Newton factor nor the multigrid hierarchy fits ({e})"))
}

/// The f32 floor of the GPU's anchored f32 evaluation: the smallest max force (× the
/// scene's force scale) f32 holds at a relaxed d-cone, ≈ F32_FLOOR_AT_33·(R/h / 33)^F32_FLOOR_POWER,
/// fitted to the stability map's "held" runs (docs/frontier/f32-floor.csv: L-BFGS + Gauss–Newton
/// and FIRE restarted at the f64 reference, R/h = 33 … 3464, lavapipe).
pub const F32_FLOOR_AT_33: f64 = 4e-6;
pub const F32_FLOOR_POWER: f64 = 1.0;
/// f32 is chosen only where the asked tolerance is this many times above its floor.
const F32_MARGIN: f64 = 10.0;

pub fn f32_floor(r_over_h: f64) -> f64 {
    F32_FLOOR_AT_33 * (r_over_h / 33.0).powf(F32_FLOOR_POWER)
}

/// `--precision auto` on the GPU: f64 where the adapter has it, unless the asked max-force
/// tolerance is well above the f32 floor at the scene's thickness (then f32, the full-rate
/// precision of most GPUs); f32 where the adapter has no f64 (Metal), with a warning when
/// the tolerance is below the floor. Returns the choice and why.
pub fn resolve_precision(cfg: &SceneConfig, has_f64: bool) -> (crate::backend::Precision, String) {
    use crate::backend::Precision;
    let r_over_h = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0) / cfg.material.thickness;
    let floor = f32_floor(r_over_h);
    let tol = cfg.solver.force_tol;
    let enough = tol >= F32_MARGIN * floor;
    match (has_f64, enough) {
        (_, true) => (
            Precision::F32,
            format!("precision auto: f32 (the tolerance {tol:.1e} is above {F32_MARGIN}× the f32 floor {floor:.1e} at R/h = {r_over_h:.0})"),
        ),
        (true, false) => (
            Precision::F64,
            format!("precision auto: f64 (the tolerance {tol:.1e} is below {F32_MARGIN}× the f32 floor {floor:.1e} at R/h = {r_over_h:.0})"),
        ),
        (false, false) => (
            Precision::F32,
            format!("precision auto: f32, the adapter has no f64 — warning: the tolerance {tol:.1e} is below {F32_MARGIN}× the f32 floor {floor:.1e} at R/h = {r_over_h:.0}; expect the run to stall above it (raise --force-tol or use --stop-when-stable)"),
        ),
    }
}

pub fn fit_memory(cfg: &SceneConfig, opts: &mut RunOptions, limit: &MemoryLimit) -> Result<String, String> {
    let est = MemoryEstimate::for_run(cfg, opts);
    match est.check(limit) {
        Err(_) if opts.certify => {
            opts.certify = false;
            let lean = MemoryEstimate::for_run(cfg, opts).check(limit)?;
            let mib = est.total_bytes as f64 / (1u64 << 20) as f64;
            Ok(format!("{lean}; stability certificate skipped: with its factor the estimate is {mib:.1} MiB"))
        }
        checked => checked,
    }
}

/// The memory a run may use: `--memory-limit`, else the memory available now (what the
/// sparse factor's own check uses).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemoryLimit {
    pub bytes: u64,
    pub from_flag: bool,
}

impl MemoryLimit {
    pub fn available() -> MemoryLimit {
        MemoryLimit { bytes: crate::config::available_memory_bytes(), from_flag: false }
    }

    pub fn describe(&self) -> String {
        let mib = self.bytes as f64 / (1u64 << 20) as f64;
        if self.from_flag {
            format!("--memory-limit of {mib:.1} MiB")
        } else {
            format!("{mib:.1} MiB of memory available")
        }
    }
}

/// `--memory-limit`: bytes, or a number with a binary suffix K, M, G or T (`500M`, `8G`,
/// `1.5G`; `KiB`, `MB`, … read the same).
impl std::str::FromStr for MemoryLimit {
    type Err = String;
    fn from_str(s: &str) -> Result<MemoryLimit, String> {
        let t = s.trim();
        let upper = t.to_ascii_uppercase();
        let digits = upper.trim_end_matches("IB").trim_end_matches('B');
        let (num, scale) = match digits.chars().last() {
            Some('K') => (&digits[..digits.len() - 1], 1u64 << 10),
            Some('M') => (&digits[..digits.len() - 1], 1 << 20),
            Some('G') => (&digits[..digits.len() - 1], 1 << 30),
            Some('T') => (&digits[..digits.len() - 1], 1 << 40),
            _ => (digits, 1),
        };
        let bad = || format!("`{s}`: expected bytes, or a number with K, M, G or T (e.g. 500M, 8G)");
        let v: f64 = num.trim().parse().map_err(|_| bad())?;
        let bytes = v * scale as f64;
        if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
            return Err(bad());
        }
        Ok(MemoryLimit { bytes: bytes as u64, from_flag: true })
    }
}

pub struct RunResult {
    pub summary: Summary,
    pub positions: Vec<f64>,
    pub gradient: Vec<f64>,
    pub history: Vec<HistoryRow>,
    /// Each iteration's step where the method records them (Newton; steps.csv).
    pub steps: Vec<crate::minimize::StepRecord>,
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
        BackendChoice::Cpu => match &scene.symmetry {
            Some(sym) => {
                let mut b = SymmetricBackend::new(CpuBackend::new(scene.model.clone()), sym.clone());
                if !opts.quiet {
                    eprintln!("solving on the {} (lattice.symmetry)", sym.describe());
                }
                run_with(&mut b, scene, scene_name, opts)
            }
            None => {
                let mut b = CpuBackend::new(scene.model.clone());
                run_with(&mut b, scene, scene_name, opts)
            }
        },
        BackendChoice::Gpu { .. } if scene.symmetry.is_some() => Err(RunError(format!(
            "lattice.symmetry = \"{}\" runs on the CPU backend only (the GPU evaluates the whole sheet); \
             drop --backend gpu, or set lattice.symmetry = \"none\"",
            scene.config.lattice.symmetry.name()
        ))),
        BackendChoice::Gpu { adapter, precision, absolute_f32 } => {
            let gopts = crate::backend::gpu::GpuOptions {
                adapter: adapter.clone(),
                precision: *precision,
                absolute_f32: *absolute_f32,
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

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind", content = "detail")]
pub enum StopReason {
    Converged {
        force_tol: f64,
        rms_tol: f64,
    },
    IterationLimit(usize),
    EvaluationLimit(usize),
    TimeLimit(f64),
    /// The energy became non-finite.
    Diverged,
    /// The method could make no step (its own reason where it has one).
    Failed(String),
    /// An output (a checkpoint, convergence.csv, state.vtu) could not be written; the run
    /// ends there with exit 1, its last written checkpoint intact.
    WriteFailed(String),
    /// An observer found the observables it watches stable (`--stop-when`): stopped before
    /// the force tolerance, on purpose.
    Stable(String),
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Converged { force_tol, rms_tol } => {
                write!(f, "converged: max force ≤ {force_tol:e} and RMS force ≤ {rms_tol:e} (× force scale)")
            }
            StopReason::IterationLimit(n) => write!(f, "iteration limit {n} reached"),
            StopReason::EvaluationLimit(n) => write!(f, "evaluation limit {n} reached"),
            StopReason::TimeLimit(s) => write!(f, "time limit {s} s reached"),
            StopReason::Diverged => f.write_str("diverged: the energy became non-finite (time step too large?)"),
            StopReason::Failed(why) | StopReason::WriteFailed(why) => f.write_str(why),
            StopReason::Stable(why) => write!(f, "stopped: {why}"),
        }
    }
}

#[derive(Serialize, Deserialize)]
struct RunBook {
    elapsed: f64,
    history: Vec<HistoryRow>,
    /// Iterations and evaluations of the relaxations before the last escape from a saddle.
    #[serde(default)]
    escapes: u32,
    #[serde(default)]
    iteration_offset: u64,
    #[serde(default)]
    evaluation_offset: u64,
    /// The relaxations of a held-effective run (`loading.hold`) finished so far.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    deflection_passes: Vec<crate::deflection_hold::DeflectionPass>,
    /// `elapsed` as the checkpoint this session resumed from recorded it.
    #[serde(skip)]
    elapsed_at_resume: f64,
    /// Seconds this session spent in the observer (kept out of `elapsed`).
    #[serde(skip)]
    observing: f64,
}

pub fn run_with<B: Backend>(
    b: &mut B,
    scene: &Scene,
    scene_name: &str,
    opts: &RunOptions,
) -> Result<RunResult, RunError> {
    let cfg = &scene.config;
    let sol = &cfg.solver;
    let auto;
    let opts = if opts.method == Method::Auto {
        let mut o = opts.clone();
        let why = resolve_auto(cfg, &mut o, &MemoryLimit::available());
        if !o.quiet {
            eprintln!("{}", why.unwrap_or_default());
        }
        auto = o;
        &auto
    } else {
        opts
    };
    // The backend was built from this scene's model; read the host copy, not the backend's.
    let model = &scene.model;
    let n = b.len();
    if !crate::config::solver_pair_ok(opts.method, opts.preconditioner) {
        return Err(RunError(format!(
            "preconditioner `{}` works with method lbfgs, not `{}`",
            opts.preconditioner.name(),
            opts.method.name()
        )));
    }
    if opts.write {
        std::fs::create_dir_all(&opts.out)
            .map_err(|e| RunError(format!("{}: cannot create output directory: {e}", opts.out.display())))?;
    }
    let ck_path = opts.out.join(CHECKPOINT_FILE);

    // On a symmetric reduction vectors hold the orbit representatives (`model::symmetry`):
    // per-point fields are read there, and states are averaged in and expanded out.
    let sym = b.symmetry().cloned();
    let reduce = |v: Vec<f64>| match &sym {
        Some(s) => s.at_reps(&v),
        None => v,
    };
    // Preconditioner / masses and displacement caps, per component.
    let spacing = model.local_spacing();
    let stiff = reduce(model.diagonal_stiffness());
    let cap_spacing = reduce(spacing.clone());
    let w: Vec<f64> = stiff.iter().flat_map(|&k| [1.0 / k; 3]).collect();
    let cap: Vec<f64> = cap_spacing.iter().flat_map(|&s| [opts.max_step * s; 3]).collect();
    let min_spacing = cap_spacing.iter().cloned().fold(f64::INFINITY, f64::min);
    let (wv, capv) = (b.alloc(), b.alloc());
    b.upload(wv, &w);
    b.upload(capv, &cap);
    let mut start = scene.loaded(opts.start.clone().unwrap_or_else(|| scene.initial.clone()));
    if start.len() != 3 * model.n_points {
        return Err(RunError(format!(
            "start state has {} values, the scene needs {}",
            start.len(),
            3 * model.n_points
        )));
    }

    if cfg.loading.hold == DeflectionHold::Effective {
        // The first pass's guess: the sheet rides about the start's gap below the ring (the
        // automatic wall is built for that stand-off), so the centre goes that much lower.
        let rim = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
        let drop = scene.resolved.gap.min(0.5 * cfg.loading.deflection.unwrap_or(0.0) * rim);
        crate::deflection_hold::shift_centre(&mut start, -drop, rim);
    }
    let tol = (sol.force_tol * scene.resolved.force_scale, sol.rms_tol * scene.resolved.force_scale);
    // Newton's steps are exact, so it may move points further per trial (the line search
    // still shortens a step that runs into the wall).
    let max_move = opts.max_step * min_spacing * if opts.method == Method::Newton { 10.0 } else { 1.0 };
    let hash = scene_hash(cfg);
    let mut book = RunBook {
        elapsed: 0.0,
        history: Vec::new(),
        escapes: 0,
        iteration_offset: 0,
        evaluation_offset: 0,
        deflection_passes: Vec::new(),
        elapsed_at_resume: 0.0,
        observing: 0.0,
    };
    let mut resume = opts.resume;
    let t0 = Instant::now();
    let bar = progress_bar(opts.quiet, sol.max_iters as u64);
    // The whole sheet's mirror, for Newton's curved step on symmetric states: built once.
    let mirror = (opts.method == Method::Newton).then(|| scene.mirror()).flatten();
    // One relaxation per pass; a saddle that is escaped starts the next pass from beside it.
    let (m, p, stop, certificate) = loop {
        let xv = b.alloc();
        match &sym {
            // The closest symmetric state (a perturbed start loses its asymmetric part).
            Some(s) => b.upload_positions(xv, &s.average(&start)),
            None => b.upload_positions(xv, &start),
        }
        let setup = Setup {
            method: opts.method,
            preconditioner: opts.preconditioner,
            refresh_iters: opts.refresh_iters,
            multigrid: sol.multigrid,
            x: xv,
            w: wv,
            cap: capv,
            max_move,
            dt0: opts.dt0,
            // A flat sheet in a ring, solved whole: its pattern may turn about the axis.
            turn: (opts.method == Method::Newton
                && sol.turn_pattern
                && sym.is_none()
                && scene.config.container.is_some())
            .then(|| crate::minimize::turn::PatternTurn::new(&scene.lattice))
            .flatten(),
            mirror: mirror.clone(),
        };
        let mut m = crate::minimize::build(b, setup).map_err(RunError)?;
        if std::mem::take(&mut resume) {
            // Also under --quiet: a scheduler that always passes --resume (and a sweep's
            // continuation its --start) logs where the run begins.
            let from = if opts.start.is_some() { "the --start state" } else { "the initial state" };
            if ck_path.exists() {
                book = restore_checkpoint(b, m.as_mut(), &ck_path, &hash, n)?;
                if opts.start.is_some() {
                    eprintln!("resuming from {}: --start is used only where there is no checkpoint", ck_path.display());
                }
            } else {
                eprintln!("no checkpoint in {}: starting from {from}", opts.out.display());
            }
        }
        let (p, stop) = relax(b, m.as_mut(), scene, opts, tol, &mut book, &t0, &bar, &hash, &ck_path)?;
        if matches!(stop, StopReason::Converged { .. }) && cfg.loading.hold == DeflectionHold::Effective {
            if let Some(next) =
                hold_effective(scene, &expanded(&sym, b.download(m.x())), &mut book, m.iterations(), opts)
            {
                book.iteration_offset += m.iterations();
                book.evaluation_offset += m.evaluations();
                start = next;
                continue;
            }
        }
        let certificate = match (&stop, opts.certify) {
            (StopReason::Converged { .. }, true) => {
                // Of the whole sheet: on a reduction it says whether the symmetric state
                // is stable against breaking the symmetry.
                let x = expanded(&sym, b.download(m.x()));
                match crate::certificate::certify(model, &x) {
                    Ok(c) => Some(c),
                    Err(e) => {
                        if !opts.quiet {
                            eprintln!("stability certificate skipped: {e}");
                        }
                        None
                    }
                }
            }
            _ => None,
        };
        let saddle = certificate.as_ref().and_then(|c| c.negative_mode.as_ref());
        if let (Some(s), Some(_)) = (&sym, saddle) {
            // The escape would break the symmetry the reduction keeps: say so and stop here.
            eprintln!(
                "warning: the symmetric state of the {} is a saddle of the whole sheet (lowest eigenvalue {:.3e}): \
                 it breaks the symmetry; relax the whole sheet from it (lattice.symmetry = \"none\", --start \
                 OUT/state.vtu --escape 1) to find the minimum",
                s.describe(),
                certificate.as_ref().map(|c| c.lowest_eigenvalues[0]).unwrap_or(0.0)
            );
            break (m, p, stop, certificate);
        }
        match saddle {
            Some(mode) if book.escapes < opts.escapes => {
                book.escapes += 1;
                book.iteration_offset += m.iterations();
                book.evaluation_offset += m.evaluations();
                start = b.download(m.x());
                crate::certificate::step_along(&mut start, mode, &spacing, &model.held, 0.5);
                if !opts.quiet {
                    eprintln!(
                        "saddle (lowest eigenvalue {:.3e}): escaping along its mode",
                        certificate.as_ref().map(|c| c.lowest_eigenvalues[0]).unwrap_or(0.0)
                    );
                }
            }
            _ => break (m, p, stop, certificate),
        }
    };
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let diverged = !p.eval.energy.is_finite() || !p.max_force.is_finite();
    let status = if diverged {
        Status::Diverged
    } else if matches!(stop, StopReason::Converged { .. }) {
        Status::Converged
    } else {
        Status::NotConverged
    };
    book.elapsed = book.elapsed_at_resume + t0.elapsed().as_secs_f64() - book.observing;
    let positions = expanded(&sym, b.download(m.x()));
    let gradient = expanded(&sym, b.download(m.g()));
    let rim = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
    let c = model.center;
    let finite = |v: f64| if v.is_finite() { v } else { f64::NAN };
    let reaction = p.eval.reaction;
    let mut summary = Summary {
        thinsheet_version: env!("CARGO_PKG_VERSION").into(),
        scene: scene_name.into(),
        status,
        converged: status == Status::Converged,
        stop_reason: stop.to_string(),
        stop,
        method: m.label(),
        preconditioner: m.factor_stats(),
        pattern_turns: m.turns(),
        certificate,
        escapes: book.escapes,
        peak_memory_bytes: peak_memory_bytes(),
        memory_estimate: MemoryEstimate::for_run(cfg, opts),
        backend: b.info(),
        iterations: book.iteration_offset + m.iterations(),
        evaluations: book.evaluation_offset + m.evaluations(),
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
        deflection_hold: (cfg.loading.hold == DeflectionHold::Effective).then(|| hold_report(cfg, &book)),
        resolved: scene.resolved.clone(),
        analysis: AnalysisRecord::skipped(analysis_skip_reason(status, cfg).unwrap_or(ANALYSIS_NOT_RUN)),
        config: cfg.clone(),
    };
    if opts.write {
        let written = match &summary.stop {
            StopReason::WriteFailed(_) => Ok(()), // the relaxation's write failed: nothing more
            _ => {
                let state = (!diverged).then_some((positions.as_slice(), gradient.as_slice()));
                let mode = summary.certificate.as_ref().and_then(|c| c.negative_mode.as_deref());
                write_final(b, m.as_ref(), scene, state, mode, &hash, &book, &ck_path, &opts.out)
            }
        };
        if let Err(e) = written {
            summary.stop_reason = e.0.clone();
            summary.stop = StopReason::WriteFailed(e.0);
        }
        if let StopReason::WriteFailed(why) = &summary.stop {
            // Still say in summary.json why the run ended, for a sweep's table, if it can be written.
            summary.analysis = AnalysisRecord::skipped("the run ended on a failed write");
            return Err(match write_summary(&opts.out, &summary) {
                Ok(()) => RunError(why.clone()),
                Err(e) => RunError(format!("{why}; {e}")),
            });
        }
        write_summary(&opts.out, &summary)?;
    }
    Ok(RunResult { summary, positions, gradient, history: book.history, steps: m.step_records() })
}

/// The outputs of a finished relaxation but summary.json. `state` (positions, gradient) is
/// None for a diverged run: only finite states are written, so it keeps its last good
/// checkpoint. `mode`: a saddle's unstable mode, for state.vtu.
#[allow(clippy::too_many_arguments)] // the run's context, one call site
fn write_final<B: Backend>(
    b: &mut B,
    m: &dyn Solver<B>,
    scene: &Scene,
    state: Option<(&[f64], &[f64])>,
    mode: Option<&[f64]>,
    hash: &str,
    book: &RunBook,
    ck_path: &Path,
    out: &Path,
) -> Result<(), RunError> {
    if let Some((positions, gradient)) = state {
        write_checkpoint(b, m, hash, book, ck_path)?;
        let extra = crate::io::state::curvature_fields(&scene.lattice, &scene.model, positions);
        write_state(&out.join("state.vtu"), &scene.lattice, &scene.model, positions, Some(gradient), mode, &extra)
            .map_err(|e| RunError(e.to_string()))?;
    }
    write_tables(m, book, out)
}

/// convergence.csv, and steps.csv where the method records its steps (Newton); another
/// method's run removes an earlier run's steps.csv from the directory, which would no
/// longer describe its state.
fn write_tables<B: Backend>(m: &dyn Solver<B>, book: &RunBook, out: &Path) -> Result<(), RunError> {
    write_history(&out.join("convergence.csv"), &book.history).map_err(|e| RunError(e.to_string()))?;
    let (steps, path) = (m.step_records(), out.join("steps.csv"));
    let written = if steps.is_empty() {
        std::fs::remove_file(&path).or_else(|e| if e.kind() == std::io::ErrorKind::NotFound { Ok(()) } else { Err(e) })
    } else {
        crate::io::steps::write_steps(&path, &steps)
    };
    written.map_err(|e| RunError(format!("{}: {e}", path.display())))
}

pub const SUMMARY_FILE: &str = "summary.json";

/// Read DIR/summary.json; the error names the file and what is wrong with it.
pub fn read_summary(dir: &Path) -> Result<Summary, String> {
    let p = dir.join(SUMMARY_FILE);
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: cannot be read: {e}", p.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not a thinsheet summary: {e}", p.display()))
}

/// Write OUT/summary.json atomically.
pub fn write_summary(out: &Path, summary: &Summary) -> Result<(), RunError> {
    let path = out.join("summary.json");
    let js = serde_json::to_string_pretty(summary).map_err(|e| RunError(e.to_string()))?;
    write_atomic(&path, js.as_bytes()).map_err(|e| RunError(format!("{}: cannot be written: {e}", path.display())))
}

/// The executor's loop for one relaxation: batches of the solver's iterations, progress,
/// limits and checkpoints.
#[allow(clippy::too_many_arguments)] // the run's context, one call site
fn relax<B: Backend>(
    b: &mut B,
    m: &mut dyn Solver<B>,
    scene: &Scene,
    opts: &RunOptions,
    tol: (f64, f64),
    book: &mut RunBook,
    t0: &Instant,
    bar: &Option<indicatif::ProgressBar>,
    hash: &str,
    ck_path: &Path,
) -> Result<(Progress, StopReason), RunError> {
    let sol = &scene.config.solver;
    let secs = |book: &RunBook| book.elapsed_at_resume + t0.elapsed().as_secs_f64() - book.observing;
    let batch = m.batch();
    let it0 = m.iterations();
    let mut last_ck_iter = it0;
    let mut last_ck_time = Instant::now();
    loop {
        let done = book.iteration_offset + m.iterations();
        let left = (sol.max_iters as u64).saturating_sub(done) as usize;
        // Each iteration evaluates at least once: a batch no longer than the evaluations left
        // stops FIRE (one per iteration) exactly at max_evals, not up to a batch past it.
        let evals_done = book.evaluation_offset + m.evaluations();
        let evals_left = (sol.max_evals as u64).saturating_sub(evals_done) as usize;
        // Resumed at or past a limit (a scheduler resubmitting a finished job): stop where
        // the state stands, not one iteration further.
        if left == 0 || evals_left == 0 {
            let e = b.evaluate(m.x(), m.g());
            let mut p = Progress::measured(b, e, m.g());
            let stop = if p.meets(tol) {
                StopReason::Converged { force_tol: sol.force_tol, rms_tol: sol.rms_tol }
            } else if left == 0 {
                StopReason::IterationLimit(sol.max_iters)
            } else {
                StopReason::EvaluationLimit(sol.max_evals)
            };
            return Ok((p, stop));
        }
        // A backend that anchors positions moves its anchor on fixed iterations: batches
        // end there, so that a cut and resumed run moves it where an uninterrupted one does.
        let recenter = b.recenter_interval();
        let to_recenter = recenter.map(|k| (k - m.iterations() % k) as usize).unwrap_or(usize::MAX);
        let p = m.steps(b, batch.min(left).min(evals_left).min(to_recenter), tol);
        if let Some(k) = recenter {
            if m.iterations() % k == 0 && p.eval.energy.is_finite() {
                b.recenter(m.x());
            }
        }
        let it = book.iteration_offset + m.iterations();
        let evals = book.evaluation_offset + m.evaluations();
        let row = HistoryRow {
            iteration: it,
            evaluations: evals,
            seconds: secs(book),
            energy: p.eval.energy.total(),
            max_force: p.max_force,
            rms_force: p.rms_force,
        };
        if row.energy.is_finite() && row.max_force.is_finite() {
            book.history.push(row);
        }
        if let Some(bar) = bar {
            bar.set_position(it);
            let rate = (m.iterations() - it0) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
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
        let stop = if !p.eval.energy.is_finite() {
            Some(StopReason::Diverged)
        } else if p.failed {
            let why = m
                .failure()
                .unwrap_or_else(|| "minimizer failed: no descent step found / persistent uphill motion".to_string());
            Some(StopReason::Failed(why))
        } else if p.converged {
            Some(StopReason::Converged { force_tol: sol.force_tol, rms_tol: sol.rms_tol })
        } else if it as usize >= sol.max_iters {
            Some(StopReason::IterationLimit(sol.max_iters))
        } else if evals as usize >= sol.max_evals {
            Some(StopReason::EvaluationLimit(sol.max_evals))
        } else if sol.max_seconds > 0.0 && secs(book) >= sol.max_seconds {
            Some(StopReason::TimeLimit(sol.max_seconds))
        } else {
            None
        };
        let seen = match &opts.observer {
            Some(o) => observe(b, m, o, &row, stop.is_some(), book),
            None => None,
        };
        if let Some(stop) = stop.or(seen.map(StopReason::Stable)) {
            return Ok((p, stop));
        }
        let due_iter = sol.checkpoint_iters > 0 && m.iterations() - last_ck_iter >= sol.checkpoint_iters as u64;
        let due_time = last_ck_time.elapsed().as_secs_f64() >= sol.checkpoint_seconds;
        if opts.write && (due_iter || due_time) {
            book.elapsed = secs(book);
            let written = write_checkpoint(b, m, hash, book, ck_path).and_then(|()| write_tables(m, book, &opts.out));
            if let Err(e) = written {
                return Ok((p, StopReason::WriteFailed(e.0)));
            }
            last_ck_iter = m.iterations();
            last_ck_time = Instant::now();
        }
    }
}

/// After a converged pass of a held-effective run: records the pass and returns the start
/// of the next one (the state with its centre moved), or None when the pass holds the target
/// or the target cannot be held (then the run ends here, and summary.json says which).
fn hold_effective(
    scene: &Scene,
    x: &[f64],
    book: &mut RunBook,
    iterations: u64,
    opts: &RunOptions,
) -> Option<Vec<f64>> {
    use crate::deflection_hold::{next_pass, shift_centre, DeflectionPass, NextPass};
    let rim = scene.config.container.as_ref().map(|c| c.radius)?;
    let target = scene.config.loading.deflection?;
    let nominal = x[3 * scene.model.center + 2] / rim;
    let effective = crate::deflection_hold::reaction_deflection(scene, x);
    let this = DeflectionPass { nominal, effective, iterations };
    // A finished run resumed converges at once in its last pass: the same pass, not a new one.
    if book.deflection_passes.last() != Some(&this) {
        book.deflection_passes.push(this);
    }
    let pass = book.deflection_passes.len();
    let next = next_pass(&book.deflection_passes, target);
    let said = |what: String| {
        if !opts.quiet {
            eprintln!(
                "hold pass {pass}: centre at {nominal:.6} R, {} above the ring's reaction; {what}",
                effective.map(|e| format!("{e:.6} R")).unwrap_or_else(|| "nothing touches the ring".into())
            );
        }
    };
    match next {
        NextPass::MoveTo(z) => {
            said(format!("moving it to {z:.6} R"));
            let mut start = x.to_vec();
            shift_centre(&mut start, (z - nominal) * rim, rim);
            Some(start)
        }
        NextPass::Held => {
            said(format!("holds the effective ε = {target}"));
            None
        }
        NextPass::GiveUp => {
            // Also under --quiet: the run's answer is not at the deflection asked for.
            eprintln!(
                "warning: loading.hold = \"effective\" not met after {pass} pass(es): the centre stands {} above the ring's reaction, not {target} R (see summary.json deflection_hold)",
                effective.map(|e| format!("{e:.6} R")).unwrap_or_else(|| "(no contact)".into())
            );
            None
        }
    }
}

/// summary.json's `deflection_hold` from the passes run.
fn hold_report(cfg: &SceneConfig, book: &RunBook) -> crate::deflection_hold::DeflectionHoldReport {
    use crate::deflection_hold::{next_pass, DeflectionHoldReport, NextPass, HOLD_TOLERANCE};
    let target = cfg.loading.deflection.unwrap_or(f64::NAN);
    DeflectionHoldReport {
        target,
        met: next_pass(&book.deflection_passes, target) == NextPass::Held,
        tolerance: HOLD_TOLERANCE,
        passes: book.deflection_passes.clone(),
    }
}

/// The mirror-symmetric part of a start (`run --symmetrize-start`, a sweep's branch
/// prediction): the scene must be a whole sheet in a ring, which the mirror maps onto itself.
/// Said in the log even under --quiet, with the asymmetry removed.
pub fn symmetrized_start(scene: &Scene, x: &[f64]) -> Result<Vec<f64>, String> {
    let Some(mirror) = scene.mirror() else {
        return Err(if scene.symmetry.is_some() {
            "--symmetrize-start: the scene is a symmetric reduction (lattice.symmetry), whose start is symmetrized already".into()
        } else {
            "--symmetrize-start: needs a sheet in a ring ([container]), which the mirror y → −y maps onto itself".into()
        });
    };
    eprintln!(
        "thinsheet run: the start symmetrized about the mirror y → −y (its asymmetry, max over points |x − mirror image|, was {:.3e} R)",
        2.0 * mirror.asymmetry(x) / scene.config.container.as_ref().map_or(1.0, |c| c.radius)
    );
    Ok(mirror.symmetric_part(x))
}

/// A backend vector as the whole sheet's (expanded from a symmetric reduction's
/// representatives; a gradient too: it holds the whole sheet's values there).
fn expanded(sym: &Option<std::sync::Arc<crate::model::symmetry::Symmetry>>, v: Vec<f64>) -> Vec<f64> {
    match sym {
        Some(s) => s.expand(&v),
        None => v,
    }
}

/// Shows the observer the state after a batch when it asks for it (or the run ends); the
/// download and the observer's own work are kept out of the run's clock.
fn observe<B: Backend>(
    b: &mut B,
    m: &mut dyn Solver<B>,
    observer: &SharedObserver,
    row: &HistoryRow,
    last: bool,
    book: &mut RunBook,
) -> Option<String> {
    let mut o = observer.0.lock().unwrap_or_else(|e| e.into_inner());
    if !(last || o.due(row.iteration, row.max_force, row.rms_force)) {
        return None;
    }
    let t = Instant::now();
    let x = expanded(&b.symmetry().cloned(), b.download(m.x()));
    let seen = o.observe(&Observation { row: *row, last, x: &x });
    book.observing += t.elapsed().as_secs_f64();
    seen
}

fn restore_checkpoint<B: Backend>(
    b: &mut B,
    m: &mut dyn Solver<B>,
    ck_path: &Path,
    hash: &str,
    n: usize,
) -> Result<RunBook, RunError> {
    let ck = Checkpoint::read(ck_path).map_err(|e| RunError(e.to_string()))?;
    let bad = |w: String| RunError(format!("checkpoint {}: {w}", ck_path.display()));
    if ck.header.scene_hash != hash {
        return Err(bad(format!(
            "was written for a different scene (hash {} ≠ {hash}); use another --out directory or drop --resume",
            ck.header.scene_hash
        )));
    }
    let label = m.label();
    if ck.header.method != label {
        return Err(bad(format!("was written by method `{}`, not `{label}`", ck.header.method)));
    }
    if ck.header.n_values != n {
        return Err(bad(format!("holds {} values, the scene needs {n}", ck.header.n_values)));
    }
    // Every stored vector finite: a checkpoint's checksum says it was not torn, not that
    // what was written is a state.
    let vector = |name: &str| match ck.vector(name) {
        None => Err(format!("lacks vector `{name}`")),
        Some(v) if v.iter().any(|a| !a.is_finite()) => {
            Err(format!("vector `{name}` holds non-finite values; delete the checkpoint to start afresh"))
        }
        Some(v) => Ok(v.to_vec()),
    };
    b.restore_representation(&|name: &str| ck.vector(name).map(|v| v.to_vec())).map_err(bad)?;
    m.restore(b, &vector, &ck.header.scalars).map_err(bad)?;
    let mut book: RunBook = serde_json::from_value(ck.header.run.clone()).map_err(|e| bad(e.to_string()))?;
    // Counts no run could have reached: a crafted or foreign record, not a state to go on from.
    if !(book.elapsed.is_finite() && book.elapsed >= 0.0) {
        return Err(bad(format!("records an elapsed time of {} s; delete it to start afresh", book.elapsed)));
    }
    let done = book.iteration_offset.checked_add(m.iterations());
    if done.is_none_or(|d| d > 1_000_000_000_000) {
        return Err(bad("records more than 10¹² iterations; delete it to start afresh".into()));
    }
    book.elapsed_at_resume = book.elapsed;
    Ok(book)
}

fn write_checkpoint<B: Backend>(
    b: &mut B,
    m: &dyn Solver<B>,
    hash: &str,
    book: &RunBook,
    path: &Path,
) -> Result<(), RunError> {
    let mut saved = m.save(b);
    saved.vectors.extend(b.representation(m.x()));
    if saved.vectors.iter().any(|(_, v)| v.iter().any(|x| !x.is_finite())) {
        return Ok(()); // never checkpoint a non-finite state
    }
    let (names, data): (Vec<String>, Vec<Vec<f64>>) = saved.vectors.into_iter().unzip();
    let ck = Checkpoint {
        header: Header {
            version: env!("CARGO_PKG_VERSION").into(),
            scene_hash: hash.into(),
            method: m.label(),
            n_values: b.len(),
            vectors: names,
            scalars: saved.scalars,
            run: serde_json::to_value(book).map_err(|e| RunError(e.to_string()))?,
        },
        vectors: data,
    };
    ck.write(path).map_err(|e| RunError(format!("checkpoint {}: cannot be written: {e}", path.display())))
}

/// Peak resident memory of this process (VmHWM in /proc/self/status), where the system has it.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb = s.lines().find(|l| l.starts_with("VmHWM:"))?.split_whitespace().nth(1)?.parse::<u64>().ok()?;
    Some(kb * 1024)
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

pub use crate::minimize::fire::FireParams;

#[cfg(test)]
mod tests {
    use super::MemoryLimit;

    #[test]
    fn memory_limits_read_bytes_and_binary_suffixes() {
        let bytes = |s: &str| s.parse::<MemoryLimit>().map(|l| l.bytes);
        assert_eq!(bytes("4096"), Ok(4096));
        assert_eq!(bytes("500M"), Ok(500 << 20));
        assert_eq!(bytes("8G"), Ok(8 << 30));
        assert_eq!(bytes("8GiB"), Ok(8 << 30));
        assert_eq!(bytes("8gb"), Ok(8 << 30));
        assert_eq!(bytes("1.5G"), Ok(3 << 29));
        assert_eq!(bytes("2T"), Ok(2 << 40));
        for bad in ["", "G", "10x", "0", "-1G", "nan", "inf", "1e30T"] {
            assert!(bytes(bad).is_err(), "{bad:?} accepted");
        }
    }
}

#[cfg(test)]
mod precision_tests {
    use super::*;
    use crate::backend::Precision;

    #[test]
    fn precision_auto_takes_f32_only_well_above_its_floor() {
        let mut cfg = SceneConfig::small_dcone();
        // The default tolerance (1e-6) is below f32's floor at every thickness.
        assert_eq!(resolve_precision(&cfg, true).0, Precision::F64);
        let (p, why) = resolve_precision(&cfg, false);
        assert!(p == Precision::F32 && why.contains("warning"), "{why}");
        // A tolerance far above the floor at R/h = 33 takes f32; the same at R/h = 3300 not.
        cfg.solver.force_tol = 1e-3;
        assert_eq!(resolve_precision(&cfg, true).0, Precision::F32);
        cfg.material.thickness /= 100.0;
        assert!(f32_floor(3300.0) * F32_MARGIN > 1e-3);
        assert_eq!(resolve_precision(&cfg, true).0, Precision::F64);
    }
}
