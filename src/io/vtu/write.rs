//! Writing `.vtu` files: ASCII data in shortest round-trip notation, atomically.

use super::{Field, Location, VtuError, VTK_TRIANGLE};
use std::borrow::Cow;
use std::fmt::Write as _;
use std::path::Path;

/// Writes a triangle mesh with point and cell fields to `path` as an ASCII VTK XML
/// UnstructuredGrid.
///
/// `point_data` fields hold `points.len() × components` values, `cell_data` fields
/// `triangles.len() × components`. Floats are written in shortest round-trip form, so
/// [`super::read_vtu`] returns them bit for bit (`-0.0` included).
///
/// The file is replaced atomically: the content goes to a temporary file in the same
/// directory, which is fsynced and renamed over `path`; readers see the old file or the new
/// one, never a mixture. All input is checked first, and nothing is written when
/// * a coordinate or field value is NaN or infinite ([`VtuError::NonFinite`], naming the field
///   and the point/cell index),
/// * a field has the wrong length, zero components, an empty, duplicate or control-character
///   name, or a triangle refers to a missing point ([`VtuError::InvalidInput`]).
pub fn write_vtu(
    path: &Path,
    points: &[[f64; 3]],
    triangles: &[[u32; 3]],
    point_data: &[Field],
    cell_data: &[Field],
) -> Result<(), VtuError> {
    let grid = Grid { points, triangles, point_data, cell_data };
    validate(path, grid)?;
    let xml = render(grid);
    crate::io::atomic::write_atomic(path, xml.as_bytes()).map_err(|source| VtuError::Io {
        path: path.to_path_buf(),
        action: "cannot be written".to_string(),
        source,
    })
}

/// The parts of one UnstructuredGrid piece.
#[derive(Clone, Copy)]
struct Grid<'a> {
    points: &'a [[f64; 3]],
    triangles: &'a [[u32; 3]],
    point_data: &'a [Field<'a>],
    cell_data: &'a [Field<'a>],
}

fn validate(path: &Path, grid: Grid) -> Result<(), VtuError> {
    let Grid { points, triangles, point_data, cell_data } = grid;
    let invalid = |message: String| VtuError::InvalidInput { path: path.to_path_buf(), message };
    for (index, p) in points.iter().enumerate() {
        if let Some(component) = p.iter().position(|v| !v.is_finite()) {
            return Err(VtuError::NonFinite {
                path: path.to_path_buf(),
                field: None,
                location: Location::Point,
                index,
                component,
                components: 3,
                value: p[component],
            });
        }
    }
    let n_points = points.len();
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(&v) = tri.iter().find(|&&v| v as usize >= n_points) {
            return Err(invalid(format!("triangle {t} refers to point {v} but there are only {n_points} points")));
        }
    }
    for (fields, location, n) in [(point_data, Location::Point, n_points), (cell_data, Location::Cell, triangles.len())]
    {
        for (i, field) in fields.iter().enumerate() {
            let section = match location {
                Location::Point => "point data",
                Location::Cell => "cell data",
            };
            if field.name.is_empty() {
                return Err(invalid(format!("{section} field #{i} has an empty name")));
            }
            if field.name.chars().any(char::is_control) {
                return Err(invalid(format!("{section} field {:?} has a control character in its name", field.name)));
            }
            if fields[..i].iter().any(|f| f.name == field.name) {
                return Err(invalid(format!("{section} field `{}` appears twice", field.name)));
            }
            if field.components == 0 {
                return Err(invalid(format!("field `{}` has 0 components", field.name)));
            }
            let expected = n.checked_mul(field.components);
            if expected != Some(field.data.len()) {
                return Err(invalid(format!(
                    "field `{}` has {} values but {n} {location}s × {} components need {}",
                    field.name,
                    field.data.len(),
                    field.components,
                    expected.map_or("more than usize::MAX".to_string(), |e| e.to_string()),
                )));
            }
            if let Some(k) = field.data.iter().position(|v| !v.is_finite()) {
                return Err(VtuError::NonFinite {
                    path: path.to_path_buf(),
                    field: Some(field.name.to_string()),
                    location,
                    index: k / field.components,
                    component: k % field.components,
                    components: field.components,
                    value: field.data[k],
                });
            }
        }
    }
    Ok(())
}

/// Appends `v` in a form that parses back to the same bits: plain decimals for ordinary
/// magnitudes, exponent notation for very small or large ones.
fn push_f64(out: &mut String, v: f64) {
    let a = v.abs();
    // `write!` into a String cannot fail.
    if a == 0.0 || (1e-4..1e15).contains(&a) {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

fn xml_escape(s: &str) -> Cow<'_, str> {
    if !s.contains(['&', '<', '>', '"', '\'']) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

fn push_float_array(out: &mut String, name: &str, components: usize, data: &[f64]) {
    let _ = writeln!(
        out,
        "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"{components}\" format=\"ascii\">",
        xml_escape(name)
    );
    // One tuple per line for vectors, a few scalars per line otherwise.
    let per_line = if components > 1 { components } else { 6 };
    for line in data.chunks(per_line) {
        out.push_str("          ");
        for (i, &v) in line.iter().enumerate() {
            if i > 0 {
                out.push(' ');
            }
            push_f64(out, v);
        }
        out.push('\n');
    }
    out.push_str("        </DataArray>\n");
}

fn push_int_array(out: &mut String, ty: &str, name: &str, values: impl Iterator<Item = u64>) {
    let _ = writeln!(out, "        <DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">");
    let mut in_line = 0;
    for v in values {
        if in_line == 0 {
            out.push_str("          ");
        } else {
            out.push(' ');
        }
        let _ = write!(out, "{v}");
        in_line += 1;
        if in_line == 12 {
            out.push('\n');
            in_line = 0;
        }
    }
    if in_line > 0 {
        out.push('\n');
    }
    out.push_str("        </DataArray>\n");
}

fn render(grid: Grid) -> String {
    let Grid { points, triangles, point_data, cell_data } = grid;
    let mut out = String::with_capacity(64 * (points.len() + triangles.len()) + 1024);
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n",
    );
    out.push_str("  <UnstructuredGrid>\n");
    let _ = writeln!(out, "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">", points.len(), triangles.len());
    for (tag, fields) in [("PointData", point_data), ("CellData", cell_data)] {
        if fields.is_empty() {
            continue;
        }
        let _ = writeln!(out, "      <{tag}>");
        for f in fields {
            push_float_array(&mut out, f.name, f.components, f.data);
        }
        let _ = writeln!(out, "      </{tag}>");
    }
    out.push_str("      <Points>\n");
    push_float_array(&mut out, "Points", 3, points.as_flattened());
    out.push_str("      </Points>\n");
    out.push_str("      <Cells>\n");
    push_int_array(&mut out, "Int64", "connectivity", triangles.as_flattened().iter().map(|&v| u64::from(v)));
    push_int_array(&mut out, "Int64", "offsets", (1..=triangles.len() as u64).map(|i| 3 * i));
    push_int_array(&mut out, "UInt8", "types", std::iter::repeat_n(u64::from(VTK_TRIANGLE), triangles.len()));
    out.push_str("      </Cells>\n");
    out.push_str("    </Piece>\n");
    out.push_str("  </UnstructuredGrid>\n");
    out.push_str("</VTKFile>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_format_round_trips() {
        for v in [0.0, -0.0, 1.0, 0.1, 1e-300, 5e-324, -1.7976931348623157e308, 123456.789, 1e15, 1e-4] {
            let mut s = String::new();
            push_f64(&mut s, v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
    }
}
