//! The backend interface: the single place where "CPU or GPU" is decided.
//!
//! Minimizers keep their loop on the host and their vectors in the backend, addressed by
//! [`Vector`] handles, so a GPU backend never copies the state to the host per iteration.
//! Every vector holds 3N reals (x, y, z per point). Operations that return a scalar
//! (`evaluate`, `dot`, `point_norms`) are host–device synchronisations on a GPU and are
//! counted by [`Backend::syncs`].

pub mod cpu;
pub mod cpu_eval;
pub mod fire_batch;
pub mod gpu;
pub mod symmetric;

pub use cpu_eval::Eval;

use crate::model::Model;

/// Floating-point precision of a backend's arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F64,
}

/// Handle to a backend-resident vector of 3N reals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Vector(pub usize);

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct BackendInfo {
    /// "cpu" or "gpu".
    pub kind: String,
    /// Device description (CPU threads, or adapter name, backend and driver).
    pub device: String,
    /// "f64" or "f32".
    pub precision: String,
}

/// Where a batch of iterations left the minimizer (also what a device-resident FIRE batch
/// returns, `fire_steps`). `failed`: no step could be made (for FIRE: non-finite energy or
/// n_neg_max consecutive uphill steps).
#[derive(Debug, Clone, Copy, Default)]
pub struct Progress {
    pub steps: u64,
    pub eval: Eval,
    pub max_force: f64,
    pub rms_force: f64,
    pub converged: bool,
    pub failed: bool,
}

impl Progress {
    pub fn at(eval: Eval) -> Progress {
        Progress { eval, ..Default::default() }
    }
    /// Whether the (max, RMS) force targets `tol` are met; marks the progress converged if
    /// they are.
    pub fn meets(&mut self, tol: (f64, f64)) -> bool {
        self.converged |= self.max_force <= tol.0 && self.rms_force <= tol.1;
        self.converged
    }
    /// At a point evaluated as `eval`, with the force norms of its gradient `g`.
    pub fn measured<B: Backend>(b: &mut B, eval: Eval, g: Vector) -> Progress {
        let (max_force, rms_force) = b.point_norms(g);
        Progress { eval, max_force, rms_force, ..Default::default() }
    }
}

/// `alloc`, `upload` and `download` of a backend that keeps its vectors in host memory
/// (a field `vecs: Vec<Vec<f64>>`, each vector `len()` reals): the CPU backend and the
/// symmetric reduction.
macro_rules! host_vectors {
    () => {
        fn alloc(&mut self) -> Vector {
            let n = self.len();
            self.vecs.push(vec![0.0; n]);
            Vector(self.vecs.len() - 1)
        }
        fn upload(&mut self, v: Vector, data: &[f64]) {
            self.vecs[v.0].copy_from_slice(data);
        }
        fn download(&mut self, v: Vector) -> Vec<f64> {
            self.vecs[v.0].clone()
        }
    };
}
pub(crate) use host_vectors;

#[allow(clippy::len_without_is_empty)] // a vector length, never empty
pub trait Backend {
    fn info(&self) -> BackendInfo;
    fn model(&self) -> &Model;
    /// Number of reals per vector (3N; 3 per representative on a symmetric reduction).
    fn len(&self) -> usize {
        3 * self.model().n_points
    }
    /// A new zero-filled vector.
    fn alloc(&mut self) -> Vector;
    fn upload(&mut self, v: Vector, data: &[f64]);
    /// Upload positions (x, y, z per point). A backend may store positions relative to an
    /// anchor of its own (the f32 GPU backend does, `gpu::anchor`); `download` gives back
    /// the positions either way.
    fn upload_positions(&mut self, v: Vector, data: &[f64]) {
        self.upload(v, data)
    }
    /// Move the anchor of stored positions to the positions in `x` (no-op where positions
    /// are stored as they are). The run calls it every `recenter_interval()` iterations.
    fn recenter(&mut self, _x: Vector) {}
    /// Iterations between calls of `recenter`, where the backend anchors positions.
    fn recenter_interval(&self) -> Option<u64> {
        None
    }
    /// What a checkpoint keeps beside the solver's vectors so that a resume is bit for bit
    /// (the anchor and x's stored part): named vectors, none where positions are stored as
    /// they are.
    fn representation(&mut self, _x: Vector) -> Vec<(String, Vec<f64>)> {
        Vec::new()
    }
    /// Take back what `representation` gave, from a checkpoint's named vectors, before the
    /// solver uploads its own.
    fn restore_representation(&mut self, _part: &dyn Fn(&str) -> Option<Vec<f64>>) -> Result<(), String> {
        Ok(())
    }
    fn download(&mut self, v: Vector) -> Vec<f64>;
    /// Energy at `x` and its gradient into `g` (zero at held points).
    fn evaluate(&mut self, x: Vector, g: Vector) -> Eval;
    fn dot(&mut self, a: Vector, b: Vector) -> f64;
    /// y ← a·x + b·y.
    fn axpby(&mut self, a: f64, x: Vector, b: f64, y: Vector);
    /// y ← y + a·(w ∘ x), elementwise weights w (a diagonal preconditioner or inverse mass).
    fn axpy_weighted(&mut self, a: f64, w: Vector, x: Vector, y: Vector);
    fn copy(&mut self, src: Vector, dst: Vector);
    /// x ← x + dt·v, with each point's displacement shortened to at most `cap` (per point,
    /// stored in every component of the point).
    fn step_capped(&mut self, x: Vector, v: Vector, dt: f64, cap: Vector);
    /// Max and RMS over free points of the per-point Euclidean norm.
    fn point_norms(&mut self, v: Vector) -> (f64, f64);
    /// Whether the device still works (a GPU can be lost mid-run).
    fn health(&self) -> Result<(), String> {
        Ok(())
    }
    /// The symmetric reduction this backend's vectors live on (`symmetric`), if any: its
    /// vectors then hold 3 reals per orbit representative, not per point.
    fn symmetry(&self) -> Option<&std::sync::Arc<crate::model::symmetry::Symmetry>> {
        None
    }
    /// Host–device synchronisations so far (0 on the CPU).
    fn syncs(&self) -> u64 {
        0
    }
    /// r ← B q, B one application of a multigrid hierarchy built for this backend's
    /// lattice. Returns whether it ran on a device: a GPU runs the cycle's smoothers and
    /// transfers as kernels beside the evaluation (`gpu::multigrid`, the host solving only
    /// the coarsest level); the default downloads q, applies on the host and uploads r.
    fn multigrid_apply(&mut self, mg: &mut crate::multigrid::Multigrid, q: Vector, r: Vector) -> bool {
        let mut v = self.download(q);
        mg.apply(&mut v);
        self.upload(r, &v);
        false
    }
    /// Advance FIRE by up to `steps` iterations on the device, where the backend can run
    /// FIRE's iterations itself (one status record per call); None where it cannot, and the
    /// minimizer runs its host-driven reference on the operations above.
    fn fire_steps(&mut self, _state: &mut fire_batch::FireState, _steps: usize) -> Option<fire_batch::FireBatch> {
        None
    }
}
