//! Symmetric reductions (`lattice.symmetry`): the reduced energy, gradient and Hessian are
//! the whole sheet's on symmetric states, a reduced run ends where the whole sheet does,
//! its outputs are of the whole sheet, and scenes without the symmetry are refused.

mod common;

use common::{assert_cut_and_resumed_run_is_bit_exact, run_command, scene, Lcg};
use thinsheet::backend::cpu::CpuBackend;
use thinsheet::backend::symmetric::SymmetricBackend;
use thinsheet::backend::Backend;
use thinsheet::model::hessian::{HessianKind, HessianPattern};
use thinsheet::model::symmetry::{ReducedHessian, SystemHessian};
use thinsheet::run::{run, RunOptions};
use thinsheet::scene::Scene;

/// A one-fold d-cone (fold on +x, the mirror line) with a rim-dense map.
fn dcone_text(rings: usize, h: f64, symmetry: &str) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\nsymmetry = \"{symmetry}\"\n\
         [[lattice.density]]\nr = 1.0\nw = 0.1\ns = -0.004\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.1\n\
         [initial]\nshape = \"cone\"\ndepth = 0.1\nfold = 0.2\nperturb = 0.01\n\
         [solver]\nmethod = \"lbfgs\"\npreconditioner = \"gauss-newton\"\n"
    )
}

/// A c-cone in force control (axisymmetric below buckling).
fn ccone_text(rings: usize, symmetry: &str) -> String {
    format!(
        "[lattice]\nkind = \"cone\"\nrings = {rings}\nside = 1.4\nhalf_angle_deg = 84.29\nsymmetry = \"{symmetry}\"\n\
         [[lattice.density]]\nr = 1.05\nw = 0.1\ns = -0.006\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"force\"\nforce = 2e-6\n[initial]\nshape = \"cone\"\n\
         [solver]\nmethod = \"lbfgs\"\npreconditioner = \"gauss-newton\"\n"
    )
}

/// A symmetric state off equilibrium: the scene's start, symmetrized, plus a symmetric
/// random displacement of a tenth of a spacing.
fn symmetric_state(s: &Scene, seed: u64) -> Vec<f64> {
    let sym = s.symmetry.as_ref().unwrap();
    let spacing = s.model.local_spacing();
    let mut rng = Lcg(seed);
    let mut x = s.initial.clone();
    for (i, v) in x.iter_mut().enumerate() {
        if !s.model.held[i / 3] {
            *v += 0.1 * spacing[i / 3] * rng.next();
        }
    }
    sym.average(&x)
}

#[test]
fn the_reduced_gradient_is_the_derivative_across_the_mirror_line_and_the_wedge_sides() {
    for text in [dcone_text(8, 0.03, "mirror"), ccone_text(9, "wedge"), ccone_text(9, "mirror")] {
        let s = scene(&text);
        let sym = s.symmetry.clone().unwrap();
        let mut b = SymmetricBackend::new(CpuBackend::new(s.model.clone()), sym.clone());
        let y = symmetric_state(&s, 3);
        let (xv, gv, dv) = (b.alloc(), b.alloc(), b.alloc());
        b.upload(xv, &y);
        let e0 = b.evaluate(xv, gv).energy.total();
        // The energy is the whole sheet's at the expanded state.
        let (whole, _) = common::eval(&s.model, &sym.expand(&y));
        assert_eq!(e0, whole.energy.total(), "{}: reduced energy is not the whole sheet's", sym.describe());
        // A random direction, including the points on the mirror line and at the centre.
        let mut rng = Lcg(11);
        let spacing = sym.at_reps(&s.model.local_spacing());
        let held = sym.at_reps(&s.model.held);
        let d: Vec<f64> = (0..b.len()).map(|i| if held[i / 3] { 0.0 } else { spacing[i / 3] * rng.next() }).collect();
        let d = sym.average(&sym.expand(&d));
        b.upload(dv, &d);
        let slope = b.dot(gv, dv);
        let t = 1e-4;
        let at = |b: &mut SymmetricBackend<CpuBackend>, a: f64| {
            let z: Vec<f64> = y.iter().zip(&d).map(|(y, d)| y + a * d).collect();
            let v = b.alloc();
            b.upload(v, &z);
            let g = b.alloc();
            b.evaluate(v, g).energy.total()
        };
        let fd = (at(&mut b, t) - at(&mut b, -t)) / (2.0 * t);
        assert!(
            (fd - slope).abs() <= 1e-6 * slope.abs(),
            "{}: ⟨g, d⟩ = {slope:e}, central difference {fd:e}",
            sym.describe()
        );
        // The reduced gradient holds the whole sheet's gradient at the representatives.
        let (_, gw) = common::eval(&s.model, &sym.expand(&y));
        let gr = b.download(gv);
        let gmax = gw.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (r, &p) in sym.reps.iter().enumerate() {
            for a in 0..3 {
                let (red, full) = (gr[3 * r + a], gw[3 * p as usize + a]);
                assert!((red - full).abs() <= 1e-9 * gmax, "{}: point {p}: {red:e} vs {full:e}", sym.describe());
            }
        }
    }
}

#[test]
fn the_reduced_hessian_is_pt_h_p_for_both_kinds() {
    for text in [dcone_text(7, 0.03, "mirror"), ccone_text(8, "wedge")] {
        let s = scene(&text);
        let sym = s.symmetry.clone().unwrap();
        let y = symmetric_state(&s, 5);
        let x = sym.expand(&y);
        let mut rng = Lcg(7);
        let v: Vec<f64> = (0..3 * sym.n_reduced()).map(|_| rng.next()).collect();
        let v = sym.average(&sym.expand(&v));
        for kind in [HessianKind::GaussNewton, HessianKind::Exact] {
            let pattern = HessianPattern::new(&s.model, kind);
            let k = ReducedHessian::new(&sym, &pattern, &s.model.held);
            let h = pattern.assemble(&s.model, &x);
            let kval = k.reduce(&sym, &h);
            let kv = k.multiply(&kval, &v);
            // The system's K assembles one triangle of each orbit, counted for all: the same
            // K to rounding, from a 1/|G| share of the elements.
            let system = SystemHessian::new(&s.model, kind, Some(&sym));
            let kw = system.assemble_as(&s.model, &y, kind);
            let kmax = kval.iter().fold(0.0f64, |m, a| m.max(a.abs()));
            for (i, (a, b)) in kw.iter().zip(&kval).enumerate() {
                assert!((a - b).abs() <= 1e-12 * kmax, "{} {kind:?}: K[{i}] {a:e} vs {b:e}", sym.describe());
            }
            let (shown, all) = (system.triangles_assembled(&s.model), s.model.n_triangles());
            let share = match s.config.lattice.symmetry {
                thinsheet::config::SymmetryKind::Mirror => 0.6,
                _ => 0.25,
            };
            assert!((shown as f64) < share * all as f64, "{}: {shown} of {all} triangles assembled", sym.describe());
            // Pᵀ(H P v) = M · average(H P v).
            let hpv = pattern.multiply(&h, &sym.expand(&v));
            let avg = sym.average(&hpv);
            let scale = kv.iter().fold(0.0f64, |m, a| m.max(a.abs()));
            for r in 0..sym.n_reduced() {
                if s.model.held[sym.reps[r] as usize] {
                    continue;
                }
                for a in 0..3 {
                    let want = sym.orbit[r] as f64 * avg[3 * r + a];
                    if sym.mask[r][a] == 0.0 {
                        continue; // identity rows where the reduction fixes a component
                    }
                    let got = kv[3 * r + a];
                    assert!(
                        (got - want).abs() <= 1e-10 * scale,
                        "{} {kind:?}: row {r}.{a}: {got:e} vs {want:e}",
                        sym.describe()
                    );
                }
            }
        }
    }
}

fn relax(text: &str) -> thinsheet::run::RunResult {
    relax_with(text, None)
}

fn relax_with(text: &str, method: Option<thinsheet::config::Method>) -> thinsheet::run::RunResult {
    let s = scene(text);
    let mut o = RunOptions::for_scene(std::env::temp_dir(), &s.config.solver);
    if let Some(m) = method {
        o.method = m;
        o.preconditioner = thinsheet::config::PreconditionerKind::Diagonal;
    }
    o.write = false;
    o.quiet = true;
    run(&s, "test", &o).unwrap_or_else(|e| panic!("{e}"))
}

/// The uniform d-cone of `configs/dcone.toml` (20 rings, R/h = 33, no fold).
fn uniform_dcone(symmetry: &str) -> String {
    let mut t = common::dcone(20, 0.03, &format!("symmetry = \"{symmetry}\""));
    t.push_str("[solver]\nmethod = \"lbfgs\"\npreconditioner = \"gauss-newton\"\n");
    t
}

#[test]
fn reduced_runs_end_in_the_whole_sheets_minimum() {
    // The uniform d-cone's minimum at R/h = 33 is mirror-symmetric about its fold; the
    // sub-critical c-cone is axisymmetric.
    for (whole, reduced) in [
        (uniform_dcone("none"), uniform_dcone("mirror")),
        (ccone_text(16, "none"), ccone_text(16, "wedge")),
        (ccone_text(16, "none"), ccone_text(16, "mirror")),
    ] {
        let (w, r) = (relax(&whole), relax(&reduced));
        for res in [&w, &r] {
            assert!(res.summary.converged, "{}", res.summary.stop_reason);
            let c = res.summary.certificate.as_ref().expect("a certificate");
            assert_eq!(c.stability, thinsheet::certificate::Stability::Minimum);
        }
        let (ew, er) = (w.summary.energy_total, r.summary.energy_total);
        assert!(((ew - er) / ew).abs() < 1e-8, "energies {ew:e} (whole) and {er:e} (reduced)");
        // The whole sheet's positions, point by point: radius and height (the c-cone may
        // turn about its axis, a zero mode of both).
        assert_eq!(w.positions.len(), r.positions.len());
        let rz = |x: &[f64]| -> Vec<[f64; 2]> { x.chunks(3).map(|p| [p[0].hypot(p[1]), p[2]]).collect() };
        let d = rz(&w.positions)
            .iter()
            .zip(rz(&r.positions))
            .fold(0.0f64, |m, (a, b)| m.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs()));
        assert!(d < 1e-5, "positions differ by up to {d:e} R");
        assert!(r.summary.backend.device.contains("of"), "the backend says it reduced: {}", r.summary.backend.device);
    }
}

#[test]
fn newton_on_a_wedge_converges_to_the_whole_sheets_c_cone() {
    let newton = Some(thinsheet::config::Method::Newton);
    let (w, r) = (relax_with(&ccone_text(16, "none"), newton), relax_with(&ccone_text(16, "wedge"), newton));
    for res in [&w, &r] {
        assert!(res.summary.converged, "{}", res.summary.stop_reason);
        assert_eq!(res.summary.certificate.as_ref().unwrap().stability, thinsheet::certificate::Stability::Minimum);
    }
    let (ew, er) = (w.summary.energy_total, r.summary.energy_total);
    assert!(((ew - er) / ew).abs() < 1e-10, "energies {ew:e} (whole) and {er:e} (wedge)");
    // Quadratic on both: the reduction changes the linear algebra, not the iteration.
    assert!(r.summary.iterations <= w.summary.iterations + 1, "{} vs {}", r.summary.iterations, w.summary.iterations);
    let nnz = |s: &thinsheet::run::Summary| s.preconditioner.as_ref().unwrap().factor_nnz as f64;
    assert!(nnz(&r.summary) < 0.3 * nnz(&w.summary), "the wedge's factor: {} vs {}", nnz(&r.summary), nnz(&w.summary));
}

#[test]
fn newton_bends_its_steps_on_symmetric_states_only_and_ends_in_the_whole_sheets_minimum() {
    // The curved step (`minimize/newton/curve.rs`) runs on a reduction, where the pattern
    // cannot turn, and on a whole sheet while its state is mirror-symmetric (the unperturbed
    // c-cone); on the perturbed whole d-cone it would ride the fold's turn.
    let newton = Some(thinsheet::config::Method::Newton);
    let c = relax_with(&ccone_text(16, "none"), newton);
    assert!(
        c.summary.preconditioner.as_ref().unwrap().curve_steps > 0,
        "the symmetric whole c-cone takes curved steps"
    );
    let (w, r) = (relax_with(&uniform_dcone("none"), newton), relax_with(&uniform_dcone("mirror"), newton));
    for res in [&w, &r] {
        assert!(res.summary.converged, "{}", res.summary.stop_reason);
        assert_eq!(res.summary.certificate.as_ref().unwrap().stability, thinsheet::certificate::Stability::Minimum);
    }
    let curve = |s: &thinsheet::run::Summary| s.preconditioner.as_ref().unwrap().curve_steps;
    assert_eq!(curve(&w.summary), 0, "the perturbed whole sheet takes no curved step");
    assert!(curve(&r.summary) > 0, "the mirror half takes curved steps");
    let (ew, er) = (w.summary.energy_total, r.summary.energy_total);
    assert!(((ew - er) / ew).abs() < 1e-10, "energies {ew:e} (whole) and {er:e} (mirror)");
    assert!(r.summary.iterations <= w.summary.iterations, "{} vs {}", r.summary.iterations, w.summary.iterations);
}

#[test]
fn a_symmetric_saddle_is_certified_as_one_and_the_whole_sheet_goes_lower() {
    // On 14 rings with a rim-dense map the one-fold d-cone at R/h = 33 breaks the mirror:
    // the reduction's state is stationary, and the whole sheet's certificate finds the
    // negative mode that the reduction cannot follow.
    // Written out: state.vtu carries the mode that breaks the symmetry (max point norm 1,
    // antisymmetric under the mirror), the minimum's none.
    let dir = tempfile::tempdir().unwrap();
    let written = |text: &str, name: &str| {
        let s = scene(text);
        let mut o = RunOptions::for_scene(dir.path().join(name), &s.config.solver);
        o.quiet = true;
        let r = run(&s, "test", &o).unwrap_or_else(|e| panic!("{e}"));
        let v = thinsheet::io::vtu::read_vtu(&dir.path().join(name).join("state.vtu")).unwrap();
        (r, v.point_field("unstable_mode").map(|(c, d)| (c, d.to_vec())), s)
    };
    let (r, mode, s) = written(&dcone_text(14, 0.03, "mirror"), "mirror");
    assert!(r.summary.converged, "{}", r.summary.stop_reason);
    let c = r.summary.certificate.as_ref().expect("a certificate");
    assert_eq!(c.stability, thinsheet::certificate::Stability::Saddle, "λ = {:?}", c.lowest_eigenvalues);
    let (components, mode) = mode.expect("a saddle's state.vtu has its unstable_mode");
    assert_eq!((components, mode.len()), (3, 3 * s.model.n_points));
    let norms: Vec<f64> = mode.chunks(3).map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).collect();
    assert!((norms.iter().cloned().fold(0.0, f64::max) - 1.0).abs() < 1e-12);
    let sym = s.symmetry.as_ref().unwrap();
    let symmetric_part = sym.expand(&sym.average(&mode));
    let share = symmetric_part.iter().map(|a| a * a).sum::<f64>() / mode.iter().map(|a| a * a).sum::<f64>();
    assert!(share < 1e-6, "the mode breaks the mirror: its symmetric part has {share:e} of its norm²");
    let (w, mode, _) = written(&dcone_text(14, 0.03, "none"), "whole");
    assert_eq!(w.summary.certificate.as_ref().unwrap().stability, thinsheet::certificate::Stability::Minimum);
    assert!(mode.is_none(), "a minimum's state.vtu has no unstable mode");
    assert!(
        w.summary.energy_total < r.summary.energy_total * (1.0 - 1e-7),
        "{:e} vs {:e}",
        w.summary.energy_total,
        r.summary.energy_total
    );
}

#[test]
fn a_symmetrized_start_on_a_saddle_ends_in_the_tilted_minimum() {
    // The scene above whose minimum breaks the mirror, relaxed whole with Newton, then
    // started again from that minimum symmetrized (`run --symmetrize-start`, what a sweep's
    // `continuation = "branch"` passes where it predicts the tilt gone): a wrong prediction,
    // here the symmetric state is a saddle, which Newton leaves along its negative mode and
    // ends in the tilted minimum (or its mirror twin: the same energy).
    let dir = tempfile::tempdir().unwrap();
    let text = dcone_text(14, 0.03, "none")
        .replace("method = \"lbfgs\"\npreconditioner = \"gauss-newton\"", "method = \"newton\"");
    let cfg = write(dir.path(), "whole.toml", &text);
    let summary = |out: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    let tilted = dir.path().join("tilted");
    let o = run_command(&cfg, &tilted).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = scene(&text);
    let mirror = s.mirror().expect("a whole sheet in a ring has the mirror");
    let x = thinsheet::io::state::read_positions(&tilted.join("state.vtu"), s.model.n_points).unwrap();
    assert!(2.0 * mirror.asymmetry(&x) > 1e-2, "the minimum is tilted: asymmetry {:e} R", 2.0 * mirror.asymmetry(&x));
    assert!(mirror.asymmetry(&mirror.symmetric_part(&x)) < 1e-14);
    let first = summary(&tilted);
    assert_eq!(first["certificate"]["stability"], "minimum");

    let again = dir.path().join("again");
    let o = run_command(&cfg, &again)
        .args(["--start", tilted.join("state.vtu").to_str().unwrap(), "--symmetrize-start"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("start symmetrized about the mirror"), "the log says so: {err}");
    let second = summary(&again);
    assert_eq!(second["certificate"]["stability"], "minimum");
    // Left inside the run (a negative-curvature step) or after its certificate (an escape).
    let left =
        second["escapes"].as_u64().unwrap() + second["preconditioner"]["negative_curvature_steps"].as_u64().unwrap();
    assert!(left >= 1, "the symmetric saddle was left: {second}");
    let (e1, e2) = (first["energy_total"].as_f64().unwrap(), second["energy_total"].as_f64().unwrap());
    assert!(((e1 - e2) / e1).abs() < 1e-8, "the same minimum: {e1:e} vs {e2:e}");

    // Refused, naming why: on a reduction (symmetric already), without a ring, without --start.
    let half = write(dir.path(), "half.toml", &dcone_text(14, 0.03, "mirror"));
    let plate =
        "[lattice]\nkind = \"disk\"\nrings = 4\nside = 1.0\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
                 [loading]\nmode = \"clamp-boundary\"\n[initial]\nshape = \"stretched\"\nstrain = [0.01, 0.0, 0.0]\n";
    let plate = write(dir.path(), "plate.toml", plate);
    let start = tilted.join("state.vtu");
    for (cfg, args, says) in [
        (&half, vec!["--start", start.to_str().unwrap(), "--symmetrize-start"], "symmetric reduction"),
        (&plate, vec!["--start", start.to_str().unwrap(), "--symmetrize-start"], "ring"),
        (&cfg, vec!["--symmetrize-start"], "--start"),
    ] {
        let o = run_command(cfg, &dir.path().join("refused")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_reduced_run_writes_the_whole_sheet_and_nonsense_combinations_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "wedge.toml", &ccone_text(16, "wedge"));
    let out = dir.path().join("out");
    let o = run_command(&cfg, &out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = scene(&ccone_text(16, "wedge"));
    let x = thinsheet::io::state::read_positions(&out.join("state.vtu"), s.model.n_points)
        .unwrap_or_else(|e| panic!("state.vtu of the whole sheet: {e}"));
    assert_eq!(x.len(), 3 * s.model.n_points);
    // Six-fold symmetric: every point where the turn of its representative puts it.
    let sym = s.symmetry.as_ref().unwrap();
    let back = sym.expand(&sym.average(&x));
    let d = x.iter().zip(&back).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(d < 1e-12, "the written state is not symmetric (off by {d:e})");
    assert!(out.join("rim.json").exists() && out.join("profile.csv").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["config"]["lattice"]["symmetry"], "wedge");
    assert_eq!(summary["resolved"]["n_points"].as_u64().unwrap() as usize, s.model.n_points);

    // A wedge of a d-cone: exit 2, naming the field.
    let bad = write(dir.path(), "bad.toml", &dcone_text(8, 0.03, "wedge"));
    let o = run_command(&bad, &dir.path().join("bad")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("bad.toml") && err.contains("lattice.symmetry") && err.contains("cone"), "{err}");
    // A mirror of a sheared start.
    let sheared = "[lattice]\nkind = \"disk\"\nrings = 4\nside = 1.0\nsymmetry = \"mirror\"\n\
                   [material]\nyoung = 1.0\npoisson = 0.3\nthickness = 0.01\n\
                   [loading]\nmode = \"clamp-boundary\"\n[initial]\nshape = \"stretched\"\nstrain = [0.01, 0.0, 0.002]\n";
    let bad = write(dir.path(), "sheared.toml", sheared);
    let o = run_command(&bad, &dir.path().join("sheared")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("lattice.symmetry") && err.contains("exy"), "{err}");
    // The GPU does not run on a reduction (yet): a clear refusal, not a panic.
    for (args, says) in [(vec!["--backend", "gpu"], "CPU backend")] {
        let o = run_command(&cfg, &dir.path().join("refused")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && o.status.code() != Some(101), "{args:?}: {err}");
        assert!(err.contains(says) && err.contains("lattice.symmetry"), "{args:?}: {err}");
    }
}

#[test]
fn a_reduced_run_cut_and_resumed_ends_bit_for_bit_where_an_uninterrupted_one_does() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "mirror.toml", &uniform_dcone("mirror"));
    assert_cut_and_resumed_run_is_bit_exact(&cfg, dir.path(), 17);
    // Newton, whose curved steps run inside an iteration.
    common::assert_cut_and_resumed_run_is_bit_exact_with(&cfg, &dir.path().join("newton"), 9, &["--method", "newton"]);
}

#[test]
fn six_sectors_of_a_wedge_relaxed_c_cone_agree_to_rounding() {
    // The wedge state is six-fold symmetric by construction, and six evenly spaced sectors
    // map onto each other under the turn by 60° (Θ/6 in material angle): so the sector
    // analysis must give six equal rim values — to rounding, any binning or unwrapping bug
    // across the seam shows (a sector centred on the seam gathered from one side only until
    // this test found it). The whole sheet from the same symmetric start keeps the symmetry
    // only to within its force tolerance: its sectors agree to 10⁻³, a regression bound
    // (measured 5.9·10⁻⁵ on 2026-12-17).
    use thinsheet::analysis::rim::{report, RimSettings};
    let settings = RimSettings { sectors: 6, sector_width: 0.25, ..RimSettings::default() };
    for (symmetry, tol) in [("wedge", 1e-9), ("none", 1e-3)] {
        let text = ccone_text(16, symmetry);
        let s = scene(&text);
        let r = relax(&text);
        let (rep, _) = report(&s, &r.positions, settings, Some(2e-6), None).unwrap();
        assert_eq!(rep.sector_ratios.len(), 6);
        let m = rep.sector_ratios.iter().sum::<f64>() / 6.0;
        let spread = rep.sector_ratios.iter().fold(0.0f64, |a, q| a.max((q - m).abs())) / m;
        println!("{symmetry}: sector ratios {:?}, spread {spread:e}", rep.sector_ratios);
        assert!(spread < tol, "{symmetry}: the six sectors spread by {spread:e} (ratios {:?})", rep.sector_ratios);
    }
}

#[test]
fn a_perturbed_re_minimization_after_a_reduced_run_runs_on_the_whole_sheet() {
    // `run --perturb` after a mirror run: were the re-minimization reduced too, the
    // perturbation would be averaged away and the saddle would look stable.
    let text = dcone_text(14, 0.03, "mirror");
    let s = scene(&text);
    let dir = tempfile::tempdir().unwrap();
    let mut o = RunOptions::for_scene(dir.path().to_path_buf(), &s.config.solver);
    o.write = false;
    o.quiet = true;
    let r = run(&s, "test", &o).unwrap();
    thinsheet::stability::after_run(&s, "test", &o, &r, Some(0.05), 1, 0).unwrap();
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("stability.json")).unwrap()).unwrap();
    let de = js[0]["relative_energy_change"].as_f64().unwrap();
    assert!(de < -1e-7, "the whole sheet should leave the symmetric saddle downhill: ΔE/E = {de:e}");
}

/// The memory estimate sizes the solver's factor for the points a reduction solves, which the
/// scene file gives before the lattice is built: the orbit count of the built reduction.
#[test]
fn the_solved_points_before_the_build_are_the_reductions_orbits() {
    for (text, whole) in
        [(dcone_text(9, 0.01, "mirror"), false), (ccone_text(9, "wedge"), false), (dcone_text(9, 0.01, "none"), true)]
    {
        let s = scene(&text);
        let solved = s.config.solved_points();
        match &s.symmetry {
            Some(sym) => assert_eq!(solved, sym.n_reduced(), "{:?}", s.config.lattice.symmetry),
            None => assert!(whole && solved == s.model.n_points),
        }
    }
}
