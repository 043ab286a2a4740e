//! The analysis as users read it: `thinsheet run` then `thinsheet analyze`, and the values in
//! rim.json and profile.csv checked — not only their presence — on a one-fold d-cone, a
//! two-fold d-cone and a buckled c-cone (the warnings), with --compare and --color drawing.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const TAU: f64 = std::f64::consts::TAU;

fn thinsheet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_thinsheet")).args(args).output().unwrap()
}

/// A shipped scene with lines replaced, written into `dir`.
fn scene(dir: &Path, name: &str, base: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(base)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{base} has no line {from:?}");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// L-BFGS with the Gauss–Newton factor: seconds where the scenes' default FIRE takes minutes.
fn relax(scene: &Path, out: &Path) {
    let (s, o) = (scene.to_str().unwrap(), out.to_str().unwrap());
    let o = thinsheet(&[
        "run",
        s,
        "--out",
        o,
        "--quiet",
        "--no-certify",
        "--method",
        "lbfgs",
        "--preconditioner",
        "gauss-newton",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn profile(out: &Path) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(out.join("profile.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("r,c_rr,c_tt"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

fn angle_gap(a: f64, b: f64) -> f64 {
    ((a - b).rem_euclid(TAU)).min((b - a).rem_euclid(TAU))
}

#[test]
fn a_one_fold_dcone_gives_one_lifted_region_and_rim_values_that_match_its_profile() {
    let dir = tempfile::tempdir().unwrap();
    // The small d-cone at R/h = 100 from a one-fold start (2 s with Gauss–Newton).
    let s = scene(
        dir.path(),
        "fold",
        "configs/dcone.toml",
        &[("thickness = 0.03", "thickness = 0.01"), ("perturb = 0.01", "perturb = 0.01\nfold = 0.2")],
    );
    let out = dir.path().join("fold");
    relax(&s, &out);
    let rim = json(&out.join("rim.json"));
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["analysis"]["status"], "ok");
    assert_eq!(rim["lifted_regions"], 1, "{rim}");
    // The profile sector's centre line is 5π/6 from the buckled region's (§II).
    let buckle = rim["buckled_region"]["center"].as_f64().unwrap();
    let sector = rim["sector_centers"][0].as_f64().unwrap();
    assert!((angle_gap(buckle, sector) - 5.0 * TAU / 12.0).abs() < 1e-9, "buckle {buckle}, sector {sector}");
    // Rim values are the means of the four largest C_rr near the peak: between the profile's
    // fourth largest and its largest value there, and the ratio is their quotient.
    let p = profile(&out);
    assert!(p.windows(2).all(|w| w[0][0] <= w[1][0]), "profile sorted by r");
    let (h, r_rim) = (0.01f64, 1.0f64);
    let window = (3.0 * (h * r_rim).sqrt()).min(0.25);
    let mut near: Vec<f64> = p.iter().filter(|q| (q[0] - r_rim).abs() < window).map(|q| q[1]).collect();
    near.sort_by(|a, b| b.total_cmp(a));
    let c_rr = rim["c_rr_rim"].as_f64().unwrap();
    assert!(c_rr <= near[0] && c_rr >= near[3], "C_rr {c_rr} against the profile's top four {:?}", &near[..4]);
    let ratio = (c_rr / rim["c_tt_rim"].as_f64().unwrap()).abs();
    assert!((rim["ratio"].as_f64().unwrap() - ratio).abs() < 1e-12);
    // The paper's one sector is a back sector (facing away from the fold): their mean is it.
    assert_eq!(
        (rim["back_sectors"].as_u64(), rim["back_ratio_mean"].as_f64()),
        (Some(1), rim["sector_ratios"][0].as_f64())
    );
    // b ∝ √(hR) (paper fig. 7): the c-cones of docs/studies/fig4-ccone give b = 1.5–1.7 √(hR)
    // and the paper finds the d-cone's b equal to the c-cone's; allow a factor 2 either way.
    let b = rim["width_b"].as_f64().unwrap();
    let scale = (h * r_rim).sqrt();
    assert!((0.75 * scale..3.4 * scale).contains(&b), "b = {b}, √(hR) = {scale}");
    // d ∝ (R/h)^{3/2} F/(YR) (paper fig. 6): the same c-cones give d/[(R/h)^{3/2}F/(YR)] = 2.3–4.8.
    let d = rim["depth_d"].as_f64().unwrap();
    let f = summary["reaction_force"].as_f64().unwrap();
    let x6 = (1.0 / h).powf(1.5) * f;
    assert!((1.0 * x6..10.0 * x6).contains(&d), "d = {d}, (R/h)^3/2 F/(YR) = {x6}");
    assert!(d < 0.1, "d below the deflection εR");
    // The cushion: the sheet rides below the ring line by its stand-off s, so the cone the
    // ring holds is deeper than the nominal ε by ≈ s (the contact point sits under the ring,
    // its radial offset of order s·ε); summary.json carries the same effective deflection.
    let (eps, eff) = (rim["deflection"].as_f64().unwrap(), rim["effective_deflection"].as_f64().unwrap());
    let standoff = rim["contact_standoff"].as_f64().unwrap();
    assert!(standoff > 0.0 && standoff < 0.1, "stand-off {standoff}");
    assert!(((eff - eps) - standoff).abs() <= 0.2 * standoff, "ε {eps}, effective {eff}, stand-off {standoff}");
    assert_eq!(summary["analysis"]["effective_deflection"].as_f64(), Some(eff));

    // The lift-off against the inextensible d-cone (lift.csv, rim.json's `lift`): angles
    // are measured from the buckled region's centre, so the sheet stands highest near 0;
    // the bins above the rule's threshold are the buckled region's, no more and no fewer
    // (one bin either side for where the region's edges fall); the theory's top is
    // ε(ψ(0)/ε − 1) with ψ(0)/ε = 3.825 of the closed form (n = 3.8045, θ₁ = 69.49°).
    let lift = &rim["lift"];
    let rows: Vec<[f64; 3]> = std::fs::read_to_string(out.join("lift.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert!(rows.len() >= 8 && rows.windows(2).all(|w| w[0][0] < w[1][0]), "lift.csv sorted by angle");
    let top = rows.iter().max_by(|a, b| a[1].total_cmp(&b[1])).unwrap();
    let width = rim["buckled_region"]["width"].as_f64().unwrap();
    assert!(top[0].to_radians().abs() < 0.25 * width, "highest at {}° of a {width} rad region", top[0]);
    assert!((top[1] - lift["peak"].as_f64().unwrap()).abs() < 1e-15);
    // Bins are as coarse as the points near the ring need (at most settings.bins); none empty.
    let bin = TAU / rows.len() as f64;
    assert!(rows.windows(2).all(|w| ((w[1][0] - w[0][0]).to_radians() - bin).abs() < 1e-6), "equal bins");
    let above = rows.iter().filter(|r| r[1] > lift["threshold"].as_f64().unwrap()).count() as f64 * bin;
    assert!((above - width).abs() <= 2.0 * bin + 1e-12, "{above} rad above the threshold, region {width}");
    assert!((lift["peak_inextensible"].as_f64().unwrap() - eff * 2.825).abs() < 2e-3 * eff, "{lift}");
    let w_in = lift["width_inextensible"].as_f64().unwrap();
    assert!(w_in > 0.0 && w_in < 138.99f64.to_radians(), "the rule narrows the theory's 139°: {w_in}");

    // --compare and --color draw: the normalized profiles of two runs and a coloured top view.
    let other = dir.path().join("other");
    relax(&scene(dir.path(), "thick", "configs/dcone.toml", &[]), &other);
    let a = thinsheet(&["analyze", out.to_str().unwrap(), "--compare", other.to_str().unwrap(), "--color", "c-rr"]);
    assert_eq!(a.status.code(), Some(0), "{}", String::from_utf8_lossy(&a.stderr));
    for f in ["profiles_normalized.svg", "profiles_normalized.png", "shape_top.png", "shape_top.svg", "profile.png"] {
        assert!(std::fs::metadata(out.join(f)).map(|m| m.len() > 1000).unwrap_or(false), "{f} not drawn");
    }
    let svg = std::fs::read_to_string(out.join("profiles_normalized.svg")).unwrap();
    assert!(svg.contains("other"), "the compared run is in the legend");
}

#[test]
fn a_two_fold_dcone_and_a_buckled_ccone_are_flagged() {
    let dir = tempfile::tempdir().unwrap();
    // Without the fold the R/h = 100 small d-cone settles with two lifted regions.
    let two = dir.path().join("two");
    relax(&scene(dir.path(), "two", "configs/dcone.toml", &[("thickness = 0.03", "thickness = 0.01")]), &two);
    let a = thinsheet(&["analyze", two.to_str().unwrap()]);
    assert_eq!(a.status.code(), Some(0));
    assert_eq!(json(&two.join("rim.json"))["lifted_regions"], 2);
    assert!(String::from_utf8_lossy(&a.stderr).contains("this d-cone lifts off the ring in 2 places"));
    // A c-cone pushed with 1.5 F_d buckles: the axisymmetric theory no longer applies.
    let big = dir.path().join("big");
    relax(&scene(dir.path(), "big", "configs/ccone-small.toml", &[("force = 2e-6", "force = 6e-6")]), &big);
    let a = thinsheet(&["analyze", big.to_str().unwrap()]);
    assert_eq!(a.status.code(), Some(0));
    assert!(json(&big.join("rim.json"))["lifted_regions"].as_u64().unwrap() >= 1);
    assert!(String::from_utf8_lossy(&a.stderr).contains("this c-cone has buckled"));
}

#[test]
fn an_axisymmetric_ccone_agrees_across_symmetric_sectors_and_records_its_orientation_spread() {
    // configs/ccone.toml (h = R/866, 0.67 F_d, 37 iterations): an axisymmetric minimum.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ccone");
    relax(Path::new(&format!("{}/configs/ccone.toml", env!("CARGO_MANIFEST_DIR"))), &out);
    let a = thinsheet(&["analyze", out.to_str().unwrap(), "--sectors", "8"]);
    assert_eq!(a.status.code(), Some(0), "{}", String::from_utf8_lossy(&a.stderr));
    let rim = json(&out.join("rim.json"));
    assert_eq!(rim["lifted_regions"], 0, "axisymmetric: {rim}");
    let v = |k: &str| -> Vec<f64> { rim[k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let (ratio, c_rr, c_tt) = (v("sector_ratios"), v("sector_c_rr"), v("sector_c_tt"));
    assert_eq!(ratio.len(), 8);
    // Derived: the eight sectors, 45° apart from the one opposite the seam, fall at four
    // orientations against the hexagonal lattice (0°, 15°, 30°, 45° ≡ 15° modulo its 60°
    // turns and 30° mirrors), and the relaxed state has the lattice's symmetry to the
    // relaxation's tolerance (forces 10⁻⁶ F): sectors of one orientation agree to 10⁻⁶.
    for (i, j) in [(0, 4), (2, 6), (1, 3), (1, 5), (1, 7)] {
        for (name, x) in [("ratio", &ratio), ("C_rr", &c_rr), ("C_θθ", &c_tt)] {
            assert!((x[i] - x[j]).abs() <= 1e-6 * x[i].abs(), "sectors {i} and {j}: {name} {} against {}", x[i], x[j]);
        }
    }
    // Regression bounds, not derived (measured 2026-12-17, docs/measurements/sectors/): the
    // orientations do NOT agree — the per-triangle curvature of the paper's model reads a
    // 21% larger ratio across a lattice row (30°: 1.371) than near one (15°: 1.129; 0°:
    // 1.197), on this graded lattice and under refinement too (README "Analysis"); the
    // eight-sector mean C_rr equals the analytic peak (1.004) where one sector reads 0.894.
    let spread = ratio.iter().cloned().fold(f64::MIN, f64::max) / ratio.iter().cloned().fold(f64::MAX, f64::min);
    assert!((1.15..1.30).contains(&spread), "orientation spread of the ratio {spread} (measured 1.215)");
    let mean = rim["peak_ratio_to_analytic"].as_f64().unwrap();
    assert!((0.97..1.04).contains(&mean), "eight-sector mean peak / analytic {mean} (measured 1.004)");
}
