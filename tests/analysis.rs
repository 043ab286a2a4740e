//! Analysis checks: principal curvatures of exact surfaces, the buckled region and rim peak
//! of a d-cone.

mod common;
use common::*;
use thinsheet::analysis::curvature::analyze;
use thinsheet::analysis::rim::{report, RimSettings};
use thinsheet::backend::cpu_eval::triangle_tensors;
use thinsheet::minimize::Method;
use thinsheet::run::{run, RunOptions, Status};

fn wrapped(shape: &str, radius: f64, rings: usize) -> Vec<thinsheet::analysis::curvature::TriangleCurvature> {
    let s = scene(&format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 0.5\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
         [loading]\nmode = \"none\"\n[initial]\nshape = \"{shape}\"\nradius = {radius}\n"
    ));
    let curv: Vec<[f64; 3]> = triangle_tensors(&s.model, &s.initial).into_iter().map(|(_, c)| c).collect();
    analyze(&s.lattice, &curv).into_iter().zip(&s.model.bend_area).filter(|(_, &a)| a > 0.0).map(|(t, _)| t).collect()
}

#[test]
fn principal_curvatures_of_a_cylinder_and_their_directions() {
    let rho = 2.0;
    let mut worst = Vec::new();
    for rings in [8, 16] {
        let tri = wrapped("cylinder", rho, rings);
        let mut w = 0.0f64;
        for t in &tri {
            // Wrapped about the y axis, bending along x, concave towards −z: curvature −1/ρ
            // along x, 0 along y.
            w = w.max((t.k2 + 1.0 / rho).abs() * rho).max(t.k1.abs() * rho);
            let along_x = t.k1_angle.abs() - std::f64::consts::FRAC_PI_2;
            assert!(along_x.abs() < 0.05, "zero-curvature direction is not the axis: {}", t.k1_angle);
        }
        worst.push(w);
    }
    assert!(worst[0] < 0.05 && worst[1] < worst[0], "cylinder curvature errors {worst:?}");
}

#[test]
fn principal_curvatures_of_a_sphere() {
    let rho = 3.0;
    let mut worst = Vec::new();
    for rings in [8, 16] {
        let tri = wrapped("sphere", rho, rings);
        let w = tri.iter().map(|t| ((t.k1 + 1.0 / rho).abs().max((t.k2 + 1.0 / rho).abs())) * rho).fold(0.0, f64::max);
        worst.push(w);
    }
    // The azimuthal-equidistant wrap distorts lengths by (r/ρ)²/6 ≈ 0.5% at the edge.
    assert!(worst[0] < 0.05 && worst[1] < 0.05, "sphere curvature errors {worst:?}");
}

fn relaxed(extra: &str) -> (thinsheet::scene::Scene, Vec<f64>) {
    let s = scene(&dcone(16, 0.03, extra).replace("side = 1.5", "side = 1.77"));
    let mut o = RunOptions::new(Default::default());
    o.write = false;
    o.method = Method::Lbfgs;
    let r = run(&s, "test", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged);
    (s, r.positions)
}

#[test]
fn a_dcone_has_one_buckled_region_and_a_rim_peak() {
    let (s, x) = relaxed("");
    let (r, profile) = report(&s, &x, RimSettings { sector_width: 0.4, ..Default::default() }, None, None).unwrap();
    let b = r.buckled_region.expect("a d-cone lifts off the rim somewhere");
    assert!(b.width > 0.0 && b.width < std::f64::consts::PI, "buckled width {}", b.width);
    assert!(profile.len() > 10);
    assert!(r.ratio > 0.0 && r.ratio.is_finite());
    assert!((r.peak_radius - 1.0).abs() < 0.15, "C_rr peak at r = {}", r.peak_radius);
}
