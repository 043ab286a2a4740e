//! Checks of the device itself, for the test suite and `benches/gpu-check.sh`: every
//! built-in and operation the kernels use applied on the device, and every kernel compiled
//! in every variant.

use super::kernels::{self, Kernel};
use super::layout::{grid, real_bytes, real_from_bytes, Dims};
use super::{adapter, GpuBackend, GpuError, GpuOptions, Precision, PrecisionExt};
use wgpu::util::DeviceExt;

impl GpuBackend {
    /// Apply every operation and built-in the kernels use to the pairs (a[i], b[i]) on the
    /// device (test support; see shaders/builtins_check.wgsl for the 16 + 4 outputs).
    /// Returns (real outputs, 16 per pair; accumulator outputs, 4 per pair).
    pub fn check_builtins(&mut self, a: &[f64], b: &[f64]) -> Result<(Vec<f64>, Vec<f64>), GpuError> {
        assert_eq!(a.len(), b.len());
        let n = a.len();
        let p = self.precision;
        let st = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC;
        let mk = |label: &str, contents: &[u8]| {
            self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: st,
            })
        };
        let ba = mk("check a", &real_bytes(a, p));
        let bb = mk("check b", &real_bytes(b, p));
        let out = mk("check out", &vec![0u8; 16 * n * p.bytes() as usize]);
        let out_acc = mk("check out acc", &vec![0u8; 4 * n * self.acc.bytes() as usize]);
        let mut dims = Dims::zeroed_dims();
        dims.n_comp = n as u32;
        let dbuf = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("check dims"),
            contents: bytemuck::bytes_of(&dims),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let layout = self.pipes[Kernel::BuiltinsCheck.index()].as_ref().unwrap().get_bind_group_layout(0);
        let bg = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("check"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: dbuf.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: ba.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: bb.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: out.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 4, resource: out_acc.as_entire_binding() },
            ],
        });
        let g = grid(n, self.limits.max_compute_workgroups_per_dimension);
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: None, timestamp_writes: None });
            pass.set_pipeline(self.pipes[Kernel::BuiltinsCheck.index()].as_ref().unwrap());
            pass.set_bind_group(0, &bg, &[]);
            pass.dispatch_workgroups(g.0, g.1, 1);
        }
        let read = |enc: &mut wgpu::CommandEncoder, src: &wgpu::Buffer| {
            let s = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("check staging"),
                size: src.size(),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            enc.copy_buffer_to_buffer(src, 0, &s, 0, src.size());
            s
        };
        let s1 = read(&mut enc, &out);
        let s2 = read(&mut enc, &out_acc);
        self.queue.submit([enc.finish()]);
        let r1 = self.map_read(&s1, s1.size());
        let r2 = self.map_read(&s2, s2.size());
        self.health()?;
        Ok((real_from_bytes(&r1.unwrap(), p), real_from_bytes(&r2.unwrap(), self.acc)))
    }
}

/// What [`compile_all_variants`] built.
#[derive(Debug, Clone)]
pub struct CompileReport {
    pub adapter: String,
    pub has_f64: bool,
    /// (variant "real f64, acc f64", kernel name) of every pipeline created.
    pub compiled: Vec<(String, String)>,
}

/// Create the pipeline of every kernel in every variant the adapter supports (all three
/// where it has SHADER_F64): the "every shader compiles" check.
pub fn compile_all_variants(opts: &GpuOptions) -> Result<CompileReport, GpuError> {
    let inst = adapter::instance();
    let ad = adapter::choose(&inst, adapter::wanted_name(&opts.adapter), Precision::F32)?;
    let rep = adapter::report(&ad);
    let (device, _queue) = pollster::block_on(ad.request_device(&wgpu::DeviceDescriptor {
        label: Some("thinsheet compile check"),
        required_features: if rep.f64 { wgpu::Features::SHADER_F64 } else { wgpu::Features::empty() },
        required_limits: ad.limits(),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .map_err(|e| GpuError::RequestDevice { adapter: rep.name.clone(), message: e.to_string() })?;
    let mut compiled = Vec::new();
    for (real, acc) in kernels::variants(rep.f64) {
        for k in Kernel::ALL {
            kernels::build(&device, k, real, acc, &rep.name)?;
            compiled.push((format!("real {}, acc {}", real.name(), acc.name()), k.name()));
        }
    }
    Ok(CompileReport { adapter: rep.describe(), has_f64: rep.f64, compiled })
}
