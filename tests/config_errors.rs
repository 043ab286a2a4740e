//! Every invalid config gives one clear error naming the file, the field and the rule,
//! and `thinsheet` exits with status 2 — never a panic, never a silent default.

use std::process::Command;
use thinsheet::config::SceneConfig;

const GOOD: &str = r#"
[lattice]
kind = "disk"
rings = 6
side = 1.5
[material]
young = 1.0
poisson = 0.3
thickness = 0.01
[container]
radius = 1.0
[loading]
mode = "deflection"
deflection = 0.1
[initial]
shape = "flat"
"#;

fn expect_error(text: &str, field: &str, rule_part: &str) {
    let e = SceneConfig::from_toml(text, "bad.toml").expect_err("config should be rejected");
    assert_eq!(e.file, "bad.toml");
    assert!(e.field.contains(field), "field `{}` does not name `{field}` ({e})", e.field);
    assert!(e.rule.contains(rule_part), "rule `{}` does not say `{rule_part}`", e.rule);
}

#[test]
fn the_good_config_is_accepted() {
    SceneConfig::from_toml(GOOD, "good.toml").unwrap();
}

#[test]
fn wrong_type() {
    expect_error(&GOOD.replace("thickness = 0.01", "thickness = \"thin\""), "material.thickness", "invalid type");
}

#[test]
fn missing_field() {
    expect_error(&GOOD.replace("young = 1.0\n", ""), "material", "young");
}

#[test]
fn unknown_key() {
    expect_error(&GOOD.replace("young = 1.0", "young = 1.0\nyoungs = 2.0"), "material", "unknown field");
}

#[test]
fn non_positive_thickness() {
    expect_error(&GOOD.replace("thickness = 0.01", "thickness = 0.0"), "material.thickness", "> 0");
    expect_error(&GOOD.replace("thickness = 0.01", "thickness = -0.01"), "material.thickness", "> 0");
}

/// Thin-plate theory holds for h ≪ the sheet's size: a tenth of lattice.side is the most.
#[test]
fn a_sheet_as_thick_as_its_size_is_outside_the_model() {
    SceneConfig::from_toml(&GOOD.replace("thickness = 0.01", "thickness = 0.15"), "ok.toml").unwrap();
    expect_error(&GOOD.replace("thickness = 0.01", "thickness = 0.16"), "material.thickness", "lattice.side / 10");
    expect_error(&GOOD.replace("thickness = 0.01", "thickness = 1e6"), "material.thickness", "thin sheet");
}

#[test]
fn poisson_out_of_range() {
    expect_error(&GOOD.replace("poisson = 0.3", "poisson = 0.5"), "material.poisson", "(−1, 0.5)");
    expect_error(&GOOD.replace("poisson = 0.3", "poisson = -1.0"), "material.poisson", "(−1, 0.5)");
}

#[test]
fn folding_density_map_names_the_region() {
    let t = GOOD.replace("side = 1.5", "side = 1.5\n[[lattice.density]]\nr = 0.2\nw = 0.1\ns = -0.001\n[[lattice.density]]\nr = 1.0\nw = 0.1\ns = -0.02");
    expect_error(&t, "lattice.density[1]", "folds");
}

#[test]
fn rim_outside_the_sheet() {
    expect_error(&GOOD.replace("radius = 1.0", "radius = 1.4"), "container.radius", "outside the sheet");
}

#[test]
fn lattice_too_large_for_memory() {
    expect_error(&GOOD.replace("rings = 6", "rings = 90000"), "lattice.rings", "memory");
}

#[test]
fn mode_requires_its_parameter() {
    expect_error(&GOOD.replace("deflection = 0.1\n", ""), "loading.deflection", "required");
}

#[test]
fn the_push_width_xi_needs_force_control() {
    // ξ shapes the push's G(x, y) (§II): in deflection control nothing pushes, and an
    // explicit ξ once had no effect without a word (an audit, 2026-12-21).
    expect_error(&GOOD.replace("deflection = 0.1", "deflection = 0.1\nxi = 0.01"), "loading.xi", "mode = \"force\"");
    let force = GOOD.replace("mode = \"deflection\"\ndeflection = 0.1", "mode = \"force\"\nforce = 1e-4\nxi = 0.01");
    SceneConfig::from_toml(&force, "good.toml").unwrap();
}

#[test]
fn the_effective_hold_needs_deflection_control() {
    let force =
        GOOD.replace("mode = \"deflection\"\ndeflection = 0.1", "mode = \"force\"\nforce = 1e-4\nhold = \"effective\"");
    expect_error(&force, "loading.hold", "only allowed when mode = \"deflection\"");
    expect_error(&GOOD.replace("deflection = 0.1", "deflection = 0.1\nhold = \"contact\""), "loading.hold", "");
    SceneConfig::from_toml(&GOOD.replace("deflection = 0.1", "deflection = 0.1\nhold = \"effective\""), "good.toml")
        .unwrap();
}

#[test]
fn fold_needs_a_disk_cone_start_and_a_sane_size() {
    let cone = GOOD.replace("shape = \"flat\"", "shape = \"cone\"\ndepth = 0.1");
    expect_error(&GOOD.replace("shape = \"flat\"", "shape = \"flat\"\nfold = 0.2"), "initial.fold", "only to shape");
    expect_error(&cone.replace("depth = 0.1", "depth = 0.1\nfold = 2.0"), "initial.fold", "[0, 1]");
    expect_error(
        &cone.replace("depth = 0.1", "depth = 0.1\nfold = 0.2\nfold_width = 0.0"),
        "initial.fold_width",
        "(0, π]",
    );
    expect_error(
        &cone.replace("depth = 0.1", "depth = 0.1\nfold_azimuth = 0.3"),
        "initial.fold_azimuth",
        "needs initial.fold",
    );
    expect_error(
        &cone.replace("depth = 0.1", "depth = 0.1\nfold = 0.2\nfold_azimuth = 4.0"),
        "initial.fold_azimuth",
        "[−π, π]",
    );
    SceneConfig::from_toml(&cone.replace("depth = 0.1", "depth = 0.1\nfold = 0.2"), "good.toml").unwrap();
    SceneConfig::from_toml(&cone.replace("depth = 0.1", "depth = 0.1\nfold = 0.2\nfold_azimuth = -0.16"), "good.toml")
        .unwrap();
}

#[test]
fn solver_choices_are_checked() {
    let with = |solver: &str| format!("{GOOD}[solver]\n{solver}\n");
    expect_error(&with("method = \"bfgs\""), "solver.method", "unknown variant");
    expect_error(&with("preconditioner = \"ilu\""), "solver.preconditioner", "unknown variant");
    expect_error(
        &with("method = \"fire\"\npreconditioner = \"gauss-newton\""),
        "solver.preconditioner",
        "needs solver.method = \"lbfgs\"",
    );
    expect_error(&with("refresh_iters = 0"), "solver.refresh_iters", "≥ 1");
    SceneConfig::from_toml(
        &with("method = \"lbfgs\"\npreconditioner = \"gauss-newton\"\nrefresh_iters = 5"),
        "good.toml",
    )
    .unwrap();
}

#[test]
fn analysis_sectors_are_checked() {
    let with = |a: &str| format!("{GOOD}[analysis]\n{a}\n");
    expect_error(&with("sectors = 0"), "analysis.sectors", "1..=60");
    expect_error(&with("sectors = 61"), "analysis.sectors", "1..=60");
    expect_error(&with("sector = 6"), "analysis", "unknown field");
    assert_eq!(SceneConfig::from_toml(&with("sectors = 6"), "good.toml").unwrap().analysis.sectors, 6);
    assert_eq!(SceneConfig::from_toml(GOOD, "good.toml").unwrap().analysis.sectors, 1);
}

#[test]
fn the_cli_refuses_gauss_newton_without_lbfgs() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("good.toml");
    std::fs::write(&p, GOOD).unwrap();
    let out = dir.path().to_str().unwrap();
    for extra in [
        vec!["--method", "fire", "--preconditioner", "gauss-newton"],
        vec!["--method", "cg", "--preconditioner", "gauss-newton"],
        vec!["--refresh-iters", "0"],
    ] {
        let mut args = vec!["run", p.to_str().unwrap(), "--quiet", "--out", out];
        args.extend(&extra);
        let o = Command::new(env!("CARGO_BIN_EXE_thinsheet")).args(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--preconditioner gauss-newton needs --method lbfgs") || err.contains("--refresh-iters"),
            "{err}"
        );
    }
}

#[test]
fn the_cli_exits_2_with_the_message() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, GOOD.replace("poisson = 0.3", "poisson = 0.7")).unwrap();
    for cmd in [
        vec!["eval", p.to_str().unwrap()],
        vec!["run", p.to_str().unwrap(), "--quiet", "--out", dir.path().to_str().unwrap()],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_thinsheet")).args(&cmd).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("bad.toml") && err.contains("material.poisson") && err.contains("(−1, 0.5)"), "{err}");
        assert!(!err.contains("panicked"));
    }
    let o = Command::new(env!("CARGO_BIN_EXE_thinsheet")).args(["eval", "/nonexistent.toml"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn fold_azimuth_turns_the_one_fold_start() {
    // configs/dcone.toml's hexagonal lattice is six-fold symmetric, so a fold put at 60° is
    // the fold at 0° carried point for point onto the lattice turned by 60°.
    let text = |az: f64| {
        thinsheet::config::SMALL_DCONE
            .replace("perturb = 0.01", &format!("perturb = 0.0\nfold = 0.2\nfold_azimuth = {az}"))
    };
    let build = |t: &str| thinsheet::scene::Scene::build(&SceneConfig::from_toml(t, "fold.toml").unwrap()).unwrap();
    let (a, b) = (build(&text(0.0)), build(&text(std::f64::consts::FRAC_PI_3)));
    let (s, c) = std::f64::consts::FRAC_PI_3.sin_cos();
    let rest = &a.lattice.rest;
    let mut lifted_differs = false;
    for (v, p) in rest.iter().enumerate() {
        let q = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
        let w = rest.iter().position(|r| (r[0] - q[0]).hypot(r[1] - q[1]) < 1e-9).expect("a lattice point");
        assert!((b.initial[3 * w + 2] - a.initial[3 * v + 2]).abs() < 1e-12, "point {v}: heights differ");
        lifted_differs |= (a.initial[3 * v + 2] - a.initial[3 * w + 2]).abs() > 1e-3;
    }
    assert!(lifted_differs, "the fold must make the start non-axisymmetric");
}

#[test]
fn a_mirror_reduction_refuses_a_fold_off_its_mirror_line() {
    // The mirror half keeps y → −y exactly: a fold placed off the line would be averaged
    // away without a word (found by an audit, 2026-12-21); on the line (0, ±π) it is kept.
    let scene = |azimuth: f64| {
        GOOD.replace("kind = \"disk\"", "kind = \"disk\"\nsymmetry = \"mirror\"").replace(
            "shape = \"flat\"",
            &format!("shape = \"cone\"\ndepth = 0.1\nfold = 0.2\nfold_azimuth = {azimuth}"),
        )
    };
    expect_error(&scene(1.0), "initial.fold_azimuth", "mirror line");
    for ok in [0.0, std::f64::consts::PI, -std::f64::consts::PI] {
        SceneConfig::from_toml(&scene(ok), "good.toml").unwrap_or_else(|e| panic!("{ok}: {e}"));
    }
}
