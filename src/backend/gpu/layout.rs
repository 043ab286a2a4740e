//! Device buffer layout: what is uploaded once, how it is packed, and the size check
//! against the adapter's limits.
//!
//! Read-only, uploaded once (reals in the evaluation precision):
//! - `edge_pts`   4 u32 per edge: p, q, wing a, wing b (NONE on the boundary);
//! - `eref`       11 reals per edge: ℓ₀ (all edges), |E(p→q)|² − ℓ₀² (all edges), then the
//!                anchor's edge vectors p→q, p→a, p→b (rewritten when the anchor moves,
//!                `anchor.rs`; only ℓ₀ is read without an anchor);
//! - `anchor`     4 reals per point: X, Y, Z, X² + Y² − R_wall² (zero anchor in f64);
//! - `edge_slots` 2 u32 per edge: index 6t + k of its slots in `tri_grad`, or NONE;
//! - `tri_edges`  3 u32 per triangle;
//! - `tri_data`   20 reals per triangle: A_t, bending weight, O_t (9, row-major), K_t (9);
//! - `csr`        u32: offsets (N+1) | held flags (N) | incidence (edge << 2 | role);
//! - `prm`        material, wall and push constants.
//!
//! Packing keeps every kernel within 8 storage bindings (WebGPU's default limit per
//! stage) and each triangle's operands in one contiguous 80/160-byte record.
//! Scratch, written every evaluation: `edge_val` (Δ, θ per edge), `dth` (12 reals per
//! edge: ∂θ/∂x of the four stencil points, then their gradient terms), `tri_grad`
//! (6 per triangle), and reduction partials in the accumulation type.

use super::error::GpuError;
use super::{Precision, PrecisionExt};
use crate::lattice::NONE;
use crate::model::Model;
use bytemuck::{Pod, Zeroable};

pub const WG: u32 = 256;

/// Mirrors `struct Dims` of shaders/common.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Dims {
    pub n_points: u32,
    pub n_edges: u32,
    pub n_tris: u32,
    pub n_comp: u32,
    pub center: u32,
    pub wall_on: u32,
    pub push_on: u32,
    pub push_pt: u32,
    pub held_off: u32,
    pub inc_off: u32,
    pub n_wg_tri: u32,
    pub n_wg_pts: u32,
    pub n_free: u32,
    /// 1 where positions are anchored (see `anchor.rs`).
    pub anchored: u32,
    pub pad: [u32; 2],
}

/// Workgroup grid for `n` invocations: (x, y) with x ≤ `max_dim`.
pub fn grid(n: usize, max_dim: u32) -> (u32, u32) {
    let wg = n.div_ceil(WG as usize).max(1) as u64;
    let md = max_dim.max(1) as u64;
    if wg <= md {
        (wg as u32, 1)
    } else {
        (md as u32, wg.div_ceil(md) as u32)
    }
}

pub fn groups(g: (u32, u32)) -> u32 {
    g.0 * g.1
}

/// Real numbers as bytes of `p`.
pub fn real_bytes(data: &[f64], p: Precision) -> Vec<u8> {
    match p {
        Precision::F64 => bytemuck::cast_slice(data).to_vec(),
        Precision::F32 => {
            let v: Vec<f32> = data.iter().map(|&x| x as f32).collect();
            bytemuck::cast_slice(&v).to_vec()
        }
    }
}

/// Bytes of `p` back to f64.
pub fn real_from_bytes(b: &[u8], p: Precision) -> Vec<f64> {
    match p {
        Precision::F64 => b.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect(),
        Precision::F32 => b.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap()) as f64).collect(),
    }
}

/// The packed read-only arrays of a model.
pub struct Packed {
    pub edge_pts: Vec<u32>,
    pub edge_slots: Vec<u32>,
    pub tri_edges: Vec<u32>,
    pub tri_data: Vec<f64>,
    pub csr: Vec<u32>,
    pub prm: Vec<f64>,
    pub held_off: u32,
    pub inc_off: u32,
}

pub fn pack(m: &Model) -> Packed {
    let mut edge_pts = Vec::with_capacity(4 * m.n_edges());
    for (e, w) in m.edges.iter().zip(&m.wings) {
        edge_pts.extend_from_slice(&[e[0], e[1], w[0], w[1]]);
    }
    let mut edge_slots = Vec::with_capacity(2 * m.n_edges());
    for s in &m.edge_slots {
        for [t, k] in s {
            edge_slots.push(if *t == NONE { NONE } else { 6 * t + k });
        }
    }
    let tri_edges: Vec<u32> = m.tri_edges.iter().flatten().copied().collect();
    let mut tri_data = Vec::with_capacity(20 * m.n_triangles());
    for t in 0..m.n_triangles() {
        tri_data.push(m.area[t]);
        tri_data.push(m.bend_area[t]);
        tri_data.extend_from_slice(&m.strain_op[t]);
        tri_data.extend_from_slice(&m.curvature_op[t]);
    }
    let n = m.n_points;
    let held_off = (n + 1) as u32;
    let inc_off = (2 * n + 1) as u32;
    let mut csr = Vec::with_capacity(2 * n + 1 + m.incidence.len());
    csr.extend_from_slice(&m.offsets);
    csr.extend(m.held.iter().map(|&h| h as u32));
    csr.extend(m.incidence.iter().map(|&[e, r]| (e << 2) | r));
    let (wr, wcp) = m.wall.map(|w| (w.radius, w.cp)).unwrap_or((0.0, 0.0));
    let (pf, pxi, poff) = m.push.map(|(_, p)| (p.force, p.xi, p.offset)).unwrap_or((0.0, 1.0, 0.0));
    let mt = &m.material;
    let mut prm = vec![0.0; 12];
    for (i, v) in [
        (P_STRETCH, mt.stretch),
        (P_POISSON, mt.poisson),
        (P_KAPPA, mt.kappa),
        (P_KAPPAG, mt.kappa_g),
        (P_WALL_R, wr),
        (P_WALL_CP, wcp),
        (P_PUSH_F, pf),
        (P_PUSH_XI, pxi),
        (P_PUSH_OFF, poff),
    ] {
        prm[i] = v;
    }
    Packed { edge_pts, edge_slots, tri_edges, tri_data, csr, prm, held_off, inc_off }
}

// Slots of the material and external parameters in `prm` (WGSL constants generated from
// this table, kernels::header).
super::kernels::shared_indices! { PRM_INDICES:
    P_STRETCH = 0,
    P_POISSON = 1,
    P_KAPPA = 2,
    P_KAPPAG = 3,
    P_WALL_R = 4,
    P_WALL_CP = 5,
    P_PUSH_F = 6,
    P_PUSH_XI = 7,
    P_PUSH_OFF = 8,
}

/// Every device buffer of a model: (name, bytes). `vectors` counts the 3N-real vectors
/// (one entry, each vector is its own buffer of that size).
pub fn buffer_plan(m: &Model, real: Precision, acc: Precision) -> Vec<(String, u64)> {
    let r = real.bytes();
    let a = acc.bytes();
    let (n, e, t) = (m.n_points as u64, m.n_edges() as u64, m.n_triangles() as u64);
    let wg_p = (n.div_ceil(WG as u64)).max(1);
    let wg_t = (t.div_ceil(WG as u64)).max(1);
    vec![
        ("vector (x, v, g, ...: 3N reals each)".into(), 3 * n * r),
        ("edge_pts".into(), 16 * e),
        ("eref".into(), super::anchor::EREF as u64 * e * r),
        ("anchor".into(), 4 * n * r),
        ("edge_slots".into(), 8 * e),
        ("edge_val".into(), 2 * e * r),
        ("dth".into(), 12 * e * r),
        ("tri_edges".into(), 12 * t),
        ("tri_data".into(), 20 * t * r),
        ("tri_grad".into(), 6 * t * r),
        ("csr".into(), 4 * (2 * n + 1 + m.incidence.len() as u64)),
        ("tri partials".into(), 3 * wg_t * a),
        ("point partials".into(), 4 * wg_p * a),
    ]
}

/// Refuse a plan with a buffer above the adapter's storage-binding or buffer-size limit.
pub fn check_fits(plan: &[(String, u64)], adapter: &str, max_binding: u64, max_buffer: u64) -> Result<(), GpuError> {
    for (name, bytes) in plan {
        for (limit, limit_name) in [(max_binding, "max_storage_buffer_binding_size"), (max_buffer, "max_buffer_size")] {
            if *bytes > limit {
                return Err(GpuError::TooLarge {
                    adapter: adapter.to_string(),
                    buffer: name.clone(),
                    bytes: *bytes,
                    limit_name,
                    limit,
                });
            }
        }
    }
    // Indices are u32 and incidence entries carry the edge in 30 bits.
    Ok(())
}

/// Bytes one evaluation must move at least (each array touched by a pass read or written
/// once per pass, perfect caching of the gathers): the numerator of the memory floor.
/// Anchored (f32) evaluations also read the anchor's edge and point data.
pub fn eval_bytes(m: &Model, real: Precision, anchored: bool) -> u64 {
    let r = real.bytes();
    let (n, e, t) = (m.n_points as u64, m.n_edges() as u64, m.n_triangles() as u64);
    let inc = m.incidence.len() as u64;
    let x = 3 * n * r;
    let a = anchored as u64;
    let eref = if anchored { super::anchor::EREF as u64 } else { 1 } * e * r;
    let pass1 = x + 16 * e + eref + 2 * e * r + 12 * e * r;
    let pass2 = 12 * t + 20 * t * r + 2 * e * r + 6 * t * r;
    let pass3 = 8 * e + 6 * t * r + x + 16 * e + (1 + 3 * a) * e * r + 2 * 12 * e * r;
    let pass4 = 4 * (2 * n + 1 + inc) + 12 * e * r + x + x + 4 * a * n * r;
    pass1 + pass2 + pass3 + pass4
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `struct Dims` of shaders/common.wgsl, field by field, against the Rust struct the host
    /// uploads: names in order, each a u32 at the offset the Rust layout gives it.
    #[test]
    fn the_wgsl_dims_block_is_the_rust_one() {
        let src = super::super::kernels::COMMON;
        let body = src.split("struct Dims {").nth(1).and_then(|s| s.split('}').next()).expect("struct Dims");
        let wgsl: Vec<(String, String)> = body
            .lines()
            .map(|l| l.split("//").next().unwrap().trim())
            .filter(|l| !l.is_empty())
            .map(|l| {
                let (n, t) = l.trim_end_matches(',').split_once(':').expect("name: type");
                (n.trim().to_string(), t.trim().to_string())
            })
            .collect();
        let rust: Vec<(&str, usize)> = vec![
            ("n_points", std::mem::offset_of!(Dims, n_points)),
            ("n_edges", std::mem::offset_of!(Dims, n_edges)),
            ("n_tris", std::mem::offset_of!(Dims, n_tris)),
            ("n_comp", std::mem::offset_of!(Dims, n_comp)),
            ("center", std::mem::offset_of!(Dims, center)),
            ("wall_on", std::mem::offset_of!(Dims, wall_on)),
            ("push_on", std::mem::offset_of!(Dims, push_on)),
            ("push_pt", std::mem::offset_of!(Dims, push_pt)),
            ("held_off", std::mem::offset_of!(Dims, held_off)),
            ("inc_off", std::mem::offset_of!(Dims, inc_off)),
            ("n_wg_tri", std::mem::offset_of!(Dims, n_wg_tri)),
            ("n_wg_pts", std::mem::offset_of!(Dims, n_wg_pts)),
            ("n_free", std::mem::offset_of!(Dims, n_free)),
            ("anchored", std::mem::offset_of!(Dims, anchored)),
        ];
        assert_eq!(std::mem::size_of::<Dims>(), 4 * wgsl.len(), "Dims: {} WGSL fields", wgsl.len());
        for (i, (name, ty)) in wgsl.iter().enumerate() {
            assert_eq!(ty, "u32", "Dims.{name}");
            match rust.get(i) {
                Some((n, off)) => assert_eq!((name.as_str(), 4 * i), (*n, *off), "Dims field {i}"),
                None => assert!(name.starts_with("pad"), "Dims.{name} has no Rust field"),
            }
        }
    }
}
