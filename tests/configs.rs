//! The shipped scenes: every file in configs/ is valid, and the small check scenes converge.

use thinsheet::config::SceneConfig;
use thinsheet::minimize::Method;
use thinsheet::run::{run, RunOptions, Status};
use thinsheet::scene::Scene;

#[test]
fn every_shipped_config_is_valid_and_builds() {
    let mut n = 0;
    for entry in std::fs::read_dir("configs").unwrap() {
        let p = entry.unwrap().path();
        if p.extension().map(|e| e == "toml").unwrap_or(false) {
            let cfg = SceneConfig::from_file(&p).unwrap_or_else(|e| panic!("{e}"));
            let s = Scene::build(&cfg).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            // The scene's config holds what an auto lattice chose.
            assert_eq!(s.resolved.n_points, s.config.n_points());
            n += 1;
        }
    }
    assert!(n >= 6, "expected the shipped scenes, found {n}");
    // The embedded default is configs/dcone-default.toml, the small d-cone configs/dcone.toml.
    assert_eq!(
        SceneConfig::default_scene(),
        SceneConfig::from_file(std::path::Path::new("configs/dcone-default.toml")).unwrap()
    );
    assert_eq!(SceneConfig::small_dcone(), SceneConfig::from_file(std::path::Path::new("configs/dcone.toml")).unwrap());
}

fn converge(path: &str) -> thinsheet::run::RunResult {
    let s = Scene::build(&SceneConfig::from_file(std::path::Path::new(path)).unwrap()).unwrap();
    let mut o = RunOptions::new(Default::default());
    o.write = false;
    o.method = Method::Lbfgs;
    let r = run(&s, path, &o).unwrap();
    assert_eq!(r.summary.status, Status::Converged, "{path}: {}", r.summary.stop_reason);
    r
}

#[test]
fn plate_cylinder_and_force_controlled_dcone_converge() {
    let plate = converge("configs/plate.toml");
    assert!(plate.summary.energy.bending().abs() < 1e-12 * plate.summary.energy.stretching);
    let cyl = converge("configs/cylinder.toml");
    assert!(cyl.summary.energy.bending() > 10.0 * cyl.summary.energy.stretching);
    let d = converge("configs/dcone-force.toml");
    assert!((d.summary.deflection - 0.1).abs() < 0.005, "dcone-force settles at ε = {}", d.summary.deflection);
}

#[test]
fn shipped_lattices_keep_well_inside_the_shape_bounds() {
    // Lattice::build refuses triangles of quality < MIN_TRIANGLE_QUALITY and edge-length
    // ratios > MAX_SPACING_RATIO; the shipped scenes stay at least ten times inside both.
    for entry in std::fs::read_dir("configs").unwrap() {
        let p = entry.unwrap().path();
        if p.extension().map(|e| e == "toml").unwrap_or(false) {
            let cfg = SceneConfig::from_file(&p).unwrap();
            let lattice = thinsheet::lattice::auto::resolve(&cfg).unwrap();
            let st = thinsheet::lattice::Lattice::build(&lattice).unwrap().shape_stats();
            let ratio = st.max_edge / st.min_edge;
            println!("{}: worst quality {:.3}, edge ratio {:.2}", p.display(), st.min_quality, ratio);
            assert!(st.min_quality >= 10.0 * thinsheet::lattice::MIN_TRIANGLE_QUALITY, "{}", p.display());
            assert!(ratio <= thinsheet::lattice::MAX_SPACING_RATIO / 10.0, "{}", p.display());
        }
    }
}
