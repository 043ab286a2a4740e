//! `thinsheet frontier` on small scenes: the error series are computed against the reference
//! it records, the lattice series is measured against its finest level, the map's cells are
//! classified by the stated rules, the charts are drawn; and the failure the first map found
//! (Newton stepping through the rim wall) stays fixed. Timings are never asserted.

mod common;

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn thinsheet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_thinsheet"))
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

/// Rows of a CSV written by the frontier (no quoted commas in the numeric columns read).
fn csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut rows = Vec::new();
    for l in lines {
        // Split outside quotes.
        let (mut cells, mut cur, mut quoted) = (Vec::new(), String::new(), false);
        for ch in l.chars() {
            match ch {
                '"' => quoted = !quoted,
                ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                c => cur.push(c),
            }
        }
        cells.push(cur);
        rows.push(cells);
    }
    (head, rows)
}

fn col(head: &[String], name: &str) -> usize {
    head.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {head:?}"))
}

#[test]
fn frontier_measures_errors_against_its_reference_and_classifies_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("small.toml");
    std::fs::write(&scene, common::dcone(10, 0.03, "")).unwrap();
    let out = dir.path().join("fr");
    let st = thinsheet()
        .args(["frontier", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .args(["--configs", "lbfgs-gn,fire", "--max-seconds", "20", "--lattice-levels", "0.6,0.8,1,1.2"])
        .args(["--map-scene", scene.to_str().unwrap(), "--map-r-over-h", "33,1000", "--map-max-seconds", "2"])
        .output()
        .unwrap();
    assert!(st.status.success(), "frontier failed: {}", String::from_utf8_lossy(&st.stderr));
    let sdir = out.join("small");

    // Every snapshot's error is its observable against the recorded reference.
    let reference = json(&sdir.join("reference.json"));
    let (head, rows) = csv(&sdir.join("trajectories.csv"));
    assert!(rows.len() > 10, "too few snapshots: {}", rows.len());
    for (k, name) in ["energy", "ratio", "c_rr", "width_b"].iter().enumerate() {
        // An observable the rim analysis cannot give on this lattice is null (not NaN).
        let Some(r) = reference["observables"][name].as_f64() else {
            assert!(reference["observables"][name].is_null());
            continue;
        };
        for row in &rows {
            let (v, e) = (&row[col(&head, name)], &row[col(&head, &format!("error_{name}"))]);
            if v.is_empty() {
                continue;
            }
            let v: f64 = v.parse().unwrap();
            let e: f64 = e.parse().unwrap();
            // The CSV keeps ten significant digits of v.
            let tol = 1e-8 * (v / r).abs() + 1e-15;
            assert!((e - ((v - r) / r).abs()).abs() <= tol, "observable {k} {name}: {v} vs {r} gives {e}");
        }
    }
    // Both configurations meet the default tolerance on this thick sheet and then agree with
    // the reference to far better than the lattice's own error.
    let (head, runs) = csv(&sdir.join("runs.csv"));
    assert_eq!(runs.len(), 2);
    for r in &runs {
        assert!(r[col(&head, "outcome")].starts_with("converged"), "{r:?}");
        let e: f64 = r[col(&head, "error_energy_at_default_tol")].parse().unwrap();
        assert!(e < 1e-6, "energy error at the default tolerance {e}");
    }
    // The lattice series: four levels, the finest its own reference.
    let (head, levels) = csv(&sdir.join("lattices.csv"));
    assert_eq!(levels.len(), 4);
    let finest = levels.iter().max_by_key(|l| l[col(&head, "points")].parse::<usize>().unwrap()).unwrap();
    assert_eq!(finest[col(&head, "error_energy_vs_finest")].parse::<f64>().unwrap(), 0.0);
    let coarsest: f64 = levels[0][col(&head, "error_energy_vs_finest")].parse().unwrap();
    assert!(coarsest > 1e-4, "a 6-ring lattice should differ from a 12-ring one: {coarsest}");

    // The map: at R/h = 1000 FIRE cannot converge in 2 s (measured: its smallest max force
    // 2.7 × the force scale) and is called stalled, with the residual it reached; L-BFGS +
    // Gauss–Newton converges at R/h = 33 (measured 0.29 s with a sweep beside it: the limit
    // was 0.3 s until a loaded machine missed it).
    let (head, cells) = csv(&out.join("map.csv"));
    let find = |c: &str, rh: &str| cells.iter().find(|r| r[0] == c && r[col(&head, "r_over_h")] == rh).unwrap().clone();
    let fire = find("fire", "1000");
    assert!(fire[col(&head, "outcome")].starts_with("stalled at"), "{fire:?}");
    assert!(fire[col(&head, "stop")].contains("time limit"), "{fire:?}");
    assert!(find("lbfgs-gn", "33")[col(&head, "outcome")].starts_with("converged"));
    let md = std::fs::read_to_string(out.join("map.md")).unwrap();
    assert!(md.contains("| fire |") && md.contains("R/h = 1000"), "{md}");

    // The charts exist in both formats.
    for stem in ["small/error-ratio", "small/error-energy-evaluations", "map", "residual-floor"] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("{stem}.{ext}"));
            assert!(std::fs::metadata(&p).map(|m| m.len() > 1000).unwrap_or(false), "{} missing or empty", p.display());
        }
    }
    let all = json(&out.join("frontier.json"));
    assert_eq!(all["scenes"][0]["runs"].as_array().unwrap().len(), 2);
}

#[test]
fn frontier_refuses_an_unknown_configuration_naming_the_ones_it_knows() {
    let st = thinsheet().args(["frontier", "--configs", "bfgs", "--no-map"]).output().unwrap();
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("--configs") && err.contains("lbfgs-gn"), "{err}");
}

/// The first stability map found Newton "converging" on the small d-cone at R/h = 300 to a
/// state 0.2% of the reference's energy: its stretched steps had carried rim points through
/// the wall's core, below the ring (reaction force negative, nothing lifted). Steps are now
/// bounded by half of each point's distance to the rim circle.
#[test]
fn newton_does_not_step_through_the_rim_wall() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("d300.toml");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dcone.toml")).unwrap();
    std::fs::write(&scene, text.replace("thickness = 0.03", "thickness = 0.0033333333")).unwrap();
    let out = dir.path().join("out");
    let st = common::run_command(&scene, &out).args(["--method", "newton"]).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let s = json(&out.join("summary.json"));
    let reaction = s["reaction_force"].as_f64().unwrap();
    assert!(reaction > 0.0, "the holder must push the sheet into the ring: reaction {reaction}");
    let rim = json(&out.join("rim.json"));
    assert!(rim["lifted_regions"].as_u64().unwrap() >= 1, "a d-cone lifts off the ring somewhere");
    // L-BFGS + Gauss–Newton's minimum on this lattice is 1.534e-8 Y R³; through the wall it
    // was 2.8e-11.
    let e = s["energy_total"].as_f64().unwrap();
    assert!(e > 1.4e-8, "energy {e}");
}

/// `method = "auto"` (scene file or `--method auto`) takes what the frontier measured as
/// fastest, L-BFGS + Gauss–Newton, where its factor fits the memory, L-BFGS with the
/// multigrid hierarchy where only that fits, and the diagonal preconditioner below.
#[test]
fn auto_takes_gauss_newton_where_its_factor_fits_then_multigrid_then_the_diagonal() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("auto.toml");
    std::fs::write(&scene, common::dcone(12, 0.03, "") + "[solver]\nmethod = \"auto\"\n").unwrap();
    let out = dir.path().join("fits");
    let st = common::run_command(&scene, &out).output().unwrap();
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["method"], "lbfgs/gauss-newton", "{}", s["method"]);
    assert_eq!(s["status"], "converged");

    // The thin scene's factor needs ≈ 240 MiB, its multigrid hierarchy ≈ 59 MiB, its
    // lattice and model ≈ 21 MiB.
    let thin = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dcone-thin.toml");
    for (limit, expect) in [("100M", "lbfgs/multigrid"), ("30M", "lbfgs")] {
        let out = dir.path().join(limit);
        let st = common::run_command(&thin, &out)
            .args(["--method", "auto", "--memory-limit", limit, "--max-iters", "3", "--no-certify"])
            .output()
            .unwrap();
        assert_eq!(
            st.status.code(),
            Some(3),
            "a 3-iteration run stops on its limit: {}",
            String::from_utf8_lossy(&st.stderr)
        );
        let s = json(&out.join("summary.json"));
        assert_eq!(s["method"], expect, "under --memory-limit {limit}");
    }
}

/// `--stop-when-stable TOL` ends FIRE on the small d-cone before the force tolerance
/// would, with exit 0 and stop kind "stable", and the state it stops at is within TOL of the
/// converged one in energy and rim ratio (the rule's measured promise in f64).
#[test]
fn stop_when_stable_ends_early_within_its_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &Path, extra: &[&str]| {
        let st = Command::new(env!("CARGO_BIN_EXE_thinsheet"))
            .args([
                "run",
                "configs/dcone.toml",
                "--method",
                "fire",
                "--no-certify",
                "--quiet",
                "--out",
                out.to_str().unwrap(),
            ])
            .args(extra)
            .output()
            .unwrap();
        assert_eq!(st.status.code(), Some(0), "{}", String::from_utf8_lossy(&st.stderr));
        (json(&out.join("summary.json")), json(&out.join("rim.json")))
    };
    let (full, full_rim) = run(&dir.path().join("full"), &[]);
    let (early, early_rim) = run(&dir.path().join("early"), &["--stop-when-stable", "1e-2"]);
    assert_eq!(full["status"], "converged");
    assert_eq!(early["stop"]["kind"], "stable", "{}", early["stop"]);
    assert!(early["iterations"].as_u64() < full["iterations"].as_u64());
    let rel = |a: &Value, b: &Value| (a.as_f64().unwrap() / b.as_f64().unwrap() - 1.0).abs();
    assert!(rel(&early["energy_total"], &full["energy_total"]) < 1e-2);
    assert!(rel(&early_rim["ratio"], &full_rim["ratio"]) < 1e-2);

    let st = thinsheet()
        .args(["run", "--stop-when-stable", "2", "--out", dir.path().join("bad").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("--stop-when-stable"));
}

/// With `auto` the default, `--dt0` (FIRE's time step) would be ignored without a word:
/// it is refused unless the method is FIRE.
#[test]
fn dt0_without_fire_is_refused_not_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let st =
        thinsheet().args(["run", "--dt0", "0.1", "--out", dir.path().join("o").to_str().unwrap()]).output().unwrap();
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("--dt0") && err.contains("--method fire"), "{err}");
}
