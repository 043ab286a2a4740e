//! GPU benchmark: evaluations per second and FIRE iterations per second for d-cone
//! lattices of given sizes, beside the memory floor (bytes one evaluation must move ÷
//! memory bandwidth). Used by `benches/gpu.rs` (and `benches/gpu-check.sh`); works on
//! lavapipe for small sizes.
//!
//! Throughput is measured without host synchronisation inside the timed region except
//! one readback at its end: `count` evaluations are recorded into command buffers, then
//! one small buffer is read back (timing the device, not the host round trip).

use super::{Buf, GpuBackend, GpuError, GpuOptions, Precision, PrecisionExt};
use crate::backend::fire_batch::{FireParams, FireState};
use crate::backend::Backend;
use std::time::Instant;

#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRow {
    pub adapter: String,
    pub precision: String,
    pub rings: usize,
    pub points: usize,
    pub edges: usize,
    pub triangles: usize,
    pub evals_per_s: f64,
    pub fire_iters_per_s: f64,
    /// Bytes one evaluation must move (lower bound, `layout::eval_bytes`).
    pub bytes_per_eval: u64,
    /// Measured seconds per evaluation.
    pub eval_s: f64,
    /// bytes_per_eval / bandwidth, when a bandwidth is given.
    pub floor_s: Option<f64>,
    /// Achieved bandwidth in GB/s if the evaluation moved exactly bytes_per_eval.
    pub effective_gbs: f64,
}

impl GpuBackend {
    /// Seconds for `count` evaluations at x into g recorded back to back, then one read.
    pub fn time_evaluations(&mut self, x: crate::backend::Vector, g: crate::backend::Vector, count: usize) -> f64 {
        let t0 = Instant::now();
        let mut done = 0;
        while done < count {
            let n = (count - done).min(64);
            let last = done + n == count;
            let size = super::ctrl_bytes(self.acc);
            let read = if last { Some((Buf::ECtrl, size)) } else { None };
            self.run(
                |b, pass| {
                    for _ in 0..n {
                        b.record_eval(pass, Buf::V(x.0), Buf::V(g.0), Buf::ECtrl);
                    }
                },
                read,
            );
            done += n;
        }
        t0.elapsed().as_secs_f64()
    }
}

fn calibrate(mut f: impl FnMut(usize) -> f64, budget_s: f64) -> (usize, f64) {
    // Warm-up (pipeline caches, first-touch allocation), then one probe, then the run.
    f(1);
    let t1 = f(2).max(1e-6) / 2.0;
    let n = ((budget_s / t1) as usize).clamp(3, 100_000);
    (n, f(n))
}

/// Run the benchmark for every (rings, precision). `bandwidth_gbs` (e.g. 3350 for an H100
/// SXM) gives the memory floor; `budget_s` is the measuring time per case and quantity.
/// f32 is measured twice, anchored (what runs use) and with absolute positions ("f32
/// absolute"), so that the anchor's cost is a ratio measured side by side.
pub fn bench_gpu(
    rings: &[usize],
    precisions: &[Precision],
    bandwidth_gbs: Option<f64>,
    budget_s: f64,
    adapter: Option<String>,
) -> Result<Vec<BenchRow>, GpuError> {
    let mut rows = Vec::new();
    for &r in rings {
        let scene = crate::scene::uniform_dcone(r, 0.01);
        let variants = precisions.iter().flat_map(|&p| {
            let absolute: &[bool] = if p == Precision::F32 { &[false, true] } else { &[false] };
            absolute.iter().map(move |&a| (p, a))
        });
        for (p, absolute_f32) in variants {
            let opts = GpuOptions { adapter: adapter.clone(), precision: p, absolute_f32, ..Default::default() };
            let mut b = GpuBackend::new(scene.model.clone(), &opts)?;
            let x = b.alloc();
            let g = b.alloc();
            b.upload(x, &scene.initial);
            let (ne, te) = calibrate(|n| b.time_evaluations(x, g, n), budget_s);
            let eval_s = te / ne as f64;
            // FIRE: tolerances 0 so that no batch stops early.
            let v = b.alloc();
            let w = b.alloc();
            let cap = b.alloc();
            let len = b.len();
            b.upload(w, &vec![1.0; len]);
            b.upload(cap, &vec![1e-3; len]);
            let mut st = FireState::new(FireParams::default(), x, v, g, w, cap);
            let (nf, tf) = calibrate(
                |n| {
                    let t0 = Instant::now();
                    st.s.n_neg = 0;
                    let _ = b.fire_steps(&mut st, n);
                    t0.elapsed().as_secs_f64()
                },
                budget_s,
            );
            b.health()?;
            let bytes = b.eval_bytes();
            rows.push(BenchRow {
                adapter: b.adapter_report().name.clone(),
                precision: if absolute_f32 { "f32 absolute".into() } else { p.name().into() },
                rings: r,
                points: scene.model.n_points,
                edges: scene.model.n_edges(),
                triangles: scene.model.n_triangles(),
                evals_per_s: 1.0 / eval_s,
                fire_iters_per_s: nf as f64 / tf,
                bytes_per_eval: bytes,
                eval_s,
                floor_s: bandwidth_gbs.map(|bw| bytes as f64 / (bw * 1e9)),
                effective_gbs: bytes as f64 / eval_s / 1e9,
            });
        }
    }
    Ok(rows)
}

/// One application of the multigrid preconditioner (issue 15), on the host and on the
/// device, for a d-cone lattice.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MultigridBenchRow {
    pub adapter: String,
    pub precision: String,
    pub points: usize,
    pub levels: usize,
    /// Measured seconds per application: rayon on the host's cores (f64), and on the device.
    pub host_s: f64,
    pub device_s: f64,
    /// Bytes one application must move (lower bound, `multigrid::apply_bytes`) in the
    /// device's precision.
    pub bytes_per_apply: u64,
    pub floor_s: Option<f64>,
    pub effective_gbs: f64,
}

/// Time the multigrid V-cycle (default parameters) on the host and through the GPU backend
/// for every (rings, precision), on the Gauss–Newton Hessian of the jiggled initial cone
/// at R/h = 100.
pub fn bench_multigrid(
    rings: &[usize],
    precisions: &[Precision],
    bandwidth_gbs: Option<f64>,
    budget_s: f64,
    adapter: Option<String>,
) -> Result<Vec<MultigridBenchRow>, GpuError> {
    use crate::model::hessian::{HessianKind, HessianPattern};
    use crate::multigrid::Multigrid;
    let mut rows = Vec::new();
    for &r in rings {
        let scene = crate::scene::uniform_dcone(r, 0.01);
        let m = &scene.model;
        let hp = HessianPattern::new(m, HessianKind::GaussNewton);
        let x = scene.loaded(scene.initial.clone());
        let params = crate::config::MultigridConfig::default();
        let mut mg = Multigrid::new(&m.held, &hp.col_ptr, &hp.row_idx, params).map_err(|e| {
            GpuError::RequestDevice { adapter: "-".into(), message: format!("multigrid benchmark: {e}") }
        })?;
        mg.setup(&hp.col_ptr, &hp.row_idx, &hp.assemble(m, &x), 1e-8);
        let v: Vec<f64> = (0..hp.dim).map(|i| ((i as f64) * 0.618_033_988_749).fract() - 0.5).collect();
        let (nh, th) = calibrate(
            |n| {
                let t0 = Instant::now();
                for _ in 0..n {
                    let mut w = v.clone();
                    mg.apply(&mut w);
                }
                t0.elapsed().as_secs_f64()
            },
            budget_s,
        );
        for &p in precisions {
            let opts = GpuOptions { adapter: adapter.clone(), precision: p, ..Default::default() };
            let mut b = GpuBackend::new(m.clone(), &opts)?;
            let (q, out) = (b.alloc(), b.alloc());
            b.upload(q, &v);
            let (nd, td) = calibrate(
                |n| {
                    let t0 = Instant::now();
                    for _ in 0..n {
                        b.multigrid_apply(&mut mg, q, out);
                    }
                    let _ = b.dot(out, out); // the last application has finished
                    t0.elapsed().as_secs_f64()
                },
                budget_s,
            );
            b.health()?;
            let bytes = super::multigrid::apply_bytes_of(&mg, p.bytes());
            let device_s = td / nd as f64;
            rows.push(MultigridBenchRow {
                adapter: b.adapter_report().name.clone(),
                precision: p.name().into(),
                points: m.n_points,
                levels: mg.levels().len(),
                host_s: th / nh as f64,
                device_s,
                bytes_per_apply: bytes,
                floor_s: bandwidth_gbs.map(|bw| bytes as f64 / (bw * 1e9)),
                effective_gbs: bytes as f64 / device_s / 1e9,
            });
        }
    }
    Ok(rows)
}

/// The floor column's header suffix and one cell of it (ms), shared by both tables.
fn floor_header(bandwidth_gbs: Option<f64>) -> String {
    bandwidth_gbs.map(|b| format!(" @ {b} GB/s")).unwrap_or_default()
}
fn floor_cell(floor_s: Option<f64>) -> String {
    floor_s.map(|f| format!("{:.4}", f * 1e3)).unwrap_or_else(|| "-".into())
}

/// The multigrid rows as a Markdown table.
pub fn multigrid_table(rows: &[MultigridBenchRow], bandwidth_gbs: Option<f64>) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "| adapter | precision | points | levels | host ms/apply (f64) | device ms/apply | MB/apply | floor ms/apply{} | effective GB/s |\n",
        floor_header(bandwidth_gbs)
    ));
    s.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.3} | {:.3} | {:.1} | {} | {:.1} |\n",
            r.adapter,
            r.precision,
            r.points,
            r.levels,
            r.host_s * 1e3,
            r.device_s * 1e3,
            r.bytes_per_apply as f64 / 1e6,
            floor_cell(r.floor_s),
            r.effective_gbs
        ));
    }
    s
}

/// The rows as a Markdown table.
pub fn bench_table(rows: &[BenchRow], bandwidth_gbs: Option<f64>) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "| adapter | precision | points | evals/s | FIRE iters/s | ms/eval | MB/eval | floor ms/eval{} | effective GB/s |\n",
        floor_header(bandwidth_gbs)
    ));
    s.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {:.1} | {:.1} | {:.3} | {:.1} | {} | {:.1} |\n",
            r.adapter,
            r.precision,
            r.points,
            r.evals_per_s,
            r.fire_iters_per_s,
            r.eval_s * 1e3,
            r.bytes_per_eval as f64 / 1e6,
            floor_cell(r.floor_s),
            r.effective_gbs
        ));
    }
    s
}
