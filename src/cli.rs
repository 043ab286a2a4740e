//! Command-line interface: run, eval, lattice, analyze, theory, adapters, bench.

use crate::backend::Precision;
use crate::config::{solver_pair_ok, Method, PreconditionerKind};
use crate::config::{ConfigError, SceneConfig, DEFAULT_SCENE_NAME};
use crate::run::{BackendChoice, MemoryLimit, RunOptions, Status};
use crate::scene::Scene;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

/// Exit statuses.
pub const EXIT_OK: i32 = 0;
pub const EXIT_ERROR: i32 = 1;
pub const EXIT_BAD_INPUT: i32 = 2;
pub const EXIT_NOT_CONVERGED: i32 = 3;
pub const EXIT_DIVERGED: i32 = 4;
/// Converged, but the stability certificate says the state is a saddle.
pub const EXIT_SADDLE: i32 = 5;

#[derive(Parser)]
#[command(
    name = "thinsheet",
    version,
    about = "Relax thin elastic sheets (d-cones, c-cones) to mechanical equilibrium on CPU or GPU"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum BackendKind {
    Cpu,
    Gpu,
}

/// `run --precision`: the GPU's precision, or `auto` (run::resolve_precision).
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PrecisionArg {
    Auto,
    F32,
    F64,
}

#[derive(Subcommand)]
pub enum Command {
    /// Relax a scene to equilibrium and write state.vtu, summary.json, convergence.csv.
    Run {
        /// Scene file (TOML); without it the embedded default (the main job, configs/dcone-default.toml) runs.
        config: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Minimizer; default solver.method of the scene, else auto (L-BFGS with the Gauss–Newton factor where it fits the memory, else with multigrid, else diagonal).
        #[arg(long, value_enum)]
        method: Option<Method>,
        /// L-BFGS preconditioner; default solver.preconditioner of the scene, else diagonal.
        #[arg(long, value_enum)]
        preconditioner: Option<PreconditionerKind>,
        /// Iterations between Gauss–Newton refactorizations (overrides solver.refresh_iters).
        #[arg(long)]
        refresh_iters: Option<usize>,
        #[arg(long, value_enum, default_value = "cpu")]
        backend: BackendKind,
        /// GPU adapter name (substring); also WGPU_ADAPTER_NAME.
        #[arg(long)]
        adapter: Option<String>,
        /// GPU precision; auto: f64 where the adapter has it unless the tolerance is far above
        /// f32's floor at the scene's thickness (run::resolve_precision).
        #[arg(long, value_enum, default_value = "auto")]
        precision: PrecisionArg,
        /// Override solver.max_iters.
        #[arg(long)]
        max_iters: Option<usize>,
        /// Continue from OUT/checkpoint.bin; where there is none, start afresh (from --start
        /// where given), so that a scheduler can always pass it.
        #[arg(long)]
        resume: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Stability check (§II): after converging, displace every point randomly by up to
        /// AMPLITUDE local spacings, re-minimize, and report the distance between the minima.
        #[arg(long)]
        perturb: Option<f64>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Start-state spread (§II): also relax from this many perturbed initial states.
        #[arg(long, default_value_t = 0)]
        starts: usize,
        /// FIRE initial time step Δt₀ (unitless; default 0.1).
        #[arg(long)]
        dt0: Option<f64>,
        /// Largest displacement of a point per step, in local spacings.
        #[arg(long, default_value_t = 0.1)]
        max_step: f64,
        /// Start from a state file instead of the configured initial state: a relaxed
        /// thicker sheet (continuation in h), or a state of another lattice of the same flat
        /// sheet (a coarser one), whose displacement is interpolated onto this lattice.
        #[arg(long)]
        start: Option<PathBuf>,
        /// Start from the mirror-symmetric part of the --start state (its average with its
        /// image under y → −y): a continuation past the thickness where the fold's tilt off
        /// the mirror line vanishes (README, "Iterations against thickness"). The certificate
        /// still says whether the symmetric state is the minimum.
        #[arg(long, requires = "start")]
        symmetrize_start: bool,
        /// When the certificate finds a saddle, step along its negative mode and re-minimize,
        /// up to N times (default 3 for newton, 0 for the other methods).
        #[arg(long, conflicts_with = "no_certify")]
        escape: Option<u32>,
        /// Skip the stability certificate (lowest eigenvalues of the exact Hessian) of a
        /// converged state.
        #[arg(long)]
        no_certify: bool,
        /// Refuse to start when the estimated peak memory exceeds this (bytes, or e.g.
        /// 500M, 8G); default: the memory available.
        #[arg(long)]
        memory_limit: Option<MemoryLimit>,
        /// Stop once the energy and the rim ratio have each changed by less than TOL
        /// (relative) over two successive log-spaced intervals (README, "Speed against
        /// accuracy": in f64 the stopped state was within TOL of the converged one on every
        /// measured run); the force tolerance still ends a run that gets there first.
        #[arg(long, value_name = "TOL")]
        stop_when_stable: Option<f64>,
    },
    /// Print the energy split and gradient norms of a scene's initial state or of a state file.
    Eval {
        config: PathBuf,
        /// Positions from a .vtu state file instead of the initial state (of another lattice
        /// of a flat sheet: interpolated, as `run --start`).
        #[arg(long)]
        state: Option<PathBuf>,
        #[arg(long)]
        json: bool,
        /// Also certify the state: lowest eigenvalues of the exact Hessian (minimum, saddle
        /// or marginal).
        #[arg(long)]
        certify: bool,
        /// As for `run`: refuse when the estimated peak memory exceeds this.
        #[arg(long)]
        memory_limit: Option<MemoryLimit>,
    },
    /// Write a scene's lattice (initial state, rest coordinates, fields) as .vtu.
    Lattice {
        config: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Rim observables of a run directory (rim.json, profile.csv, plots).
    Analyze {
        dir: PathBuf,
        /// Angular width of the profile sector (rad).
        #[arg(long, default_value_t = 0.05)]
        sector_width: f64,
        /// Angle between the sector's and the buckled region's centre lines (rad; default 5π/6).
        #[arg(long, default_value_t = 5.0 * std::f64::consts::PI / 6.0)]
        separation: f64,
        /// Average the rim values over this many evenly spaced sectors (default: the scene's
        /// `[analysis] sectors`, else 1).
        #[arg(long)]
        sectors: Option<usize>,
        /// Other analyzed run directories to chart normalized C_rr profiles with.
        #[arg(long)]
        compare: Vec<PathBuf>,
        /// Field that colours the top view.
        #[arg(long, value_enum, default_value = "height")]
        color: crate::analysis::rim::ColorField,
    },
    /// Run a study (a parameter sweep of a scene): every case in its own run directory,
    /// then results.csv/json and the paper's figures. Exit 0 when every case converged to a
    /// minimum, 3 when some did not (each is a row of the table with its state).
    Sweep {
        /// Study file (TOML, see studies/); not with --collect.
        study: Option<PathBuf>,
        /// Output directory (default sweeps/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Cases to run at once on this machine; each gets cores/jobs threads.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Continue a sweep in OUT: skip finished cases, resume the others from their checkpoints.
        #[arg(long)]
        resume: bool,
        /// Only the final line.
        #[arg(long)]
        quiet: bool,
        /// Submit the unfinished cases as a SLURM job array instead of running them here.
        #[arg(long)]
        slurm: bool,
        /// SLURM partition (--slurm).
        #[arg(long, requires = "slurm")]
        partition: Option<String>,
        /// Wall-time limit per task, as sbatch takes it (--slurm).
        #[arg(long, requires = "slurm")]
        time: Option<String>,
        /// CPUs per task (--slurm); the case runs with as many threads.
        #[arg(long, requires = "slurm")]
        cpus_per_task: Option<usize>,
        /// Further sbatch argument, passed as it is (repeatable; --slurm).
        #[arg(long = "sbatch-arg", requires = "slurm", allow_hyphen_values = true)]
        sbatch_arg: Vec<String>,
        /// Build the results table and figures of the sweep in DIR as it stands (e.g. after
        /// its SLURM tasks ended); runs nothing.
        #[arg(long, conflicts_with_all = ["study", "slurm", "resume"])]
        collect: Option<PathBuf>,
        /// Check the study and list its cases (directory, parameters); write and run nothing.
        #[arg(long, conflicts_with_all = ["collect", "slurm", "resume"])]
        dry_run: bool,
    },
    /// Speed against accuracy: each solver configuration on each scene (default: a thick
    /// and a thin d-cone and a c-cone), the error of energy, rim ratio, rim C_rr and b against
    /// a reference along the run, charts with the Pareto front, a lattice-resolution series
    /// and the stability map over R/h (DIR/frontier.json, README "Speed against accuracy").
    Frontier {
        /// Scene files (default: the shipped frontier set, embedded).
        scenes: Vec<PathBuf>,
        #[arg(long, default_value = "frontier")]
        out: PathBuf,
        /// Configurations METHOD[@BACKEND] (fire, cg, lbfgs, lbfgs-gn, newton; @cpu,
        /// @gpu-f32, @gpu-f32-absolute, @gpu-f64); default every method on the CPU, plus the GPU set with --gpu.
        #[arg(long, value_delimiter = ',')]
        configs: Vec<String>,
        /// Add the GPU configurations (FIRE f32/f64, L-BFGS f32, L-BFGS + Gauss–Newton f32/f64).
        #[arg(long)]
        gpu: bool,
        #[arg(long)]
        adapter: Option<String>,
        /// Wall-clock limit of each configuration's run per scene (the reference: 4×).
        #[arg(long, default_value_t = 120.0)]
        max_seconds: f64,
        /// Ring-count factors of the lattice series (the largest is the finest).
        #[arg(long, value_delimiter = ',', default_values_t = vec![0.5, 0.71, 1.0, 1.41])]
        lattice_levels: Vec<f64>,
        #[arg(long)]
        no_lattices: bool,
        /// The stability map's scene (default: the small d-cone, configs/dcone.toml) and thicknesses.
        #[arg(long)]
        map_scene: Option<PathBuf>,
        #[arg(long, value_delimiter = ',', default_values_t = vec![33.0, 100.0, 300.0, 866.0, 3464.0])]
        map_r_over_h: Vec<f64>,
        /// Wall-clock limit of each map cell.
        #[arg(long, default_value_t = 60.0)]
        map_max_seconds: f64,
        #[arg(long)]
        no_map: bool,
        #[arg(long)]
        quiet: bool,
    },
    /// Is the lattice fine enough for the thickness? Relax the scene on its lattice and with the
    /// ring count scaled (default one level coarser, ×0.71) and report how far energy, rim
    /// ratio, rim C_rr, b and the force move, with b in rim spacings (DIR/resolution.{json,md};
    /// each level is a run directory, DIR/rings-N/).
    Resolution {
        /// Scene file (default: the embedded default scene).
        config: Option<PathBuf>,
        #[arg(long, default_value = "resolution")]
        out: PathBuf,
        /// Ring-count factors (1 = the scene's lattice; the largest is the reference).
        #[arg(long, value_delimiter = ',', default_values_t = vec![0.71, 1.0])]
        levels: Vec<f64>,
        /// Wall-clock limit of each relaxation.
        #[arg(long, default_value_t = 1800.0)]
        max_seconds: f64,
        /// Start each level from the relaxed state of the coarser one before it (interpolated
        /// onto its lattice), so every level relaxes the same state; flat sheets only.
        #[arg(long)]
        chain: bool,
        /// Resume each level from the checkpoint in its run directory (DIR/rings-N/); a
        /// level that had finished is not relaxed again (its certificate is recomputed).
        #[arg(long)]
        resume: bool,
        #[arg(long)]
        quiet: bool,
    },
    /// Draw the paper's figures 3–7 (and the d-cone force law) from a sweep's results table,
    /// with power-law fits and their standard errors (DIR/figures/, DIR/fits.json).
    Figures { dir: PathBuf },
    /// Analytic solutions.
    Theory {
        #[command(subcommand)]
        which: Theory,
    },
    /// List GPU adapters with backend, type, driver, f64 support and buffer limits.
    Adapters,
    /// Evaluations per second on the CPU for lattices of given ring counts; with
    /// --converge, iterations and time to converge the small d-cone per method.
    Bench {
        #[arg(long, value_delimiter = ',', default_values_t = vec![58usize, 150, 300])]
        rings: Vec<usize>,
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
        /// Thicknesses h/R for the convergence table (e.g. 0.03,0.02,0.01).
        #[arg(long, value_delimiter = ',')]
        converge: Vec<f64>,
        /// Also benchmark the GPU (f32 and f64 where available) on these lattices.
        #[arg(long)]
        gpu: bool,
        /// GPU memory bandwidth in GB/s, for the memory floor column.
        #[arg(long)]
        bandwidth: Option<f64>,
        /// Instead: the Gauss–Newton factor's fill on these lattices (R/h = 866) under AMD and
        /// under geometric nested dissection (issue 15); with --numeric also one factorization.
        #[arg(long)]
        orderings: bool,
        #[arg(long, requires = "orderings")]
        numeric: bool,
        /// Instead: L-BFGS with the Gauss–Newton factor and with the multigrid hierarchy,
        /// side by side, to convergence on uniform d-cones of --rings (or on --config's
        /// scene) at each --r-over-h (issue 15); --csv FILE also writes the rows.
        #[arg(long)]
        preconditioners: bool,
        #[arg(long, value_delimiter = ',', default_values_t = vec![866.0])]
        r_over_h: Vec<f64>,
        #[arg(long, requires = "preconditioners", conflicts_with = "rings")]
        config: Option<PathBuf>,
        #[arg(long, requires = "preconditioners")]
        csv: Option<PathBuf>,
        #[arg(long)]
        adapter: Option<String>,
    },
}

#[derive(Subcommand)]
pub enum Theory {
    /// The linear c-cone solution of §IV / appendix B: C_rr(r) near the rim.
    Ccone {
        /// Take h, R, Y, ν, θ₀ from a c-cone scene; F from --force.
        #[arg(long, conflicts_with_all = ["h", "radius", "young", "poisson", "half_angle_deg"])]
        config: Option<PathBuf>,
        #[arg(long)]
        h: Option<f64>,
        #[arg(long, default_value_t = 1.0)]
        radius: f64,
        #[arg(long, default_value_t = 1.0)]
        young: f64,
        #[arg(long, default_value_t = 0.3)]
        poisson: f64,
        /// Half opening angle θ₀ in degrees (default: ε = cot θ₀ = 0.1).
        #[arg(long)]
        half_angle_deg: Option<f64>,
        #[arg(long)]
        force: Option<f64>,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The classical inextensible d-cone (Cerda & Mahadevan 1998, small ε): the width of the
    /// region where the sheet lifts off the ring.
    Dcone,
}

/// Errors with their exit status.
pub struct Failure {
    pub code: i32,
    pub message: String,
}

impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure { code: EXIT_BAD_INPUT, message: e.to_string() }
    }
}

fn fail(code: i32, message: impl Into<String>) -> Failure {
    Failure { code, message: message.into() }
}

pub fn load(config: Option<&Path>) -> Result<(SceneConfig, String), Failure> {
    match config {
        None => Ok((SceneConfig::default_scene(), DEFAULT_SCENE_NAME.to_string())),
        Some(p) => Ok((SceneConfig::from_file(p)?, p.display().to_string())),
    }
}

/// Most perturbed starts `run --starts` relaxes after the run (each a whole relaxation).
const MAX_STARTS: usize = 100;

pub fn main_with(cli: Cli) -> Result<i32, Failure> {
    if let Command::Bench { rings, seconds, converge, r_over_h, .. } = &cli.command {
        bench_input(rings, *seconds, converge, r_over_h).map_err(|e| fail(EXIT_BAD_INPUT, e))?;
    }
    match cli.command {
        Command::Run {
            config,
            out,
            method,
            preconditioner,
            refresh_iters,
            backend,
            adapter,
            precision,
            max_iters,
            resume,
            quiet,
            perturb,
            seed,
            starts,
            dt0,
            max_step,
            start,
            symmetrize_start,
            escape,
            no_certify,
            memory_limit,
            stop_when_stable,
        } => {
            if stop_when_stable.is_some_and(|t| !(t.is_finite() && t > 0.0 && t < 1.0)) {
                return Err(fail(EXIT_BAD_INPUT, "--stop-when-stable: must be a number in (0, 1)"));
            }
            // Checked before the relaxation, not after it: the stability check uses them last.
            if let Some(a) = perturb {
                crate::stability::check_amplitude(a).map_err(|e| fail(EXIT_BAD_INPUT, e))?;
            }
            if starts > MAX_STARTS {
                return Err(fail(EXIT_BAD_INPUT, format!("--starts: at most {MAX_STARTS} (got {starts})")));
            }
            let (mut cfg, name) = load(config.as_deref())?;
            // A lattice sized by the physics gets its rings now: the memory checks below need them.
            cfg.lattice = crate::lattice::auto::resolve(&cfg).map_err(|e| e.in_file(&name))?;
            if let Some(n) = max_iters {
                if n == 0 {
                    return Err(fail(EXIT_BAD_INPUT, "--max-iters: must be ≥ 1"));
                }
                cfg.solver.max_iters = n;
            }
            if !(max_step.is_finite() && max_step > 0.0) {
                return Err(fail(EXIT_BAD_INPUT, "--max-step: must be a finite number > 0"));
            }
            if let Some(d) = dt0 {
                if !(d.is_finite() && d > 0.0) {
                    return Err(fail(EXIT_BAD_INPUT, "--dt0: must be a finite number > 0"));
                }
            }
            if refresh_iters == Some(0) {
                return Err(fail(EXIT_BAD_INPUT, "--refresh-iters: must be ≥ 1"));
            }
            let mut opts = RunOptions::for_scene(out.clone(), &cfg.solver);
            let (method_flag, preconditioner_flag) = (method, preconditioner);
            opts.method = method.unwrap_or(opts.method);
            opts.preconditioner = match (preconditioner, method) {
                (Some(p), _) => p,
                // `--method` other than lbfgs on a scene whose L-BFGS preconditioner is set:
                // the scene's choice belongs to the method the flag replaced.
                (None, Some(m)) if !solver_pair_ok(m, opts.preconditioner) => PreconditionerKind::Diagonal,
                (None, _) => opts.preconditioner,
            };
            opts.refresh_iters = refresh_iters.map(|n| n as u64).unwrap_or(opts.refresh_iters);
            let (method, preconditioner) = (opts.method, opts.preconditioner);
            if !solver_pair_ok(method, preconditioner) {
                // Name where each half of the combination came from.
                let from_method = match (method_flag, cfg.solver.method) {
                    (Some(_), _) => "--method",
                    (None, Some(_)) => "solver.method",
                    (None, None) => "the default",
                };
                if preconditioner_flag.is_none() {
                    return Err(ConfigError {
                        file: name.clone(),
                        field: "solver.preconditioner".into(),
                        rule: format!(
                            "\"{}\" needs method lbfgs, but the method is {} ({from_method}): set solver.method = \"lbfgs\" or pass --method lbfgs",
                            preconditioner.name(),
                            method.name()
                        ),
                    }
                    .into());
                }
                return Err(fail(
                    EXIT_BAD_INPUT,
                    format!(
                        "--preconditioner {} needs --method lbfgs (method is {}, {from_method})",
                        preconditioner.name(),
                        method.name()
                    ),
                ));
            }
            // The GPU's options mean nothing to the CPU backend: say so rather than ignore them.
            if matches!(backend, BackendKind::Cpu) {
                if let Some(a) = &adapter {
                    return Err(fail(EXIT_BAD_INPUT, format!("--adapter {a:?}: chooses a GPU; add --backend gpu")));
                }
                if matches!(precision, PrecisionArg::F32) {
                    return Err(fail(
                        EXIT_BAD_INPUT,
                        "--precision f32: the GPU's precision; the CPU backend computes in f64 (add --backend gpu)",
                    ));
                }
            }
            opts.backend = match backend {
                BackendKind::Cpu => BackendChoice::Cpu,
                BackendKind::Gpu => {
                    let precision = match precision {
                        PrecisionArg::F32 => Precision::F32,
                        PrecisionArg::F64 => Precision::F64,
                        PrecisionArg::Auto => {
                            let has_f64 = crate::backend::gpu::adapter::has_f64(&adapter)
                                .map_err(|e| fail(EXIT_ERROR, e.to_string()))?;
                            let (p, why) = crate::run::resolve_precision(&cfg, has_f64);
                            if !quiet {
                                eprintln!("thinsheet run: {why}");
                            }
                            p
                        }
                    };
                    BackendChoice::Gpu { adapter, precision, absolute_f32: false }
                }
            };
            opts.resume = resume;
            opts.quiet = quiet;
            opts.dt0 = dt0;
            opts.max_step = max_step;
            opts.certify = !no_certify;
            // Before the lattice is built: a run that cannot fit is refused, not OOM-killed.
            let limit = memory_limit.unwrap_or_else(MemoryLimit::available);
            if let Some(why) = crate::run::resolve_auto(&cfg, &mut opts, &limit) {
                if !quiet {
                    eprintln!("thinsheet run: {why}");
                }
            }
            if dt0.is_some() && opts.method != Method::Fire {
                return Err(fail(
                    EXIT_BAD_INPUT,
                    format!(
                        "--dt0 is FIRE's initial time step, but the method is {}: pass --method fire",
                        opts.method.name()
                    ),
                ));
            }
            opts.escapes = escape.unwrap_or(if opts.method == Method::Newton { 3 } else { 0 });
            let memory = crate::run::fit_memory(&cfg, &mut opts, &limit).map_err(|e| fail(EXIT_ERROR, e))?;
            if !quiet {
                eprintln!("thinsheet run: {memory}");
            }
            let scene = std::sync::Arc::new(Scene::build(&cfg).map_err(|e| e.in_file(&name))?);
            if let Some(tol) = stop_when_stable {
                let watch = crate::frontier::observe::StableStop::new(scene.clone(), tol);
                opts.observer = Some(crate::run::SharedObserver(std::sync::Arc::new(std::sync::Mutex::new(watch))));
            }
            if let Some(p) = &start {
                let mut s = crate::io::state::read_start(p, &scene.lattice).map_err(|e| fail(EXIT_BAD_INPUT, e))?;
                if symmetrize_start {
                    s.x = crate::run::symmetrized_start(&scene, &s.x)
                        .map_err(|e| fail(EXIT_BAD_INPUT, format!("{name}: {e}")))?;
                }
                // Said even under --quiet: the state a run starts from belongs in its log.
                if let Some(n) = s.interpolated_from {
                    eprintln!(
                        "thinsheet run: the start {} holds a lattice of {n} points: its displacement interpolated onto the scene's {}",
                        p.display(),
                        scene.lattice.rest.len()
                    );
                }
                // A finite start can still be no state (points on top of one another, a
                // point at 10³⁰⁰): refuse it here, naming the file, not as a divergence.
                let (e, mx, _, _) = crate::run::evaluate_state(&scene, &scene.loaded(s.x.clone()));
                if !(e.energy.total().is_finite() && mx.is_finite()) {
                    return Err(fail(
                        EXIT_BAD_INPUT,
                        format!(
                            "{}: the start's energy or forces are not finite (energy {:e}, max |∇E| {mx:e}): coincident points or points far off the sheet",
                            p.display(),
                            e.energy.total()
                        ),
                    ));
                }
                opts.start = Some(s.x);
            }
            // One run per output directory, held until this arm returns (the run, the
            // stability checks and the analysis all write in it).
            let _lock = crate::io::lock::DirLock::acquire(&out).map_err(|e| fail(EXIT_ERROR, e.to_string()))?;
            if !quiet {
                // Only L-BFGS has a preconditioner; Newton factors the exact Hessian itself.
                let how = match opts.method {
                    crate::minimize::Method::Lbfgs => format!(" ({} preconditioner)", opts.preconditioner.name()),
                    crate::minimize::Method::Newton => " (exact Hessian)".to_string(),
                    _ => String::new(),
                };
                eprintln!(
                    "thinsheet run: {name}: {} points, {} triangles, method {}{how}, backend {:?}",
                    scene.resolved.n_points,
                    scene.resolved.n_triangles,
                    opts.method.name(),
                    backend
                );
            }
            let mut res = crate::run::run(&scene, &name, &opts).map_err(|e| fail(EXIT_ERROR, e.to_string()))?;
            let s = &res.summary;
            println!(
                "{}: {} after {} iterations, {} evaluations, {:.1} s — energy {:.12e} (stretching {:.6e}, bending {:.6e}, rim {:.3e}, push {:.3e}); max force {:.3e} (tolerance {:.3e}); ε = {:.5}{}",
                name,
                match s.status {
                    Status::Converged => "converged",
                    Status::NotConverged if matches!(s.stop, crate::run::StopReason::Stable(_)) => "stopped (observables stable)",
                    Status::NotConverged => "NOT CONVERGED",
                    Status::Diverged => "DIVERGED",
                },
                s.iterations,
                s.evaluations,
                s.wall_seconds,
                s.energy_total,
                s.energy.stretching,
                s.energy.bending(),
                s.energy.rim,
                s.energy.push,
                s.max_force,
                s.max_force_tol,
                s.deflection,
                s.reaction_force.map(|f| format!(", reaction force {f:.6e}")).unwrap_or_default()
            );
            println!("  ({}); outputs in {}", s.stop_reason, out.display());
            if let (Some(p), Some(last)) = (s.preconditioner.as_ref(), s.pattern_turns.last()) {
                println!(
                    "  Newton left {} saddle(s) along the negative mode and turned the pattern {} time(s), last {} (minimize::turn; summary.json pattern_turns)",
                    p.negative_curvature_steps,
                    s.pattern_turns.len(),
                    last.kept_degrees.map_or("not kept: no trial below the start".into(), |d| format!("by {d:.2}°"))
                );
            }
            if let Some(c) = &s.certificate {
                println!(
                    "  stability: {} — lowest eigenvalues of D^-1/2 H D^-1/2 {} (marginal below {:.0e}){}",
                    serde_json::to_value(c.stability)
                        .ok()
                        .and_then(|v| v.as_str().map(String::from))
                        .unwrap_or_default(),
                    c.lowest_eigenvalues.iter().take(3).map(|l| format!("{l:.3e}")).collect::<Vec<_>>().join(", "),
                    c.marginal_tolerance,
                    if s.escapes > 0 {
                        format!("; left {} saddle(s) along their negative mode", s.escapes)
                    } else {
                        String::new()
                    }
                );
            }
            let saddle = s.certificate.as_ref().is_some_and(|c| c.stability == crate::certificate::Stability::Saddle);
            if s.status == Status::Converged {
                crate::stability::after_run(&scene, &name, &opts, &res, perturb, seed, starts)
                    .map_err(|e| fail(EXIT_ERROR, e))?;
            }
            let status = s.status;
            // The analysis of a run stopped on a limit is written too, marked provisional
            // (rim.json: "converged": false). Its outcome goes to summary.json and the
            // terminal; the exit status stays the relaxation's.
            if crate::run::analysis_skip_reason(status, &scene.config).is_none() {
                res.summary.analysis = analyze_run(&out, quiet);
                crate::run::write_summary(&out, &res.summary).map_err(|e| fail(EXIT_ERROR, e.to_string()))?;
            }
            Ok(match status {
                Status::Converged if saddle => EXIT_SADDLE,
                Status::Converged => EXIT_OK,
                // Stopped as asked (--stop-when-stable), not on a limit.
                Status::NotConverged if matches!(res.summary.stop, crate::run::StopReason::Stable(_)) => EXIT_OK,
                Status::NotConverged => EXIT_NOT_CONVERGED,
                Status::Diverged => EXIT_DIVERGED,
            })
        }
        Command::Eval { config, state, json, certify, memory_limit } => {
            let (mut cfg, name) = load(Some(&config))?;
            cfg.lattice = crate::lattice::auto::resolve(&cfg).map_err(|e| e.in_file(&name))?;
            let memory = crate::run::MemoryEstimate::new(&cfg, false, certify);
            let limit = memory_limit.unwrap_or_else(MemoryLimit::available);
            eprintln!("thinsheet eval: {}", memory.check(&limit).map_err(|e| fail(EXIT_ERROR, e))?);
            let scene = Scene::build(&cfg).map_err(|e| e.in_file(&name))?;
            let x = match &state {
                None => scene.initial.clone(),
                Some(p) => crate::io::state::read_start(p, &scene.lattice).map_err(|e| fail(EXIT_BAD_INPUT, e))?.x,
            };
            let (e, mx, rms, _) = crate::run::evaluate_state(&scene, &x);
            let finite = e.energy.total().is_finite() && mx.is_finite() && rms.is_finite() && e.reaction.is_finite();
            if !finite && state.is_none() {
                // Validation should make this unreachable; refuse rather than print NaN.
                return Err(ConfigError {
                    file: name.clone(),
                    field: "initial".into(),
                    rule: format!(
                        "the initial state's energy or gradient is not finite (energy {:e}, max |∇E| {mx:e}); check [initial] against [lattice] and [container]",
                        e.energy.total()
                    ),
                }
                .into());
            }
            let certificate = if certify {
                let x = scene.loaded(x.clone());
                Some(
                    crate::certificate::certify(&scene.model, &x)
                        .map_err(|e| fail(EXIT_ERROR, format!("certificate: {e}")))?,
                )
            } else {
                None
            };
            let mut report = serde_json::json!({
                "scene": name,
                "state": state.as_ref().map(|p| p.display().to_string()).unwrap_or("initial".into()),
                "n_points": scene.resolved.n_points,
                "n_triangles": scene.resolved.n_triangles,
                "energy": {
                    "stretching": e.energy.stretching,
                    "bending_mean": e.energy.bending_mean,
                    "bending_gauss": e.energy.bending_gauss,
                    "rim": e.energy.rim,
                    "push": e.energy.push,
                    "elastic": e.energy.elastic(),
                    "total": e.energy.total(),
                },
                "gradient_max_norm": mx,
                "gradient_rms_norm": rms,
                "reaction_force": e.reaction,
                "memory_estimate": memory,
                "resolved": scene.resolved,
            });
            if let Some(c) = &certificate {
                report["certificate"] = serde_json::to_value(c).map_err(|e| fail(EXIT_ERROR, e.to_string()))?;
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&report).unwrap());
            } else {
                println!("{name}: {} points, {} triangles", scene.resolved.n_points, scene.resolved.n_triangles);
                println!("  stretching      {:.12e}", e.energy.stretching);
                println!("  bending (mean)  {:.12e}", e.energy.bending_mean);
                println!("  bending (Gauss) {:.12e}", e.energy.bending_gauss);
                println!("  rim wall        {:.12e}", e.energy.rim);
                println!("  push            {:.12e}", e.energy.push);
                println!("  total           {:.12e}", e.energy.total());
                println!("  |∇E| max {:.6e}, RMS {:.6e} (per point)", mx, rms);
                println!(
                    "  density ratio centre {:.2}, rim {}",
                    scene.resolved.density_ratio_center,
                    scene.resolved.density_ratio_rim.map(|r| format!("{r:.2}")).unwrap_or("-".into())
                );
                if let Some(c) = &certificate {
                    println!(
                        "  stability: {:?} — lowest eigenvalues of D^-1/2 H D^-1/2 {:?}",
                        c.stability, c.lowest_eigenvalues
                    );
                }
            }
            if !finite {
                let p = state.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
                return Err(fail(
                    EXIT_DIVERGED,
                    format!("{p}: the energy or its gradient is not finite at this state"),
                ));
            }
            Ok(EXIT_OK)
        }
        Command::Resolution { config, out, levels, max_seconds, chain, resume, quiet } => {
            if !(max_seconds.is_finite() && max_seconds > 0.0) {
                return Err(fail(EXIT_BAD_INPUT, "--max-seconds: must be a finite number > 0"));
            }
            let (cfg, name) = load(config.as_deref())?;
            let opts = crate::frontier::resolution::CheckOptions {
                factors: levels,
                max_seconds,
                chain,
                out: out.clone(),
                resume,
                quiet,
            };
            let rep = crate::frontier::resolution::check(&cfg, &name, &opts).map_err(|e| {
                use crate::frontier::resolution::CheckError;
                let code = match &e {
                    CheckError::BadInput(_) => EXIT_BAD_INPUT,
                    CheckError::NotConverged(_) => EXIT_NOT_CONVERGED,
                    CheckError::Failed(_) => EXIT_ERROR,
                };
                fail(code, e.to_string())
            })?;
            let files = crate::frontier::resolution::write(&out, &rep).map_err(|e| fail(EXIT_ERROR, e))?;
            println!(
                "{name}: rim ratio between {} and {} rings: {}, the back sectors' mean {} (b = {} rim spacings on the finer){}; {}",
                rep.levels[rep.levels.len().saturating_sub(2)].rings,
                rep.levels.last().unwrap().rings,
                rep.verdict(),
                rep.back_verdict(),
                rep.levels.last().unwrap().b_over_spacing.map(|b| format!("{b:.1}")).unwrap_or("-".into()),
                if rep.levels.iter().all(|l| l.converged) { "" } else { " — some levels did not converge" },
                files.join(", ")
            );
            if let Some(note) = &rep.cushion_note {
                println!("  note: {note}");
            }
            Ok(EXIT_OK)
        }
        Command::Lattice { config, out } => {
            let (cfg, name) = load(Some(&config))?;
            let scene = Scene::build(&cfg).map_err(|e| e.in_file(&name))?;
            let extra = crate::io::state::curvature_fields(&scene.lattice, &scene.model, &scene.initial);
            crate::io::state::write_state(&out, &scene.lattice, &scene.model, &scene.initial, None, None, &extra)
                .map_err(|e| fail(EXIT_ERROR, e.to_string()))?;
            // The rim band's width, b ≈ 1.5√(hR) (fitted to the c-cone study's b, README
            // "Results: the c-cone grid"; the d-cones of fig. 3 give 1.3–1.5), in rim spacings.
            let b_est = cfg.container.as_ref().map(|c| 1.5 * (cfg.material.thickness * c.radius).sqrt());
            let rim_b = match (b_est, scene.resolved.spacing_rim) {
                (Some(b), Some(s)) => {
                    format!("; rim spacing {s:.5}, b ≈ 1.5√(hR) = {b:.5} = {:.1} rim spacings", b / s)
                }
                _ => String::new(),
            };
            println!(
                "{name}: {} points, {} triangles, {} edges ({} hinges); uniform spacing {:.5}; density ratio centre {:.2}, rim {}{rim_b} → {}",
                scene.resolved.n_points,
                scene.resolved.n_triangles,
                scene.resolved.n_edges,
                scene.lattice.topo.n_hinges(),
                scene.resolved.uniform_spacing,
                scene.resolved.density_ratio_center,
                scene.resolved.density_ratio_rim.map(|r| format!("{r:.2}")).unwrap_or("-".into()),
                out.display()
            );
            Ok(EXIT_OK)
        }
        Command::Analyze { dir, sector_width, separation, sectors, compare, color } => {
            if !(sector_width.is_finite() && sector_width > 0.0 && sector_width < std::f64::consts::PI) {
                return Err(fail(EXIT_BAD_INPUT, "--sector-width: must lie in (0, π) rad"));
            }
            if !separation.is_finite() || sectors.is_some_and(|k| !(1..=crate::config::MAX_SECTORS).contains(&k)) {
                return Err(fail(
                    EXIT_BAD_INPUT,
                    format!("--separation must be finite and --sectors in 1..={}", crate::config::MAX_SECTORS),
                ));
            }
            let settings = crate::analysis::rim::RimSettings { sector_width, separation, ..Default::default() };
            let opts = crate::analysis::rim::AnalyzeOptions { settings, sectors, compare, color, quiet: false };
            // Checked before the lock, which would create DIR/.lock in any directory; a run
            // still going has its .lock and no summary.json yet.
            let summary = dir.join("summary.json");
            if !summary.is_file() && !dir.join(crate::io::lock::LOCK_FILE).is_file() {
                return Err(fail(
                    EXIT_BAD_INPUT,
                    format!("{}: not a run directory (no {})", dir.display(), summary.display()),
                ));
            }
            // A run still writing in DIR (or another analyze) must not overlap this one.
            let _lock = crate::io::lock::DirLock::acquire(&dir).map_err(|e| fail(EXIT_ERROR, e.to_string()))?;
            crate::analysis::rim::analyze_dir(&dir, &opts).map_err(|e| match e {
                crate::analysis::rim::AnalyzeError::Input(m) => fail(EXIT_BAD_INPUT, m),
                crate::analysis::rim::AnalyzeError::Failed(m) => fail(EXIT_ERROR, format!("analysis failed: {m}")),
            })?;
            Ok(EXIT_OK)
        }
        Command::Frontier {
            scenes,
            out,
            configs,
            gpu,
            adapter,
            max_seconds,
            lattice_levels,
            no_lattices,
            map_scene,
            map_r_over_h,
            map_max_seconds,
            no_map,
            quiet,
        } => {
            use crate::frontier::{configuration, Configuration, FrontierOptions};
            let positive = |v: f64| v.is_finite() && v > 0.0;
            if !positive(max_seconds) || !positive(map_max_seconds) {
                return Err(fail(EXIT_BAD_INPUT, "--max-seconds, --map-max-seconds: must be finite and > 0"));
            }
            if lattice_levels.iter().chain(&map_r_over_h).any(|v| !positive(*v)) {
                return Err(fail(
                    EXIT_BAD_INPUT,
                    "--lattice-levels, --map-r-over-h: every value must be finite and > 0",
                ));
            }
            let names: Vec<String> = if configs.is_empty() {
                let gpu_set: &[&str] = if gpu { configuration::GPU_SET } else { &[] };
                configuration::CPU_SET.iter().chain(gpu_set).map(|s| s.to_string()).collect()
            } else {
                configs
            };
            let configurations = names
                .iter()
                .map(|n| Configuration::parse(n))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| fail(EXIT_BAD_INPUT, format!("--configs: {e}")))?;
            let load = |p: &Path| -> Result<(String, SceneConfig), Failure> {
                Ok((p.display().to_string(), SceneConfig::from_file(p)?))
            };
            let scenes = if scenes.is_empty() {
                crate::frontier::DEFAULT_SCENES
                    .iter()
                    .map(|(n, t)| Ok((n.to_string(), SceneConfig::from_toml(t, n)?)))
                    .collect::<Result<Vec<_>, Failure>>()?
            } else {
                scenes.iter().map(|p| load(p)).collect::<Result<Vec<_>, _>>()?
            };
            let map = if no_map {
                None
            } else {
                let scene = match &map_scene {
                    Some(p) => load(p)?,
                    None => (crate::config::SMALL_DCONE_NAME.to_string(), SceneConfig::small_dcone()),
                };
                // Each column's scene is the map's with h = R/value: refused here, before any run.
                let radius = scene.1.container.as_ref().map_or(1.0, |c| c.radius);
                for &rh in &map_r_over_h {
                    let mut cfg = scene.1.clone();
                    cfg.material.thickness = radius / rh;
                    cfg.validate(&scene.0)
                        .map_err(|e| fail(EXIT_BAD_INPUT, format!("--map-r-over-h {rh}: {}: {}", e.field, e.rule)))?;
                }
                Some(crate::frontier::map::MapOptions { scene, r_over_h: map_r_over_h, max_seconds: map_max_seconds })
            };
            let opts = FrontierOptions {
                scenes,
                configurations,
                adapter,
                out,
                max_seconds,
                lattice_levels: if no_lattices { Vec::new() } else { lattice_levels },
                map,
                quiet,
            };
            let rep = crate::frontier::frontier(&opts).map_err(|e| fail(EXIT_ERROR, e))?;
            println!(
                "frontier: {} scenes{}, {} files in {}",
                rep.scenes.len(),
                if rep.map.is_some() { " and the stability map" } else { "" },
                rep.files.len(),
                opts.out.display()
            );
            Ok(EXIT_OK)
        }
        Command::Sweep {
            study,
            out,
            jobs,
            resume,
            quiet,
            slurm,
            partition,
            time,
            cpus_per_task,
            sbatch_arg,
            collect,
            dry_run,
        } => {
            use crate::study::{Mode, Outcome};
            let swept = |e: crate::study::sweep::SweepError| fail(e.code, e.message);
            let outcome = match (collect, study) {
                (Some(dir), _) => crate::study::collect(&dir, quiet).map_err(swept)?,
                (None, None) => return Err(fail(EXIT_BAD_INPUT, "sweep: give a study file, or --collect DIR")),
                (None, Some(file)) => {
                    if jobs == 0 {
                        return Err(fail(EXIT_BAD_INPUT, "--jobs: must be ≥ 1"));
                    }
                    let study = crate::study::spec::Study::from_file(&file)?;
                    let out = out.unwrap_or_else(|| crate::study::default_out(&study));
                    if dry_run {
                        println!("{}: {} cases, into {}", file.display(), study.cases.len(), out.display());
                        for c in &study.cases {
                            println!("  {}: {}", c.dir, crate::study::spec::describe(&c.params));
                        }
                        return Ok(EXIT_OK);
                    }
                    let mode = if slurm {
                        Mode::Slurm(crate::study::slurm::SlurmOptions {
                            partition,
                            time,
                            cpus_per_task,
                            sbatch_args: sbatch_arg,
                        })
                    } else {
                        Mode::Local { jobs }
                    };
                    crate::study::sweep(&study, &out, mode, resume, quiet).map_err(swept)?
                }
            };
            match outcome {
                Outcome::Submitted { out, job_id, cases } => {
                    println!(
                        "submitted job array {job_id} ({cases} tasks, one per unfinished case); when they have ended: thinsheet sweep --collect {}",
                        out.display()
                    );
                    Ok(EXIT_OK)
                }
                Outcome::Finished { out, tally } => {
                    println!("{}: {}", out.display(), tally.describe());
                    Ok(if tally.all_converged() { EXIT_OK } else { EXIT_NOT_CONVERGED })
                }
            }
        }
        Command::Figures { dir } => {
            let rep = crate::study::figures::draw(&dir).map_err(|e| fail(EXIT_BAD_INPUT, e))?;
            println!(
                "{}: drew {} from {} converged cases ({} left out){}",
                dir.join(crate::study::figures::FIGURES_DIR).display(),
                if rep.drawn.is_empty() { "nothing".to_string() } else { rep.drawn.join(", ") },
                rep.cases_used,
                rep.cases_left_out,
                if rep.not_drawn.is_empty() {
                    String::new()
                } else {
                    format!("; not drawn: {}", rep.not_drawn.join("; "))
                }
            );
            for why in &rep.left_out {
                println!("  left out: {why}");
            }
            Ok(EXIT_OK)
        }
        Command::Theory { which } => theory_command(which).map_err(|e| fail(EXIT_BAD_INPUT, e)).map(|_| EXIT_OK),
        Command::Adapters => {
            let list = crate::backend::gpu::list_adapters();
            if list.is_empty() {
                return Err(fail(
                    EXIT_ERROR,
                    format!("no GPU adapter found. {}", crate::backend::gpu::HOW_TO_GET_AN_ADAPTER),
                ));
            }
            for a in &list {
                println!("{}", a.describe());
                println!(
                    "    max storage binding {} MiB, max buffer {} MiB, {} storage buffers per stage, {} KiB workgroup memory",
                    a.max_storage_buffer_binding_size >> 20,
                    a.max_buffer_size >> 20,
                    a.max_storage_buffers_per_shader_stage,
                    a.max_compute_workgroup_storage_size >> 10
                );
            }
            Ok(EXIT_OK)
        }
        Command::Bench { rings, preconditioners, r_over_h, config, csv, .. } if preconditioners => {
            let cfg = match &config {
                Some(p) => Some(load(Some(p))?.0),
                None => None,
            };
            let rows = crate::bench::preconditioner_table(cfg.as_ref(), &rings, &r_over_h);
            if let Some(path) = csv {
                crate::io::atomic::write_atomic(&path, rows.as_bytes())
                    .map_err(|e| fail(EXIT_BAD_INPUT, format!("{}: cannot write: {e}", path.display())))?;
            }
            Ok(EXIT_OK)
        }
        Command::Bench { rings, orderings, numeric, .. } if orderings => {
            crate::bench::ordering_table(&rings, numeric);
            Ok(EXIT_OK)
        }
        Command::Bench { rings, seconds, converge, gpu, bandwidth, adapter, .. } => {
            if converge.is_empty() {
                crate::bench::cpu_table(&rings, seconds);
                if gpu {
                    // One lattice and precision at a time, so a lattice the adapter refuses
                    // is reported and the others still run.
                    let mut rows = Vec::new();
                    let mut refused = Vec::new();
                    for &r in &rings {
                        for p in [Precision::F32, Precision::F64] {
                            match crate::backend::gpu::bench_gpu(&[r], &[p], bandwidth, seconds, adapter.clone()) {
                                Ok(mut v) => rows.append(&mut v),
                                Err(e) => refused.push(format!("{} rings, {p:?}: {e}", r)),
                            }
                        }
                    }
                    println!("{}", crate::backend::gpu::bench_table(&rows, bandwidth));
                    let mut mg_rows = Vec::new();
                    for &r in &rings {
                        for p in [Precision::F32, Precision::F64] {
                            match crate::backend::gpu::bench_multigrid(&[r], &[p], bandwidth, seconds, adapter.clone())
                            {
                                Ok(mut v) => mg_rows.append(&mut v),
                                Err(e) => refused.push(format!("multigrid, {} rings, {p:?}: {e}", r)),
                            }
                        }
                    }
                    println!("{}", crate::backend::gpu::multigrid_table(&mg_rows, bandwidth));
                    for r in &refused {
                        println!("not run: {r}");
                    }
                }
            } else {
                crate::bench::convergence_table(&converge);
            }
            Ok(EXIT_OK)
        }
    }
}

/// `thinsheet bench`'s numbers checked before any work: each ring count must make a
/// valid bench scene (`scene::uniform_dcone_config`), the time per measurement finite and
/// at most an hour, each thickness of --converge one the small d-cone's lattice can hold,
/// and each R/h a thin sheet's.
fn bench_input(rings: &[usize], seconds: f64, converge: &[f64], r_over_h: &[f64]) -> Result<(), String> {
    for &r in rings {
        crate::scene::uniform_dcone_config(r, 0.01).map_err(|e| format!("--rings {r}: {} {}", e.field, e.rule))?;
    }
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        return Err(format!("--seconds: must be finite, > 0 and ≤ 3600 (got {seconds})"));
    }
    // The small d-cone's lattice resolves h down to R/1000; above a tenth of its side a
    // sheet is not thin (`config::MIN_SIDE_PER_THICKNESS`).
    let thickest = SceneConfig::small_dcone().lattice.side / crate::config::MIN_SIDE_PER_THICKNESS;
    if let Some(h) = converge.iter().find(|h| !(h.is_finite() && (1e-3..=thickest).contains(*h))) {
        return Err(format!(
            "--converge: thicknesses h/R must lie in [0.001, {thickest}], thin sheets the small d-cone's lattice resolves (got {h})"
        ));
    }
    // Each R/h must make a valid bench scene (the thin-sheet bound), and stay above 10⁻⁶ R.
    for &v in r_over_h {
        if !(v.is_finite() && v <= 1e6) {
            return Err(format!("--r-over-h: values must be finite and at most 10⁶ (got {v})"));
        }
        crate::scene::uniform_dcone_config(rings.first().copied().unwrap_or(8), 1.0 / v)
            .map_err(|e| format!("--r-over-h {v}: {} {}", e.field, e.rule))?;
    }
    Ok(())
}

/// The analysis at the end of `run`, as summary.json records it; a failure is reported on
/// the terminal also under --quiet.
fn analyze_run(out: &Path, quiet: bool) -> crate::run::AnalysisRecord {
    use crate::run::{AnalysisRecord, AnalysisStatus};
    let aopts = crate::analysis::rim::AnalyzeOptions { quiet, ..crate::analysis::rim::AnalyzeOptions::quiet() };
    match crate::analysis::rim::analyze_dir(out, &aopts) {
        Ok(rep) => {
            AnalysisRecord { status: AnalysisStatus::Ok, reason: None, effective_deflection: rep.effective_deflection }
        }
        Err(e) => {
            eprintln!("analysis failed: {e} (the exit status is the relaxation's)");
            AnalysisRecord { status: AnalysisStatus::Failed, reason: Some(e.to_string()), effective_deflection: None }
        }
    }
}

/// A c-cone parameter error in the words of `theory ccone`'s flags.
fn theory_flag_error(e: &crate::analysis::ccone_theory::CconeError) -> String {
    use crate::analysis::ccone_theory::CconeError;
    let flag = |name: &str| match name {
        "thickness" => "--h",
        "rim_radius" => "--radius",
        "young" => "--young",
        "poisson" => "--poisson",
        "theta0" => "--half-angle-deg",
        _ => "--force",
    };
    match e {
        CconeError::NonFinite(n) => format!("{}: must be finite", flag(n)),
        CconeError::NonPositive(n) => format!("{}: must be > 0", flag(n)),
        CconeError::Poisson(v) => format!("--poisson: must lie in (-1, 0.5] (got {v})"),
        CconeError::Angle(v) => format!("--half-angle-deg: must lie in (0, 90) (got {})", v.to_degrees()),
        CconeError::Degenerate(z) => format!(
            "--h with --force: the rim parameter ζ_c is {z}, and the paper's rim solution needs a finite ζ_c ≥ 1 (a thinner sheet or a larger force)"
        ),
    }
}

/// `thinsheet theory ccone`: the linear c-cone solution of §IV / appendix B as a C_rr(r)
/// profile near the rim (CSV), with its peak and FWHM.
fn theory_command(t: Theory) -> Result<(), String> {
    use crate::analysis::ccone_theory::{params_for, CconeParams, CconeSolution};
    let (config, h, radius, young, poisson, half_angle_deg, force, out) = match t {
        Theory::Ccone { config, h, radius, young, poisson, half_angle_deg, force, out } => {
            (config, h, radius, young, poisson, half_angle_deg, force, out)
        }
        Theory::Dcone => {
            let s = crate::analysis::dcone_theory::solve();
            println!(
                "inextensible d-cone (small ε): n = {:.5}, θ₁ = {:.5} rad; the sheet lifts off the ring over 2θ₁ = {:.5} rad = {:.2}°",
                s.n,
                s.theta1,
                s.lifted_width(),
                s.lifted_width().to_degrees()
            );
            return Ok(());
        }
    };
    let force = force.ok_or("--force: required (the pushing force F)")?;
    let p = match &config {
        Some(path) => {
            let cfg = SceneConfig::from_file(path).map_err(|e| e.to_string())?;
            params_for(&cfg, force).ok_or_else(|| {
                format!("{}: field `lattice.kind`: must be \"cone\" for the c-cone solution", path.display())
            })?
        }
        None => CconeParams {
            thickness: h.ok_or("--h: required without --config (thickness in units of R)")?,
            rim_radius: radius,
            young,
            poisson,
            theta0: half_angle_deg.unwrap_or((10.0f64).atan().to_degrees()).to_radians(),
            force,
        },
    };
    if !(force > 0.0) {
        return Err(format!("--force: must be > 0, the force that pushes the cone into the ring (got {force})"));
    }
    let sol = CconeSolution::new(&p).map_err(|e| match &config {
        Some(path) => format!("{}: {e}", path.display()),
        None => theory_flag_error(&e),
    })?;
    let rc = sol.rim_distance();
    let w = 8.0 * sol.decay_length();
    let prof = sol.profile((rc - w).max(1e-9), rc + w, 801);
    let mut csv = String::from("r,c_rr\n");
    for (r, c) in &prof {
        csv.push_str(&format!("{r:e},{c:e}\n"));
    }
    match &out {
        Some(path) => {
            crate::io::atomic::write_atomic(path, csv.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => print!("{csv}"),
    }
    if let Some(pk) = sol.rim_peak() {
        eprintln!(
            "c-cone (h = {}, R = {}, θ₀ = {:.4}°, F = {:e}): C_rr peak {:.6e} at r = {:.6}, FWHM b = {:.6e}",
            p.thickness,
            p.rim_radius,
            p.theta0.to_degrees(),
            p.force,
            pk.crr_peak,
            pk.r_peak,
            pk.fwhm
        );
    }
    Ok(())
}
