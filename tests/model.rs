//! Checks of the model (issue: core model): gradients of every term, rest states,
//! invariances, planar stress, cylinder, sphere, the c-cone seam.

mod common;
use common::*;
use thinsheet::model::Model;

/// Energy of one term only: the model with every other term switched off.
#[derive(Clone, Copy, Debug)]
enum Term {
    Stretching,
    Bending,
    Rim,
    Push,
}

fn only(model: &Model, term: Term) -> Model {
    let mut m = model.clone();
    if !matches!(term, Term::Stretching) {
        m.material.stretch = 0.0;
    }
    if !matches!(term, Term::Bending) {
        m.material.kappa = 0.0;
        m.material.kappa_g = 0.0;
    }
    if !matches!(term, Term::Rim) {
        m.wall = None;
    }
    if !matches!(term, Term::Push) {
        m.push = None;
    }
    m
}

/// Central differences of the term's energy against its own analytic gradient, on a sample
/// of coordinates; error relative to that term's gradient max norm.
fn fd_check(model: &Model, x: &[f64], term: Term) {
    let m = only(model, term);
    let (_, g) = eval(&m, x);
    let gmax = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(gmax > 0.0, "{term:?}: zero gradient, nothing tested");
    let spacing = m.local_spacing();
    let mut idx: Vec<usize> = (0..x.len()).step_by(7).collect();
    // Include the largest components and the centre point.
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|a, b| g[*b].abs().partial_cmp(&g[*a].abs()).unwrap());
    idx.extend_from_slice(&order[..20]);
    idx.extend_from_slice(&[3 * m.center, 3 * m.center + 1, 3 * m.center + 2]);
    let mut worst = 0.0f64;
    for &i in &idx {
        if m.held[i / 3] {
            continue;
        }
        let h = 1e-5 * spacing[i / 3];
        let energy = |d: f64| {
            let mut y = x.to_vec();
            y[i] += d;
            eval(&m, &y).0.energy.total()
        };
        // Fourth-order central difference.
        let fd = (8.0 * (energy(h) - energy(-h)) - (energy(2.0 * h) - energy(-2.0 * h))) / (12.0 * h);
        worst = worst.max((fd - g[i]).abs() / gmax);
    }
    assert!(worst <= 1e-6, "{term:?}: finite-difference mismatch {worst:.2e} of the term's max gradient");
}

#[test]
fn gradient_of_every_term_matches_finite_differences_dcone() {
    let s = scene(&dcone_force(8, 0.02, 1e-4));
    let x = jiggle(&s.model, &s.initial, 0.05, 7);
    for t in [Term::Stretching, Term::Bending, Term::Rim, Term::Push] {
        fd_check(&s.model, &x, t);
    }
}

#[test]
fn gradient_of_every_term_matches_finite_differences_ccone() {
    let s = scene(&ccone(8, 0.02, 1e-4));
    let x = jiggle(&s.model, &s.initial, 0.05, 11);
    for t in [Term::Stretching, Term::Bending, Term::Rim, Term::Push] {
        fd_check(&s.model, &x, t);
    }
}

#[test]
fn ghost_boundary_rule_gradient_matches_finite_differences() {
    let s = scene(&dcone(6, 0.02, "boundary_bending = \"ghost\""));
    let x = jiggle(&s.model, &s.initial, 0.05, 3);
    fd_check(&s.model, &x, Term::Bending);
}

#[test]
fn rest_state_has_zero_energy_and_gradient() {
    let s = scene(&format!(
        "[lattice]\nkind = \"disk\"\nrings = 12\nside = 1.5\n[[lattice.density]]\nr = 0.5\nw = 0.2\ns = -0.02\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n[loading]\nmode = \"none\"\n[initial]\nshape = \"flat\"\n"
    ));
    let (e, g) = eval(&s.model, &s.initial);
    assert!(e.energy.total().abs() < 1e-28, "energy at rest {:?}", e.energy);
    let gmax = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    // Scale: the force of a 1e-12 strain on one edge, hY·a·1e-12.
    assert!(gmax < 1e-12 * 0.01 * 0.1, "gradient at rest {gmax:e}");
}

fn rotate(x: &[f64], angle: (f64, f64), shift: [f64; 3]) -> Vec<f64> {
    let (a, b) = angle;
    let r = nalgebra::Rotation3::from_euler_angles(a, b, 0.3);
    x.chunks(3)
        .flat_map(|p| {
            let q = r * nalgebra::Vector3::new(p[0], p[1], p[2]);
            [q[0] + shift[0], q[1] + shift[1], q[2] + shift[2]]
        })
        .collect()
}

#[test]
fn elastic_energy_is_invariant_under_rigid_motions() {
    for text in [dcone(8, 0.02, ""), ccone(8, 0.02, 1e-4)] {
        let s = scene(&text);
        let mut m = s.model.clone();
        m.wall = None;
        m.push = None;
        m.held.iter_mut().for_each(|h| *h = false);
        let x = jiggle(&m, &s.initial, 0.05, 5);
        let (e0, g0) = eval(&m, &x);
        let y = rotate(&x, (0.7, -0.4), [0.3, -1.1, 2.0]);
        let (e1, g1) = eval(&m, &y);
        let rel = (e1.energy.total() - e0.energy.total()).abs() / e0.energy.total();
        assert!(rel <= 1e-12, "energy changed by {rel:e} under a rigid motion");
        // The gradient rotates with the sheet.
        let gr = rotate(&g0, (0.7, -0.4), [0.0; 3]);
        let gmax = g0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let worst = gr.iter().zip(&g1).fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        assert!(worst <= 1e-9 * gmax, "gradient not covariant: {:e}", worst / gmax);
    }
}

#[test]
fn planar_stress_gives_the_continuum_energy_on_a_variable_density_lattice() {
    let e = [2e-3, -1e-3, 7e-4];
    let s = scene(&format!(
        "[lattice]\nkind = \"disk\"\nrings = 14\nside = 1.2\n\
         [[lattice.density]]\nr = 0.0\nw = 0.15\ns = -0.01\n[[lattice.density]]\nr = 0.7\nw = 0.1\ns = -0.006\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n[loading]\nmode = \"none\"\n\
         [initial]\nshape = \"stretched\"\nstrain = [{}, {}, {}]\n",
        e[0], e[1], e[2]
    ));
    let (ev, _) = eval(&s.model, &s.initial);
    let m = s.model.material;
    let area: f64 = s.model.area.iter().sum();
    let tr = e[0] + e[1];
    let det = e[0] * e[1] - e[2] * e[2];
    let exact = area * m.stretch * (tr * tr + 2.0 * (m.poisson - 1.0) * det);
    let rel = (ev.energy.stretching - exact).abs() / exact;
    assert!(rel <= 1e-10, "planar stress: {} vs continuum {exact} (rel {rel:e})", ev.energy.stretching);
    assert!(ev.energy.bending().abs() <= 1e-20, "flat sheet has bending {:e}", ev.energy.bending());
}

/// Mean bending energy density over the triangles that carry bending, and max |Det C|/|C|².
fn wrapped(shape: &str, radius: f64, rings: usize) -> (f64, f64, f64, thinsheet::model::Material) {
    let s = scene(&format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 0.5\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
         [loading]\nmode = \"none\"\n[initial]\nshape = \"{shape}\"\nradius = {radius}\n"
    ));
    let mut m = s.model.clone();
    m.material.stretch = 0.0;
    let (e, _) = eval(&m, &s.initial);
    let bend_area: f64 = m.bend_area.iter().sum();
    let tens = thinsheet::backend::cpu_eval::triangle_tensors(&m, &s.initial);
    let mut worst_det = 0.0f64;
    for (t, (_, c)) in tens.iter().enumerate() {
        if m.bend_area[t] > 0.0 {
            let det = c[0] * c[1] - c[2] * c[2];
            let n2 = c[0] * c[0] + c[1] * c[1] + 2.0 * c[2] * c[2];
            worst_det = worst_det.max(det.abs() / n2);
        }
    }
    (e.energy.bending() / bend_area, worst_det, s.lattice.uniform_spacing, m.material)
}

#[test]
fn cylinder_bending_energy_converges_like_a_squared() {
    let rho = 2.0;
    let mut errs = Vec::new();
    for rings in [8, 16] {
        let (density, det, a, mat) = wrapped("cylinder", rho, rings);
        let exact = mat.kappa / (2.0 * rho * rho);
        let err = (density - exact).abs() / exact;
        assert!(err < 2.0 * (a / rho).powi(2) + 1e-9, "cylinder: rel error {err:e} at a/ρ = {}", a / rho);
        assert!(det < 4.0 * (a / rho).powi(2), "cylinder: |Det C|/|C|² = {det:e}");
        errs.push((a, err));
    }
    // Halving a cuts the error by about 4 (or it is already at rounding level).
    let (e1, e2) = (errs[0].1, errs[1].1);
    assert!(e2 < 1e-12 || (e1 / e2 > 3.0 && e1 / e2 < 5.5), "cylinder error ratio {} ({errs:?})", e1 / e2);
}

#[test]
fn sphere_bending_energy_is_two_kappa_plus_kappa_g_over_rho_squared() {
    let rho = 2.0;
    let mut errs = Vec::new();
    for rings in [8, 16] {
        let (density, _, a, mat) = wrapped("sphere", rho, rings);
        let exact = (2.0 * mat.kappa + mat.kappa_g) / (rho * rho);
        let err = (density - exact).abs() / exact;
        // No flat sheet wraps a sphere isometrically: the azimuthal-equidistant wrap
        // shortens circles by sin(r/ρ)/(r/ρ) ≈ 1 − r²/6ρ², which the rest-geometry operators
        // see as a curvature error of that order (side 0.5: (0.5/ρ)²/3 at most).
        let bound = 2.0 * (a / rho).powi(2) + (0.5 / rho).powi(2) / 3.0;
        assert!(err < bound, "sphere: rel error {err:e} above {bound:e} at a/ρ = {}", a / rho);
        errs.push(err);
    }
    assert_eq!(errs.len(), 2);
}

#[test]
fn ccone_seam_joined_at_its_initial_cone_has_zero_stretching() {
    // A triangulated circular cone is not exactly isometric to the flat sector: each edge
    // is a chord, shorter than its geodesic by (Δψ)²/24 with Δψ the azimuth it spans. So
    // "zero stretching" means: every edge, including those across the seam, has exactly
    // its chord strain, and the stretching vanishes like a² under refinement.
    let mut ratios = Vec::new();
    for rings in [8, 16] {
        let s = scene(&ccone(rings, 0.01, 1e-4));
        let (e, _) = eval(&s.model, &s.initial);
        assert!(e.energy.bending() > 0.0);
        ratios.push(e.energy.stretching / e.energy.bending());
        let m = &s.model;
        let x = &s.initial;
        let t0 = s.lattice.half_angle.unwrap();
        for (k, &[p, q]) in m.edges.iter().enumerate() {
            let (p, q) = (p as usize, q as usize);
            let l3 = ((x[3 * q] - x[3 * p]).powi(2)
                + (x[3 * q + 1] - x[3 * p + 1]).powi(2)
                + (x[3 * q + 2] - x[3 * p + 2]).powi(2))
            .sqrt();
            let l0 = m.rest_length[k];
            let rmid = 0.5 * (s.lattice.rest_radius(p) + s.lattice.rest_radius(q));
            let dpsi = if rmid > 0.0 { l0 / (rmid * t0.sin()) } else { 0.0 };
            let bound = dpsi * dpsi / 24.0 * 1.5 + 1e-13;
            if rmid > 0.9 * l0 {
                assert!(
                    (l3 / l0 - 1.0).abs() <= bound,
                    "edge {k} ({p},{q}): strain {:e} > chord bound {bound:e}",
                    l3 / l0 - 1.0
                );
            }
        }
    }
    assert!(ratios[0] / ratios[1] > 3.0, "stretching/bending does not fall like a²: {ratios:?}");
    let s = scene(&ccone(12, 0.01, 1e-4));
    // The seam really is joined: its points are shared by triangles on both sides.
    let lat = &s.lattice;
    let on_seam: Vec<usize> = (1..lat.n_points()).filter(|&v| lat.rest[v][1] == 0.0 && lat.rest[v][0] > 0.0).collect();
    assert_eq!(on_seam.len(), 12);
    for v in on_seam {
        let mut above = false;
        let mut below = false;
        for t in &lat.triangles {
            if t.contains(&(v as u32)) {
                let c = lat.patch_coords(t);
                let cy = (c[0][1] + c[1][1] + c[2][1]) / 3.0;
                above |= cy > 0.0;
                below |= cy < 0.0;
            }
        }
        assert!(above && below, "seam point {v} is not shared across the seam");
    }
}

#[test]
fn paper_lattice_has_67951_points_and_the_reported_density_ratios() {
    let mut cfg = thinsheet::config::SceneConfig::from_file(std::path::Path::new("configs/dcone-paper.toml")).unwrap();
    // The shipped scene starts from a folded cone; its lattice at rest must be stress-free.
    cfg.initial.shape = thinsheet::config::InitialShape::Flat;
    (cfg.initial.fold, cfg.initial.perturb) = (None, 0.0);
    let s = thinsheet::scene::Scene::build(&cfg).unwrap();
    assert_eq!(s.resolved.n_points, 67_951);
    let (e, _) = eval(&s.model, &s.initial);
    assert!(e.energy.elastic().abs() < 1e-25, "flat start elastic energy {:e}", e.energy.elastic());
    // Figure 1(b): about 3.2 at the centre and 4.4 at the rim.
    assert!((s.resolved.density_ratio_center - 3.2).abs() < 0.4, "{}", s.resolved.density_ratio_center);
    assert!((s.resolved.density_ratio_rim.unwrap() - 4.4).abs() < 0.4, "{:?}", s.resolved.density_ratio_rim);
}

/// Gauss–Bonnet on the triangulated disk: interior angle deficits plus boundary turning
/// angles sum to 2π for any positions — a check of the topology (the c-cone seam must be
/// joined, or the cut would count as boundary).
#[test]
fn gauss_bonnet_holds_on_deformed_dcone_and_ccone_lattices() {
    for text in [dcone_force(8, 0.02, 1e-4), ccone(8, 0.02, 1e-4)] {
        let s = scene(&text);
        let x = jiggle(&s.model, &s.initial, 0.1, 9);
        let n = s.lattice.n_points();
        let mut angle_sum = vec![0.0; n];
        for t in &s.lattice.triangles {
            for k in 0..3 {
                let (a, b, c) = (t[k] as usize, t[(k + 1) % 3] as usize, t[(k + 2) % 3] as usize);
                let u: Vec<f64> = (0..3).map(|i| x[3 * b + i] - x[3 * a + i]).collect();
                let v: Vec<f64> = (0..3).map(|i| x[3 * c + i] - x[3 * a + i]).collect();
                let dot: f64 = (0..3).map(|i| u[i] * v[i]).sum();
                let nu = u.iter().map(|q| q * q).sum::<f64>().sqrt();
                let nv = v.iter().map(|q| q * q).sum::<f64>().sqrt();
                angle_sum[a] += (dot / (nu * nv)).clamp(-1.0, 1.0).acos();
            }
        }
        let total: f64 = (0..n)
            .map(|v| {
                if s.lattice.topo.boundary[v] {
                    std::f64::consts::PI - angle_sum[v]
                } else {
                    std::f64::consts::TAU - angle_sum[v]
                }
            })
            .sum();
        assert!((total - std::f64::consts::TAU).abs() < 1e-9, "Gauss–Bonnet total {total}");
    }
}
