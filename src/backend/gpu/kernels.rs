//! The WGSL kernels: one source file per kernel in `shaders/`, assembled as
//! `header + shaders/common.wgsl (+ shaders/physics.wgsl) + shaders/<kernel>.wgsl`, where the header fixes the scalar
//! types (`alias real = f32|f64; alias acc = f32|f64;`). Naga's WGSL needs no `enable`
//! for f64: the device feature `SHADER_F64` alone admits the type.
//!
//! Variants: (real, acc) = (f32, f32), (f32, f64) and (f64, f64). `acc` is the type of
//! reductions and FIRE's scalars; it is f64 whenever the adapter has SHADER_F64 (also for
//! f32 evaluation), so sums of f32 terms are accumulated in f64 where available.
//!
//! All kernels use workgroups of 256 invocations (a multiple of every SIMD width in
//! practice: 8 on lavapipe, 32 on NVIDIA, 32/64 on AMD, and the size of the shared-memory
//! reduction trees; 256·4 accumulators of f64 = 8 KiB of workgroup memory, half the
//! WebGPU default limit). Each kernel binds at most 8 storage buffers plus one uniform,
//! within the WebGPU default of 8 storage buffers per stage.

use super::{Precision, PrecisionExt};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kernel {
    Edge,
    Triangle,
    EdgeGather,
    Vertex,
    EnergyReduce,
    Norms,
    Reduce4,
    FireStep,
    FireFinish,
    FireVelocity,
    FireMix,
    FireMove,
    Axpby,
    Scale,
    AxpyWeighted,
    StepCapped,
    MgResidual,
    MgChebyshev,
    MgTransfer,
    MgAdd,
    BuiltinsCheck,
}

pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");
/// The energy terms of `model/`, one function each (edge strain, hinge angle, stretching,
/// bending, wall, push); appended to the kernels that evaluate them.
pub const PHYSICS: &str = include_str!("../../../shaders/physics.wgsl");
const USES_PHYSICS: [&str; 3] = ["edge.wgsl", "triangle.wgsl", "vertex.wgsl"];
/// The partials reduction of `reduce4` and `fire_scalars`: it reads their bindings, so it is
/// appended to those kernels only.
pub const REDUCE_PARTIALS: &str = include_str!("../../../shaders/reduce_partials.wgsl");
const USES_PARTIALS: [&str; 2] = ["reduce4.wgsl", "fire_scalars.wgsl"];

/// (file name, source) of every shader file.
pub const SHADER_FILES: &[(&str, &str)] = &[
    ("common.wgsl", COMMON),
    ("physics.wgsl", PHYSICS),
    ("reduce_partials.wgsl", REDUCE_PARTIALS),
    ("edge.wgsl", include_str!("../../../shaders/edge.wgsl")),
    ("triangle.wgsl", include_str!("../../../shaders/triangle.wgsl")),
    ("edge_gather.wgsl", include_str!("../../../shaders/edge_gather.wgsl")),
    ("vertex.wgsl", include_str!("../../../shaders/vertex.wgsl")),
    ("energy_reduce.wgsl", include_str!("../../../shaders/energy_reduce.wgsl")),
    ("norms.wgsl", include_str!("../../../shaders/norms.wgsl")),
    ("reduce4.wgsl", include_str!("../../../shaders/reduce4.wgsl")),
    ("fire_scalars.wgsl", include_str!("../../../shaders/fire_scalars.wgsl")),
    ("fire_velocity.wgsl", include_str!("../../../shaders/fire_velocity.wgsl")),
    ("fire_mix.wgsl", include_str!("../../../shaders/fire_mix.wgsl")),
    ("fire_move.wgsl", include_str!("../../../shaders/fire_move.wgsl")),
    ("axpby.wgsl", include_str!("../../../shaders/axpby.wgsl")),
    ("scale.wgsl", include_str!("../../../shaders/scale.wgsl")),
    ("axpy_weighted.wgsl", include_str!("../../../shaders/axpy_weighted.wgsl")),
    ("step_capped.wgsl", include_str!("../../../shaders/step_capped.wgsl")),
    ("mg_residual.wgsl", include_str!("../../../shaders/mg_residual.wgsl")),
    ("mg_chebyshev.wgsl", include_str!("../../../shaders/mg_chebyshev.wgsl")),
    ("mg_transfer.wgsl", include_str!("../../../shaders/mg_transfer.wgsl")),
    ("mg_add.wgsl", include_str!("../../../shaders/mg_add.wgsl")),
    ("builtins_check.wgsl", include_str!("../../../shaders/builtins_check.wgsl")),
];

/// The only built-in functions the kernels may call (exact on lavapipe in f64; see
/// DESIGN "Precision"). Barriers and workgroupUniformLoad are synchronisation, not math.
pub const ALLOWED_BUILTINS: &[&str] =
    &["sqrt", "abs", "min", "max", "select", "workgroupBarrier", "workgroupUniformLoad"];

impl Kernel {
    pub const ALL: [Kernel; 21] = [
        Kernel::Edge,
        Kernel::Triangle,
        Kernel::EdgeGather,
        Kernel::Vertex,
        Kernel::EnergyReduce,
        Kernel::Norms,
        Kernel::Reduce4,
        Kernel::FireStep,
        Kernel::FireFinish,
        Kernel::FireVelocity,
        Kernel::FireMix,
        Kernel::FireMove,
        Kernel::Axpby,
        Kernel::Scale,
        Kernel::AxpyWeighted,
        Kernel::StepCapped,
        Kernel::MgResidual,
        Kernel::MgChebyshev,
        Kernel::MgTransfer,
        Kernel::MgAdd,
        Kernel::BuiltinsCheck,
    ];

    pub fn index(self) -> usize {
        self as usize
    }

    /// Shader file and entry point.
    pub fn file_and_entry(self) -> (&'static str, &'static str) {
        match self {
            Kernel::Edge => ("edge.wgsl", "main"),
            Kernel::Triangle => ("triangle.wgsl", "main"),
            Kernel::EdgeGather => ("edge_gather.wgsl", "main"),
            Kernel::Vertex => ("vertex.wgsl", "main"),
            Kernel::EnergyReduce => ("energy_reduce.wgsl", "main"),
            Kernel::Norms => ("norms.wgsl", "main"),
            Kernel::Reduce4 => ("reduce4.wgsl", "main"),
            Kernel::FireStep => ("fire_scalars.wgsl", "fire_step"),
            Kernel::FireFinish => ("fire_scalars.wgsl", "fire_finish"),
            Kernel::FireVelocity => ("fire_velocity.wgsl", "main"),
            Kernel::FireMix => ("fire_mix.wgsl", "main"),
            Kernel::FireMove => ("fire_move.wgsl", "main"),
            Kernel::Axpby => ("axpby.wgsl", "main"),
            Kernel::Scale => ("scale.wgsl", "main"),
            Kernel::AxpyWeighted => ("axpy_weighted.wgsl", "main"),
            Kernel::StepCapped => ("step_capped.wgsl", "main"),
            Kernel::MgResidual => ("mg_residual.wgsl", "main"),
            Kernel::MgChebyshev => ("mg_chebyshev.wgsl", "main"),
            Kernel::MgTransfer => ("mg_transfer.wgsl", "main"),
            Kernel::MgAdd => ("mg_add.wgsl", "main"),
            Kernel::BuiltinsCheck => ("builtins_check.wgsl", "main"),
        }
    }

    pub fn name(self) -> String {
        let (f, e) = self.file_and_entry();
        if e == "main" {
            f.trim_end_matches(".wgsl").to_string()
        } else {
            format!("{}::{e}", f.trim_end_matches(".wgsl"))
        }
    }
}

/// Index constants shared by Rust and WGSL, defined once: `shared_indices! { TABLE: A = 0,
/// B = 1 }` defines `pub const A: usize` … and `TABLE`, a list of (name, value) that
/// [`header`] writes into every kernel as `const A: u32 = 0u;`.
macro_rules! shared_indices {
    ($table:ident: $($name:ident = $value:expr),* $(,)?) => {
        $(#[allow(dead_code)] pub const $name: usize = $value;)*
        pub const $table: &[(&str, usize)] = &[$((stringify!($name), $value)),*];
    };
}
pub(crate) use shared_indices;

/// Every table of shared indices.
fn shared_tables() -> [&'static [(&'static str, usize)]; 2] {
    [super::fire::CTRL_INDICES, super::layout::PRM_INDICES]
}

fn file(name: &str) -> &'static str {
    SHADER_FILES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s).expect("shader file listed")
}

/// The type header of a variant.
pub fn header(real: Precision, acc: Precision) -> String {
    let max = |p: Precision| match p {
        Precision::F32 => "3.40282346638528859812e+38",
        Precision::F64 => "1.7976931348623157e+308",
    };
    let mut h = format!(
        "alias real = {r};\nalias acc = {a};\nconst REAL_MAX: real = {rm};\nconst ACC_MAX: acc = {am};\n",
        r = real.wgsl(),
        a = acc.wgsl(),
        rm = max(real),
        am = max(acc)
    );
    for (name, value) in shared_tables().into_iter().flatten() {
        h += &format!("const {name}: u32 = {value}u;\n");
    }
    h
}

/// Complete WGSL source of `kernel` for the (real, acc) variant.
pub fn source(kernel: Kernel, real: Precision, acc: Precision) -> String {
    let (f, _) = kernel.file_and_entry();
    let partials = if USES_PARTIALS.contains(&f) { REDUCE_PARTIALS } else { "" };
    let physics = if USES_PHYSICS.contains(&f) { PHYSICS } else { "" };
    format!("{}\n{}\n{}\n{}\n{}", header(real, acc), COMMON, physics, partials, file(f))
}

/// The (real, acc) variants an adapter with or without SHADER_F64 can run.
pub fn variants(has_f64: bool) -> Vec<(Precision, Precision)> {
    if has_f64 {
        vec![(Precision::F32, Precision::F32), (Precision::F32, Precision::F64), (Precision::F64, Precision::F64)]
    } else {
        vec![(Precision::F32, Precision::F32)]
    }
}

/// Compile `kernel` and create its compute pipeline (layout derived from the shader),
/// catching validation errors instead of letting wgpu panic.
pub fn build(
    device: &wgpu::Device,
    kernel: Kernel,
    real: Precision,
    acc: Precision,
    adapter: &str,
) -> Result<wgpu::ComputePipeline, super::GpuError> {
    let src = source(kernel, real, acc);
    let (_, entry) = kernel.file_and_entry();
    let name = kernel.name();
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(&name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(&name),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    match pollster::block_on(scope.pop()) {
        None => Ok(pipeline),
        Some(e) => Err(super::GpuError::Shader {
            kernel: name,
            precision: format!("real {}, acc {}", real.name(), acc.name()),
            adapter: adapter.to_string(),
            message: e.to_string(),
        }),
    }
}
