//! Studies: parameter sweeps of a scene, run on this machine (`--jobs N`) or as a SLURM job
//! array, summarized in one results table and drawn as the paper's figures.
//!
//! `spec` reads and expands a study file, `sweep` lays out the output directory and runs
//! the cases, `slurm` writes and submits the job array, `results` builds the table, `fit`
//! and `figures` draw figures 3–7 with their fits.

pub mod branch;
pub mod figures;
pub mod fit;
pub mod results;
pub mod slurm;
pub mod spec;
pub mod sweep;

use results::Tally;
use slurm::SlurmOptions;
use spec::Study;
use std::path::{Path, PathBuf};
use sweep::SweepError;

/// What `thinsheet sweep` does.
pub enum Mode {
    /// Run the cases here, `jobs` at a time.
    Local { jobs: usize },
    /// Submit the unfinished cases as a job array.
    Slurm(SlurmOptions),
}

pub enum Outcome {
    /// Every case ran (or had run): the table and figures are written.
    Finished { out: PathBuf, tally: Tally },
    /// The job array is submitted; the table comes with `--collect`.
    Submitted { out: PathBuf, job_id: String, cases: usize },
}

/// The default output directory of a study: `sweeps/NAME`.
pub fn default_out(study: &Study) -> PathBuf {
    Path::new("sweeps").join(&study.name)
}

/// `thinsheet sweep STUDY [--out OUT] ...`.
pub fn sweep(study: &Study, out: &Path, mode: Mode, resume: bool, quiet: bool) -> Result<Outcome, SweepError> {
    let _lock = crate::io::lock::DirLock::acquire(out).map_err(|e| SweepError { code: 1, message: e.to_string() })?;
    sweep::prepare(study, out, resume, quiet)?;
    let binary = slurm::this_binary()?;
    match mode {
        Mode::Local { jobs } => {
            sweep::run_local(study, out, jobs, &binary, quiet)?;
            finish(study, out, quiet)
        }
        Mode::Slurm(opts) => match slurm::submit(study, out, &binary, &opts)? {
            Some(job_id) => {
                let cases =
                    study.cases.iter().filter(|c| !sweep::case_state(&sweep::case_path(out, c)).0.finished()).count();
                Ok(Outcome::Submitted { out: out.to_path_buf(), job_id, cases })
            }
            None => finish(study, out, quiet),
        },
    }
}

/// `thinsheet sweep --collect OUT`: the table and figures of what OUT holds now.
pub fn collect(out: &Path, quiet: bool) -> Result<Outcome, SweepError> {
    let study = sweep::read_study(out)?;
    let _lock = crate::io::lock::DirLock::acquire(out).map_err(|e| SweepError { code: 1, message: e.to_string() })?;
    finish(&study, out, quiet)
}

fn finish(study: &Study, out: &Path, quiet: bool) -> Result<Outcome, SweepError> {
    let err1 = |message: String| SweepError { code: 1, message };
    let (_, tally) = results::collect(study, out).map_err(err1)?;
    let rep = figures::draw(out).map_err(err1)?;
    if !quiet {
        eprintln!(
            "results: {} and {} ({}); figures in {}: {}",
            out.join(results::RESULTS_CSV).display(),
            results::RESULTS_JSON,
            tally.describe(),
            out.join(figures::FIGURES_DIR).display(),
            if rep.drawn.is_empty() { "none".to_string() } else { rep.drawn.join(", ") }
        );
        for why in &rep.left_out {
            eprintln!("  left out of the figures: {why}");
        }
        for f in &rep.fits {
            eprintln!(
                "  {} {}: slope {:.4}{}{}",
                f.figure,
                f.series,
                f.fit.slope,
                f.fit.slope_se.map(|e| format!(" ± {e:.4}")).unwrap_or_default(),
                f.paper_slope.map(|p| format!(" (paper {p})")).unwrap_or_default()
            );
        }
    }
    Ok(Outcome::Finished { out: out.to_path_buf(), tally })
}
