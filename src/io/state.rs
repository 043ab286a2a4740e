//! State files: a relaxed (or initial) sheet as VTK XML UnstructuredGrid for ParaView.
//! Points are current positions; point data `rest_position` (material coordinates, z = 0)
//! and `force` (−∂E/∂x); cell data per triangle: energy densities, strain and curvature
//! tensors (xx, yy, xy in material axes), plus whatever analysis fields the caller adds.

use super::vtu::{read_vtu, write_vtu, Field, VtuError};
use crate::backend::cpu_eval::triangle_tensors;
use crate::lattice::locate::{transfer, RestLocator};
use crate::lattice::Lattice;
use crate::model::Model;
use std::path::Path;

/// Extra per-triangle fields (name, components, data).
pub type CellFields = Vec<(String, usize, Vec<f64>)>;

/// Per-triangle curvature in material polar coordinates about the centre, for state files:
/// C_rr, C_θθ, C_rθ and the principal curvatures k1 ≥ k2 (`model::curvature`).
pub fn curvature_fields(lattice: &Lattice, model: &Model, x: &[f64]) -> CellFields {
    let curv: Vec<[f64; 3]> = triangle_tensors(model, x).into_iter().map(|(_, c)| c).collect();
    let a = crate::model::curvature::analyze(lattice, &curv);
    vec![
        ("C_rr".into(), 1, a.iter().map(|t| t.c_rr).collect()),
        ("C_tt".into(), 1, a.iter().map(|t| t.c_tt).collect()),
        ("C_rt".into(), 1, a.iter().map(|t| t.c_rt).collect()),
        ("k1".into(), 1, a.iter().map(|t| t.k1).collect()),
        ("k2".into(), 1, a.iter().map(|t| t.k2).collect()),
    ]
}

/// Per-triangle energy densities and tensors at positions x.
pub fn triangle_fields(model: &Model, x: &[f64]) -> CellFields {
    let tens = triangle_tensors(model, x);
    let mut es = Vec::with_capacity(tens.len());
    let mut eb = Vec::with_capacity(tens.len());
    let mut strain = Vec::with_capacity(3 * tens.len());
    let mut curv = Vec::with_capacity(3 * tens.len());
    for (t, (g, c)) in tens.iter().enumerate() {
        es.push(model.material.stretching(*g).0);
        let (m, gs, _) = model.material.bending(*c);
        eb.push(if model.bend_area[t] > 0.0 { m + gs } else { 0.0 });
        strain.extend_from_slice(g);
        curv.extend_from_slice(c);
    }
    vec![
        ("stretching_energy_density".into(), 1, es),
        ("bending_energy_density".into(), 1, eb),
        ("strain".into(), 3, strain),
        ("curvature".into(), 3, curv),
    ]
}

/// `mode`: a saddle's unstable mode (the certificate's lowest eigenvector as a displacement
/// field, max point norm 1), written as the point field `unstable_mode` — in ParaView, Warp
/// By Vector shows which way the state falls.
pub fn write_state(
    path: &Path,
    lat: &Lattice,
    model: &Model,
    x: &[f64],
    g: Option<&[f64]>,
    mode: Option<&[f64]>,
    extra: &CellFields,
) -> Result<(), VtuError> {
    let points: Vec<[f64; 3]> = x.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
    let rest: Vec<f64> = lat.rest.iter().flat_map(|p| [p[0], p[1], 0.0]).collect();
    let force: Vec<f64> = g.map(|g| g.iter().map(|v| -v).collect()).unwrap_or_default();
    let mut pd = vec![Field { name: "rest_position", components: 3, data: &rest }];
    if g.is_some() {
        pd.push(Field { name: "force", components: 3, data: &force });
    }
    // A mode of the wrong length is refused by write_vtu (InvalidInput), not dropped.
    if let Some(mode) = mode {
        pd.push(Field { name: "unstable_mode", components: 3, data: mode });
    }
    let mut cells = triangle_fields(model, x);
    cells.extend(extra.iter().cloned());
    let cd: Vec<Field> = cells.iter().map(|(n, c, d)| Field { name: n, components: *c, data: d }).collect();
    write_vtu(path, &points, &lat.triangles, &pd, &cd)
}

/// A start state read for a scene's lattice.
pub struct Start {
    /// Positions, 3 reals per point of the scene's lattice.
    pub x: Vec<f64>,
    /// The point count of the file's lattice where it was another lattice and the state was
    /// interpolated onto the scene's.
    pub interpolated_from: Option<usize>,
}

/// A start state for `lat`: the file's positions where it holds the same lattice, else its
/// displacement field interpolated linearly on its own rest triangulation (`rest_position`)
/// at the scene's rest points — a state relaxed on a coarser lattice, or at another
/// resolution of the same sheet, starts a finer one. Only for flat sheets, whose material
/// plane is the same for every lattice of the sheet, and only where the file's sheet covers
/// the scene's.
pub fn read_start(path: &Path, lat: &Lattice) -> Result<Start, String> {
    let d = read_vtu(path).map_err(|e| e.to_string())?;
    let at = |field: &str, rule: String| format!("{}: field `{field}`: {rule}", path.display());
    finite_points(path, &d.points)?;
    let rest: Option<Vec<[f64; 2]>> = match d.point_field("rest_position") {
        Some((3, v)) if v.len() == 3 * d.points.len() => Some(v.chunks(3).map(|c| [c[0], c[1]]).collect()),
        Some((c, v)) => {
            return Err(at(
                "rest_position",
                format!("has {c} components and {} values for {} points; needs 3 per point", v.len(), d.points.len()),
            ))
        }
        None => None,
    };
    let scale = lat.uniform_spacing * 1e-6;
    let same = d.points.len() == lat.rest.len()
        && rest
            .as_ref()
            .is_none_or(|r| r.iter().zip(&lat.rest).all(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) <= scale));
    if same {
        return Ok(Start { x: d.points.iter().flat_map(|p| *p).collect(), interpolated_from: None });
    }
    let other = format!("holds another lattice ({} points; the scene's has {})", d.points.len(), lat.rest.len());
    let Some(rest) = rest else {
        return Err(at("rest_position", format!("{other}, and without rest positions it cannot be interpolated")));
    };
    if !lat.is_flat() {
        return Err(at(
            "Points",
            format!("{other}; a state is interpolated between lattices of a flat sheet only, and this scene is a cone"),
        ));
    }
    if d.triangles.is_empty() {
        return Err(at("Cells", format!("{other}, and without its triangles it cannot be interpolated")));
    }
    let reach = |r: &[[f64; 2]]| r.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max);
    let (theirs, ours) = (reach(&rest), reach(&lat.rest));
    if ours > theirs * (1.0 + 1e-3) {
        return Err(at(
            "rest_position",
            format!("{other} on a sheet of radius {theirs:.6}, which does not cover the scene's ({ours:.6})"),
        ));
    }
    let x: Vec<f64> = d.points.iter().flat_map(|p| *p).collect();
    let moved = transfer(&RestLocator::new(&rest, &d.triangles), &x, &lat.rest);
    if let Some(i) = moved.iter().position(|v| !v.is_finite()) {
        return Err(at(
            "Cells",
            format!("{other}; interpolated, point {} is not finite (a degenerate triangle)", i / 3),
        ));
    }
    Ok(Start { x: moved, interpolated_from: Some(d.points.len()) })
}

/// Positions from a state file (written by thinsheet or any tool that keeps the points and
/// their order); the point count must match the scene's lattice.
pub fn read_positions(path: &Path, n_points: usize) -> Result<Vec<f64>, String> {
    let d = read_vtu(path).map_err(|e| e.to_string())?;
    if d.points.len() != n_points {
        return Err(format!(
            "{}: field `Points`: has {} points but the scene's lattice has {n_points}",
            path.display(),
            d.points.len()
        ));
    }
    finite_points(path, &d.points)?;
    Ok(d.points.iter().flat_map(|p| *p).collect())
}

/// A state file's points must all be finite: a NaN start would run, and write, NaN.
fn finite_points(path: &Path, points: &[[f64; 3]]) -> Result<(), String> {
    match points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        Some(i) => Err(format!("{}: field `Points`: point {i} is not finite", path.display())),
        None => Ok(()),
    }
}
