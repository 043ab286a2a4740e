//! The GPU backend: the four evaluation passes of `cpu_eval.rs`, the vector operations of
//! [`Backend`] and FIRE 2.0 as WGSL compute kernels through wgpu (Vulkan, Metal, DX12).
//!
//! - Lattice, operators and material are uploaded once ([`layout`]); vectors (x, v, g, …)
//!   live on the device, one buffer each, in the evaluation precision.
//! - Evaluation: pass 1 per edge (Δ, θ, ∂θ/∂x), pass 2 per triangle (densities, ∂E/∂Δ,
//!   ∂E/∂θ, energy partials), pass 3 per edge (gather of the two triangle slots and the
//!   chain rule), pass 4 per point (fixed-order CSR gather, wall, push, reaction, held
//!   mask), then a one-workgroup reduction of the partials. No float atomics: every sum has
//!   a fixed order, so two runs give bitwise identical results.
//! - Operations returning a scalar (`evaluate`, `dot`, `point_norms`, `download`) read a
//!   small buffer back and are counted by [`Backend::syncs`].
//! - [`Backend::fire_steps`] records a whole batch of FIRE iterations (10 dispatches each)
//!   into command buffers; FIRE's scalars live in a device buffer updated by a one-thread
//!   kernel mirroring `minimize::fire::update_scalars`; converged or failed runs switch the
//!   remaining recorded kernels off by a flag; the host reads one status record per batch.
//!
//! Positions in f32 are stored relative to an anchor ([`anchor`]): f32 rounding then
//! scales with how far points moved since the anchor, not with their distance from the
//! origin. In f64 the anchor stays zero and the kernels compute what the CPU computes.
//!
//! Precision: f64 needs `Features::SHADER_F64` (Vulkan, DX12). Reductions and FIRE's
//! scalars use f64 whenever the adapter has it, also with f32 evaluation. The kernels use
//! only exactly rounded operations (see shaders/common.wgsl for the f64 atan2).
//!
//! Errors (no adapter, no f64, too large, device lost) are [`GpuError`] values; the
//! library prints nothing. A device lost after construction makes the `Backend` methods
//! return NaN and is reported by [`GpuBackend::health`].

pub mod adapter;
pub mod anchor;
pub mod bench;
pub mod checks;
pub mod error;
mod fire;
pub mod kernels;
pub mod layout;
pub mod multigrid;

pub use adapter::{list_adapters, AdapterReport};
pub use bench::{bench_gpu, bench_multigrid, bench_table, multigrid_table, BenchRow, MultigridBenchRow};
pub use checks::{compile_all_variants, CompileReport};
pub use error::{GpuError, HOW_TO_GET_AN_ADAPTER};
pub use kernels::Kernel;

use super::{Backend, BackendInfo, Eval, Vector};
use crate::model::{Energy, Model};
use layout::{grid, groups, real_bytes, real_from_bytes, Dims};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use wgpu::util::DeviceExt;

/// Scalar type of the evaluation (the backend interface's enum).
pub use crate::backend::Precision;

/// What the GPU code needs to know of a [`Precision`].
pub trait PrecisionExt: Copy {
    /// "f32" or "f64" (also the WGSL type name).
    fn name(self) -> &'static str;
    fn wgsl(self) -> &'static str {
        self.name()
    }
    /// Bytes of one real.
    fn bytes(self) -> u64;
}

impl PrecisionExt for Precision {
    fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        }
    }
    fn bytes(self) -> u64 {
        match self {
            Precision::F32 => 4,
            Precision::F64 => 8,
        }
    }
}

/// "f32"/"single" or "f64"/"double".
pub fn parse_precision(s: &str) -> Option<Precision> {
    match s.to_ascii_lowercase().as_str() {
        "f32" | "single" => Some(Precision::F32),
        "f64" | "double" => Some(Precision::F64),
        _ => None,
    }
}

/// How to open the GPU backend.
#[derive(Debug, Clone)]
pub struct GpuOptions {
    /// Substring of the adapter name (case-insensitive); else `WGPU_ADAPTER_NAME`; else
    /// the best adapter (discrete first, software last).
    pub adapter: Option<String>,
    pub precision: Precision,
    /// Lower the storage-binding limit used by the size check to this many bytes (tests,
    /// and to rehearse a smaller device); never raises the adapter's own limit.
    pub max_binding_size: Option<u64>,
    /// Accumulate reductions in f32 even where the adapter has f64 (for tests).
    pub f32_accumulation: bool,
    /// f32 only: store positions as absolute coordinates, not relative to an anchor (the
    /// formulation before issue 11, kept to measure what the anchor gains).
    pub absolute_f32: bool,
}

impl Default for GpuOptions {
    /// Best adapter, f64.
    fn default() -> Self {
        GpuOptions {
            adapter: None,
            precision: Precision::F64,
            max_binding_size: None,
            f32_accumulation: false,
            absolute_f32: false,
        }
    }
}

/// Device buffers that are not vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Buf {
    Dims,
    Prm,
    EdgePts,
    /// Per edge: the anchor's edge vectors, |E|² − ℓ₀², ℓ₀ (anchor::EREF reals).
    ERef,
    /// The anchor (3N reals).
    Anchor,
    EdgeVal,
    Dth,
    TriEdges,
    TriData,
    TriGrad,
    EdgeSlots,
    Csr,
    TPart,
    RPart,
    FPart,
    VPart,
    RedOut,
    /// Control block of stand-alone evaluations (active = 1, count = 0).
    ECtrl,
    /// FIRE's scalars.
    Fire,
    /// Scalars of the generic vector operations.
    Opp,
    V(usize),
    /// A buffer of the multigrid hierarchy's device copy ([`multigrid`]).
    Mg(usize),
}

impl Buf {
    fn id(self) -> u32 {
        match self {
            Buf::V(i) => 100 + i as u32,
            Buf::Mg(i) => multigrid::MG_ID_BASE + i as u32,
            b => {
                const ORDER: [Buf; 20] = [
                    Buf::Dims,
                    Buf::Prm,
                    Buf::EdgePts,
                    Buf::ERef,
                    Buf::Anchor,
                    Buf::EdgeVal,
                    Buf::Dth,
                    Buf::TriEdges,
                    Buf::TriData,
                    Buf::TriGrad,
                    Buf::EdgeSlots,
                    Buf::Csr,
                    Buf::TPart,
                    Buf::RPart,
                    Buf::FPart,
                    Buf::VPart,
                    Buf::RedOut,
                    Buf::ECtrl,
                    Buf::Fire,
                    Buf::Opp,
                ];
                ORDER.iter().position(|o| *o == b).unwrap() as u32
            }
        }
    }
}

/// Bytes of the Fire/control block: 16 u32 then 32 accumulators.
pub(crate) fn ctrl_bytes(acc: Precision) -> u64 {
    64 + 32 * acc.bytes()
}

pub struct GpuBackend {
    model: Model,
    precision: Precision,
    acc: Precision,
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter: AdapterReport,
    limits: wgpu::Limits,
    pipes: Vec<Option<wgpu::ComputePipeline>>,
    bufs: HashMap<Buf, wgpu::Buffer>,
    vecs: Vec<wgpu::Buffer>,
    /// Affine weight of each vector: its value is stored + weight·anchor (see [`anchor`]).
    weights: Vec<f64>,
    /// Whether positions are anchored (f32 unless `absolute_f32`).
    anchored: bool,
    /// The anchor (f32 values), once positions were first uploaded.
    anchor: Option<Vec<f64>>,
    /// A checkpoint's stored part of x, used by the next `upload_positions` of exactly
    /// the values it stands for (so that a resume is bit for bit).
    pending_offset: Option<Vec<f64>>,
    staging: wgpu::Buffer,
    vec_staging: Option<wgpu::Buffer>,
    bind_cache: HashMap<(Kernel, Vec<u32>), wgpu::BindGroup>,
    grid_e: (u32, u32),
    grid_t: (u32, u32),
    grid_p: (u32, u32),
    grid_c: (u32, u32),
    n_free: usize,
    syncs: u64,
    lost: Arc<Mutex<Option<String>>>,
    /// The multigrid hierarchy's device copy and its buffers.
    mg: Option<multigrid::DeviceHierarchy>,
    mg_bufs: Vec<wgpu::Buffer>,
    /// The storage-binding limit the size checks use (`GpuOptions::max_binding_size`).
    max_binding: u64,
}

const STAGING_BYTES: u64 = 1024;

impl GpuBackend {
    /// Open an adapter, check the lattice fits, compile the kernels and upload the model.
    pub fn new(model: Model, opts: &GpuOptions) -> Result<GpuBackend, GpuError> {
        let inst = adapter::instance();
        let ad = adapter::choose(&inst, adapter::wanted_name(&opts.adapter), opts.precision)?;
        let rep = adapter::report(&ad);
        let has_f64 = rep.f64;
        let acc = if has_f64 && !opts.f32_accumulation { Precision::F64 } else { Precision::F32 };
        let limits = ad.limits();
        let max_binding = opts
            .max_binding_size
            .map(|m| m.min(limits.max_storage_buffer_binding_size))
            .unwrap_or(limits.max_storage_buffer_binding_size);
        check_model(&model, opts.precision, acc, &rep.name, max_binding, limits.max_buffer_size)?;
        check_limits(&limits, &rep.name)?;

        let features = if acc == Precision::F64 || opts.precision == Precision::F64 {
            wgpu::Features::SHADER_F64
        } else {
            wgpu::Features::empty()
        };
        let (device, queue) = pollster::block_on(ad.request_device(&wgpu::DeviceDescriptor {
            label: Some("thinsheet"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::RequestDevice { adapter: rep.name.clone(), message: e.to_string() })?;

        let lost = Arc::new(Mutex::new(None::<String>));
        {
            let l = lost.clone();
            device.set_device_lost_callback(move |reason, msg| {
                let mut g = l.lock().unwrap_or_else(|p| p.into_inner());
                g.get_or_insert(format!("{reason:?}: {msg}"));
            });
            let l = lost.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                let mut g = l.lock().unwrap_or_else(|p| p.into_inner());
                g.get_or_insert(format!("{e}"));
            }));
        }

        let mut pipes: Vec<Option<wgpu::ComputePipeline>> = vec![None; Kernel::ALL.len()];
        for k in Kernel::ALL {
            pipes[k.index()] = Some(kernels::build(&device, k, opts.precision, acc, &rep.name)?);
        }

        let max_dim = limits.max_compute_workgroups_per_dimension;
        let n = model.n_points;
        let grid_e = grid(model.n_edges(), max_dim);
        let grid_t = grid(model.n_triangles(), max_dim);
        let grid_p = grid(n, max_dim);
        let grid_c = grid(3 * n, max_dim);
        let packed = layout::pack(&model);
        let p = opts.precision;
        let n_free = model.n_free();
        let dims = Dims {
            n_points: n as u32,
            n_edges: model.n_edges() as u32,
            n_tris: model.n_triangles() as u32,
            n_comp: 3 * n as u32,
            center: model.center as u32,
            wall_on: model.wall.is_some() as u32,
            push_on: model.push.is_some() as u32,
            push_pt: model.push.map(|(c, _)| c as u32).unwrap_or(u32::MAX),
            held_off: packed.held_off,
            inc_off: packed.inc_off,
            n_wg_tri: groups(grid_t),
            n_wg_pts: groups(grid_p),
            n_free: n_free as u32,
            anchored: (p == Precision::F32 && !opts.absolute_f32) as u32,
            pad: [0; 2],
        };
        let st = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC;
        let init = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
        };
        let zeroed = |label: &str, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage: st,
                mapped_at_creation: false,
            })
        };
        let mut bufs = HashMap::new();
        bufs.insert(
            Buf::Dims,
            init("dims", bytemuck::bytes_of(&dims), wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST),
        );
        bufs.insert(Buf::Prm, init("prm", &real_bytes(&packed.prm, p), st));
        bufs.insert(Buf::EdgePts, init("edge_pts", bytemuck::cast_slice(&packed.edge_pts), st));
        bufs.insert(Buf::ERef, init("eref", &real_bytes(&anchor::edge_reference(&model, None), p), st));
        bufs.insert(Buf::Anchor, init("anchor", &real_bytes(&anchor::point_reference(&model, None), p), st));
        bufs.insert(Buf::EdgeSlots, init("edge_slots", bytemuck::cast_slice(&packed.edge_slots), st));
        bufs.insert(Buf::TriEdges, init("tri_edges", bytemuck::cast_slice(&packed.tri_edges), st));
        bufs.insert(Buf::TriData, init("tri_data", &real_bytes(&packed.tri_data, p), st));
        bufs.insert(Buf::Csr, init("csr", bytemuck::cast_slice(&packed.csr), st));
        let (e, t) = (model.n_edges() as u64, model.n_triangles() as u64);
        bufs.insert(Buf::EdgeVal, zeroed("edge_val", 2 * e * p.bytes()));
        bufs.insert(Buf::Dth, zeroed("dth", 12 * e * p.bytes()));
        bufs.insert(Buf::TriGrad, zeroed("tri_grad", 6 * t * p.bytes()));
        bufs.insert(Buf::TPart, zeroed("tri partials", 3 * groups(grid_t) as u64 * acc.bytes()));
        bufs.insert(Buf::RPart, zeroed("wall partials", (groups(grid_p) as u64 + 2) * acc.bytes()));
        bufs.insert(Buf::FPart, zeroed("point partials", 4 * groups(grid_p) as u64 * acc.bytes()));
        bufs.insert(Buf::VPart, zeroed("v partials", groups(grid_p) as u64 * acc.bytes()));
        bufs.insert(Buf::RedOut, zeroed("reduction out", 4 * acc.bytes()));
        bufs.insert(Buf::Fire, zeroed("fire", ctrl_bytes(acc)));
        bufs.insert(Buf::Opp, zeroed("op scalars", 4 * p.bytes()));
        let mut ectrl = fire::Ctrl::new();
        ectrl.u[fire::U_ACTIVE] = 1;
        bufs.insert(Buf::ECtrl, init("eval ctrl", &ectrl.to_bytes(acc), st));
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("staging"),
            size: STAGING_BYTES,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let b = GpuBackend {
            model,
            precision: p,
            acc,
            device,
            queue,
            adapter: rep,
            limits,
            pipes,
            bufs,
            vecs: Vec::new(),
            weights: Vec::new(),
            anchored: p == Precision::F32 && !opts.absolute_f32,
            anchor: None,
            pending_offset: None,
            staging,
            vec_staging: None,
            bind_cache: HashMap::new(),
            grid_e,
            grid_t,
            grid_p,
            grid_c,
            n_free,
            syncs: 0,
            lost,
            mg: None,
            mg_bufs: Vec::new(),
            max_binding,
        };
        b.health()?;
        Ok(b)
    }

    /// "name (backend, type, driver …, f64 yes|no)", for tests and logs to print.
    pub fn adapter_description(&self) -> String {
        self.adapter.describe()
    }
    /// The adapter with the evaluation's precision and the reductions' accumulator type.
    pub fn describe(&self) -> String {
        format!(
            "adapter: {} (precision {}, reductions {})",
            self.adapter.describe(),
            self.precision().name(),
            self.accumulation().name()
        )
    }
    pub fn adapter_report(&self) -> &AdapterReport {
        &self.adapter
    }
    pub fn precision(&self) -> Precision {
        self.precision
    }
    /// Type of reductions and FIRE scalars on this device.
    pub fn accumulation(&self) -> Precision {
        self.acc
    }
    /// The limits the device was created with (the adapter's own).
    pub fn limits(&self) -> &wgpu::Limits {
        &self.limits
    }
    /// Bytes one evaluation must move at least (see `layout::eval_bytes`).
    pub fn eval_bytes(&self) -> u64 {
        layout::eval_bytes(&self.model, self.precision, self.anchored)
    }

    /// Ok while the device works; the loss or command error otherwise.
    pub fn health(&self) -> Result<(), GpuError> {
        match self.lost.lock().unwrap_or_else(|p| p.into_inner()).clone() {
            None => Ok(()),
            Some(m) => Err(GpuError::DeviceLost { adapter: self.adapter.name.clone(), message: m }),
        }
    }
    fn is_lost(&self) -> bool {
        self.lost.lock().unwrap_or_else(|p| p.into_inner()).is_some()
    }
    fn set_lost(&self, msg: String) {
        self.lost.lock().unwrap_or_else(|p| p.into_inner()).get_or_insert(msg);
    }

    fn buffer(&self, b: Buf) -> &wgpu::Buffer {
        match b {
            Buf::V(i) => &self.vecs[i],
            Buf::Mg(i) => &self.mg_bufs[i],
            b => &self.bufs[&b],
        }
    }

    fn bind_group(&mut self, k: Kernel, bufs: &[Buf]) -> wgpu::BindGroup {
        let key = (k, bufs.iter().map(|b| b.id()).collect::<Vec<_>>());
        if let Some(bg) = self.bind_cache.get(&key) {
            return bg.clone();
        }
        let layout = self.pipes[k.index()].as_ref().unwrap().get_bind_group_layout(0);
        let entries: Vec<wgpu::BindGroupEntry> = bufs
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry { binding: i as u32, resource: self.buffer(*b).as_entire_binding() })
            .collect();
        let bg = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("thinsheet"),
            layout: &layout,
            entries: &entries,
        });
        self.bind_cache.insert(key, bg.clone());
        bg
    }

    fn dispatch(&mut self, pass: &mut wgpu::ComputePass<'_>, k: Kernel, bufs: &[Buf], g: (u32, u32)) {
        let bg = self.bind_group(k, bufs);
        pass.set_pipeline(self.pipes[k.index()].as_ref().unwrap());
        pass.set_bind_group(0, &bg, &[]);
        pass.dispatch_workgroups(g.0, g.1, 1);
    }

    /// The evaluation passes at x into g under control block `ctrl`.
    fn record_eval(&mut self, pass: &mut wgpu::ComputePass<'_>, x: Buf, g: Buf, ctrl: Buf) {
        use Buf::*;
        let (ge, gt, gp) = (self.grid_e, self.grid_t, self.grid_p);
        self.dispatch(pass, Kernel::Edge, &[Dims, ctrl, x, EdgePts, ERef, EdgeVal, Dth], ge);
        self.dispatch(pass, Kernel::Triangle, &[Dims, ctrl, Prm, TriEdges, TriData, EdgeVal, TriGrad, TPart], gt);
        self.dispatch(pass, Kernel::EdgeGather, &[Dims, ctrl, x, EdgePts, ERef, EdgeSlots, TriGrad, Dth], ge);
        self.dispatch(pass, Kernel::Vertex, &[Dims, ctrl, Prm, x, Csr, Dth, g, RPart, Anchor], gp);
        self.dispatch(pass, Kernel::EnergyReduce, &[Dims, ctrl, TPart, RPart], (1, 1));
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("thinsheet") })
    }

    /// Run `f` in one compute pass, then optionally copy `read` (size bytes) into the staging
    /// buffer, submit, and return the bytes read back (one sync).
    fn run<F>(&mut self, f: F, read: Option<(Buf, u64)>) -> Option<Vec<u8>>
    where
        F: FnOnce(&mut Self, &mut wgpu::ComputePass<'_>),
    {
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
            f(self, &mut pass);
        }
        if let Some((b, size)) = read {
            enc.copy_buffer_to_buffer(self.buffer(b), 0, &self.staging, 0, size);
        }
        self.queue.submit([enc.finish()]);
        read.and_then(|(_, size)| {
            let st = self.staging.clone();
            self.map_read(&st, size)
        })
    }

    /// Map `buf` (MAP_READ) and copy out `size` bytes; counts one sync.
    fn map_read(&mut self, buf: &wgpu::Buffer, size: u64) -> Option<Vec<u8>> {
        self.syncs += 1;
        let slice = buf.slice(0..size);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        if let Err(e) = self.device.poll(wgpu::PollType::wait_indefinitely()) {
            self.set_lost(format!("poll: {e}"));
            return None;
        }
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                self.set_lost(format!("map: {e}"));
                return None;
            }
            Err(_) => {
                self.set_lost("map callback dropped".into());
                return None;
            }
        }
        let out = match slice.get_mapped_range() {
            Ok(v) => v.to_vec(),
            Err(e) => {
                self.set_lost(format!("mapped range: {e}"));
                return None;
            }
        };
        buf.unmap();
        if self.is_lost() {
            return None;
        }
        Some(out)
    }

    fn write_opp(&self, vals: &[f64]) {
        self.queue.write_buffer(self.buffer(Buf::Opp), 0, &real_bytes(vals, self.precision));
    }

    fn acc_values(&self, b: &[u8]) -> Vec<f64> {
        real_from_bytes(b, self.acc)
    }
}

impl Dims {
    fn zeroed_dims() -> Dims {
        bytemuck::Zeroable::zeroed()
    }
}

/// Refuse a model whose buffers exceed the limits (see `layout::check_fits`).
pub fn check_model(
    model: &Model,
    real: Precision,
    acc: Precision,
    adapter: &str,
    max_binding: u64,
    max_buffer: u64,
) -> Result<(), GpuError> {
    if model.n_edges() >= (1 << 30) {
        return Err(GpuError::TooLarge {
            adapter: adapter.into(),
            buffer: "csr (edge index in 30 bits)".into(),
            bytes: model.n_edges() as u64,
            limit_name: "edges",
            limit: 1 << 30,
        });
    }
    layout::check_fits(&layout::buffer_plan(model, real, acc), adapter, max_binding, max_buffer)
}

fn check_limits(l: &wgpu::Limits, adapter: &str) -> Result<(), GpuError> {
    let need = [
        (l.max_storage_buffers_per_shader_stage as u64, 8, "max_storage_buffers_per_shader_stage"),
        (l.max_compute_invocations_per_workgroup as u64, 256, "max_compute_invocations_per_workgroup"),
        (l.max_compute_workgroup_size_x as u64, 256, "max_compute_workgroup_size_x"),
        (l.max_compute_workgroup_storage_size as u64, 8 * 1024 + 16, "max_compute_workgroup_storage_size"),
    ];
    for (have, want, name) in need {
        if have < want {
            return Err(GpuError::RequestDevice {
                adapter: adapter.into(),
                message: format!("{name} is {have}, thinsheet's kernels need {want}"),
            });
        }
    }
    Ok(())
}

fn nan_eval() -> Eval {
    let n = f64::NAN;
    Eval { energy: Energy { stretching: n, bending_mean: n, bending_gauss: n, rim: n, push: n }, reaction: n }
}

impl Backend for GpuBackend {
    fn health(&self) -> Result<(), String> {
        GpuBackend::health(self).map_err(|e| e.to_string())
    }
    fn info(&self) -> BackendInfo {
        BackendInfo {
            kind: "gpu".into(),
            device: format!("{}; reductions in {}", self.adapter.describe(), self.acc.name()),
            precision: self.precision.name().into(),
        }
    }
    fn model(&self) -> &Model {
        &self.model
    }
    fn alloc(&mut self) -> Vector {
        let size = (3 * self.model.n_points as u64 * self.precision.bytes()).max(16);
        let b = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("vector"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        self.vecs.push(b);
        self.weights.push(0.0);
        Vector(self.vecs.len() - 1)
    }
    fn upload(&mut self, v: Vector, data: &[f64]) {
        assert_eq!(data.len(), self.len(), "upload: wrong length");
        self.write_stored(v, data, 0.0);
    }
    fn upload_positions(&mut self, v: Vector, data: &[f64]) {
        assert_eq!(data.len(), self.len(), "upload: wrong length");
        if !self.anchored {
            return self.write_stored(v, data, 1.0);
        }
        if self.anchor.is_none() {
            self.set_anchor(anchor::anchor_for(data));
        }
        let a = self.anchor.as_ref().unwrap();
        let u = match self.pending_offset.take() {
            Some(u) if anchor::value(&u, 1.0, Some(a)) == data => u,
            _ => data.iter().zip(a).map(|(&x, &a)| anchor::round32(x - a)).collect(),
        };
        self.write_stored(v, &u, 1.0);
    }
    fn recenter(&mut self, x: Vector) {
        if !self.anchored || self.anchor.is_none() || self.is_lost() {
            return;
        }
        self.ensure_positions(x);
        let old = self.anchor.clone().unwrap();
        let value = self.download(x);
        if value.iter().any(|v| !v.is_finite()) {
            return; // a diverged state keeps its anchor; the run stops on it anyway
        }
        let new = anchor::anchor_for(&value);
        for i in 0..self.vecs.len() {
            let w = self.weights[i];
            if w != 0.0 {
                let u = self.download_stored(Vector(i));
                self.write_stored(Vector(i), &anchor::rebased(&u, w, &old, &new), w);
            }
        }
        self.set_anchor(new);
    }
    fn recenter_interval(&self) -> Option<u64> {
        self.anchored.then_some(anchor::RECENTER_ITERS)
    }
    fn representation(&mut self, x: Vector) -> Vec<(String, Vec<f64>)> {
        if !self.anchored || self.anchor.is_none() {
            return Vec::new();
        }
        self.ensure_positions(x);
        let a = self.anchor.clone().unwrap();
        vec![(anchor::ANCHOR_NAME.into(), a), (anchor::OFFSET_NAME.into(), self.download_stored(x))]
    }
    fn restore_representation(&mut self, part: &dyn Fn(&str) -> Option<Vec<f64>>) -> Result<(), String> {
        let (Some(a), Some(u)) = (part(anchor::ANCHOR_NAME), part(anchor::OFFSET_NAME)) else {
            return Ok(()); // written by another backend: positions are anchored on upload
        };
        if !self.anchored {
            return Ok(());
        }
        if a.len() != self.len() || u.len() != self.len() {
            return Err(format!("its anchor holds {} values, the scene needs {}", a.len(), self.len()));
        }
        self.set_anchor(a);
        self.pending_offset = Some(u);
        Ok(())
    }
    fn download(&mut self, v: Vector) -> Vec<f64> {
        let u = self.download_stored(v);
        anchor::value(&u, self.weights[v.0], self.anchor.as_deref())
    }
    fn evaluate(&mut self, x: Vector, g: Vector) -> Eval {
        assert_ne!(x, g, "evaluate: x and g must differ");
        if self.is_lost() {
            return nan_eval();
        }
        self.ensure_positions(x);
        self.weights[g.0] = 0.0;
        let size = ctrl_bytes(self.acc);
        match self.run(|b, pass| b.record_eval(pass, Buf::V(x.0), Buf::V(g.0), Buf::ECtrl), Some((Buf::ECtrl, size))) {
            Some(bytes) => fire::Ctrl::from_bytes(&bytes, self.acc).eval(),
            None => nan_eval(),
        }
    }
    fn dot(&mut self, a: Vector, b: Vector) -> f64 {
        self.ensure_plain(a);
        self.ensure_plain(b);
        self.reduce(a, b).map(|r| r[2]).unwrap_or(f64::NAN)
    }
    fn axpby(&mut self, a: f64, x: Vector, b: f64, y: Vector) {
        let gc = self.grid_c;
        if x == y {
            self.weights[y.0] *= a + b;
            self.write_opp(&[a + b]);
            self.run(|s, pass| s.dispatch(pass, Kernel::Scale, &[Buf::Dims, Buf::Opp, Buf::V(y.0)], gc), None);
        } else {
            self.weights[y.0] = a * self.weights[x.0] + b * self.weights[y.0];
            self.write_opp(&[a, b]);
            self.run(
                |s, pass| s.dispatch(pass, Kernel::Axpby, &[Buf::Dims, Buf::Opp, Buf::V(x.0), Buf::V(y.0)], gc),
                None,
            );
        }
    }
    fn axpy_weighted(&mut self, a: f64, w: Vector, x: Vector, y: Vector) {
        assert!(w != y && x != y, "aliasing vector arguments");
        self.ensure_plain(w);
        self.ensure_plain(x);
        let gc = self.grid_c;
        self.write_opp(&[a]);
        self.run(
            |s, pass| {
                s.dispatch(
                    pass,
                    Kernel::AxpyWeighted,
                    &[Buf::Dims, Buf::Opp, Buf::V(w.0), Buf::V(x.0), Buf::V(y.0)],
                    gc,
                )
            },
            None,
        );
    }
    fn copy(&mut self, src: Vector, dst: Vector) {
        if src == dst {
            return;
        }
        self.weights[dst.0] = self.weights[src.0];
        let size = 3 * self.model.n_points as u64 * self.precision.bytes();
        let mut enc = self.encoder();
        enc.copy_buffer_to_buffer(&self.vecs[src.0], 0, &self.vecs[dst.0], 0, size);
        self.queue.submit([enc.finish()]);
    }
    fn step_capped(&mut self, x: Vector, v: Vector, dt: f64, cap: Vector) {
        assert!(x != v && x != cap, "aliasing vector arguments");
        self.ensure_plain(v);
        self.ensure_plain(cap);
        let gp = self.grid_p;
        self.write_opp(&[dt]);
        self.run(
            |s, pass| {
                s.dispatch(
                    pass,
                    Kernel::StepCapped,
                    &[Buf::Dims, Buf::Opp, Buf::V(x.0), Buf::V(v.0), Buf::V(cap.0)],
                    gp,
                )
            },
            None,
        );
    }
    fn point_norms(&mut self, v: Vector) -> (f64, f64) {
        match self.reduce(v, v) {
            Some(r) => {
                let nf = (self.n_free as f64).max(1.0);
                (r[0].sqrt(), (r[1] / nf).sqrt())
            }
            None => (f64::NAN, f64::NAN),
        }
    }
    fn syncs(&self) -> u64 {
        self.syncs
    }
    fn multigrid_apply(&mut self, mg: &mut crate::multigrid::Multigrid, q: Vector, r: Vector) -> bool {
        if self.device_multigrid_apply(mg, q, r).is_ok() {
            return true;
        }
        // The hierarchy exceeds the adapter's buffer limits: the host applies it.
        let mut v = self.download(q);
        mg.apply(&mut v);
        self.upload(r, &v);
        false
    }
    fn fire_steps(
        &mut self,
        state: &mut crate::backend::fire_batch::FireState,
        steps: usize,
    ) -> Option<crate::backend::fire_batch::FireBatch> {
        Some(fire::fire_steps(self, state, steps))
    }
}

impl GpuBackend {
    /// (max free |a_p|², Σ free |a_p|², a·b, a·a) — one sync.
    fn reduce(&mut self, a: Vector, b: Vector) -> Option<[f64; 4]> {
        if self.is_lost() {
            return None;
        }
        let gp = self.grid_p;
        let size = 4 * self.acc.bytes();
        let bytes = self.run(
            |s, pass| {
                s.dispatch(
                    pass,
                    Kernel::Norms,
                    &[Buf::Dims, Buf::ECtrl, Buf::V(a.0), Buf::V(b.0), Buf::Csr, Buf::FPart],
                    gp,
                );
                s.dispatch(pass, Kernel::Reduce4, &[Buf::Dims, Buf::FPart, Buf::RedOut], (1, 1));
            },
            Some((Buf::RedOut, size)),
        )?;
        let v = self.acc_values(&bytes);
        Some([v[0], v[1], v[2], v[3]])
    }
}
