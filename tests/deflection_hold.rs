//! `loading.hold = "effective"` (issue 13's wall cushion): the run relaxes in passes until
//! the centre stands `loading.deflection`·R above the ring's reaction, says so in
//! summary.json and rim.json, and resumes bit for bit when it is cut inside a later pass.

mod common;
use common::*;
use std::path::Path;

fn held(rings: usize) -> String {
    dcone(rings, 0.01, "").replace("deflection = 0.1\n", "deflection = 0.1\nhold = \"effective\"\n")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn the_centre_is_moved_until_it_stands_the_deflection_above_the_rings_reaction() {
    let dir = tempfile::tempdir().unwrap();
    let (nominal_out, held_out) = (dir.path().join("nominal"), dir.path().join("held"));
    let nominal_cfg = write(dir.path(), "nominal.toml", &dcone(20, 0.01, ""));
    let held_cfg = write(dir.path(), "held.toml", &held(20));
    for (cfg, out) in [(&nominal_cfg, &nominal_out), (&held_cfg, &held_out)] {
        let o = run_command(cfg, out).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // Held nominally, the cushion makes the cone deeper than asked.
    let rim = json(&nominal_out.join("rim.json"));
    let cushioned = rim["reaction_deflection"].as_f64().unwrap();
    assert!(cushioned > 0.103, "the 20-ring sheet rides a spacing below the ring: {cushioned}");
    assert!(json(&nominal_out.join("summary.json")).get("deflection_hold").is_none());

    let s = json(&held_out.join("summary.json"));
    let hold = &s["deflection_hold"];
    assert_eq!(hold["met"], true, "{hold}");
    let passes = hold["passes"].as_array().unwrap();
    assert!((2..=4).contains(&passes.len()), "{hold}");
    let last = passes.last().unwrap();
    let eff = last["effective"].as_f64().unwrap();
    assert!((eff - 0.1).abs() <= 1e-4 * 0.1, "{hold}");
    // The last pass is the state written: its centre, its reaction, its iterations summed.
    assert_eq!(s["deflection"].as_f64(), last["nominal"].as_f64());
    assert!(s["deflection"].as_f64().unwrap() < 0.1 - 0.003, "the centre is held lower: {}", s["deflection"]);
    let rim = json(&held_out.join("rim.json"));
    assert_eq!(rim["reaction_deflection"].as_f64(), Some(eff));
    let total: u64 = passes.iter().map(|p| p["iterations"].as_u64().unwrap()).sum();
    assert_eq!(s["iterations"].as_u64(), Some(total));
    assert_eq!(s["stop"]["kind"], "converged");
    // Shallower than the nominal run's cone: less energy.
    let energy = |d: &Path| json(&d.join("summary.json"))["energy_total"].as_f64().unwrap();
    assert!(energy(&held_out) < energy(&nominal_out));
}

#[test]
fn a_held_run_cut_inside_its_second_pass_resumes_to_the_same_minimum_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "held.toml", &held(14));
    // Where pass 1 ends, from an uncut run; the cut falls 5 iterations into pass 2.
    let probe = dir.path().join("probe");
    let o = run_command(&cfg, &probe).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = json(&probe.join("summary.json"));
    let passes = s["deflection_hold"]["passes"].as_array().unwrap().clone();
    assert!(passes.len() >= 2 && passes[1]["iterations"].as_u64().unwrap() > 6, "{passes:?}");
    let cut = passes[0]["iterations"].as_u64().unwrap() + 5;
    assert_cut_and_resumed_run_is_bit_exact(&cfg, &dir.path().join("cut"), cut);
    let resumed = json(&dir.path().join("cut/cut/summary.json"));
    assert_eq!(resumed["deflection_hold"], s["deflection_hold"], "the passes survive the cut");
}
