//! `thinsheet resolution SCENE`: the paper's warning sign (§II) as a command — relax the
//! scene on its own lattice and on others with the ring count scaled (default one level
//! coarser, ×0.71 ≈ 1/√2, half the points), and report how far the observables a user
//! publishes move between them, with the rim band's width b in lattice spacings. A rim
//! ratio that moves by more than [`RESOLVED`] between the two finest levels is not resolved.
//! Beside the paper's one sector at 5π/6 it reports the mean over the back of the ring
//! (the ratio every 7.5°, 120°–240° from the fold,
//! [`crate::analysis::rim::back_ratios`]) and its own verdict: measured, one sector carries
//! the lattice's phase (±3% at R/h = 3464), which no step of the lattice makes smaller.
//! With three levels or more it also extrapolates each observable from the three finest
//! ([`super::extrapolate`]: the observed order, the value at zero spacing and the GCI of the
//! finest level), or says that their changes do not shrink.
//!
//! Each level is an ordinary run directory, DIR/rings-N/ (state.vtu, summary.json,
//! convergence.csv, checkpoints): a check of a thin sheet takes hours, so it shows each
//! level's progress and survives being stopped — `--resume` resumes each level from its
//! checkpoint as `run --resume` does (a level that had finished is not relaxed again; only
//! its certificate is recomputed).
//!
//! The wall's stand-off scales with the rim spacing (§II's r⁻⁸ wall, `container.wall =
//! "auto"`), so under a nominal deflection each level holds a different effective one, and
//! the observables move with it as well as with the lattice. Each level records the
//! effective deflection; where it moves, the report says so and names `hold = "effective"`,
//! which compares the levels at equal effective deflection.

use super::extrapolate::{richardson, Extrapolation};
use super::observe::{Observables, NAMES};
use super::{build, save, with_solver};
use crate::analysis::rim::{report, RimSettings, BACK_SECTORS};
use crate::config::{DeflectionHold, LoadingMode, SceneConfig};
use crate::lattice::locate::{transfer, RestLocator};
use crate::run::{run, RunOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The relative change of the rim ratio between the two finest levels below which the
/// lattice counts as resolved for it (issue 13's target for the auto lattice).
pub const RESOLVED: f64 = 0.02;

#[derive(Debug, Clone, Serialize)]
pub struct Level {
    /// Ring-count factor against the scene's lattice.
    pub factor: f64,
    pub rings: usize,
    pub points: usize,
    /// Edge length at the rim, and b in units of it.
    pub spacing_rim: Option<f64>,
    pub b_over_spacing: Option<f64>,
    pub converged: bool,
    pub iterations: u64,
    pub seconds: f64,
    /// The reaction (deflection control) or pushing force, in units of κ/R.
    pub force_over_kappa: Option<f64>,
    /// The centre's height above the ring's reaction ÷R (rim.json's `reaction_deflection`).
    pub effective_deflection: Option<f64>,
    pub observables: Observables,
    /// Relative change of each observable (NAMES order) against the finest level.
    pub change: [f64; 4],
    /// The mean rim ratio of the back sectors among [`BACK_SECTORS`] (None where the sheet
    /// has no buckled region or the analysis cannot be made), how many, and its relative
    /// change against the finest level.
    pub back_ratio: Option<f64>,
    pub back_sectors: usize,
    pub back_ratio_change: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ResolutionReport {
    pub scene: String,
    pub r_over_h: f64,
    /// Coarsest first.
    pub levels: Vec<Level>,
    /// Whether each level started from the one before (`--chain`) rather than cold.
    pub chained: bool,
    /// Rim ratio change between the two finest levels, and whether it is within [`RESOLVED`].
    pub ratio_change: f64,
    pub resolved: bool,
    /// The same for the back sectors' mean ratio (NaN where a level has none).
    pub back_ratio_change: f64,
    pub back_resolved: bool,
    /// With three levels or more: each observable (NAMES, then `back_ratio`) extrapolated from
    /// the three finest, at their rim spacings.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub extrapolation: Vec<Extrapolated>,
    /// Set where a nominal deflection let the effective one move between the two finest
    /// levels by more than [`CUSHION_MOVES`]: by how much, and what to do about it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cushion_note: Option<String>,
}

/// One observable's extrapolation.
#[derive(Debug, Clone, Serialize)]
pub struct Extrapolated {
    pub observable: String,
    #[serde(flatten)]
    pub result: Extrapolation,
}

/// Each observable of the three finest levels extrapolated to zero spacing (the rim spacing,
/// or the inverse ring factor where a lattice has none); empty below three levels.
fn extrapolate(levels: &[Level]) -> Vec<Extrapolated> {
    let [.., c, b, a] = levels else { return Vec::new() };
    let h = [a, b, c].map(|l| l.spacing_rim.unwrap_or(1.0 / l.factor));
    let mut out: Vec<Extrapolated> = (0..NAMES.len())
        .map(|k| Extrapolated {
            observable: NAMES[k].to_string(),
            result: richardson(h, [a, b, c].map(|l| l.observables.values()[k])),
        })
        .collect();
    out.push(Extrapolated {
        observable: "back_ratio".into(),
        result: richardson(h, [a, b, c].map(|l| l.back_ratio.unwrap_or(f64::NAN))),
    });
    out
}

/// The relative move of the effective deflection between the two finest levels above which
/// the report warns that the cushion, not only the lattice, moves the observables (at the
/// paper's sheet a 1% deeper effective cone moves the energy by about 2–3%).
pub const CUSHION_MOVES: f64 = 1e-3;

impl ResolutionReport {
    /// "0.42% — resolved", or why not: the one sector's change.
    pub fn verdict(&self) -> String {
        verdict_of(self.ratio_change)
    }

    /// The same for the back sectors' mean.
    pub fn back_verdict(&self) -> String {
        verdict_of(self.back_ratio_change)
    }
}

fn verdict_of(change: f64) -> String {
    if change.is_nan() {
        "cannot tell — a level has no rim values (too coarse for the analysis, no buckled region, or a single level)"
            .into()
    } else if change <= RESOLVED {
        format!("{:.2}% — resolved", 100.0 * change)
    } else {
        format!("{:.2}% — NOT resolved: refine the lattice where b is", 100.0 * change)
    }
}

/// How a check runs its levels.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// Ring-count factors against the scene's lattice.
    pub factors: Vec<f64>,
    /// Wall-clock limit of each level's relaxation (a resumed level counts its time before).
    pub max_seconds: f64,
    /// Start each level from the one before it.
    pub chain: bool,
    /// The report's directory; each level runs in its `rings-N/`.
    pub out: PathBuf,
    /// Resume each level from its checkpoint.
    pub resume: bool,
    pub quiet: bool,
}

/// Why a check stopped, by the exit status it deserves.
#[derive(Debug, Clone, PartialEq)]
pub enum CheckError {
    /// A bad option (exit 2).
    BadInput(String),
    /// A chained level did not converge (exit 3): resume it.
    NotConverged(String),
    Failed(String),
}

impl std::fmt::Display for CheckError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CheckError::BadInput(m) | CheckError::NotConverged(m) | CheckError::Failed(m) => f.write_str(m),
        }
    }
}

/// The run directory of the level with `rings` rings.
pub fn level_dir(out: &Path, rings: usize) -> PathBuf {
    out.join(format!("rings-{rings}"))
}

/// Relax `cfg` at each ring-count factor with the scene's solver (`[solver] method`, "auto"
/// where it names none) to the scene's tolerance, at most `max_seconds` each; with `chain`,
/// each level after the coarsest starts from the one before it, interpolated onto its
/// lattice (`lattice::locate::transfer`), so every level relaxes the same state — not each
/// whichever its cold start falls into — and the finer ones start near their minimum.
pub fn check(cfg: &SceneConfig, name: &str, opts: &CheckOptions) -> Result<ResolutionReport, CheckError> {
    let CheckOptions { factors, max_seconds, chain, quiet, .. } = opts;
    let (max_seconds, chain, quiet) = (*max_seconds, *chain, *quiet);
    if factors.is_empty() || factors.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(CheckError::BadInput("--levels: ring-count factors must be finite and > 0".into()));
    }
    if chain && !cfg.lattice.kind.is_flat() {
        return Err(CheckError::BadInput("--chain: a state moves between the lattices of a flat sheet only; a cone's lattices have no common material plane (run each level cold)".into()));
    }
    let mut fs = factors.to_vec();
    fs.sort_by(f64::total_cmp);
    fs.dedup();
    // Levels that round to one ring count are one level; a check compares two at least.
    let rings = |f: f64| ((cfg.lattice.rings as f64 * f).round() as usize).max(2);
    if cfg.lattice.resolve.is_none() {
        fs.dedup_by_key(|f| rings(*f));
    }
    if fs.len() < 2 {
        return Err(CheckError::BadInput(format!(
            "--levels: a check compares two lattices at least, and {:?} gives {}",
            factors,
            match cfg.lattice.resolve {
                Some(_) => "one level".to_string(),
                None => format!("only {} rings", rings(fs[0])),
            }
        )));
    }
    let mut levels = Vec::new();
    // The relaxed state of the level before: its lattice's point location and positions.
    let mut before: Option<(RestLocator, Vec<f64>)> = None;
    for &f in &fs {
        let mut c = with_solver(cfg, 1.0, max_seconds);
        // A lattice sized by the physics is refined through its own knob (rings ∝ spacings per b).
        match &mut c.lattice.resolve {
            Some(r) => r.rim_spacings_per_b *= f,
            None => c.lattice.rings = rings(f),
        }
        c.validate(name).map_err(|e| CheckError::Failed(e.to_string()))?;
        let scene = build(&c, name).map_err(CheckError::Failed)?;
        // The scene's own solver ("auto" where it names none: the factor where it fits).
        let mut o = RunOptions::for_scene(level_dir(&opts.out, scene.config.lattice.rings), &c.solver);
        (o.quiet, o.resume) = (quiet, opts.resume);
        // Memory before work, as `run` checks it: the certificate is skipped where its factor
        // does not fit beside the rest, and a level that cannot fit at all is refused.
        let memory = crate::run::fit_memory(&scene.config, &mut o, &crate::run::MemoryLimit::available())
            .map_err(|e| CheckError::Failed(format!("{name} at factor {f}: {e}")))?;
        if !quiet {
            eprintln!("resolution {name} at factor {f}: {memory}");
        }
        if let Some((grid, x)) = before.as_ref().filter(|_| chain) {
            o.start = Some(transfer(grid, x, &scene.lattice.rest));
        }
        if !quiet {
            eprintln!(
                "resolution {name}: {} rings, {} points in {}",
                scene.config.lattice.rings,
                scene.resolved.n_points,
                o.out.display()
            );
        }
        let r = run(&scene, name, &o)
            .map_err(|e| CheckError::Failed(format!("{name} at {} rings: {e}", scene.config.lattice.rings)))?;
        let s = &r.summary;
        let obs = Observables::of(&scene, &r.positions, s.energy_total);
        let back =
            report(&scene, &r.positions, RimSettings { sectors: BACK_SECTORS, ..Default::default() }, None, None)
                .ok()
                .and_then(|(b, _)| b.back_ratio_mean.map(|m| (m, b.back_sectors)));
        let kappa = scene.model.material.kappa;
        let radius = c.container.as_ref().map(|k| k.radius).unwrap_or(1.0);
        let force = s.reaction_force.or(s.pushing_force).map(|f| f.abs() * radius / kappa);
        let spacing = scene.resolved.spacing_rim;
        if !quiet {
            eprintln!(
                "resolution {name}: {} rings, {} points: {} in {} iterations, {:.1} s; rim ratio {:.4} (back mean {}), b/spacing {}",
                scene.config.lattice.rings,
                scene.resolved.n_points,
                if s.converged { "converged" } else { "NOT converged" },
                s.iterations,
                s.wall_seconds,
                obs.ratio,
                back.map(|(m, _)| format!("{m:.4}")).unwrap_or("-".into()),
                spacing.map(|sp| format!("{:.2}", obs.width_b / sp)).unwrap_or("-".into())
            );
        }
        levels.push(Level {
            factor: f,
            rings: scene.config.lattice.rings,
            points: scene.resolved.n_points,
            spacing_rim: spacing,
            b_over_spacing: spacing.map(|sp| obs.width_b / sp),
            converged: s.converged,
            iterations: s.iterations,
            seconds: s.wall_seconds,
            force_over_kappa: force,
            effective_deflection: crate::deflection_hold::reaction_deflection(&scene, &r.positions),
            observables: obs,
            change: [f64::NAN; 4],
            back_ratio: back.map(|b| b.0),
            back_sectors: back.map(|b| b.1).unwrap_or(0),
            back_ratio_change: f64::NAN,
        });
        if chain {
            // An unrelaxed state is no start for the finer levels: their runs (and checkpoints)
            // would hold another state than the chain's.
            if !s.converged {
                return Err(CheckError::NotConverged(format!(
                    "{name} at {} rings did not converge ({}); the finer levels start from its state, so the check stops here: rerun with --resume (and a larger --max-seconds where the time ran out) to go on from {}",
                    scene.config.lattice.rings,
                    s.stop_reason,
                    o.out.display()
                )));
            }
            before = Some((RestLocator::new(&scene.lattice.rest, &scene.lattice.triangles), r.positions));
        }
    }
    let finest = levels.last().map(|l| (l.observables, l.back_ratio)).unwrap();
    for l in &mut levels {
        l.change = l.observables.errors(&finest.0);
        l.back_ratio_change = match (l.back_ratio, finest.1) {
            (Some(a), Some(b)) => ((a - b) / b).abs(),
            _ => f64::NAN,
        };
    }
    let next_finest = |f: fn(&Level) -> f64| if levels.len() >= 2 { f(&levels[levels.len() - 2]) } else { f64::NAN };
    let ratio_change = next_finest(|l| l.change[1]);
    let back_ratio_change = next_finest(|l| l.back_ratio_change);
    let extrapolation = extrapolate(&levels);
    let nominal = cfg.loading.mode == LoadingMode::Deflection && cfg.loading.hold == DeflectionHold::Nominal;
    let cushion_note = match (nominal, &levels[..]) {
        (true, [.., a, b]) => match (a.effective_deflection, b.effective_deflection) {
            (Some(ea), Some(eb)) if ((ea - eb) / eb).abs() > CUSHION_MOVES => Some(format!(
                "the effective deflection moved from {ea:.5} to {eb:.5} ({:+.2}%) between the two finest levels: the wall's stand-off shrinks with the spacing, so part of each change is the deeper cone's, not the lattice's; [loading] hold = \"effective\" compares the levels at equal effective deflection",
                100.0 * (eb - ea) / ea
            )),
            _ => None,
        },
        _ => None,
    };
    Ok(ResolutionReport {
        scene: name.to_string(),
        r_over_h: super::r_over_h(cfg),
        levels,
        chained: chain,
        ratio_change,
        resolved: ratio_change <= RESOLVED,
        back_ratio_change,
        back_resolved: back_ratio_change <= RESOLVED,
        extrapolation,
        cushion_note,
    })
}

/// DIR/resolution.json and DIR/resolution.md (the table).
pub fn write(out: &Path, rep: &ResolutionReport) -> Result<Vec<String>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    let mut md = format!(
        "# Lattice resolution: {} (R/h = {:.0})\n\n| rings | points | b / rim spacing | converged | iterations | s | F (κ/R) | ε above the reaction | {} | back ratio (sectors) (change) |\n|---|---|---|---|---|---|---|---|{}---|\n",
        rep.scene,
        rep.r_over_h,
        NAMES.iter().map(|n| format!("{n} (change)")).collect::<Vec<_>>().join(" | "),
        "---|".repeat(NAMES.len())
    );
    for l in &rep.levels {
        let v = l.observables.values();
        md += &format!(
            "| {} | {} | {} | {} | {} | {:.1} | {} | {} | {} | {} |\n",
            l.rings,
            l.points,
            l.b_over_spacing.filter(|b| b.is_finite()).map(|b| format!("{b:.2}")).unwrap_or("-".into()),
            if l.converged { "yes" } else { "no" },
            l.iterations,
            l.seconds,
            l.force_over_kappa.map(|f| format!("{f:.2}")).unwrap_or("-".into()),
            l.effective_deflection.map(|e| format!("{e:.5}")).unwrap_or("-".into()),
            (0..4).map(|k| format!("{:.5e} ({:.1e})", v[k], l.change[k])).collect::<Vec<_>>().join(" | "),
            l.back_ratio
                .map(|b| format!("{b:.5e} ({}) ({:.1e})", l.back_sectors, l.back_ratio_change))
                .unwrap_or("-".into())
        );
    }
    md += &format!(
        "\nRim ratio change between the two finest levels, one sector at 5π/6 (§II): {}; the back sectors' mean: {} (criterion {}%).\n",
        rep.verdict(),
        rep.back_verdict(),
        100.0 * RESOLVED
    );
    if !rep.extrapolation.is_empty() {
        md += "\nExtrapolated from the three finest levels (Richardson with the observed order; GCI, Roache's error band of the finest value, Celik et al. 2008):\n\n| observable | behaviour | order | extrapolated | GCI of the finest | last change |\n|---|---|---|---|---|---|\n";
        for e in &rep.extrapolation {
            let r = &e.result;
            let num = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map(f).unwrap_or("-".into());
            md += &format!(
                "| {} | {} | {} | {} | {} | {:.2}% |\n",
                e.observable,
                r.behaviour.label(),
                num(r.order, &|p| format!("{p:.2}")),
                num(r.extrapolated, &|v| format!("{v:.5e}")),
                num(r.gci_fine, &|g| format!("{:.2}%", 100.0 * g)),
                100.0 * r.last_change
            );
        }
        md += &format!("\nWhere the changes do not shrink, or shrink with an order below {} (slow), the lattices are not in the asymptotic range: the finest value's error is at least its last change, and no extrapolation is made.\n", super::extrapolate::MIN_ORDER);
    }
    if rep.chained {
        md += "\nEach level after the coarsest started from the one before it, interpolated (`--chain`).\n";
    }
    if let Some(note) = &rep.cushion_note {
        md += &format!("\nNote: {note}.\n");
    }
    Ok(vec![
        save(&out.join("resolution.json"), &serde_json::to_string_pretty(rep).unwrap())?,
        save(&out.join("resolution.md"), &md)?,
    ])
}
