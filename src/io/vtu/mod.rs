//! VTK XML UnstructuredGrid (`.vtu`) files of triangulated sheets.
//!
//! [`write_vtu`] (`write.rs`) writes a triangle mesh with per-point and per-cell fields in
//! ASCII data mode, which ParaView, VisIt and the VTK readers open directly. Every float is
//! written in Rust's shortest round-trip notation, so [`read_vtu`] gives back the very same
//! `f64` bits. Files are written atomically (`io::atomic`), so a reader never sees a
//! half-written state, and non-finite values are refused before anything touches the disk.
//!
//! [`read_vtu`] (`read.rs`) reads those files and the `.vtu` files of other tools in every
//! data mode: ASCII; binary (base64) and appended (raw or base64), uncompressed or with zlib
//! blocks, UInt32 or UInt64 headers, either byte order (`binary.rs`) — ParaView's default
//! (appended, zlib) and meshio's (binary, zlib) included, at full precision. Attributes in
//! any order, any white space, comments, `<InformationKey>` children, `Float32`/`Float64`
//! coordinates and any integer type for `connectivity`/`offsets`/`types`. Only triangle
//! cells (VTK type 5) are accepted, since that is what the sheet model is made of.
//!
//! The XML is read by the small scanner of `xml.rs` rather than an XML crate: VTK
//! XML uses a tiny subset of XML (elements, attributes, character data, comments, an XML
//! declaration), the scanner borrows the numeric text straight from the file buffer without
//! copying, and it keeps the dependency list short.

use std::io;
use std::path::PathBuf;

/// VTK cell type number of a linear triangle (`VTK_TRIANGLE`).
pub const VTK_TRIANGLE: u8 = 5;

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
    /// A valid VTK file that this reader does not handle (other cell types, LZ4 or LZMA data, …).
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

mod binary;
mod read;
mod write;
mod xml;

pub use read::read_vtu;
pub use write::write_vtu;
