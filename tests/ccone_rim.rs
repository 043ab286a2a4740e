//! Converged c-cones against the analytic linear solution of §IV: the simulated rim C_rr
//! peak lies below the analytic one (the README's claim, one-sided; the paper saw 10–15%
//! below), the gap shrinks under refinement, and the width b agrees with the analytic FWHM
//! to the profile's radial resolution; the shipped paper-thickness scene converges with its
//! own solver settings and stays axisymmetric.

mod common;
use common::scene;
use thinsheet::analysis::rim::{report, RimSettings};
use thinsheet::config::SceneConfig;
use thinsheet::minimize::{Method, PreconditionerKind};
use thinsheet::run::{run, RunOptions, Status};

/// Largest radial gap Δr between consecutive profile samples (triangle centroids) within
/// one and a half analytic widths of the peak, where the FWHM's crossings are interpolated.
fn radial_resolution(profile: &[[f64; 3]], peak: f64, b: f64) -> f64 {
    let r: Vec<f64> = profile.iter().map(|p| p[0]).filter(|r| (r - peak).abs() < 1.5 * b).collect();
    r.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max)
}

/// Rim width b against the analytic FWHM b_an. Measuring b on the sampled profile costs
/// little: a half-maximum crossing interpolated linearly between samples Δr apart on a peak
/// of width b is off by ≈ Δr²|f''|/(8|f'|) ≈ 0.1 Δr²/b (a Gaussian's f''/f' at half
/// maximum is 0.77/b), for two crossings 0.2 Δr²/b — below 10⁻³ b here. So the check is of
/// the sheet against the linear theory, and 10% of b_an is a regression bound (the README:
/// 0.052 R against 0.049 R, +6%; measured on 2026-12-15: +6.2% on the paper c-cone, −1.7%
/// and −3.5% on 36 and 64 rings).
fn assert_width(label: &str, rep: &thinsheet::analysis::rim::RimReport, profile: &[[f64; 3]]) {
    let b_an = rep.analytic_width_b.unwrap();
    let dr = radial_resolution(profile, rep.peak_radius, b_an);
    let bound = 0.1 * b_an + 0.2 * dr * dr / b_an;
    println!(
        "{label}: b {:.4} vs analytic {b_an:.4} ({:+.1}%), Δr {dr:.4}, bound {bound:.4}",
        rep.width_b,
        100.0 * (rep.width_b / b_an - 1.0)
    );
    assert!(
        (rep.width_b - b_an).abs() <= bound,
        "{label}: b = {:.4} R against the analytic {b_an:.4} R (bound {bound:.4})",
        rep.width_b
    );
}

fn ccone_peak_ratio(rings: usize) -> f64 {
    let text = format!(
        "[lattice]\nkind = \"cone\"\nrings = {rings}\nside = 1.4\nhalf_angle_deg = 84.29\n\
         [[lattice.density]]\nr = 1.05\nw = 0.1\ns = -0.006\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n[container]\nradius = 1.0\n\
         [loading]\nmode = \"force\"\nforce = 2e-6\n[initial]\nshape = \"cone\"\n"
    );
    let s = scene(&text);
    let mut o = RunOptions::new(Default::default());
    o.write = false;
    (o.method, o.preconditioner) = (Method::Lbfgs, PreconditionerKind::GaussNewton);
    let r = run(&s, "ccone", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged, "{}", r.summary.stop_reason);
    let (rep, profile) = report(&s, &r.positions, RimSettings::default(), Some(2e-6), None).unwrap();
    assert_width(&format!("rings {rings}"), &rep, &profile);
    println!(
        "rings {rings}: C_rr rim {:.4} vs analytic {:.4} (ratio {:.3}), b {:.4} vs {:.4}",
        rep.c_rr_rim,
        rep.analytic_c_rr_peak.unwrap(),
        rep.peak_ratio_to_analytic.unwrap(),
        rep.width_b,
        rep.analytic_width_b.unwrap()
    );
    rep.peak_ratio_to_analytic.unwrap()
}

#[test]
fn ccone_rim_peak_approaches_the_analytic_solution_under_refinement() {
    // F = 2e-6 ≈ 0.5 F_d: at 3.4e-6 ≈ 0.8 F_d the coarse c-cone buckles and the
    // axisymmetric theory no longer applies (see configs/ccone-small.toml).
    let coarse = ccone_peak_ratio(36);
    let fine = ccone_peak_ratio(64);
    // One-sided, as the README says: the simulated peak is below the analytic one. The
    // lower limit 0.8 is a regression bound (measured 0.82 and 0.84 on 2026-12-15).
    for q in [coarse, fine] {
        assert!(q > 0.8 && q < 1.0, "simulated/analytic rim peak {q:.3} not in (0.8, 1)");
    }
    assert!((fine - 1.0).abs() < (coarse - 1.0).abs(), "gap did not shrink: {coarse:.3} → {fine:.3}");
}

#[test]
fn paper_thickness_ccone_converges_axisymmetric_near_the_analytic_peak() {
    // configs/ccone.toml: h = R/866, 14,911 points, L-BFGS + Gauss–Newton from its [solver].
    let cfg = SceneConfig::from_file(std::path::Path::new("configs/ccone.toml")).unwrap();
    let s = thinsheet::scene::Scene::build(&cfg).unwrap();
    let mut o = RunOptions::for_scene(Default::default(), &cfg.solver);
    o.write = false;
    assert_eq!((o.method, o.preconditioner), (Method::Lbfgs, PreconditionerKind::GaussNewton));
    let r = run(&s, "ccone", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged, "{}", r.summary.stop_reason);
    let (rep, profile) = report(&s, &r.positions, RimSettings::default(), cfg.loading.force, None).unwrap();
    assert_eq!(rep.lifted_regions, 0, "the c-cone buckled: the sheet lifts off the ring");
    let q = rep.peak_ratio_to_analytic.unwrap();
    println!("paper c-cone: simulated/analytic rim peak {q:.4}, {} iterations", r.summary.iterations);
    // The README: 11% below, the paper's 10–15%. One-sided above; the lower limit 0.85 is
    // a regression bound (measured 0.894 on 2026-12-15).
    assert!(q > 0.85 && q < 1.0, "simulated/analytic rim peak {q:.3} not in (0.85, 1)");
    assert_width("paper c-cone", &rep, &profile);
}
