//! Anchored positions: how the f32 GPU backend stores a state so that f32 rounding is
//! relative to how far points moved, not to where they are (issue 11's f32 floor).
//!
//! A vector that holds positions stores u = x − X on the device, X an anchor of f32 values
//! kept on the host (and uploaded, with each edge's anchor vectors, for the kernels; see
//! shaders/common.wgsl). Every vector carries an affine weight w: its value is u + w·X.
//! Linear operations carry w exactly (y ← a·x + b·y gives w_y ← a·w_x + b·w_y), so a
//! difference of two position vectors (an L-BFGS step s = x′ − x) has w = 0 and keeps the
//! full f32 precision of the difference; operations that are not linear in X (evaluation,
//! norms, capped steps) ask for w = 1 or w = 0 and the backend converts where needed.
//!
//! The host moves the anchor to the current positions every [`RECENTER_ITERS`] iterations
//! (`Backend::recenter`), so that near a minimum |u| — and the rounding — shrinks with the
//! steps. Strains then come out of (|E|² − ℓ₀²) + 2E·δ + δ·δ with the first term in f64:
//! the cancellation of ℓ² against ℓ₀² that made f32 strains 28% wrong on a thin sheet is
//! done by the host.

use super::layout::{real_bytes, real_from_bytes};
use super::{Buf, GpuBackend, PrecisionExt, Vector};
use crate::backend::Backend;
use crate::lattice::NONE;
use crate::model::Model;

/// Reals per edge in the `eref` buffer (shaders/common.wgsl: ℓ₀, q, three vectors).
pub const EREF: usize = 11;

/// Iterations between moves of the anchor (a multiple of every solver's batch, so that
/// the moves fall on the same iterations however a run is cut into batches and resumed).
pub const RECENTER_ITERS: u64 = 200;

/// The f32 value nearest to v, as f64.
pub fn round32(v: f64) -> f64 {
    v as f32 as f64
}

/// The `eref` buffer (layout in shaders/common.wgsl), in f64 (the upload rounds to the
/// device precision): ℓ₀ of every edge, then |E(p→q)|² − ℓ₀², then per edge (p, q; wings
/// a, b) the anchor's E(p→q), E(p→a), E(p→b) (zero where a wing is missing). ℓ₀ first and
/// apart, so that an unanchored (f64) evaluation reads it contiguously and nothing else.
pub fn edge_reference(m: &Model, anchor: Option<&[f64]>) -> Vec<f64> {
    let ne = m.n_edges();
    let mut out = vec![0.0; 2 * ne];
    out.reserve((EREF - 2) * ne);
    let pt = |v: u32| -> [f64; 3] {
        match anchor {
            Some(a) if v != NONE => {
                let i = 3 * v as usize;
                [a[i], a[i + 1], a[i + 2]]
            }
            _ => [0.0; 3],
        }
    };
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    for (e, (&[p, q], &[wa, wb])) in m.edges.iter().zip(&m.wings).enumerate() {
        let xp = pt(p);
        let epq = sub(pt(q), xp);
        let epa = if wa == NONE { [0.0; 3] } else { sub(pt(wa), xp) };
        let epb = if wb == NONE { [0.0; 3] } else { sub(pt(wb), xp) };
        let l0 = m.rest_length[e];
        out[e] = l0;
        // Differences of f32 values are exact in f64, so only this sum rounds (in f64).
        out[ne + e] = (epq[0] * epq[0] + epq[1] * epq[1] + epq[2] * epq[2]) - l0 * l0;
        out.extend_from_slice(&epq);
        out.extend_from_slice(&epa);
        out.extend_from_slice(&epb);
    }
    out
}

/// Per point: X, Y, Z of the anchor and X² + Y² − R² of the rim wall (R = 0 without
/// one), in f64 (see `Wall::gap_from_anchor`).
pub fn point_reference(m: &Model, anchor: Option<&[f64]>) -> Vec<f64> {
    let r = m.wall.map(|w| w.radius).unwrap_or(0.0);
    (0..m.n_points)
        .flat_map(|v| {
            let p = anchor.map(|a| [a[3 * v], a[3 * v + 1], a[3 * v + 2]]).unwrap_or([0.0; 3]);
            [p[0], p[1], p[2], (p[0] * p[0] + p[1] * p[1]) - r * r]
        })
        .collect()
}

/// The anchor for positions x: x rounded to f32.
pub fn anchor_for(x: &[f64]) -> Vec<f64> {
    x.iter().map(|&v| round32(v)).collect()
}

/// A vector's stored part after the anchor moves from `old` to `new`: the value
/// u + w·old = u′ + w·new, with u′ rounded to f32 (exact for the positions the new anchor
/// was taken from whenever their f64 sum old + u was).
pub fn rebased(u: &[f64], w: f64, old: &[f64], new: &[f64]) -> Vec<f64> {
    u.iter().zip(old.iter().zip(new)).map(|(&u, (&o, &n))| round32(w * (o - n) + u)).collect()
}

/// The value a stored part stands for.
pub fn value(u: &[f64], w: f64, anchor: Option<&[f64]>) -> Vec<f64> {
    match anchor {
        Some(a) if w != 0.0 => u.iter().zip(a).map(|(&u, &a)| u + w * a).collect(),
        _ => u.to_vec(),
    }
}

/// Checkpoint names of the anchor and of x's stored part (see [`Backend::representation`]).
pub(super) const ANCHOR_NAME: &str = "backend.anchor";
pub(super) const OFFSET_NAME: &str = "backend.x_minus_anchor";

/// How the backend keeps its vectors: stored parts, weights and the anchor.
impl GpuBackend {
    /// Write `data` as v's stored part, with affine weight w.
    pub(super) fn write_stored(&mut self, v: Vector, data: &[f64], w: f64) {
        self.weights[v.0] = w;
        self.queue.write_buffer(&self.vecs[v.0], 0, &real_bytes(data, self.precision));
    }

    /// v's stored part, as the device holds it (one sync).
    pub(super) fn download_stored(&mut self, v: Vector) -> Vec<f64> {
        let size = 3 * self.model.n_points as u64 * self.precision.bytes();
        if self.vec_staging.is_none() {
            self.vec_staging = Some(self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("vector staging"),
                size: size.max(16),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
        }
        let st = self.vec_staging.clone().unwrap();
        let mut enc = self.encoder();
        enc.copy_buffer_to_buffer(&self.vecs[v.0], 0, &st, 0, size);
        self.queue.submit([enc.finish()]);
        match self.map_read(&st, size) {
            Some(b) => real_from_bytes(&b, self.precision),
            None => vec![f64::NAN; self.len()],
        }
    }

    /// Make `a` the anchor: upload it and the anchor's edge vectors.
    pub(super) fn set_anchor(&mut self, a: Vec<f64>) {
        let p = self.precision;
        let eref = edge_reference(&self.model, Some(&a));
        self.queue.write_buffer(self.buffer(Buf::ERef), 0, &real_bytes(&eref, p));
        let pref = point_reference(&self.model, Some(&a));
        self.queue.write_buffer(self.buffer(Buf::Anchor), 0, &real_bytes(&pref, p));
        self.anchor = Some(a);
    }

    /// Give v weight 1 (positions), keeping its value; a vector of positions uploaded as a
    /// plain vector is converted here once.
    pub(super) fn ensure_positions(&mut self, v: Vector) {
        if self.anchored && (self.weights[v.0] != 1.0 || self.anchor.is_none()) {
            let value = self.download(v);
            self.upload_positions(v, &value);
        }
    }

    /// Give v weight 0 (a plain vector), keeping its value, for operations that are not
    /// linear in the anchor (norms, dot products, capped steps).
    pub(super) fn ensure_plain(&mut self, v: Vector) {
        if self.anchored && self.weights[v.0] != 0.0 {
            let value = self.download(v);
            self.write_stored(v, &value, 0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_survives_a_move_of_the_anchor() {
        // Positions of order 1, moved by 1e-9 (far below f32's resolution of them).
        let x: Vec<f64> = (0..30).map(|i| 0.3 + 0.07 * i as f64).collect();
        let old = anchor_for(&x);
        let u: Vec<f64> = x.iter().zip(&old).map(|(&x, &a)| round32(x - a + 1e-9)).collect();
        let before = value(&u, 1.0, Some(&old));
        let new = anchor_for(&before);
        let moved = rebased(&u, 1.0, &old, &new);
        let after = value(&moved, 1.0, Some(&new));
        for (a, b) in before.iter().zip(&after) {
            assert!((a - b).abs() <= 1e-15 * a.abs(), "{a} vs {b}");
        }
        // A difference of positions (w = 0) does not change with the anchor.
        assert_eq!(rebased(&u, 0.0, &old, &new), u);
    }
}
