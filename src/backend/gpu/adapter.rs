//! Adapter discovery and choice.
//!
//! The backends searched are those of `WGPU_BACKEND` (e.g. `vulkan`; wgpu's comma list),
//! else all compiled in (Vulkan, Metal, DX12; GL is not built: it has no f64). The adapter
//! is the first whose name contains the requested substring (case-insensitive; the
//! `GpuOptions::adapter` option, else `WGPU_ADAPTER_NAME`), preferring discrete, then
//! integrated, virtual, other and last CPU (software) adapters. With f64 requested only
//! adapters with `Features::SHADER_F64` qualify.

use super::error::GpuError;
use super::Precision;
use serde::Serialize;

/// One adapter as `thinsheet adapters` lists it.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterReport {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
    /// `Features::SHADER_F64`.
    pub f64: bool,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_storage_buffers_per_shader_stage: u32,
    pub max_compute_workgroup_storage_size: u32,
}

impl AdapterReport {
    /// One line: name, backend, type, driver, f64.
    pub fn describe(&self) -> String {
        format!(
            "{} ({}, {}, driver {} {}, f64 {})",
            self.name,
            self.backend,
            self.device_type,
            self.driver,
            self.driver_info,
            if self.f64 { "yes" } else { "no" }
        )
    }
}

pub(crate) fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

pub(crate) fn backends() -> wgpu::Backends {
    wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all())
}

pub(crate) fn report(a: &wgpu::Adapter) -> AdapterReport {
    let i = a.get_info();
    let l = a.limits();
    AdapterReport {
        name: i.name.clone(),
        backend: format!("{:?}", i.backend).to_lowercase(),
        device_type: format!("{:?}", i.device_type),
        driver: i.driver.clone(),
        driver_info: i.driver_info.clone(),
        f64: a.features().contains(wgpu::Features::SHADER_F64),
        max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
        max_buffer_size: l.max_buffer_size,
        max_storage_buffers_per_shader_stage: l.max_storage_buffers_per_shader_stage,
        max_compute_workgroup_storage_size: l.max_compute_workgroup_storage_size,
    }
}

/// Every adapter of the backends in `WGPU_BACKEND` (or all), for `thinsheet adapters`.
pub fn list_adapters() -> Vec<AdapterReport> {
    let inst = instance();
    pollster::block_on(inst.enumerate_adapters(backends())).iter().map(report).collect()
}

/// "vulkan, metal, dx12" (the searched set, as WGPU_BACKEND spells it).
pub(crate) fn backend_names(b: wgpu::Backends) -> String {
    let built = wgpu::Instance::enabled_backend_features();
    let mut v = Vec::new();
    for (flag, name) in [
        (wgpu::Backends::VULKAN, "vulkan"),
        (wgpu::Backends::METAL, "metal"),
        (wgpu::Backends::DX12, "dx12"),
        (wgpu::Backends::GL, "gl"),
    ] {
        if b.contains(flag) {
            v.push(if built.contains(flag) {
                name.to_string()
            } else {
                format!("{name} (not built for this platform)")
            });
        }
    }
    if v.is_empty() {
        "(none: check WGPU_BACKEND)".into()
    } else {
        v.join(", ")
    }
}

fn rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// The requested name: the option, else `WGPU_ADAPTER_NAME`.
pub(crate) fn wanted_name(opt: &Option<String>) -> Option<String> {
    opt.clone().or_else(|| std::env::var("WGPU_ADAPTER_NAME").ok()).filter(|s| !s.trim().is_empty())
}

/// Whether the adapter a run would get (the option, else `WGPU_ADAPTER_NAME`, else the
/// best) has f64; an error where there is no such adapter at all.
pub fn has_f64(wanted: &Option<String>) -> Result<bool, GpuError> {
    match choose(&instance(), wanted_name(wanted), Precision::F64) {
        Ok(_) => Ok(true),
        Err(GpuError::NoF64 { .. }) => Ok(false),
        Err(e) => Err(e),
    }
}

/// Choose an adapter for `precision` (see the module notes).
pub(crate) fn choose(
    inst: &wgpu::Instance,
    wanted: Option<String>,
    precision: Precision,
) -> Result<wgpu::Adapter, GpuError> {
    let all = pollster::block_on(inst.enumerate_adapters(backends()));
    let matches = |a: &wgpu::Adapter| match &wanted {
        Some(w) => a.get_info().name.to_lowercase().contains(&w.to_lowercase()),
        None => true,
    };
    let mut cands: Vec<wgpu::Adapter> = all.iter().filter(|a| matches(a)).cloned().collect();
    if cands.is_empty() {
        return Err(GpuError::NoAdapter {
            wanted,
            backends: backend_names(backends()),
            available: all.iter().map(|a| report(a).describe()).collect(),
        });
    }
    cands.sort_by_key(|a| rank(a.get_info().device_type));
    if precision == Precision::F64 {
        let has = |a: &wgpu::Adapter| a.features().contains(wgpu::Features::SHADER_F64);
        match cands.iter().find(|a| has(a)) {
            Some(a) => return Ok(a.clone()),
            None => {
                return Err(GpuError::NoF64 {
                    adapter: cands[0].get_info().name,
                    others_with_f64: all.iter().filter(|a| has(a)).map(|a| a.get_info().name).collect(),
                })
            }
        }
    }
    Ok(cands.swap_remove(0))
}
