//! VTK XML UnstructuredGrid (`.vtu`) files of triangulated sheets, ASCII data mode.
//!
//! [`write_vtu`] writes a triangle mesh with per-point and per-cell fields in the format that
//! ParaView, VisIt and the VTK readers open directly. Every float is written in Rust's shortest
//! round-trip notation, so [`read_vtu`] gives back the very same `f64` bits. Files are written
//! atomically (temporary file in the same directory, fsync, rename), so a reader never sees a
//! half-written state, and non-finite values are refused before anything touches the disk.
//!
//! [`read_vtu`] reads those files and the ASCII `.vtu` files of other tools (ParaView's "ascii"
//! data mode, VTK's `vtkXMLUnstructuredGridWriter` with `SetDataModeToAscii`): attributes in
//! any order, any white space, comments, `<InformationKey>` children, `Float32`/`Float64`
//! coordinates and any integer type for `connectivity`/`offsets`/`types`. Binary and appended
//! data modes are refused with an explanation. Only triangle cells (VTK type 5) are accepted,
//! since that is what the sheet model is made of.
//!
//! The XML is read by the small scanner at the end of this file rather than an XML crate: VTK
//! XML uses a tiny subset of XML (elements, attributes, character data, comments, an XML
//! declaration), the scanner borrows the numeric text straight from the file buffer without
//! copying, and it keeps the dependency list short.

use std::borrow::Cow;
use std::fmt::Write as _;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// VTK cell type number of a linear triangle (`VTK_TRIANGLE`).
pub const VTK_TRIANGLE: u8 = 5;

/// Deepest element nesting [`read_vtu`] accepts; VTK files nest about 6 levels.
const MAX_DEPTH: usize = 64;

/// One named data array attached to the points or to the cells of a mesh.
///
/// `data` holds `n × components` values, tuple after tuple (`x0 y0 z0 x1 y1 z1 …` for a
/// 3-component vector), where `n` is the number of points (point data) or of triangles
/// (cell data). ParaView shows 1-component fields as scalars and 3-component ones as vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field<'a> {
    /// Array name shown by ParaView; non-empty, unique within its point or cell section.
    pub name: &'a str,
    /// Number of components per tuple (1 for a scalar, 3 for a vector); at least 1.
    pub components: usize,
    /// The values, `n × components` of them.
    pub data: &'a [f64],
}

impl<'a> Field<'a> {
    /// A field of `components` values per point or cell.
    pub fn new(name: &'a str, components: usize, data: &'a [f64]) -> Self {
        Self { name, components, data }
    }

    /// A scalar field: one value per point or cell.
    pub fn scalar(name: &'a str, data: &'a [f64]) -> Self {
        Self::new(name, 1, data)
    }

    /// A 3-vector field: `x y z` per point or cell.
    pub fn vector(name: &'a str, data: &'a [f64]) -> Self {
        Self::new(name, 3, data)
    }
}

/// A named array as read back from a file: `(name, components, values)`, with
/// `values.len() == n × components`.
pub type FieldData = (String, usize, Vec<f64>);

/// The content of a `.vtu` file as returned by [`read_vtu`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VtuData {
    /// Point coordinates.
    pub points: Vec<[f64; 3]>,
    /// Triangles as indices into `points`, in file order.
    pub triangles: Vec<[u32; 3]>,
    /// Point data arrays in file order: `(name, components, values)`.
    pub point_data: Vec<FieldData>,
    /// Cell data arrays in file order: `(name, components, values)`.
    pub cell_data: Vec<FieldData>,
}

impl VtuData {
    /// The point data array called `name`: `(components, values)`.
    pub fn point_field(&self, name: &str) -> Option<(usize, &[f64])> {
        find_field(&self.point_data, name)
    }

    /// The cell data array called `name`: `(components, values)`.
    pub fn cell_field(&self, name: &str) -> Option<(usize, &[f64])> {
        find_field(&self.cell_data, name)
    }
}

fn find_field<'a>(fields: &'a [FieldData], name: &str) -> Option<(usize, &'a [f64])> {
    fields.iter().find(|(n, _, _)| n == name).map(|(_, c, v)| (*c, v.as_slice()))
}

/// Whether a bad value sits on a point or on a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// A mesh point (point coordinates or point data).
    Point,
    /// A triangle (cell data).
    Cell,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Location::Point => "point",
            Location::Cell => "cell",
        })
    }
}

/// Everything that can go wrong reading or writing a `.vtu` file. Each variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VtuError {
    /// The operating system refused to read, write, sync or rename.
    #[error("{}: {action}: {source}", path.display())]
    Io {
        /// The file (for a failed write: the target, not the temporary file).
        path: PathBuf,
        /// What was being done, e.g. "cannot create temporary file".
        action: String,
        /// The operating system's error.
        source: io::Error,
    },
    /// A point coordinate or a field value is NaN or infinite; nothing was written.
    #[error("cannot write {}: {}", path.display(), non_finite_message(field.as_deref(), *location, *index, *component, *components, *value))]
    NonFinite {
        /// The file that was not written.
        path: PathBuf,
        /// The field name, or `None` for the point coordinates.
        field: Option<String>,
        location: Location,
        /// Point or cell index.
        index: usize,
        /// Component within the tuple (0-based).
        component: usize,
        /// Number of components of the array.
        components: usize,
        /// The offending value.
        value: f64,
    },
    /// The arguments of [`write_vtu`] are inconsistent (wrong lengths, bad index, bad name).
    #[error("cannot write {}: {message}", path.display())]
    InvalidInput {
        /// The file that was not written.
        path: PathBuf,
        /// What is inconsistent.
        message: String,
    },
    /// The file is not well-formed XML (or not UTF-8).
    #[error("{}: malformed XML at line {line}: {message}", path.display())]
    Malformed {
        /// The file read.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The XML is fine but is not a valid unstructured grid (missing Points, wrong counts, …).
    #[error("{}: invalid .vtu{}: {message}", path.display(), line.map(|l| format!(" at line {l}")).unwrap_or_default())]
    Invalid {
        /// The file read.
        path: PathBuf,
        /// 1-based line of the problem, where known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// A valid VTK file that this reader does not handle (binary data, other cell types, …).
    #[error("{}: unsupported .vtu{}: {message}", path.display(), line.map(|l| format!(" at line {l}")).unwrap_or_default())]
    Unsupported {
        /// The file read.
        path: PathBuf,
        /// 1-based line of the problem, where known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
}

fn non_finite_message(
    field: Option<&str>,
    location: Location,
    index: usize,
    component: usize,
    components: usize,
    value: f64,
) -> String {
    let what = match field {
        Some(f) => format!("field `{f}` has"),
        None => "the point coordinates have".to_string(),
    };
    let which = if components > 1 { format!("component {component}: ") } else { String::new() };
    format!("{what} a non-finite value at {location} {index} ({which}{value})")
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

/// Writes a triangle mesh with point and cell fields to `path` as an ASCII VTK XML
/// UnstructuredGrid.
///
/// `point_data` fields hold `points.len() × components` values, `cell_data` fields
/// `triangles.len() × components`. Floats are written in shortest round-trip form, so
/// [`read_vtu`] returns them bit for bit (`-0.0` included).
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
    validate(path, points, triangles, point_data, cell_data)?;
    let xml = render(points, triangles, point_data, cell_data);
    write_atomically(path, xml.as_bytes())
}

fn validate(
    path: &Path,
    points: &[[f64; 3]],
    triangles: &[[u32; 3]],
    point_data: &[Field],
    cell_data: &[Field],
) -> Result<(), VtuError> {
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

fn render(points: &[[f64; 3]], triangles: &[[u32; 3]], point_data: &[Field], cell_data: &[Field]) -> String {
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

/// Writes `bytes` to a fresh temporary file next to `path`, fsyncs it, renames it over `path`
/// and (on Unix) fsyncs the directory. The temporary file is removed on failure.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), VtuError> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let io_err =
        |action: &str, source: io::Error| VtuError::Io { path: path.to_path_buf(), action: action.to_string(), source };
    let file_name = path
        .file_name()
        .ok_or_else(|| VtuError::InvalidInput {
            path: path.to_path_buf(),
            message: "the path has no file name".to_string(),
        })?
        .to_string_lossy()
        .into_owned();
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (tmp, file) = loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{file_name}.{}.{n}.tmp", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io_err("cannot create temporary file", e)),
        }
    };
    let result = (|| -> Result<(), VtuError> {
        let mut w = BufWriter::new(file);
        w.write_all(bytes).map_err(|e| io_err("cannot write temporary file", e))?;
        let file = w.into_inner().map_err(|e| io_err("cannot write temporary file", e.into_error()))?;
        file.sync_all().map_err(|e| io_err("cannot sync temporary file", e))?;
        drop(file);
        fs::rename(&tmp, path).map_err(|e| io_err("cannot rename temporary file over it", e))
    })();
    match result {
        Ok(()) => {
            // Make the rename itself durable; directories cannot be opened for this everywhere,
            // and the data is already safe, so failures here are not reported.
            #[cfg(unix)]
            if let Ok(d) = File::open(&dir) {
                let _ = d.sync_all();
            }
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

/// Reads an ASCII VTK XML UnstructuredGrid made only of triangles.
///
/// Accepts the files of [`write_vtu`] and typical ASCII `.vtu` files of other tools: any
/// attribute order and white space, comments, `<InformationKey>` children, `Float32` or
/// `Float64` coordinates (Float32 text is parsed as `f64`), integer arrays of any VTK integer
/// type for `connectivity`/`offsets`/`types` and for fields (converted to `f64`), several
/// `<Piece>`s (concatenated). `String` arrays in point or cell data are skipped; `<FieldData>`
/// is ignored. Non-finite values in fields are returned as they are.
///
/// Errors ([`VtuError`], always naming the file): unreadable file, malformed XML, missing
/// `Points`/`Cells` arrays, counts that disagree with `NumberOfPoints`/`NumberOfCells`,
/// indices out of range, cells that are not triangles (VTK type 5), binary or appended data.
pub fn read_vtu(path: &Path) -> Result<VtuData, VtuError> {
    let bytes = fs::read(path).map_err(|source| VtuError::Io {
        path: path.to_path_buf(),
        action: "cannot read file".to_string(),
        source,
    })?;
    parse_vtu(path, &bytes)
}

/// Parses the bytes of a `.vtu` file; `path` is only used in error messages.
fn parse_vtu(path: &Path, bytes: &[u8]) -> Result<VtuData, VtuError> {
    // Appended data (raw or base64, VTK's default mode) can hold any bytes, '<' included, so
    // it is recognised before the XML is scanned.
    if let Some(at) = find(bytes, b"<AppendedData") {
        return Err(VtuError::Unsupported {
            path: path.to_path_buf(),
            line: Some(1 + bytes[..at].iter().filter(|&&b| b == b'\n').count()),
            message: UNSUPPORTED_MODE.to_string(),
        });
    }
    let text = std::str::from_utf8(bytes).map_err(|e| VtuError::Malformed {
        path: path.to_path_buf(),
        line: 1 + bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count(),
        message: "the file is not UTF-8 text".to_string(),
    })?;
    let root = xml::parse(text).map_err(|e| VtuError::Malformed {
        path: path.to_path_buf(),
        line: line_of(text, e.pos),
        message: e.message,
    })?;
    Reader { path, text }.grid(&root)
}

const UNSUPPORTED_MODE: &str = "only ascii .vtu is supported; save with data mode ASCII in ParaView";

/// Offset of the first occurrence of `needle` in `haystack`.
fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// 1-based line number of byte offset `pos`.
fn line_of(text: &str, pos: usize) -> usize {
    1 + text.as_bytes()[..pos.min(text.len())].iter().filter(|&&b| b == b'\n').count()
}

/// A parsed `<DataArray>`: numbers as `f64` (integers up to 2^53 are exact).
struct Array {
    name: String,
    components: usize,
    values: Vec<f64>,
    pos: usize,
}

struct Reader<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Reader<'_> {
    fn invalid(&self, pos: Option<usize>, message: impl Into<String>) -> VtuError {
        VtuError::Invalid {
            path: self.path.to_path_buf(),
            line: pos.map(|p| line_of(self.text, p)),
            message: message.into(),
        }
    }

    fn unsupported(&self, pos: Option<usize>, message: impl Into<String>) -> VtuError {
        VtuError::Unsupported {
            path: self.path.to_path_buf(),
            line: pos.map(|p| line_of(self.text, p)),
            message: message.into(),
        }
    }

    fn grid(&self, root: &xml::Element) -> Result<VtuData, VtuError> {
        if root.name != "VTKFile" {
            return Err(
                self.invalid(Some(root.pos), format!("the root element is <{}>, expected <VTKFile>", root.name))
            );
        }
        match root.attr("type") {
            Some("UnstructuredGrid") | None => {}
            Some(other) => {
                return Err(self.unsupported(
                    Some(root.pos),
                    format!("VTKFile type is \"{other}\"; only UnstructuredGrid (.vtu) is supported"),
                ))
            }
        }
        let grid = root
            .child("UnstructuredGrid")
            .ok_or_else(|| self.invalid(Some(root.pos), "no <UnstructuredGrid> element"))?;
        let mut data = VtuData::default();
        let mut pieces = 0;
        for piece in grid.children_named("Piece") {
            self.piece(piece, &mut data, pieces == 0)?;
            pieces += 1;
        }
        if pieces == 0 {
            return Err(self.invalid(Some(grid.pos), "<UnstructuredGrid> has no <Piece>"));
        }
        Ok(data)
    }

    /// Appends one `<Piece>` to `data`; the first piece defines the field list.
    fn piece(&self, piece: &xml::Element, data: &mut VtuData, first: bool) -> Result<(), VtuError> {
        let n_points = self.count_attr(piece, "NumberOfPoints")?;
        let n_cells = self.count_attr(piece, "NumberOfCells")?;
        let base = data.points.len();

        // Points.
        let points = piece.child("Points");
        match points.and_then(|p| p.children_named("DataArray").next()) {
            Some(el) => {
                let mut arr = self.array(el)?;
                if el.attr("NumberOfComponents").is_none() && arr.values.len() == 3 * n_points {
                    arr.components = 3;
                }
                if arr.components != 3 {
                    return Err(self.invalid(
                        Some(arr.pos),
                        format!("the Points array has {} components, expected 3", arr.components),
                    ));
                }
                self.check_len(&arr, n_points, "NumberOfPoints")?;
                data.points.extend(arr.values.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
            }
            None if n_points == 0 => {}
            None => {
                return Err(
                    self.invalid(Some(points.map_or(piece.pos, |p| p.pos)), "the <Piece> has no <Points> DataArray")
                )
            }
        }

        // Cells.
        let cells = piece.child("Cells");
        let find =
            |name: &str| cells.and_then(|c| c.children_named("DataArray").find(|a| a.attr("Name") == Some(name)));
        let (conn, offsets, types) = (find("connectivity"), find("offsets"), find("types"));
        if n_cells > 0 || conn.is_some() {
            let missing = |what: &str| {
                self.invalid(Some(cells.map_or(piece.pos, |c| c.pos)), format!("<Cells> has no \"{what}\" DataArray"))
            };
            let conn = self.array(conn.ok_or_else(|| missing("connectivity"))?)?;
            let offsets = self.array(offsets.ok_or_else(|| missing("offsets"))?)?;
            let types = self.array(types.ok_or_else(|| missing("types"))?)?;
            self.check_len(&offsets, n_cells, "NumberOfCells")?;
            self.check_len(&types, n_cells, "NumberOfCells")?;
            let mut start = 0usize;
            for (c, (&end, &ty)) in offsets.values.iter().zip(&types.values).enumerate() {
                if ty != f64::from(VTK_TRIANGLE) {
                    return Err(self.unsupported(
                        Some(types.pos),
                        format!(
                            "cell {c} has VTK type {ty} ({}); only triangles (type 5) are supported",
                            cell_type_name(ty)
                        ),
                    ));
                }
                let end = self.index(&offsets, end, conn.values.len())?;
                if end != start + 3 {
                    return Err(self.invalid(
                        Some(offsets.pos),
                        format!(
                            "triangle {c} has {} nodes (offsets {start}..{end}), expected 3",
                            end as i64 - start as i64
                        ),
                    ));
                }
                let mut tri = [0u32; 3];
                for (k, t) in tri.iter_mut().enumerate() {
                    let local = self.index(&conn, conn.values[start + k], usize::MAX)?;
                    if local >= n_points {
                        return Err(self.invalid(
                            Some(conn.pos),
                            format!("triangle {c} refers to point {local} but there are {n_points} points"),
                        ));
                    }
                    *t = u32::try_from(base + local)
                        .map_err(|_| self.unsupported(Some(conn.pos), "more than 2^32 points are not supported"))?;
                }
                data.triangles.push(tri);
                start = end;
            }
            if start != conn.values.len() {
                return Err(self.invalid(
                    Some(conn.pos),
                    format!("connectivity has {} entries but the offsets end at {start}", conn.values.len()),
                ));
            }
        }

        // Point and cell data.
        for (tag, n, out) in [("PointData", n_points, &mut data.point_data), ("CellData", n_cells, &mut data.cell_data)]
        {
            let mut arrays = Vec::new();
            if let Some(section) = piece.child(tag) {
                for (i, el) in section.children_named("DataArray").enumerate() {
                    if el.attr("type") == Some("String") {
                        continue;
                    }
                    let mut arr = self.array(el)?;
                    if arr.name.is_empty() {
                        arr.name = format!("array{i}");
                    }
                    self.check_len(&arr, n, if tag == "PointData" { "NumberOfPoints" } else { "NumberOfCells" })?;
                    arrays.push(arr);
                }
            }
            if first {
                out.extend(arrays.into_iter().map(|a| (a.name, a.components, a.values)));
            } else {
                if arrays.len() != out.len()
                    || arrays.iter().zip(out.iter()).any(|(a, o)| a.name != o.0 || a.components != o.1)
                {
                    return Err(self.unsupported(
                        Some(piece.pos),
                        format!("this <Piece> has different {tag} arrays than the first piece"),
                    ));
                }
                for (a, o) in arrays.into_iter().zip(out.iter_mut()) {
                    o.2.extend(a.values);
                }
            }
        }
        Ok(())
    }

    /// Converts an index-valued array entry to `usize`, requiring `0 <= v <= max`.
    fn index(&self, arr: &Array, v: f64, max: usize) -> Result<usize, VtuError> {
        if v >= 0.0 && v.fract() == 0.0 && v <= max as f64 {
            Ok(v as usize)
        } else {
            let expected = if max == usize::MAX {
                "a non-negative integer".to_string()
            } else {
                format!("an integer in 0..={max}")
            };
            Err(self.invalid(Some(arr.pos), format!("\"{}\" holds {v}, expected {expected}", arr.name)))
        }
    }

    fn check_len(&self, arr: &Array, n: usize, count_name: &str) -> Result<(), VtuError> {
        if Some(arr.values.len()) == n.checked_mul(arr.components) {
            Ok(())
        } else {
            Err(self.invalid(
                Some(arr.pos),
                format!(
                    "DataArray \"{}\" has {} values, but {count_name}={n} × {} components needs {}",
                    arr.name,
                    arr.values.len(),
                    arr.components,
                    n.saturating_mul(arr.components)
                ),
            ))
        }
    }

    fn count_attr(&self, el: &xml::Element, name: &str) -> Result<usize, VtuError> {
        let v = el
            .attr(name)
            .ok_or_else(|| self.invalid(Some(el.pos), format!("<{}> has no {name} attribute", el.name)))?;
        v.trim()
            .parse()
            .map_err(|_| self.invalid(Some(el.pos), format!("{name}=\"{v}\" is not a non-negative integer")))
    }

    /// Parses the numbers of a `<DataArray>` (its own text, not that of child elements).
    fn array(&self, el: &xml::Element) -> Result<Array, VtuError> {
        let name = el.attr("Name").unwrap_or("").to_string();
        let format = el.attr("format").unwrap_or("ascii");
        if format != "ascii" {
            return Err(self.unsupported(
                Some(el.pos),
                format!("DataArray \"{name}\" has format=\"{format}\"; {UNSUPPORTED_MODE}"),
            ));
        }
        let components = match el.attr("NumberOfComponents") {
            None => 1,
            Some(s) => match s.trim().parse::<usize>() {
                Ok(c) if c > 0 => c,
                _ => {
                    return Err(
                        self.invalid(Some(el.pos), format!("DataArray \"{name}\" has NumberOfComponents=\"{s}\""))
                    )
                }
            },
        };
        let ty = el.attr("type").unwrap_or("Float64");
        let is_float = matches!(ty, "Float32" | "Float64");
        let is_int = matches!(
            ty,
            "Int8"
                | "Int16"
                | "Int32"
                | "Int64"
                | "UInt8"
                | "UInt16"
                | "UInt32"
                | "UInt64"
                | "Char"
                | "UnsignedChar"
                | "Short"
                | "UnsignedShort"
                | "Int"
                | "UnsignedInt"
                | "Long"
                | "UnsignedLong"
                | "IdType"
        );
        if !is_float && !is_int {
            return Err(self.unsupported(
                Some(el.pos),
                format!("DataArray \"{name}\" has type=\"{ty}\", which is not a number type"),
            ));
        }
        let mut values = Vec::new();
        for chunk in &el.text {
            for tok in chunk.split_ascii_whitespace() {
                let v = if is_float {
                    tok.parse::<f64>().ok()
                } else {
                    tok.parse::<i64>().map(|i| i as f64).or_else(|_| tok.parse::<u64>().map(|u| u as f64)).ok()
                };
                match v {
                    Some(v) => values.push(v),
                    None => {
                        let pos = tok.as_ptr() as usize - self.text.as_ptr() as usize;
                        return Err(self.invalid(
                            Some(pos),
                            format!(
                                "DataArray \"{name}\" ({ty}) holds \"{}\", which is not a number",
                                tok.chars().take(40).collect::<String>()
                            ),
                        ));
                    }
                }
            }
        }
        Ok(Array { name, components, values, pos: el.pos })
    }
}

fn cell_type_name(ty: f64) -> &'static str {
    match ty as i64 {
        1 => "vertex",
        3 => "line",
        4 => "polyline",
        6 => "triangle strip",
        7 => "polygon",
        9 => "quad",
        10 => "tetrahedron",
        12 => "hexahedron",
        13 => "wedge",
        14 => "pyramid",
        22 => "quadratic triangle",
        _ => "not a triangle",
    }
}

/// A minimal non-validating XML scanner for the subset that VTK writes: elements,
/// attributes, character data, CDATA, comments, processing instructions and a DOCTYPE.
/// Entities are decoded in attribute values only (numeric text never contains them).
mod xml {
    use std::borrow::Cow;

    /// An element with its attributes, child elements and own character data.
    #[derive(Debug, Default)]
    pub struct Element<'a> {
        pub name: &'a str,
        pub attrs: Vec<(&'a str, Cow<'a, str>)>,
        pub children: Vec<Element<'a>>,
        /// The element's own text segments (not those of its children), borrowed from the file.
        pub text: Vec<&'a str>,
        /// Byte offset of the `<` of the start tag.
        pub pos: usize,
    }

    impl<'a> Element<'a> {
        pub fn attr(&self, name: &str) -> Option<&str> {
            self.attrs.iter().find(|(k, _)| *k == name).map(|(_, v)| v.as_ref())
        }

        pub fn child(&self, name: &str) -> Option<&Element<'a>> {
            self.children.iter().find(|c| c.name == name)
        }

        pub fn children_named<'s>(&'s self, name: &'s str) -> impl Iterator<Item = &'s Element<'a>> + 's {
            self.children.iter().filter(move |c| c.name == name)
        }
    }

    /// A syntax error at byte offset `pos`.
    #[derive(Debug)]
    pub struct Error {
        pub pos: usize,
        pub message: String,
    }

    fn err<T>(pos: usize, message: impl Into<String>) -> Result<T, Error> {
        Err(Error { pos, message: message.into() })
    }

    /// Parses a whole document and returns its root element.
    pub fn parse(src: &str) -> Result<Element<'_>, Error> {
        let mut p = Parser { src, pos: 0 };
        if src.starts_with('\u{feff}') {
            p.pos = 3;
        }
        let mut stack: Vec<Element> = Vec::new();
        let mut root: Option<Element> = None;
        while p.pos < src.len() {
            let rest = &src[p.pos..];
            if let Some(after) = rest.strip_prefix("<!--") {
                p.pos = p.skip_past(after, "-->", "unterminated comment")?;
            } else if let Some(after) = rest.strip_prefix("<?") {
                p.pos = p.skip_past(after, "?>", "unterminated processing instruction")?;
            } else if let Some(after) = rest.strip_prefix("<![CDATA[") {
                let start = p.pos + 9;
                let end = after
                    .find("]]>")
                    .map(|i| start + i)
                    .ok_or_else(|| Error { pos: p.pos, message: "unterminated CDATA section".into() })?;
                match stack.last_mut() {
                    Some(el) => el.text.push(&src[start..end]),
                    None => return err(p.pos, "CDATA outside the root element"),
                }
                p.pos = end + 3;
            } else if rest.starts_with("<!") {
                p.skip_doctype()?;
            } else if rest.starts_with("</") {
                let start = p.pos;
                p.pos += 2;
                let name = p.name()?;
                p.skip_ws();
                if !src[p.pos..].starts_with('>') {
                    return err(p.pos, format!("expected '>' to close </{name}"));
                }
                p.pos += 1;
                let el = match stack.pop() {
                    Some(el) => el,
                    None => return err(start, format!("closing tag </{name}> without an open element")),
                };
                if el.name != name {
                    return err(start, format!("closing tag </{name}> does not match <{}>", el.name));
                }
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            } else if rest.starts_with('<') {
                let start = p.pos;
                if root.is_some() {
                    return err(start, "content after the root element");
                }
                p.pos += 1;
                let (el, self_closing) = p.start_tag(start)?;
                if self_closing {
                    match stack.last_mut() {
                        Some(parent) => parent.children.push(el),
                        None => root = Some(el),
                    }
                } else {
                    if stack.len() >= super::MAX_DEPTH {
                        return err(start, "elements nested too deeply");
                    }
                    stack.push(el);
                }
            } else {
                let end = rest.find('<').map_or(src.len(), |i| p.pos + i);
                let text = &src[p.pos..end];
                match stack.last_mut() {
                    Some(el) => el.text.push(text),
                    None if text.trim().is_empty() => {}
                    None => return err(p.pos, "text outside the root element (is this an XML file?)"),
                }
                p.pos = end;
            }
        }
        if let Some(open) = stack.last() {
            return err(src.len(), format!("unexpected end of file inside <{}> (truncated file?)", open.name));
        }
        root.ok_or(Error { pos: src.len(), message: "no root element (empty file?)".into() })
    }

    struct Parser<'a> {
        src: &'a str,
        pos: usize,
    }

    impl<'a> Parser<'a> {
        /// Position just past `end` in `after` (a suffix of the source), or an error.
        fn skip_past(&self, after: &str, end: &str, message: &str) -> Result<usize, Error> {
            match after.find(end) {
                Some(i) => Ok(self.src.len() - after.len() + i + end.len()),
                None => err(self.pos, message),
            }
        }

        /// Skips `<!DOCTYPE …>` including an internal subset in brackets.
        fn skip_doctype(&mut self) -> Result<(), Error> {
            let start = self.pos;
            let mut depth = 0i32;
            for (i, c) in self.src[self.pos..].char_indices() {
                match c {
                    '[' => depth += 1,
                    ']' => depth -= 1,
                    '>' if depth <= 0 => {
                        self.pos += i + 1;
                        return Ok(());
                    }
                    _ => {}
                }
            }
            err(start, "unterminated <! declaration")
        }

        fn skip_ws(&mut self) {
            let rest = &self.src[self.pos..];
            self.pos += rest.len() - rest.trim_start_matches([' ', '\t', '\r', '\n']).len();
        }

        fn name(&mut self) -> Result<&'a str, Error> {
            let rest = &self.src[self.pos..];
            let len = rest
                .find(|c: char| c.is_ascii_whitespace() || matches!(c, '/' | '>' | '=' | '<' | '"' | '\''))
                .unwrap_or(rest.len());
            if len == 0 {
                return err(self.pos, "expected a name");
            }
            self.pos += len;
            Ok(&rest[..len])
        }

        /// Parses a start tag after its `<`; returns the element and whether it ended in `/>`.
        fn start_tag(&mut self, start: usize) -> Result<(Element<'a>, bool), Error> {
            let name = self.name()?;
            let mut el = Element { name, pos: start, ..Element::default() };
            loop {
                let before = self.pos;
                self.skip_ws();
                let rest = &self.src[self.pos..];
                if rest.starts_with("/>") {
                    self.pos += 2;
                    return Ok((el, true));
                }
                if rest.starts_with('>') {
                    self.pos += 1;
                    return Ok((el, false));
                }
                if rest.is_empty() {
                    return err(start, format!("unexpected end of file in the <{name}> tag"));
                }
                if self.pos == before {
                    return err(self.pos, format!("expected white space between attributes of <{name}>"));
                }
                let key = self.name()?;
                self.skip_ws();
                if !self.src[self.pos..].starts_with('=') {
                    return err(self.pos, format!("expected '=' after attribute {key} of <{name}>"));
                }
                self.pos += 1;
                self.skip_ws();
                let quote = match self.src[self.pos..].chars().next() {
                    Some(q @ ('"' | '\'')) => q,
                    _ => return err(self.pos, format!("expected a quoted value for attribute {key}")),
                };
                let vstart = self.pos + 1;
                let vlen = self.src[vstart..].find(quote).ok_or_else(|| Error {
                    pos: self.pos,
                    message: format!("unterminated value of attribute {key}"),
                })?;
                let raw = &self.src[vstart..vstart + vlen];
                if raw.contains('<') {
                    return err(vstart, format!("'<' in the value of attribute {key}"));
                }
                self.pos = vstart + vlen + 1;
                if el.attrs.iter().any(|(k, _)| *k == key) {
                    return err(before, format!("attribute {key} appears twice in <{name}>"));
                }
                let value = decode_entities(raw).ok_or_else(|| Error {
                    pos: vstart,
                    message: format!("bad entity reference in attribute {key}"),
                })?;
                el.attrs.push((key, value));
            }
        }
    }

    /// Decodes the predefined and numeric character references.
    fn decode_entities(raw: &str) -> Option<Cow<'_, str>> {
        if !raw.contains('&') {
            return Some(Cow::Borrowed(raw));
        }
        let mut out = String::with_capacity(raw.len());
        let mut rest = raw;
        while let Some(i) = rest.find('&') {
            out.push_str(&rest[..i]);
            let semi = rest[i..].find(';')? + i;
            let entity = &rest[i + 1..semi];
            let c = match entity {
                "amp" => '&',
                "lt" => '<',
                "gt" => '>',
                "quot" => '"',
                "apos" => '\'',
                _ => {
                    let code = if let Some(hex) = entity.strip_prefix("#x").or_else(|| entity.strip_prefix("#X")) {
                        u32::from_str_radix(hex, 16).ok()?
                    } else {
                        entity.strip_prefix('#')?.parse().ok()?
                    };
                    char::from_u32(code)?
                }
            };
            out.push(c);
            rest = &rest[semi + 1..];
        }
        out.push_str(rest);
        Some(Cow::Owned(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scanner_handles_comments_cdata_and_entities() {
        let src = "\u{feff}<?xml version='1.0'?>\n<!DOCTYPE x [<!ENTITY a 'b'>]>\n<!-- c -->\
                   <a  k = 'x&amp;&#65;&#x42;' ><b/><![CDATA[1 2]]> 3 </a  >\n";
        let root = xml::parse(src).unwrap();
        assert_eq!(root.name, "a");
        assert_eq!(root.attr("k"), Some("x&AB"));
        assert_eq!(root.children.len(), 1);
        assert_eq!(root.text.concat().split_whitespace().count(), 3);
    }

    #[test]
    fn scanner_rejects_bad_nesting_and_truncation() {
        for bad in ["<a><b></a></b>", "<a><b>", "<a", "<a k=1/>", "x", "", "<a></a><b/>", "<a k='1' k='2'/>"] {
            assert!(xml::parse(bad).is_err(), "{bad:?} was accepted");
        }
        let deep = "<a>".repeat(1000);
        assert!(xml::parse(&deep).is_err());
    }

    #[test]
    fn float_format_round_trips() {
        for v in [0.0, -0.0, 1.0, 0.1, 1e-300, 5e-324, -1.7976931348623157e308, 123456.789, 1e15, 1e-4] {
            let mut s = String::new();
            push_f64(&mut s, v);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{s}");
        }
    }
}
