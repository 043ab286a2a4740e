//! Analysis checks: principal curvatures of exact surfaces, the buckled region and rim peak
//! of a d-cone.

mod common;
use common::*;
use thinsheet::analysis::rim::{report, RimSettings};
use thinsheet::backend::cpu_eval::triangle_tensors;
use thinsheet::minimize::Method;
use thinsheet::model::curvature::analyze;
use thinsheet::run::{run, RunOptions, Status};

fn wrapped(shape: &str, radius: f64, rings: usize) -> Vec<thinsheet::model::curvature::TriangleCurvature> {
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

fn relaxed(rings: usize, h: f64, extra: &str) -> (thinsheet::scene::Scene, Vec<f64>) {
    let side = if rings > 16 { "side = 1.77" } else { "side = 1.5" };
    let s = scene(&dcone(rings, h, extra).replace("side = 1.5", side));
    let mut o = RunOptions::new(Default::default());
    o.write = false;
    o.method = Method::Lbfgs;
    let r = run(&s, "test", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged);
    (s, r.positions)
}

#[test]
fn free_boundary_rule_does_not_change_the_rim_region() {
    // The free outer edge is 0.77 R beyond the rim. The rule changes the outer skirt a lot
    // (up to 0.1 R at the edge, non-axisymmetrically) and that leaks ±0.014 R wiggles into
    // the rim region on this 3,601-point lattice at R/h = 33; the rim region's azimuthal
    // averages — its mean height and ring-averaged C_rr — agree to 1.5% of η and 3.4%.
    let (s1, x1) = relaxed(24, 0.03, "boundary_bending = \"none\"");
    let (s2, x2) = relaxed(24, 0.03, "boundary_bending = \"ghost\"");
    let mean_z = |s: &thinsheet::scene::Scene, x: &[f64]| {
        let v: Vec<f64> = (0..s.lattice.n_points())
            .filter(|&v| (0.95..1.05).contains(&s.lattice.rest_radius(v)))
            .map(|v| x[3 * v + 2])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let worst = (mean_z(&s1, &x1) - mean_z(&s2, &x2)).abs();
    let eta = 0.1;
    let ring_crr = |s: &thinsheet::scene::Scene, x: &[f64]| {
        let curv: Vec<[f64; 3]> = triangle_tensors(&s.model, x).into_iter().map(|(_, c)| c).collect();
        let t = analyze(&s.lattice, &curv);
        let sel: Vec<f64> = t.iter().filter(|t| (t.r - 1.0).abs() < 0.05).map(|t| t.c_rr).collect();
        sel.iter().sum::<f64>() / sel.len() as f64
    };
    let (c1, c2) = (ring_crr(&s1, &x1), ring_crr(&s2, &x2));
    println!(
        "boundary rule: rim-ring mean height differs by {:.3e} η, ring-averaged rim C_rr {c1:.5} vs {c2:.5}",
        worst / eta
    );
    assert!(worst < 0.03 * eta, "the rim ring's mean height moved by {:.3e} η between boundary rules", worst / eta);
    assert!((c1 - c2).abs() < 0.05 * c1.abs(), "ring-averaged rim C_rr {c1} vs {c2}");
}

#[test]
fn a_thin_dcone_buckles_and_a_thick_one_stays_axisymmetric() {
    let (s, x) = relaxed(12, 0.01, "");
    let (r, profile) = report(&s, &x, RimSettings { sector_width: 0.3, ..Default::default() }, None, None).unwrap();
    let b = r.buckled_region.expect("a d-cone at R/h = 100 lifts off the rim somewhere");
    assert!(b.width > 0.3 && b.width < 2.5, "buckled width {}", b.width);
    assert!(profile.len() > 10);
    assert!(r.ratio > 0.0 && r.ratio.is_finite());
    assert!((r.peak_radius - 1.0).abs() < 0.15, "C_rr peak at r = {}", r.peak_radius);
    let (s, x) = relaxed(24, 0.03, "");
    let (r, _) = report(&s, &x, RimSettings { sector_width: 0.3, ..Default::default() }, None, None).unwrap();
    assert!(r.buckled_region.is_none(), "R/h = 33 at ε = 0.1 should stay axisymmetric: {:?}", r.buckled_region);
}

#[test]
fn a_fold_start_relaxes_to_the_one_fold_dcone_on_its_axis() {
    // From the plain cone the buckled region(s) land wherever the lattice and the random
    // perturbation put them (here one region at 4.27 rad; on the 67,951-point paper lattice
    // two); `fold` seeds one on the +x axis.
    let s = scene(&format!("{}fold = 0.2\n", dcone(12, 0.01, "")));
    let mut o = RunOptions::new(Default::default());
    o.write = false;
    (o.method, o.preconditioner) = (Method::Lbfgs, thinsheet::minimize::PreconditionerKind::GaussNewton);
    let r = run(&s, "test", &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged, "{}", r.summary.stop_reason);
    let wide = RimSettings { sector_width: 0.3, ..Default::default() };
    let (rep, _) = report(&s, &r.positions, wide, None, None).unwrap();
    assert_eq!(rep.lifted_regions, 1, "{:?}", rep.buckled_region);
    let b = rep.buckled_region.unwrap();
    let off = (b.center + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    assert!(off.abs() < 0.3, "the fold was seeded on the +x axis, the buckled region is at {} rad", b.center);
}

/// Curvatures of a flat-rest disk lifted onto the graph z = f(x, y).
fn graph(
    rings: usize,
    f: impl Fn(f64, f64) -> f64,
) -> (thinsheet::scene::Scene, Vec<thinsheet::model::curvature::TriangleCurvature>) {
    let s = scene(&format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 0.5\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
         [loading]\nmode = \"none\"\n[initial]\nshape = \"flat\"\n"
    ));
    let x: Vec<f64> = s.lattice.rest.iter().flat_map(|p| [p[0], p[1], f(p[0], p[1])]).collect();
    let curv: Vec<[f64; 3]> = triangle_tensors(&s.model, &x).into_iter().map(|(_, c)| c).collect();
    let t = analyze(&s.lattice, &curv)
        .into_iter()
        .zip(&s.model.bend_area)
        .filter(|(_, &a)| a > 0.0)
        .map(|(t, _)| t)
        .collect();
    (s, t)
}

#[test]
fn principal_curvatures_of_a_saddle() {
    let rho = 4.0;
    for rings in [8, 16] {
        let (_, tri) = graph(rings, |x, y| (x * x - y * y) / (2.0 * rho));
        for t in tri.iter().filter(|t| t.r < 0.2) {
            assert!(
                (t.k1 * rho - 1.0).abs() < 0.02 && (t.k2 * rho + 1.0).abs() < 0.02,
                "saddle k1 {} k2 {} at r {}",
                t.k1,
                t.k2,
                t.r
            );
            assert!(t.k1_angle.abs() < 0.02, "k1 direction {} is not x", t.k1_angle);
        }
    }
}

#[test]
fn principal_curvatures_of_a_cone() {
    let eps = 0.1;
    let mut worst = Vec::new();
    for rings in [8, 16] {
        let (_, tri) = graph(rings, |x, y| -eps * (x * x + y * y).sqrt());
        let mut w = 0.0f64;
        for t in tri.iter().filter(|t| t.r > 0.2) {
            // Radially straight; azimuthally −ε/(ρ√(1+ε²)), ρ ≈ r.
            let kt = -eps / (t.r * (1.0 + eps * eps).sqrt());
            w = w.max(((t.c_tt - kt) / kt).abs()).max((t.c_rr / kt).abs());
        }
        worst.push(w);
    }
    // C_θθ varies like 1/r across a triangle, so the error is first order in a/r here.
    assert!(worst[0] < 0.2 && worst[1] < 0.6 * worst[0], "cone curvature errors {worst:?} do not shrink");
}
