//! Errors of the GPU backend. Every failure a user can meet (no adapter, no f64, a lattice
//! too large for the adapter, a lost device) is a value of [`GpuError`]; the backend never
//! panics on them and never prints.

use thiserror::Error;

/// How to get a GPU adapter where there is none (CI, containers, headless servers).
pub const HOW_TO_GET_AN_ADAPTER: &str =
    "install a Vulkan driver, e.g. `apt-get install mesa-vulkan-drivers` for the lavapipe software adapter, and set WGPU_BACKEND=vulkan";

#[derive(Debug, Clone, Error)]
pub enum GpuError {
    /// No adapter at all, or none whose name matches the requested one.
    #[error("no GPU adapter found{} on backends {backends}{}: {}", .wanted.as_ref().map(|w| format!(" matching \"{w}\"")).unwrap_or_default(), if .available.is_empty() { String::new() } else { format!(" (available: {})", .available.join("; ")) }, HOW_TO_GET_AN_ADAPTER)]
    NoAdapter {
        /// The backends searched (WGPU_BACKEND, else all compiled in).
        backends: String,
        /// The requested name (option or WGPU_ADAPTER_NAME), if any.
        wanted: Option<String>,
        /// Adapters that exist but did not match.
        available: Vec<String>,
    },
    /// f64 was asked of an adapter without `Features::SHADER_F64`.
    #[error("adapter \"{adapter}\" does not support f64 in shaders (wgpu feature SHADER_F64; Vulkan and DX12 adapters usually do, Metal never): use precision f32, the CPU backend, or another adapter{}", if .others_with_f64.is_empty() { String::new() } else { format!(" (with f64: {})", .others_with_f64.join("; ")) })]
    NoF64 { adapter: String, others_with_f64: Vec<String> },
    /// A buffer of this lattice exceeds one of the adapter's limits.
    #[error("lattice too large for adapter \"{adapter}\": buffer `{buffer}` needs {bytes} bytes, above the adapter's {limit_name} of {limit} bytes (use a smaller lattice, the CPU backend, or, in f64, precision f32)")]
    TooLarge { adapter: String, buffer: String, bytes: u64, limit_name: &'static str, limit: u64 },
    /// The adapter refused the device (features or limits).
    #[error("adapter \"{adapter}\" refused a device: {message}")]
    RequestDevice { adapter: String, message: String },
    /// A kernel failed to compile or validate (a bug of thinsheet or of the driver).
    #[error("GPU kernel `{kernel}` ({precision}) failed to build on \"{adapter}\": {message}")]
    Shader { kernel: String, precision: String, adapter: String, message: String },
    /// The device was lost or a command failed; results after this are not valid.
    #[error("GPU device lost on \"{adapter}\": {message}")]
    DeviceLost { adapter: String, message: String },
}
