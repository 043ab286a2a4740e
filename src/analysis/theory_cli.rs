//! `thinsheet theory ccone`: the linear c-cone solution of §IV / appendix B as a C_rr(r)
//! profile near the rim (CSV), with its peak and FWHM.

use super::ccone_theory::{CconeParams, CconeSolution};
use crate::cli::Theory;
use crate::config::{LatticeKind, SceneConfig};

/// Parameters of the analytic solution for a c-cone scene and force F.
pub fn params_for(cfg: &SceneConfig, force: f64) -> Option<CconeParams> {
    if cfg.lattice.kind != LatticeKind::Cone {
        return None;
    }
    Some(CconeParams {
        thickness: cfg.material.thickness,
        rim_radius: cfg.container.as_ref()?.radius,
        young: cfg.material.young,
        poisson: cfg.material.poisson,
        theta0: cfg.lattice.half_angle_deg?.to_radians(),
        force,
    })
}

pub fn run(t: Theory) -> Result<(), String> {
    let Theory::Ccone { config, h, radius, young, poisson, half_angle_deg, force, out } = t;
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
    let sol = CconeSolution::new(&p).map_err(|e| e.to_string())?;
    let rc = sol.rim_distance();
    let w = 8.0 * sol.decay_length();
    let prof = sol.profile((rc - w).max(1e-9), rc + w, 801);
    let mut csv = String::from("r,c_rr\n");
    for (r, c) in &prof {
        csv.push_str(&format!("{r:e},{c:e}\n"));
    }
    match &out {
        Some(path) => {
            crate::io::checkpoint::write_atomic(path, csv.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?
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
