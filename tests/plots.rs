//! Charts and scatter maps: both files are written, the SVG carries the labels, the PNG is a
//! real PNG of the documented size, and bad data never panics.

use std::fs;
use std::path::{Path, PathBuf};
use thinsheet::analysis::plots::{viridis, write_chart, write_scatter_map, Chart, PlotError, Series, Style, SIZE};

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// Checks the two files and returns the SVG text and the decoded RGB(A) pixels.
fn check_outputs(paths: &[PathBuf], stem: &Path) -> (String, Vec<u8>) {
    let svg_path = PathBuf::from(format!("{}.svg", stem.display()));
    let png_path = PathBuf::from(format!("{}.png", stem.display()));
    assert_eq!(paths, [svg_path.clone(), png_path.clone()]);

    let svg = fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg"), "not an SVG: {}", &svg[..svg.len().min(80)]);
    assert!(svg.trim_end().ends_with("</svg>"));

    let bytes = fs::read(&png_path).unwrap();
    assert!(bytes.len() > 1000, "PNG is only {} bytes", bytes.len());
    assert_eq!(bytes[..8], PNG_SIGNATURE);
    let decoder = png::Decoder::new(std::io::Cursor::new(&bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!((info.width, info.height), SIZE);
    pixels.truncate(info.buffer_size());
    (svg, pixels)
}

/// Number of distinct colours in a decoded image (a blank image has one).
fn distinct_colours(pixels: &[u8]) -> usize {
    let mut seen: Vec<&[u8]> = pixels.chunks(3).collect();
    seen.sort_unstable();
    seen.dedup();
    seen.len()
}

fn sample_chart() -> Chart {
    let h: Vec<f64> = (0..25).map(|i| 1e-3 * 1.3f64.powi(i)).collect();
    Chart {
        title: "Energy of a d-cone".into(),
        x_label: "thickness h/R".into(),
        y_label: "energy E/(Y R³)".into(),
        log_x: true,
        log_y: true,
        series: vec![
            Series::new("bending", h.iter().map(|&t| (t, t.powi(3))).collect(), Style::Points),
            Series::new("fit ∝ h³", h.iter().map(|&t| (t, 1.1 * t.powi(3))).collect(), Style::Line),
            Series::new("stretching <s> & more", h.iter().map(|&t| (t, 0.1 * t * t)).collect(), Style::LinePoints),
        ],
    }
}

#[test]
fn chart_writes_svg_and_png_with_labels_and_legend() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("energy");
    let paths = write_chart(&sample_chart(), &stem).unwrap();
    let (svg, pixels) = check_outputs(&paths, &stem);
    for text in [
        "Energy of a d-cone",
        "thickness h/R",
        "energy E/(Y R³)",
        "bending",
        "fit ∝ h³",
        "stretching &lt;s&gt; &amp; more",
        "10⁻³",
    ] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    assert!(distinct_colours(&pixels) > 20, "the PNG looks blank");
}

#[test]
fn linear_chart_and_stem_with_dots() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("rim.step-0.5");
    let chart = Chart {
        series: (0..4)
            .map(|k| {
                let pts = (0..100)
                    .map(|i| {
                        let t = i as f64 * 0.063;
                        (t, (k as f64 + 1.0) * (2.0 * t).cos())
                    })
                    .collect();
                Series::new(format!("step {k}"), pts, Style::Line)
            })
            .collect(),
        ..Chart::new("Rim curvature", "azimuth θ", "curvature κR")
    };
    let paths = write_chart(&chart, &stem).unwrap();
    let (svg, _) = check_outputs(&paths, &stem);
    for text in ["azimuth θ", "curvature κR", "step 0", "step 3"] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
}

#[test]
fn empty_chart_says_no_data() {
    let dir = tempfile::tempdir().unwrap();
    for (i, chart) in [
        Chart::new("nothing yet", "x", "y"),
        Chart { series: vec![Series::new("empty", vec![], Style::Line)], ..Chart::new("t", "x", "y") },
        // Everything is skipped: non-finite, and non-positive on the log axis.
        Chart {
            log_y: true,
            series: vec![Series::new(
                "bad",
                vec![(1.0, 0.0), (2.0, -1.0), (f64::NAN, 1.0), (3.0, f64::INFINITY)],
                Style::LinePoints,
            )],
            ..Chart::new("t", "x", "y")
        },
    ]
    .into_iter()
    .enumerate()
    {
        let stem = dir.path().join(format!("empty{i}"));
        let paths = write_chart(&chart, &stem).unwrap();
        let (svg, _) = check_outputs(&paths, &stem);
        assert!(svg.contains("no data"), "chart {i} does not say no data");
    }
}

#[test]
fn bad_values_are_skipped_without_panic() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        // Extreme but finite values on every kind of axis.
        vec![(-f64::MAX, f64::MAX), (f64::MAX, -f64::MAX), (0.0, 0.0)],
        vec![(1e-300, 1e300), (1e300, 1e-300), (5e-324, 1.0)],
        // Every value the same, and spans lost in rounding.
        vec![(1.0, 1.0); 5],
        vec![(1.0, 1.0), (1.0 + f64::EPSILON, 1.0 + f64::EPSILON)],
        vec![(0.0, 1e-320), (1e-320, 0.0)],
        // Mixed garbage.
        vec![(f64::NAN, f64::NAN), (f64::INFINITY, 1.0), (2.0, f64::NEG_INFINITY), (3.0, 4.0)],
    ];
    for (i, pts) in cases.into_iter().enumerate() {
        for (log_x, log_y) in [(false, false), (true, false), (false, true), (true, true)] {
            let chart = Chart {
                log_x,
                log_y,
                series: vec![
                    Series::new("points", pts.clone(), Style::Points),
                    Series::new("line", pts.clone(), Style::LinePoints),
                    Series::new("", pts.clone(), Style::Line),
                ],
                ..Chart::new(format!("case {i}"), "x", "y")
            };
            let stem = dir.path().join(format!("bad{i}-{log_x}-{log_y}"));
            let paths = write_chart(&chart, &stem).unwrap_or_else(|e| panic!("case {i} log {log_x}/{log_y}: {e}"));
            check_outputs(&paths, &stem);
        }
    }
}

#[test]
fn missing_directory_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("no/such/dir/chart");
    let err = write_chart(&sample_chart(), &stem).unwrap_err();
    assert!(matches!(err, PlotError::Draw { .. }), "{err:?}");
    assert!(err.to_string().contains("no/such/dir/chart"), "{err}");
    let _: &dyn std::error::Error = &err;
}

/// A hexagonal patch of a sheet: top view coordinates and a height.
fn sheet() -> (Vec<(f64, f64)>, Vec<f64>) {
    let mut pts = Vec::new();
    let mut z = Vec::new();
    let n = 30;
    for i in -n..=n {
        for j in -n..=n {
            let x = (i as f64 + 0.5 * (j % 2) as f64) / n as f64;
            let y = j as f64 * 0.866 / n as f64;
            if x * x + y * y <= 1.0 {
                pts.push((x, y));
                z.push(-0.2 * (x * x - y * y));
            }
        }
    }
    (pts, z)
}

#[test]
fn scatter_map_writes_both_files_with_colour_bar() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("top");
    let (pts, z) = sheet();
    let paths = write_scatter_map("d-cone top view", "x/R", "y/R", &pts, &z, "height z/R", &stem).unwrap();
    let (svg, pixels) = check_outputs(&paths, &stem);
    for text in ["d-cone top view", "x/R", "y/R", "height z/R"] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    // The colour bar holds both ends of viridis.
    let has = |c: [u8; 3]| pixels.chunks(3).any(|p| p == c);
    assert!(has(viridis(0.0)) || has(viridis(0.002)), "no dark end of the colour map");
    assert!(has(viridis(1.0)) || has(viridis(0.998)), "no bright end of the colour map");

    // A side view with a NaN value and a constant field.
    let side: Vec<(f64, f64)> = pts.iter().zip(&z).map(|(p, z)| (p.0, *z)).collect();
    let mut flat = vec![0.5; z.len()];
    flat[3] = f64::NAN;
    let stem = dir.path().join("side");
    let paths = write_scatter_map("", "x/R", "z/R", &side, &flat, "c", &stem).unwrap();
    check_outputs(&paths, &stem);
}

#[test]
fn scatter_map_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("bad");
    let err = write_scatter_map("t", "x", "y", &[(0.0, 0.0)], &[], "v", &stem).unwrap_err();
    assert!(matches!(err, PlotError::InvalidInput { .. }), "{err:?}");
    assert!(!dir.path().join("bad.svg").exists());

    let stem = dir.path().join("none");
    let paths =
        write_scatter_map("t", "x", "y", &[(f64::NAN, 0.0), (0.0, f64::INFINITY)], &[1.0, 2.0], "v", &stem).unwrap();
    let (svg, _) = check_outputs(&paths, &stem);
    assert!(svg.contains("no data"));
    let paths = write_scatter_map("t", "x", "y", &[], &[], "v", &stem).unwrap();
    check_outputs(&paths, &stem);
}
