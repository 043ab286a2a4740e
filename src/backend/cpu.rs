//! The CPU backend: f64, parallel over the cores with rayon. It is both the reference that
//! validates the GPU and a backend users run.

use super::cpu_eval::{evaluate, Scratch};
use super::{Backend, BackendInfo, Eval, Vector};
use crate::model::Model;
use rayon::prelude::*;

pub struct CpuBackend {
    model: Model,
    vecs: Vec<Vec<f64>>,
    scratch: Scratch,
    free: Vec<f64>,
}

impl CpuBackend {
    pub fn new(model: Model) -> CpuBackend {
        let scratch = Scratch::new(&model);
        let free = model.held.iter().map(|&h| if h { 0.0 } else { 1.0 }).collect();
        CpuBackend { model, vecs: Vec::new(), scratch, free }
    }
    /// Direct read access (CPU only; no copy).
    pub fn view(&self, v: Vector) -> &[f64] {
        &self.vecs[v.0]
    }
}

const CHUNK: usize = 8192;

impl CpuBackend {
    /// Run `f` on vector `out` (mutably) beside read-only vectors of this backend; `out` is
    /// moved out for the call, so no copy is made and aliasing is impossible.
    fn with_out<R>(&mut self, out: Vector, f: impl FnOnce(&mut [f64], &[Vec<f64>]) -> R) -> R {
        let mut o = std::mem::take(&mut self.vecs[out.0]);
        let r = f(&mut o, &self.vecs);
        self.vecs[out.0] = o;
        r
    }
}

impl Backend for CpuBackend {
    fn info(&self) -> BackendInfo {
        BackendInfo {
            kind: "cpu".into(),
            device: format!("CPU, {} threads (rayon)", rayon::current_num_threads()),
            precision: "f64".into(),
        }
    }
    fn model(&self) -> &Model {
        &self.model
    }
    super::host_vectors!();
    fn evaluate(&mut self, x: Vector, g: Vector) -> Eval {
        assert_ne!(x, g, "aliasing vector arguments");
        let mut gv = std::mem::take(&mut self.vecs[g.0]);
        let e = evaluate(&self.model, &self.vecs[x.0], &mut gv, &mut self.scratch);
        self.vecs[g.0] = gv;
        e
    }
    fn dot(&mut self, a: Vector, b: Vector) -> f64 {
        let (a, b) = (&self.vecs[a.0], &self.vecs[b.0]);
        let parts: Vec<f64> = a
            .par_chunks(CHUNK)
            .zip(b.par_chunks(CHUNK))
            .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
            .collect();
        parts.iter().sum()
    }
    fn axpby(&mut self, a: f64, x: Vector, b: f64, y: Vector) {
        if x == y {
            self.vecs[y.0].par_iter_mut().for_each(|v| *v *= a + b);
            return;
        }
        self.with_out(y, |yv, v| yv.par_iter_mut().zip(v[x.0].par_iter()).for_each(|(y, x)| *y = a * x + b * *y));
    }
    fn axpy_weighted(&mut self, a: f64, w: Vector, x: Vector, y: Vector) {
        assert!(w != y && x != y, "aliasing vector arguments");
        self.with_out(y, |yv, v| {
            yv.par_iter_mut().zip(v[x.0].par_iter()).zip(v[w.0].par_iter()).for_each(|((y, x), w)| *y += a * w * x)
        });
    }
    fn copy(&mut self, src: Vector, dst: Vector) {
        if src != dst {
            self.with_out(dst, |d, v| d.copy_from_slice(&v[src.0]));
        }
    }
    fn step_capped(&mut self, x: Vector, v: Vector, dt: f64, cap: Vector) {
        assert!(x != v && x != cap, "aliasing vector arguments");
        self.with_out(x, |xv, vecs| {
            xv.par_chunks_mut(3).zip(vecs[v.0].par_chunks(3)).zip(vecs[cap.0].par_chunks(3)).for_each(|((x, v), c)| {
                let d = [dt * v[0], dt * v[1], dt * v[2]];
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let s = if n > c[0] { c[0] / n } else { 1.0 };
                for k in 0..3 {
                    x[k] += s * d[k];
                }
            })
        });
    }
    fn point_norms(&mut self, v: Vector) -> (f64, f64) {
        let vv = &self.vecs[v.0];
        let free = &self.free;
        let parts: Vec<(f64, f64)> = vv
            .par_chunks(3 * CHUNK)
            .zip(free.par_chunks(CHUNK))
            .map(|(c, f)| {
                let mut m: f64 = 0.0;
                let mut s = 0.0;
                for (p, &fr) in c.chunks(3).zip(f) {
                    let n2 = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) * fr;
                    m = m.max(n2);
                    s += n2;
                }
                (m, s)
            })
            .collect();
        let (m, s) = parts.iter().fold((0.0f64, 0.0), |(m, s), &(a, b)| (m.max(a), s + b));
        let nf = self.free.iter().sum::<f64>().max(1.0);
        (m.sqrt(), (s / nf).sqrt())
    }
}
