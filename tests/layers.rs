//! The data road (README, "Architecture"): config → lattice → model (and sparse, multigrid, certificate)
//! → scene → backend → minimize, io → deflection_hold → run → stability → analysis → bench, cli. A module
//! may use the ones before it, never one after it, so data flows down the road. This test
//! reads every `crate::…` path in src/ and fails on an import that points up it, except the
//! edges listed below, each with the reason it is still there.

use std::path::Path;

const ROAD: &[(&str, u32)] = &[
    ("config", 0),
    ("lattice", 1),
    ("model", 2),
    ("sparse", 2),
    ("multigrid", 2),
    ("scene", 3),
    ("backend", 4),
    ("minimize", 5),
    ("io", 5),
    ("deflection_hold", 6),
    ("certificate", 2),
    ("run", 7),
    ("stability", 8),
    ("analysis", 9),
    ("bench", 10),
    ("study", 10),
    ("frontier", 10),
    ("cli", 11),
];

/// (file, module it reaches up to): edges allowed for a reason given here. None are left;
/// a new one needs its reason beside it, or better a move of the code to its rank.
const KNOWN: &[(&str, &str)] = &[];

fn rank(m: &str) -> Option<u32> {
    ROAD.iter().find(|(n, _)| *n == m).map(|(_, r)| *r)
}

fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_module_imports_from_one_later_on_the_data_road() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut all = Vec::new();
    files(&root.join("src"), &mut all);
    let mut up = Vec::new();
    for p in &all {
        let rel = p.strip_prefix(root).unwrap().to_string_lossy().replace('\\', "/");
        let own = rel.trim_start_matches("src/").split('/').next().unwrap().trim_end_matches(".rs").to_string();
        let Some(own_rank) = rank(&own) else { continue };
        let text = std::fs::read_to_string(p).unwrap();
        // Unit tests may reach anywhere.
        let text = text.split("#[cfg(test)]").next().unwrap();
        for (i, _) in text.match_indices("crate::") {
            let target: String = text[i + 7..].chars().take_while(|c| c.is_ascii_lowercase() || *c == '_').collect();
            if let Some(r) = rank(&target) {
                if r > own_rank && !KNOWN.contains(&(rel.as_str(), target.as_str())) {
                    up.push(format!("{rel} uses crate::{target}"));
                }
            }
        }
    }
    up.sort();
    up.dedup();
    assert!(up.is_empty(), "imports pointing up the data road:\n{}", up.join("\n"));
    // The known edges must still exist, or they should be struck off the list.
    for (file, target) in KNOWN {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        assert!(
            text.contains(&format!("crate::{target}")),
            "{file} no longer uses crate::{target}: remove it from KNOWN"
        );
    }
}
