//! `.vtu` writing and reading: exact round trips, refusal of bad data, files of other tools,
//! broken files.

use std::fs;
use std::path::Path;
use thinsheet::io::vtu::{read_vtu, write_vtu, Field, Location, VtuError};

/// A small sheet: a fan of triangles around a centre point, slightly buckled.
fn fan(n: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut points = vec![[0.0, 0.0, 0.1]];
    for i in 0..n {
        let t = std::f64::consts::TAU * i as f64 / n as f64;
        points.push([t.cos(), t.sin(), 0.01 * (3.0 * t).sin()]);
    }
    let tris = (0..n as u32).map(|i| [0, 1 + i, 1 + (i + 1) % n as u32]).collect();
    (points, tris)
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn roundtrip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.vtu");
    let (mut points, tris) = fan(17);
    // Awkward values: sub-normals, huge, negative zero, values with long decimal expansions.
    points[3] = [5e-324, -0.0, 1.7976931348623157e308];
    points[4] = [0.1 + 0.2, -1e-300, 123456789.123456789];
    let height: Vec<f64> = points.iter().map(|p| p[2] / std::f64::consts::PI).collect();
    let normals: Vec<f64> = points.iter().flat_map(|p| [p[0] / 3.0, -p[1], 1.0 / 7.0]).collect();
    let curvature: Vec<f64> = (0..tris.len()).map(|i| (i as f64).sqrt() * 1e-7 - 2.5).collect();
    let names = ["height <z> & \"co\"", "normal", "curvature"];
    write_vtu(
        &path,
        &points,
        &tris,
        &[Field::scalar(names[0], &height), Field::vector(names[1], &normals)],
        &[Field::new(names[2], 1, &curvature)],
    )
    .unwrap();
    assert_eq!(files_in(dir.path()), ["state.vtu"], "temporary file left behind");

    let data = read_vtu(&path).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(data.points.as_flattened()), bits(points.as_flattened()));
    assert_eq!(data.triangles, tris);
    assert_eq!(data.point_data.len(), 2);
    assert_eq!(data.point_data[0].0, names[0]);
    assert_eq!(data.point_data[0].1, 1);
    assert_eq!(bits(&data.point_data[0].2), bits(&height));
    assert_eq!(data.point_data[1].0, names[1]);
    assert_eq!(data.point_data[1].1, 3);
    assert_eq!(bits(&data.point_data[1].2), bits(&normals));
    let (c, v) = data.cell_field("curvature").unwrap();
    assert_eq!(c, 1);
    assert_eq!(bits(v), bits(&curvature));

    // Overwriting an existing file replaces it.
    write_vtu(&path, &points[..3], &tris[..1], &[], &[]).unwrap();
    let data = read_vtu(&path).unwrap();
    assert_eq!(data.points.len(), 3);
    assert_eq!(data.triangles, [tris[0]]);
    assert!(data.point_data.is_empty() && data.cell_data.is_empty());
    assert_eq!(files_in(dir.path()), ["state.vtu"]);
}

#[test]
fn empty_mesh_roundtrips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.vtu");
    write_vtu(&path, &[], &[], &[], &[]).unwrap();
    let data = read_vtu(&path).unwrap();
    assert!(data.points.is_empty() && data.triangles.is_empty());
}

#[test]
fn nan_is_rejected_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.vtu");
    let (points, tris) = fan(30);
    let mut curvature = vec![0.5; tris.len()];
    curvature[17] = f64::NAN;
    let err = write_vtu(&path, &points, &tris, &[], &[Field::scalar("curvature", &curvature)]).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("field `curvature` has a non-finite value at cell 17"), "{msg}");
    assert!(msg.contains("bad.vtu"), "{msg}");
    assert!(matches!(
        err,
        VtuError::NonFinite { ref field, location: Location::Cell, index: 17, .. }
            if field.as_deref() == Some("curvature")
    ));
    assert!(files_in(dir.path()).is_empty(), "something was written");

    // An infinite coordinate, and an infinite component of a vector point field.
    let mut bad_points = points.clone();
    bad_points[5][1] = f64::INFINITY;
    let err = write_vtu(&path, &bad_points, &tris, &[], &[]).unwrap_err();
    assert!(err.to_string().contains("at point 5"), "{err}");
    let mut v = vec![0.0; 3 * points.len()];
    v[3 * 8 + 2] = f64::NEG_INFINITY;
    let err = write_vtu(&path, &points, &tris, &[Field::vector("velocity", &v)], &[]).unwrap_err();
    assert!(err.to_string().contains("field `velocity` has a non-finite value at point 8"), "{err}");
    assert!(files_in(dir.path()).is_empty(), "something was written");

    // An existing good file is left untouched by a refused write.
    write_vtu(&path, &points, &tris, &[], &[]).unwrap();
    let before = fs::read(&path).unwrap();
    assert!(write_vtu(&path, &bad_points, &tris, &[], &[]).is_err());
    assert_eq!(fs::read(&path).unwrap(), before);
}

#[test]
fn inconsistent_input_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.vtu");
    let (points, tris) = fan(5);
    let short = vec![1.0; points.len() - 1];
    let ok = vec![1.0; points.len()];
    let cases: Vec<(&[[u32; 3]], Vec<Field>, &str)> = vec![
        (&tris, vec![Field::scalar("h", &short)], "values"),
        (&tris, vec![Field::new("h", 0, &[])], "0 components"),
        (&tris, vec![Field::scalar("", &ok)], "empty name"),
        (&tris, vec![Field::scalar("h", &ok), Field::scalar("h", &ok)], "twice"),
        (&[[0, 1, 99]], vec![], "point 99"),
    ];
    for (t, fields, expect) in cases {
        let err = write_vtu(&path, &points, t, &fields, &[]).unwrap_err();
        assert!(matches!(err, VtuError::InvalidInput { .. }), "{err}");
        assert!(err.to_string().contains(expect), "{err}");
    }
    assert!(files_in(dir.path()).is_empty());
}

/// What ParaView 5.x writes with "Data Mode: Ascii" (abridged): Float32 points with an
/// information key, Int64 connectivity, attributes in another order, odd line breaks.
const PARAVIEW_STYLE: &str = r#"<?xml version="1.0"?>
<!-- written by hand in the style of ParaView -->
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <UnstructuredGrid>
    <Piece NumberOfPoints="4"                   NumberOfCells="2"      >
      <PointData Scalars="height">
        <DataArray type="Float32" Name="height" format="ascii" RangeMin="0" RangeMax="0.5">
          0 0.5 0.25
          0.125
        </DataArray>
        <DataArray Name="label" type="String" format="ascii">
          97 0 98 0 99 0 100 0
        </DataArray>
        <DataArray type="Int32" Name="region" format="ascii" RangeMin="1" RangeMax="2">
          1 1 2 2
        </DataArray>
      </PointData>
      <CellData>
        <DataArray NumberOfComponents='3' format="ascii" Name="normal" type="Float64">
          0 0 1 0 0
          -1
        </DataArray>
      </CellData>
      <FieldData>
        <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">2.5</DataArray>
      </FieldData>
      <Points>
        <DataArray format="ascii" NumberOfComponents="3" type="Float32" Name="Points" RangeMin="0" RangeMax="1.4142135624">
          <InformationKey name="L2_NORM_RANGE" location="vtkDataArray" length="2">
            <Value index="0">
              0
            </Value>
            <Value index="1">
              1.4142135624
            </Value>
          </InformationKey>
          0 0 0 1 0 0
          1 1 0 0 1
          0
        </DataArray>
      </Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii" RangeMin="0" RangeMax="3">
          0 1 2 0 2 3
        </DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii" RangeMin="3" RangeMax="6">
          3 6
        </DataArray>
        <DataArray type="UInt8" Name="types" format="ascii" RangeMin="5" RangeMax="5">
          5 5
        </DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#;

#[test]
fn reads_paraview_style_ascii() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("paraview.vtu");
    fs::write(&path, PARAVIEW_STYLE).unwrap();
    let data = read_vtu(&path).unwrap();
    assert_eq!(data.points, [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]);
    assert_eq!(data.triangles, [[0, 1, 2], [0, 2, 3]]);
    // The String array is skipped.
    let names: Vec<&str> = data.point_data.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(names, ["height", "region"]);
    assert_eq!(data.point_field("height"), Some((1, &[0.0, 0.5, 0.25, 0.125][..])));
    assert_eq!(data.point_field("region"), Some((1, &[1.0, 1.0, 2.0, 2.0][..])));
    assert_eq!(data.cell_field("normal"), Some((3, &[0.0, 0.0, 1.0, 0.0, 0.0, -1.0][..])));

    // CRLF line endings and a byte order mark change nothing.
    let crlf = format!("\u{feff}{}", PARAVIEW_STYLE.replace('\n', "\r\n"));
    fs::write(&path, crlf).unwrap();
    assert_eq!(read_vtu(&path).unwrap(), data);
}

#[test]
fn two_pieces_are_concatenated() {
    let piece = |x: f64| {
        format!(
            r#"<Piece NumberOfPoints="3" NumberOfCells="1">
                 <CellData><DataArray type="Float64" Name="c" format="ascii">{x}</DataArray></CellData>
                 <Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">
                   {x} 0 0 1 0 0 0 1 0</DataArray></Points>
                 <Cells>
                   <DataArray type="Int32" Name="connectivity" format="ascii">0 1 2</DataArray>
                   <DataArray type="Int32" Name="offsets" format="ascii">3</DataArray>
                   <DataArray type="Int32" Name="types" format="ascii">5</DataArray>
                 </Cells>
               </Piece>"#
        )
    };
    let text = format!(
        "<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid>{}{}</UnstructuredGrid></VTKFile>",
        piece(0.5),
        piece(-0.5)
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.vtu");
    fs::write(&path, text).unwrap();
    let data = read_vtu(&path).unwrap();
    assert_eq!(data.points.len(), 6);
    assert_eq!(data.triangles, [[0, 1, 2], [3, 4, 5]]);
    assert_eq!(data.cell_field("c"), Some((1, &[0.5, -0.5][..])));
}

#[test]
fn broken_files_give_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.vtu");
    let (points, tris) = fan(12);
    let h: Vec<f64> = points.iter().map(|p| p[0]).collect();
    write_vtu(&path, &points, &tris, &[Field::scalar("h", &h)], &[]).unwrap();
    let good = fs::read(&path).unwrap();

    // Every truncation of a good file is refused with an error.
    for len in (0..good.len() - 1).step_by(7) {
        fs::write(&path, &good[..len]).unwrap();
        let err = read_vtu(&path).expect_err(&format!("truncated to {len} bytes was accepted"));
        assert!(err.to_string().contains("broken.vtu"), "{err}");
    }

    // Garbage of various kinds.
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut garbage = Vec::new();
    for _ in 0..4096 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        garbage.push(seed as u8);
    }
    let text = String::from_utf8(good.clone()).unwrap();
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (garbage, "UTF-8"),
        (b"hello world".to_vec(), "malformed"),
        (b"<VTKFile><UnstructuredGrid></VTKFile>".to_vec(), "malformed"),
        (b"<VTKFile type=\"PolyData\"><PolyData/></VTKFile>".to_vec(), "only UnstructuredGrid"),
        (text.replace("NumberOfPoints=\"13\"", "NumberOfPoints=\"14\"").into_bytes(), "NumberOfPoints"),
        (text.replace("<Points>", "<Pts>").replace("</Points>", "</Pts>").into_bytes(), "Points"),
        // ASCII numbers where base64 should be: damaged binary data, named as such.
        (text.replacen("format=\"ascii\"", "format=\"binary\"", 1).into_bytes(), "(binary)"),
        (text.replace(">\n          5 5 5", ">\n          9 5 5").into_bytes(), "only triangles"),
        (text.replace("0 1 2 0 2 3", "0 1 2 0 2 99").into_bytes(), "point 99"),
        (text.replacen("1 0", "1 zero", 1).into_bytes(), "not a number"),
    ];
    for (bytes, expect) in cases {
        fs::write(&path, &bytes).unwrap();
        let err = read_vtu(&path).expect_err(expect);
        assert!(err.to_string().contains(expect), "expected {expect:?} in: {err}");
    }

    // Appended raw data whose header promises more bytes than follow.
    let mut appended = b"<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"1\" NumberOfCells=\"0\"><Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/></Points></Piece></UnstructuredGrid><AppendedData encoding=\"raw\">_".to_vec();
    appended.extend_from_slice(&[0xff, 0xfe, 0x00, 0x80, 0x3f]);
    appended.extend_from_slice(b"</AppendedData></VTKFile>");
    fs::write(&path, &appended).unwrap();
    let err = read_vtu(&path).unwrap_err();
    assert!(err.to_string().contains("(appended)") && err.to_string().contains("promises"), "{err}");

    // A missing file names the path.
    let err = read_vtu(&dir.path().join("nope.vtu")).unwrap_err();
    assert!(matches!(err, VtuError::Io { .. }) && err.to_string().contains("nope.vtu"), "{err}");
}

#[test]
fn errors_implement_std_error() {
    fn takes(_: &dyn std::error::Error) {}
    let err = read_vtu(Path::new("/nonexistent/dir/x.vtu")).unwrap_err();
    takes(&err);
}

#[test]
fn a_state_with_a_non_finite_point_is_refused_by_name() {
    // A start state (`run --start`, `eval`) with a NaN or infinite coordinate would relax,
    // and write, NaN: refused with the file, the field and the point.
    let dir = tempfile::tempdir().unwrap();
    for (bad, what) in [("nan", "NaN"), ("inf", "infinite")] {
        let path = dir.path().join(format!("{what}.vtu"));
        fs::write(&path, PARAVIEW_STYLE.replace("          1 1 0 0 1\n", &format!("          1 1 0 0 {bad}\n")))
            .unwrap();
        let e = thinsheet::io::state::read_positions(&path, 4).unwrap_err();
        let want = format!("{}: field `Points`: point 3 is not finite", path.display());
        assert_eq!(e, want, "{what}");
    }
}

#[test]
fn a_state_with_an_unstable_mode_of_the_wrong_length_is_refused_not_written_without_it() {
    let text = "[lattice]\nkind = \"disk\"\nrings = 4\nside = 1.5\n[material]\nyoung = 1.0\npoisson = 0.3\n\
                thickness = 0.03\n[container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.1\n[initial]\nshape = \"cone\"\ndepth = 0.1\n";
    let s = thinsheet::scene::Scene::build(&thinsheet::config::SceneConfig::from_toml(text, "test").unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.vtu");
    let write = |mode: &[f64]| {
        thinsheet::io::state::write_state(&path, &s.lattice, &s.model, &s.initial, None, Some(mode), &Vec::new())
    };
    let short = vec![0.0; s.initial.len() - 3];
    match write(&short) {
        Err(VtuError::InvalidInput { message, .. }) => assert!(message.contains("unstable_mode"), "{message}"),
        other => panic!("expected InvalidInput, got {other:?}"),
    }
    assert!(!path.exists(), "nothing is written");
    write(&vec![0.0; s.initial.len()]).unwrap();
    assert!(read_vtu(&path).unwrap().point_field("unstable_mode").is_some());
}
