//! Binary `.vtu` files as other tools write them by default load at full precision:
//! meshio's binary mode (base64, zlib and uncompressed) and ParaView's appended mode (raw and
//! base64, zlib, UInt64 headers). The fixtures in tests/data/vtu/ were made from `ascii.vtu`
//! (a `thinsheet lattice` file) by `tests/data/vtu/make.py`.

use std::path::Path;
use thinsheet::io::vtu::{read_vtu, VtuData};

fn load(name: &str) -> VtuData {
    read_vtu(&Path::new("tests/data/vtu").join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn binary_and_appended_files_give_back_the_ascii_files_bits() {
    let ascii = load("ascii.vtu");
    assert_eq!(ascii.points.len(), 127);
    for (name, cell_data) in [
        ("meshio-binary-zlib.vtu", true),
        ("meshio-binary-raw.vtu", true),
        ("paraview-appended-raw-zlib.vtu", false),
        ("paraview-appended-base64-zlib.vtu", false),
    ] {
        let b = load(name);
        let flat = |d: &VtuData| d.points.iter().flatten().copied().collect::<Vec<f64>>();
        assert_eq!(bits(&flat(&b)), bits(&flat(&ascii)), "{name}: points");
        assert_eq!(b.triangles, ascii.triangles, "{name}: triangles");
        for (field, components, values) in &ascii.point_data {
            let (_, c, v) = b.point_data.iter().find(|f| &f.0 == field).unwrap_or_else(|| panic!("{name}: no {field}"));
            assert_eq!((c, bits(v)), (components, bits(values)), "{name}: point field {field}");
        }
        if cell_data {
            for (field, components, values) in &ascii.cell_data {
                let (_, c, v) =
                    b.cell_data.iter().find(|f| &f.0 == field).unwrap_or_else(|| panic!("{name}: no {field}"));
                assert_eq!((c, bits(v)), (components, bits(values)), "{name}: cell field {field}");
            }
        }
        // As a run's start state.
        let x = thinsheet::io::state::read_positions(&Path::new("tests/data/vtu").join(name), 127).unwrap();
        assert_eq!(bits(&x), bits(&flat(&ascii)));
    }
}

#[test]
fn damaged_or_unsupported_binary_data_is_refused_naming_the_file_and_array() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read("tests/data/vtu/paraview-appended-raw-zlib.vtu").unwrap();
    let text_end = good.windows(4).position(|w| w == b"   _").map(|p| p + 4).expect("the appended section");
    let mut cut = good.clone();
    // Corrupt the first compressed block (just past the first array's header).
    cut[text_end + 40] ^= 0xff;
    cut[text_end + 41] ^= 0xff;
    let lz4 = String::from_utf8_lossy(&good[..text_end])
        .replace("vtkZLibDataCompressor", "vtkLZ4DataCompressor")
        .into_bytes()
        .into_iter()
        .chain(good[text_end..].iter().copied())
        .collect::<Vec<u8>>();
    for (bytes, expect) in [(cut, "(appended)"), (lz4, "vtkLZ4DataCompressor")] {
        let p = dir.path().join("bad.vtu");
        std::fs::write(&p, bytes).unwrap();
        let e = read_vtu(&p).expect_err(expect).to_string();
        assert!(e.contains("bad.vtu") && e.contains(expect), "{e}");
    }
}
