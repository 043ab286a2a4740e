//! The multigrid V-cycle on the device (issue 15): the hierarchy's operators, inverse
//! diagonal blocks and transfers are copied to device buffers after each build, and one
//! application runs `multigrid::cycle` with every level operation a kernel
//! (shaders/mg_*.wgsl) — the preconditioner's vectors never leave the device. The
//! coarsest level's direct solve stays on the host: its right-hand side (3 reals per
//! coarse point, a few thousand) is read back once per cycle, solved and written back, so
//! one application costs `cycles` host–device synchronisations.
//!
//! Patterns (row pointers, columns, transfer weights) are uploaded once per hierarchy;
//! values (blocks, inverse blocks, Chebyshev coefficients) at every build. Commands are
//! recorded and submitted together up to each synchronisation.

use super::kernels::Kernel;
use super::layout::{grid, real_bytes, real_from_bytes};
use super::{Buf, GpuBackend, PrecisionExt};
use crate::backend::Vector;
use crate::multigrid::cycle::{self, CycleOps, Slot};
use crate::multigrid::prolongation::Prolongation;
use crate::multigrid::{LevelView, Multigrid};
use std::collections::HashMap;
use wgpu::util::DeviceExt;

/// `struct MgOp` of shaders/common.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, bytemuck::Pod, bytemuck::Zeroable)]
struct MgOp {
    n: u32,
    k: u32,
    flag: u32,
    pad: u32,
}

/// A transfer's rows on the device: row pointers, columns, weights.
struct DeviceTransfer {
    rows: usize,
    row_ptr: Buf,
    cols: Buf,
    weights: Buf,
}

struct DeviceLevel {
    n: usize,
    row_ptr: Buf,
    cols: Buf,
    blocks: Buf,
    dinv: Buf,
    /// Chebyshev coefficients (θ, s_k, t_k); absent on the coarsest level.
    coef: Option<Buf>,
    /// Interpolation from the next coarser level and restriction to it.
    p: Option<DeviceTransfer>,
    pt: Option<DeviceTransfer>,
    x: Buf,
    b: Buf,
    r: Buf,
    d: Buf,
    sol: Option<Buf>,
}

/// The device copy of one hierarchy.
pub(super) struct DeviceHierarchy {
    version: (u64, u64),
    levels: Vec<DeviceLevel>,
    /// Uniform blocks by content (one per distinct operation).
    ops: HashMap<MgOp, Buf>,
    staging: wgpu::Buffer,
}

/// A recorded command: a kernel over a grid, or a buffer copy of `bytes`.
enum Cmd {
    Dispatch(Kernel, Vec<Buf>, (u32, u32)),
    Copy(Buf, Buf, u64),
}

impl GpuBackend {
    /// r ← B q on the device; Err (nothing changed) where the hierarchy does not fit the
    /// adapter's buffer limits, and the caller applies it on the host.
    pub(super) fn device_multigrid_apply(&mut self, mg: &mut Multigrid, q: Vector, r: Vector) -> Result<(), String> {
        if self.mg.as_ref().map(|h| h.version.0) != Some(mg.version().0) {
            self.mg = None;
            self.mg_bufs.clear();
            self.bind_cache.retain(|(_, ids), _| ids.iter().all(|&i| i < MG_ID_BASE));
            self.check_hierarchy(mg)?;
            let h = self.upload_hierarchy(mg);
            self.mg = Some(h);
        } else if self.mg.as_ref().map(|h| h.version) != Some(mg.version()) {
            let mut h = self.mg.take().expect("a device hierarchy");
            self.refill_hierarchy(&mut h, mg);
            self.mg = Some(h);
        }
        self.ensure_plain(q);
        let mut h = self.mg.take().expect("a device hierarchy");
        let schedule = mg.schedule();
        if schedule.cycles > 1 && h.levels[0].sol.is_none() {
            let n = h.levels[0].n;
            h.levels[0].sol = Some(self.mg_zeroed("mg sol", 3 * n));
        }
        let mut ops = DeviceOps { gpu: self, h: &mut h, mg, input: Buf::V(q.0), cmds: Vec::new() };
        let out = cycle::apply(&mut ops, &schedule);
        let out = ops.buf(0, out);
        let bytes = 3 * ops.h.levels[0].n as u64 * ops.gpu.precision.bytes();
        ops.cmds.push(Cmd::Copy(out, Buf::V(r.0), bytes));
        ops.flush();
        self.mg = Some(h);
        self.weights[r.0] = 0.0;
        Ok(())
    }

    /// Every buffer of the hierarchy within the adapter's limits.
    fn check_hierarchy(&self, mg: &Multigrid) -> Result<(), String> {
        let (real, max_binding, max_buffer) = (self.precision.bytes(), self.max_binding, self.limits.max_buffer_size);
        for (l, v) in mg.level_views().iter().enumerate() {
            let blocks = 9 * v.a.nnz_blocks() as u64 * real;
            if blocks > max_binding.min(max_buffer) {
                return Err(format!(
                    "level {l}'s operator needs {blocks} bytes, above the adapter's storage binding limit of {} bytes",
                    max_binding.min(max_buffer)
                ));
            }
        }
        Ok(())
    }

    fn mg_buffer(&mut self, label: &str, contents: &[u8]) -> Buf {
        let usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC;
        let b = if contents.is_empty() {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 16,
                usage,
                mapped_at_creation: false,
            })
        } else {
            self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        self.mg_bufs.push(b);
        Buf::Mg(self.mg_bufs.len() - 1)
    }

    fn mg_zeroed(&mut self, label: &str, reals: usize) -> Buf {
        let bytes = vec![0u8; reals * self.precision.bytes() as usize];
        self.mg_buffer(label, &bytes)
    }

    fn mg_reals(&mut self, label: &str, data: &[f64]) -> Buf {
        let bytes = real_bytes(data, self.precision);
        self.mg_buffer(label, &bytes)
    }

    fn mg_u32(&mut self, label: &str, data: &[u32]) -> Buf {
        self.mg_buffer(label, bytemuck::cast_slice(data))
    }

    fn upload_transfer(&mut self, label: &str, t: &Prolongation) -> DeviceTransfer {
        let (row_ptr, cols, weights) = t.parts();
        let row_ptr: Vec<u32> = row_ptr.iter().map(|&k| k as u32).collect();
        DeviceTransfer {
            rows: t.n_fine,
            row_ptr: self.mg_u32(&format!("{label} rows"), &row_ptr),
            cols: self.mg_u32(&format!("{label} cols"), cols),
            weights: self.mg_reals(&format!("{label} weights"), weights),
        }
    }

    fn upload_hierarchy(&mut self, mg: &Multigrid) -> DeviceHierarchy {
        let views = mg.level_views();
        let schedule = mg.schedule();
        let mut levels = Vec::new();
        for (l, v) in views.iter().enumerate() {
            let n = v.a.n;
            let row_ptr: Vec<u32> = v.a.row_ptr.iter().map(|&k| k as u32).collect();
            let coef = schedule.smoothers.get(l).map(|c| c.table());
            levels.push(DeviceLevel {
                n,
                row_ptr: self.mg_u32("mg rows", &row_ptr),
                cols: self.mg_u32("mg cols", &v.a.cols),
                blocks: self.mg_reals("mg blocks", v.a.blocks.as_flattened()),
                dinv: self.mg_reals("mg dinv", v.dinv.as_flattened()),
                coef: coef.map(|c| self.mg_reals("mg coef", &c)),
                p: v.p.map(|p| self.upload_transfer("mg P", p)),
                pt: v.pt.map(|p| self.upload_transfer("mg Pt", p)),
                x: self.mg_zeroed("mg x", 3 * n),
                b: self.mg_zeroed("mg b", 3 * n),
                r: self.mg_zeroed("mg r", 3 * n),
                d: self.mg_zeroed("mg d", 3 * n),
                sol: None,
            });
        }
        let coarse_bytes = 3 * levels.last().map_or(1, |l| l.n) as u64 * self.precision.bytes();
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("mg coarse staging"),
            size: coarse_bytes.max(16),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        DeviceHierarchy { version: mg.version(), levels, ops: HashMap::new(), staging }
    }

    /// New values on the same patterns (the hierarchy was rebuilt at a refresh).
    fn refill_hierarchy(&mut self, h: &mut DeviceHierarchy, mg: &Multigrid) {
        let schedule = mg.schedule();
        for (l, (v, d)) in mg.level_views().iter().zip(&h.levels).enumerate() {
            self.write_mg(d.blocks, v.a.blocks.as_flattened());
            self.write_mg(d.dinv, v.dinv.as_flattened());
            if let (Some(c), Some(s)) = (d.coef, schedule.smoothers.get(l)) {
                self.write_mg(c, &s.table());
            }
        }
        h.version = mg.version();
    }

    fn write_mg(&self, b: Buf, data: &[f64]) {
        self.queue.write_buffer(self.buffer(b), 0, &real_bytes(data, self.precision));
    }
}

/// Buffer ids of the hierarchy's buffers start here (see `Buf::id`).
pub(super) const MG_ID_BASE: u32 = 1 << 20;

/// The cycle's operations recorded as device commands.
struct DeviceOps<'a> {
    gpu: &'a mut GpuBackend,
    h: &'a mut DeviceHierarchy,
    mg: &'a mut Multigrid,
    /// The vector the preconditioner is applied to.
    input: Buf,
    cmds: Vec<Cmd>,
}

impl DeviceOps<'_> {
    fn buf(&self, l: usize, s: Slot) -> Buf {
        let level = &self.h.levels[l];
        match s {
            Slot::X => level.x,
            Slot::B => level.b,
            Slot::R => level.r,
            Slot::D => level.d,
            Slot::Sol => level.sol.expect("the fine level's sum of cycles"),
            Slot::In => self.input,
        }
    }

    /// The uniform block of an operation (created at its first use).
    fn op(&mut self, n: usize, k: usize, flag: u32) -> Buf {
        let op = MgOp { n: n as u32, k: k as u32, flag, pad: 0 };
        if let Some(b) = self.h.ops.get(&op) {
            return *b;
        }
        let usage = wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST;
        let b = self.gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mg op"),
            contents: bytemuck::bytes_of(&op),
            usage,
        });
        self.gpu.mg_bufs.push(b);
        let id = Buf::Mg(self.gpu.mg_bufs.len() - 1);
        self.h.ops.insert(op, id);
        id
    }

    fn dispatch(&mut self, k: Kernel, bufs: Vec<Buf>, items: usize) {
        let g = grid(items, self.gpu.limits.max_compute_workgroups_per_dimension);
        self.cmds.push(Cmd::Dispatch(k, bufs, g));
    }

    /// Submit the recorded commands (dispatches in compute passes, copies between them).
    fn flush(&mut self) {
        let cmds = std::mem::take(&mut self.cmds);
        if cmds.is_empty() || self.gpu.is_lost() {
            return;
        }
        let mut enc = self.gpu.encoder();
        let mut i = 0;
        while i < cmds.len() {
            if let Cmd::Copy(src, dst, bytes) = &cmds[i] {
                enc.copy_buffer_to_buffer(self.gpu.buffer(*src), 0, self.gpu.buffer(*dst), 0, *bytes);
                i += 1;
                continue;
            }
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
            while let Some(Cmd::Dispatch(k, bufs, g)) = cmds.get(i) {
                self.gpu.dispatch(&mut pass, *k, bufs, *g);
                i += 1;
            }
        }
        self.gpu.queue.submit([enc.finish()]);
    }
}

impl CycleOps for DeviceOps<'_> {
    fn residual(&mut self, l: usize, x: Slot, b: Slot, r: Slot) {
        let n = self.h.levels[l].n;
        let op = self.op(n, 0, 0);
        let lv = &self.h.levels[l];
        let bufs = vec![op, lv.row_ptr, lv.cols, lv.blocks, self.buf(l, x), self.buf(l, b), self.buf(l, r)];
        self.dispatch(Kernel::MgResidual, bufs, n);
    }

    fn chebyshev(&mut self, l: usize, k: usize, from_zero: bool) {
        let n = self.h.levels[l].n;
        let op = self.op(n, k, from_zero as u32);
        let lv = &self.h.levels[l];
        let src = if from_zero { lv.b } else { lv.r };
        let coef = lv.coef.expect("a smoothed level");
        let bufs = vec![op, coef, lv.dinv, src, lv.d, lv.x];
        self.dispatch(Kernel::MgChebyshev, bufs, n);
    }

    fn restrict(&mut self, l: usize) {
        let (rows, rp, cols, w) = {
            let t = self.h.levels[l].pt.as_ref().expect("a finer level");
            (t.rows, t.row_ptr, t.cols, t.weights)
        };
        let op = self.op(rows, 0, 0);
        let bufs = vec![op, rp, cols, w, self.h.levels[l].r, self.h.levels[l + 1].b];
        self.dispatch(Kernel::MgTransfer, bufs, rows);
    }

    fn interpolate_add(&mut self, l: usize) {
        let (rows, rp, cols, w) = {
            let t = self.h.levels[l].p.as_ref().expect("a finer level");
            (t.rows, t.row_ptr, t.cols, t.weights)
        };
        let op = self.op(rows, 0, 1);
        let bufs = vec![op, rp, cols, w, self.h.levels[l + 1].x, self.h.levels[l].x];
        self.dispatch(Kernel::MgTransfer, bufs, rows);
    }

    fn coarse_solve(&mut self, l: usize) {
        // One synchronisation: B_l to the host, solved there, written to X_l.
        let n = self.h.levels[l].n;
        let bytes = 3 * n as u64 * self.gpu.precision.bytes();
        let b = self.h.levels[l].b;
        self.flush();
        let mut enc = self.gpu.encoder();
        enc.copy_buffer_to_buffer(self.gpu.buffer(b), 0, &self.h.staging, 0, bytes);
        self.gpu.queue.submit([enc.finish()]);
        let staging = self.h.staging.clone();
        let Some(raw) = self.gpu.map_read(&staging, bytes) else {
            return; // the device is lost: health() reports it
        };
        let mut x = real_from_bytes(&raw, self.gpu.precision);
        self.mg.coarse_solve(&mut x);
        self.gpu.write_mg(self.h.levels[l].x, &x);
    }

    fn copy(&mut self, l: usize, src: Slot, dst: Slot) {
        let bytes = 3 * self.h.levels[l].n as u64 * self.gpu.precision.bytes();
        self.cmds.push(Cmd::Copy(self.buf(l, src), self.buf(l, dst), bytes));
    }

    fn add(&mut self, l: usize, src: Slot, dst: Slot) {
        let n3 = 3 * self.h.levels[l].n;
        let op = self.op(n3, 0, 0);
        let bufs = vec![op, self.buf(l, src), self.buf(l, dst)];
        self.dispatch(Kernel::MgAdd, bufs, n3);
    }
}

/// The level views' sizes, for the bytes an application moves (see
/// [`apply_bytes`]).
pub fn apply_bytes_of(mg: &Multigrid, real: u64) -> u64 {
    let s = mg.schedule();
    apply_bytes(&mg.level_views(), s.smoothers.iter().map(|c| c.degree()).collect(), real, s.cycles)
}

/// Bytes one application must move at least: every operator, inverse block, transfer and
/// vector each operation touches read or written once (perfect caching of the gathers) —
/// the numerator of the memory floor, as `layout::eval_bytes` is for the evaluation.
pub fn apply_bytes(views: &[LevelView<'_>], degrees: Vec<usize>, real: u64, cycles: usize) -> u64 {
    let mut per_cycle = 0;
    for (l, v) in views.iter().enumerate() {
        let n3 = 3 * v.a.n as u64 * real;
        let residual = 4 * (v.a.n as u64 + 1) + v.a.nnz_blocks() as u64 * (4 + 9 * real) + 3 * n3;
        let Some(&degree) = degrees.get(l) else {
            per_cycle += 2 * n3; // the coarsest right-hand side out, its solution in
            continue;
        };
        // Chebyshev: inverse blocks, source, step read and written, x read and written.
        let chebyshev = 9 * v.a.n as u64 * real + 5 * n3;
        let transfer = |t: &Prolongation, n_in: u64, add: bool| {
            let (_, cols, _) = t.parts();
            4 * (t.n_fine as u64 + 1)
                + cols.len() as u64 * (4 + real)
                + 3 * n_in * real
                + (1 + add as u64) * 3 * t.n_fine as u64 * real
        };
        let coarse_n = views[l + 1].a.n as u64;
        per_cycle += (2 * degree as u64) * chebyshev
            + (2 * degree as u64) * residual
            + transfer(v.pt.expect("a finer level"), v.a.n as u64, false)
            + transfer(v.p.expect("a finer level"), coarse_n, true);
    }
    let fine = 3 * views[0].a.n as u64 * real;
    cycles as u64 * per_cycle + 2 * fine
}
