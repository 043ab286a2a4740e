//! The main job (issue 13, item 4): `thinsheet run` with no scene relaxes the embedded
//! default, a d-cone that shows the phenomenon — buckled into one fold, its rim band resolved,
//! rim values from several sectors, a certified minimum, with its pictures.

use std::process::Command;

fn json(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

#[test]
fn the_main_job_relaxes_a_buckled_resolved_d_cone_and_draws_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o =
        Command::new(env!("CARGO_BIN_EXE_thinsheet")).args(["run", "--out", out.to_str().unwrap()]).output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["status"], "converged");
    assert_eq!(s["method"], "lbfgs/gauss-newton", "auto's choice for a sheet whose factor fits");
    assert_eq!(s["certificate"]["stability"], "minimum", "{}", s["certificate"]);
    assert_eq!(s["analysis"]["status"], "ok", "{}", s["analysis"]);
    let rim = json(&out.join("rim.json"));
    // Buckled: one lifted region (the one-fold d-cone), wider than a few sectors.
    assert_eq!(rim["lifted_regions"], 1, "{}", rim["lifted_regions"]);
    let width = rim["buckled_region"]["width"].as_f64().unwrap();
    assert!(width > 0.5 && width < 3.0, "buckled region {width} rad wide");
    // Several sectors, those in the buckled region skipped; the reported C_rr and C_θθ are
    // their means, the ratio the ratio of the means.
    let values = |k: &str| -> Vec<f64> { rim[k].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect() };
    let (crr, ctt) = (values("sector_c_rr"), values("sector_c_tt"));
    assert!(crr.len() >= 3 && crr.len() == ctt.len(), "{} sectors", crr.len());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let ratio = (mean(&crr) / mean(&ctt)).abs();
    assert!((ratio - rim["ratio"].as_f64().unwrap()).abs() <= 1e-12 * ratio, "{ratio} vs {}", rim["ratio"]);
    assert!(stdout.contains("means over"), "{stdout}");
    // The rim band is resolved: b ≈ 1.5√(hR) = 0.15 R at h = R/100 (the measured c ≈ 1.5
    // within a factor 2), over ≥ 5 rim spacings by the auto lattice's choice.
    let b = rim["width_b"].as_f64().unwrap();
    assert!(b > 0.075 && b < 0.3, "b = {b}");
    assert!(stderr.contains("points") || stdout.contains("points"));
    // Its pictures.
    for f in [
        "state.vtu",
        "profile.svg",
        "profile.png",
        "shape_top.png",
        "shape_side.svg",
        "lift_profile.svg",
        "convergence_energy.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
}
