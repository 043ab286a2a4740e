//! A solver configuration of the frontier: a method (with its preconditioner) on a backend at
//! a precision, named `METHOD[@BACKEND]` — `lbfgs-gn`, `fire@gpu-f32`.

use crate::backend::Precision;
use crate::config::{solver_pair_ok, Method, PreconditionerKind};
use crate::run::BackendChoice;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Device {
    Cpu,
    Gpu(#[serde(serialize_with = "precision_name")] Precision),
    /// f32 with positions stored as they are (the formulation before anchored positions,
    /// `backend::gpu::anchor`), to measure what the anchor gains.
    GpuAbsoluteF32,
}

fn precision_name<S: serde::Serializer>(p: &Precision, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match p {
        Precision::F32 => "f32",
        Precision::F64 => "f64",
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Configuration {
    pub method: Method,
    pub preconditioner: PreconditionerKind,
    pub device: Device,
}

/// The method names of a configuration, and what they mean.
const METHODS: &[(&str, Method, PreconditionerKind)] = &[
    ("fire", Method::Fire, PreconditionerKind::Diagonal),
    ("cg", Method::Cg, PreconditionerKind::Diagonal),
    ("lbfgs", Method::Lbfgs, PreconditionerKind::Diagonal),
    ("lbfgs-gn", Method::Lbfgs, PreconditionerKind::GaussNewton),
    ("newton", Method::Newton, PreconditionerKind::Diagonal),
    ("auto", Method::Auto, PreconditionerKind::Diagonal),
];

/// The CPU configurations every frontier runs: every method in f64.
pub const CPU_SET: &[&str] = &["fire", "cg", "lbfgs", "lbfgs-gn", "newton"];
/// Added by `--gpu`: FIRE on the device in both precisions (the f32 floor), and L-BFGS with
/// and without the host-side Gauss–Newton factor in f32.
pub const GPU_SET: &[&str] = &["fire@gpu-f32", "fire@gpu-f64", "lbfgs@gpu-f32", "lbfgs-gn@gpu-f32", "lbfgs-gn@gpu-f64"];

impl Configuration {
    pub fn parse(s: &str) -> Result<Configuration, String> {
        let (m, dev) = s.split_once('@').unwrap_or((s, "cpu"));
        let &(_, method, preconditioner) = METHODS.iter().find(|(n, ..)| *n == m).ok_or_else(|| {
            let names: Vec<&str> = METHODS.iter().map(|(n, ..)| *n).collect();
            format!("configuration `{s}`: unknown method `{m}` (one of {})", names.join(", "))
        })?;
        let device = match dev {
            "cpu" | "cpu-f64" => Device::Cpu,
            "gpu-f32" => Device::Gpu(Precision::F32),
            "gpu-f32-absolute" => Device::GpuAbsoluteF32,
            "gpu" | "gpu-f64" => Device::Gpu(Precision::F64),
            other => {
                return Err(format!(
                    "configuration `{s}`: unknown backend `{other}` (cpu, gpu-f32, gpu-f32-absolute, gpu-f64)"
                ))
            }
        };
        debug_assert!(solver_pair_ok(method, preconditioner));
        Ok(Configuration { method, preconditioner, device })
    }

    pub fn name(&self) -> String {
        let m = METHODS.iter().find(|(_, m, p)| *m == self.method && *p == self.preconditioner).map(|(n, ..)| *n);
        let m = m.unwrap_or("?");
        match self.device {
            Device::Cpu => m.to_string(),
            Device::Gpu(Precision::F32) => format!("{m}@gpu-f32"),
            Device::Gpu(Precision::F64) => format!("{m}@gpu-f64"),
            Device::GpuAbsoluteF32 => format!("{m}@gpu-f32-absolute"),
        }
    }

    /// Whether this configuration computes in f64 (its converged states may serve as a
    /// reference).
    pub fn is_f64(&self) -> bool {
        matches!(self.device, Device::Cpu | Device::Gpu(Precision::F64))
    }

    pub fn backend(&self, adapter: Option<String>) -> BackendChoice {
        match self.device {
            Device::Cpu => BackendChoice::Cpu,
            Device::Gpu(precision) => BackendChoice::Gpu { adapter, precision, absolute_f32: false },
            Device::GpuAbsoluteF32 => BackendChoice::Gpu { adapter, precision: Precision::F32, absolute_f32: true },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_names_say_what_exists() {
        for s in CPU_SET.iter().chain(GPU_SET) {
            assert_eq!(Configuration::parse(s).unwrap().name(), *s);
        }
        assert!(Configuration::parse("bfgs").unwrap_err().contains("lbfgs-gn"));
        assert!(Configuration::parse("fire@tpu").unwrap_err().contains("gpu-f32"));
    }
}
