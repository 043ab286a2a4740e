//! Converged c-cones against the analytic linear solution of §IV: the rim C_rr peak agrees
//! within 20% (the paper saw 10–15% below), and the gap shrinks under refinement; the
//! shipped paper-thickness scene converges with its own solver settings and stays
//! axisymmetric.

mod common;
use common::scene;
use thinsheet::analysis::rim::{report, RimSettings};
use thinsheet::config::SceneConfig;
use thinsheet::minimize::{Method, PreconditionerKind};
use thinsheet::run::{run, RunOptions, Status};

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
    let (rep, _) = report(&s, &r.positions, RimSettings::default(), Some(2e-6), None).unwrap();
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
    for q in [coarse, fine] {
        assert!((q - 1.0).abs() < 0.2, "simulated/analytic rim peak {q:.3} is not within 20%");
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
    let (rep, _) = report(&s, &r.positions, RimSettings::default(), cfg.loading.force, None).unwrap();
    assert_eq!(rep.lifted_regions, 0, "the c-cone buckled: the sheet lifts off the ring");
    let q = rep.peak_ratio_to_analytic.unwrap();
    assert!((q - 1.0).abs() < 0.2, "simulated/analytic rim peak {q:.3} is not within 20%");
}
