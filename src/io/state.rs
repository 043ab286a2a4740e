//! State files: a relaxed (or initial) sheet as VTK XML UnstructuredGrid for ParaView.
//! Points are current positions; point data `rest_position` (material coordinates, z = 0)
//! and `force` (−∂E/∂x); cell data per triangle: energy densities, strain and curvature
//! tensors (xx, yy, xy in material axes), plus whatever analysis fields the caller adds.

use super::vtu::{read_vtu, write_vtu, Field, VtuError};
use crate::backend::cpu_eval::triangle_tensors;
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

pub fn write_state(
    path: &Path,
    lat: &Lattice,
    model: &Model,
    x: &[f64],
    g: Option<&[f64]>,
    extra: &CellFields,
) -> Result<(), VtuError> {
    let points: Vec<[f64; 3]> = x.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
    let rest: Vec<f64> = lat.rest.iter().flat_map(|p| [p[0], p[1], 0.0]).collect();
    let force: Vec<f64> = g.map(|g| g.iter().map(|v| -v).collect()).unwrap_or_default();
    let mut pd = vec![Field { name: "rest_position", components: 3, data: &rest }];
    if g.is_some() {
        pd.push(Field { name: "force", components: 3, data: &force });
    }
    let mut cells = triangle_fields(model, x);
    cells.extend(extra.iter().cloned());
    let cd: Vec<Field> = cells.iter().map(|(n, c, d)| Field { name: n, components: *c, data: d }).collect();
    write_vtu(path, &points, &lat.triangles, &pd, &cd)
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
    if let Some(i) = d.points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(format!("{}: field `Points`: point {i} is not finite", path.display()));
    }
    Ok(d.points.iter().flat_map(|p| *p).collect())
}
