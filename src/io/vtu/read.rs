//! Reading `.vtu` files (see the module above for what is accepted).

use super::{binary, xml};
use super::{VtuData, VtuError, VTK_TRIANGLE};
use std::fs;
use std::path::Path;

/// Reads a VTK XML UnstructuredGrid made only of triangles, in any data mode (module docs).
///
/// Accepts the files of [`super::write_vtu`] and the `.vtu` files of other tools: any
/// attribute order and white space, comments, `<InformationKey>` children, `Float32` or
/// `Float64` coordinates (Float32 text is parsed as `f64`), integer arrays of any VTK integer
/// type for `connectivity`/`offsets`/`types` and for fields (converted to `f64`), several
/// `<Piece>`s (concatenated). `String` arrays in point or cell data are skipped; `<FieldData>`
/// is ignored. Non-finite values in fields are returned as they are.
///
/// Errors ([`VtuError`], always naming the file): unreadable file, malformed XML, missing
/// `Points`/`Cells` arrays, counts that disagree with `NumberOfPoints`/`NumberOfCells`,
/// indices out of range, cells that are not triangles (VTK type 5), damaged binary data, a
/// compressor other than zlib.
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
    // Appended data can hold any bytes, '<' included, so it is cut out before the XML is
    // scanned: from the underscore that opens it to its closing tag.
    let mut appended = None;
    let mut xml_bytes = std::borrow::Cow::Borrowed(bytes);
    if let Some(at) = find(bytes, b"<AppendedData") {
        let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
        let unsupported = |message: &str| VtuError::Unsupported {
            path: path.to_path_buf(),
            line: Some(line),
            message: message.into(),
        };
        let open_end = at + find(&bytes[at..], b">").ok_or_else(|| unsupported("<AppendedData> is not closed"))?;
        let start_tag = String::from_utf8_lossy(&bytes[at..open_end]).into_owned();
        let underscore = open_end
            + find(&bytes[open_end..], b"_").ok_or_else(|| unsupported("<AppendedData> has no '_' before its data"))?;
        let close = bytes
            .windows(15)
            .rposition(|w| w == b"</AppendedData>")
            .filter(|&c| c > underscore)
            .ok_or_else(|| unsupported("<AppendedData> is not closed"))?;
        let encoding_base64 = start_tag.contains("encoding=\"base64\"");
        appended = Some((bytes[underscore + 1..close].to_vec(), encoding_base64));
        xml_bytes = std::borrow::Cow::Owned([&bytes[..underscore + 1], &bytes[close..]].concat());
    }
    let bytes: &[u8] = &xml_bytes;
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
    let layout = binary::Layout {
        header64: root.attr("header_type") == Some("UInt64"),
        big_endian: root.attr("byte_order") == Some("BigEndian"),
        zlib: match root.attr("compressor") {
            None | Some("") => false,
            Some("vtkZLibDataCompressor") => true,
            Some(other) => {
                return Err(VtuError::Unsupported {
                    path: path.to_path_buf(),
                    line: Some(line_of(text, root.pos)),
                    message: format!("compressor \"{other}\" is not supported; save uncompressed or with zlib"),
                })
            }
        },
    };
    Reader { path, text, layout, appended: appended.as_ref().map(|(b, e)| (b.as_slice(), *e)) }.grid(&root)
}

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
    layout: binary::Layout,
    /// The appended section's bytes (after the underscore) and whether they are base64.
    appended: Option<(&'a [u8], bool)>,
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
        if format != "ascii" {
            let bad = |m: String| self.invalid(Some(el.pos), format!("DataArray \"{name}\" ({format}): {m}"));
            let bytes = match format {
                "binary" => {
                    let text: Vec<u8> =
                        el.text.iter().flat_map(|t| t.bytes()).filter(|b| !b.is_ascii_whitespace()).collect();
                    binary::base64(&text, self.layout).map_err(bad)?
                }
                "appended" => {
                    let Some((data, is_base64)) = self.appended else {
                        return Err(self.invalid(
                            Some(el.pos),
                            format!("DataArray \"{name}\" is appended but the file has no <AppendedData>"),
                        ));
                    };
                    let offset: usize = el.attr("offset").and_then(|o| o.trim().parse().ok()).ok_or_else(|| {
                        self.invalid(Some(el.pos), format!("DataArray \"{name}\" is appended without a valid offset"))
                    })?;
                    let from =
                        data.get(offset..).ok_or_else(|| bad(format!("offset {offset} is past the appended data")))?;
                    if is_base64 { binary::base64(from, self.layout) } else { binary::raw(from, self.layout) }
                        .map_err(bad)?
                }
                other => {
                    return Err(self.unsupported(
                        Some(el.pos),
                        format!("DataArray \"{name}\" has format=\"{other}\" (ascii, binary or appended)"),
                    ))
                }
            };
            let values = binary::values(&bytes, ty, self.layout).map_err(bad)?;
            return Ok(Array { name, components, values, pos: el.pos });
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
