//! A backend on a symmetric reduction (`model::symmetry`): vectors hold the orbit
//! representatives' values of symmetric whole-sheet vectors, and every operation is the
//! whole sheet's restricted to them — inner products weighted by orbit size, per-point
//! norms over the whole sheet, energies of the whole sheet. The evaluation expands the
//! state to the whole sheet and runs the inner backend's; the gain is in what grows faster
//! than the points: the Gauss–Newton factor of K = PᵀHP and the minimizers' vectors.

use super::{Backend, BackendInfo, Eval, Vector};
use crate::model::symmetry::Symmetry;
use crate::model::Model;
use std::sync::Arc;

pub struct SymmetricBackend<B: Backend> {
    inner: B,
    sym: Arc<Symmetry>,
    vecs: Vec<Vec<f64>>,
    /// The inner backend's whole-sheet position and gradient.
    x_full: Vector,
    g_full: Vector,
    /// Per representative: orbit size, and orbit size where the point is free (0 held).
    weight: Vec<f64>,
    free_weight: Vec<f64>,
    scratch: Vec<f64>,
}

impl<B: Backend> SymmetricBackend<B> {
    pub fn new(mut inner: B, sym: Arc<Symmetry>) -> SymmetricBackend<B> {
        let (x_full, g_full) = (inner.alloc(), inner.alloc());
        let weight: Vec<f64> = sym.orbit.iter().map(|&k| k as f64).collect();
        let held = sym.at_reps(&inner.model().held);
        let free_weight = weight.iter().zip(&held).map(|(&w, &h)| if h { 0.0 } else { w }).collect();
        let scratch = vec![0.0; 3 * sym.n_points()];
        SymmetricBackend { inner, sym, vecs: Vec::new(), x_full, g_full, weight, free_weight, scratch }
    }
}

impl<B: Backend> Backend for SymmetricBackend<B> {
    fn info(&self) -> BackendInfo {
        let mut i = self.inner.info();
        i.device = format!("{} on the {}", i.device, self.sym.describe());
        i
    }
    fn model(&self) -> &Model {
        self.inner.model()
    }
    fn len(&self) -> usize {
        3 * self.sym.n_reduced()
    }
    fn symmetry(&self) -> Option<&Arc<Symmetry>> {
        Some(&self.sym)
    }
    super::host_vectors!();
    fn evaluate(&mut self, x: Vector, g: Vector) -> Eval {
        assert_ne!(x, g, "aliasing vector arguments");
        self.sym.expand_into(&self.vecs[x.0], &mut self.scratch);
        self.inner.upload_positions(self.x_full, &self.scratch);
        let e = self.inner.evaluate(self.x_full, self.g_full);
        let gf = self.inner.download(self.g_full);
        self.sym.average_into(&gf, &mut self.vecs[g.0]);
        e
    }
    fn dot(&mut self, a: Vector, b: Vector) -> f64 {
        let (a, b) = (&self.vecs[a.0], &self.vecs[b.0]);
        self.weight.iter().enumerate().map(|(r, w)| w * (0..3).map(|k| a[3 * r + k] * b[3 * r + k]).sum::<f64>()).sum()
    }
    fn axpby(&mut self, a: f64, x: Vector, b: f64, y: Vector) {
        if x == y {
            self.vecs[y.0].iter_mut().for_each(|v| *v *= a + b);
            return;
        }
        let xv = std::mem::take(&mut self.vecs[x.0]);
        self.vecs[y.0].iter_mut().zip(&xv).for_each(|(y, x)| *y = a * x + b * *y);
        self.vecs[x.0] = xv;
    }
    fn axpy_weighted(&mut self, a: f64, w: Vector, x: Vector, y: Vector) {
        assert!(w != y && x != y, "aliasing vector arguments");
        let mut yv = std::mem::take(&mut self.vecs[y.0]);
        yv.iter_mut().zip(&self.vecs[x.0]).zip(&self.vecs[w.0]).for_each(|((y, x), w)| *y += a * w * x);
        self.vecs[y.0] = yv;
    }
    fn copy(&mut self, src: Vector, dst: Vector) {
        if src != dst {
            let s = std::mem::take(&mut self.vecs[src.0]);
            self.vecs[dst.0].copy_from_slice(&s);
            self.vecs[src.0] = s;
        }
    }
    fn step_capped(&mut self, x: Vector, v: Vector, dt: f64, cap: Vector) {
        assert!(x != v && x != cap, "aliasing vector arguments");
        let mut xv = std::mem::take(&mut self.vecs[x.0]);
        for ((x, v), c) in xv.chunks_mut(3).zip(self.vecs[v.0].chunks(3)).zip(self.vecs[cap.0].chunks(3)) {
            let d = [dt * v[0], dt * v[1], dt * v[2]];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let s = if n > c[0] { c[0] / n } else { 1.0 };
            for k in 0..3 {
                x[k] += s * d[k];
            }
        }
        self.vecs[x.0] = xv;
    }
    /// The whole sheet's: each representative stands for its orbit's points (the group
    /// acts by isometries, so they share its norm).
    fn point_norms(&mut self, v: Vector) -> (f64, f64) {
        let vv = &self.vecs[v.0];
        let (mut m, mut s) = (0.0f64, 0.0);
        for (r, &w) in self.free_weight.iter().enumerate() {
            if w > 0.0 {
                let n2 = vv[3 * r] * vv[3 * r] + vv[3 * r + 1] * vv[3 * r + 1] + vv[3 * r + 2] * vv[3 * r + 2];
                m = m.max(n2);
                s += w * n2;
            }
        }
        let nf = self.free_weight.iter().sum::<f64>().max(1.0);
        (m.sqrt(), (s / nf).sqrt())
    }
    fn health(&self) -> Result<(), String> {
        self.inner.health()
    }
    fn syncs(&self) -> u64 {
        self.inner.syncs()
    }
}
