//! FIRE 2.0 on the device: a batch of iterations recorded into command buffers, with the
//! scalars in the `Fire` block of shaders/common.wgsl (16 u32, then 32 accumulators).
//!
//! One iteration of `minimize::fire::reference_steps`, as dispatches (the backend's
//! `fire_steps` capability; the shared state is `backend::fire_batch`):
//!   norms(g, v)   → partials of max|F_p|², Σ|F_p|², g·v, g·g
//!   fire_scalars  → failure of the last step, convergence, update_scalars, n_neg stop
//!   fire_velocity → uphill: x −= ½Δt·v, v = 0; then v += −Δt·m⁻¹∘g; partials of v·v
//!   fire_mix      → a = −α|v|/|F|, b = 1 − α
//!   fire_move     → v = a·g + b·v; x += capped Δt·v
//!   edge, triangle, edge_gather, vertex, energy_reduce → E(x), g (counts the iteration)
//! After the last iteration: norms + fire_scalars::finish (the reference's final checks),
//! then one copy of the block to the host: one sync per batch.

use super::{Buf, GpuBackend, Kernel, Precision};
use crate::backend::fire_batch::{FireBatch, FireState};
use crate::backend::Eval;
use crate::model::Energy;

// The control block's slots, shared with the kernels: the WGSL constants of the same names
// are generated from this table (kernels::header), so the two sides cannot drift apart.
super::kernels::shared_indices! { CTRL_INDICES:
    U_ACTIVE = 0,   // 0: every kernel of the batch is a no-op
    U_UPHILL = 1,   // this iteration: half step back and v = 0
    U_MIX = 2,      // this iteration: mix v with the force direction
    U_CONV = 3,
    U_FAILED = 4,
    U_NPOS = 5,
    U_NNEG = 6,
    U_STEPS = 7,    // iterations done in this batch
    U_ITER_LO = 8,  // FireScalars::iteration (u64)
    U_ITER_HI = 9,
    U_COUNT = 10,   // the next evaluation counts as an iteration
    U_NDELAY = 11,
    U_NNEGMAX = 12,
    R_DT = 0,
    R_ALPHA = 1,
    R_FMAX = 2,
    R_FRMS = 3,
    R_GN = 4,
    R_MIXA = 5,
    R_MIXB = 6,
    R_ES = 7,       // energy terms: stretching, bending mean, bending gauss, rim, push,
    R_EM = 8,       // then the reaction
    R_EG = 9,
    R_ER = 10,
    R_EP = 11,
    R_REACT = 12,
    R_DT0 = 13,
    R_DTMAXF = 14,
    R_DTMINF = 15,
    R_FINC = 16,
    R_FDEC = 17,
    R_ALPHA0 = 18,
    R_FALPHA = 19,
    R_TOLMAX = 20,
    R_TOLRMS = 21,
    R_NF = 22,      // max(number of free points, 1)
    R_VN = 23,
    R_POWER = 24,
}

/// Iterations per command buffer (10 dispatches each): submitted as recorded, so the
/// device starts while the host records the rest.
const ITERS_PER_SUBMIT: usize = 64;

/// Host image of the control block.
#[derive(Debug, Clone)]
pub struct Ctrl {
    pub u: [u32; 16],
    pub r: [f64; 32],
}

impl Ctrl {
    pub fn new() -> Ctrl {
        Ctrl { u: [0; 16], r: [0.0; 32] }
    }
    pub fn to_bytes(&self, acc: Precision) -> Vec<u8> {
        let mut b: Vec<u8> = bytemuck::cast_slice(&self.u).to_vec();
        b.extend(super::layout::real_bytes(&self.r, acc));
        b
    }
    pub fn from_bytes(b: &[u8], acc: Precision) -> Ctrl {
        let mut c = Ctrl::new();
        for (i, w) in b[..64].chunks_exact(4).enumerate() {
            c.u[i] = u32::from_le_bytes(w.try_into().unwrap());
        }
        let r = super::layout::real_from_bytes(&b[64..], acc);
        c.r.copy_from_slice(&r[..32]);
        c
    }
    pub fn eval(&self) -> Eval {
        Eval {
            energy: Energy {
                stretching: self.r[R_ES],
                bending_mean: self.r[R_EM],
                bending_gauss: self.r[R_EG],
                rim: self.r[R_ER],
                push: self.r[R_EP],
            },
            reaction: self.r[R_REACT],
        }
    }
}

fn failed_batch(st: &FireState) -> FireBatch {
    FireBatch { steps: 0, eval: st.last, max_force: f64::NAN, rms_force: f64::NAN, converged: false, failed: true }
}

pub(super) fn fire_steps(b: &mut GpuBackend, st: &mut FireState, steps: usize) -> FireBatch {
    if b.is_lost() {
        return failed_batch(st);
    }
    // The batch moves x (positions) by v and writes g: weights as their kernels assume.
    b.ensure_positions(st.x);
    for v in [st.v, st.inv_mass, st.cap] {
        b.ensure_plain(v);
    }
    b.weights[st.g.0] = 0.0;
    let p = &st.params;
    let mut c = Ctrl::new();
    c.u[U_ACTIVE] = 1;
    c.u[U_NPOS] = st.s.n_pos;
    c.u[U_NNEG] = st.s.n_neg;
    c.u[U_ITER_LO] = st.s.iteration as u32;
    c.u[U_ITER_HI] = (st.s.iteration >> 32) as u32;
    c.u[U_COUNT] = 0;
    c.u[U_NDELAY] = p.n_delay;
    c.u[U_NNEGMAX] = p.n_neg_max;
    c.r[R_DT] = st.s.dt;
    c.r[R_ALPHA] = st.s.alpha;
    c.r[R_DT0] = p.dt0;
    c.r[R_DTMAXF] = p.dt_max_factor;
    c.r[R_DTMINF] = p.dt_min_factor;
    c.r[R_FINC] = p.f_inc;
    c.r[R_FDEC] = p.f_dec;
    c.r[R_ALPHA0] = p.alpha0;
    c.r[R_FALPHA] = p.f_alpha;
    c.r[R_TOLMAX] = st.tol_max;
    c.r[R_TOLRMS] = st.tol_rms;
    c.r[R_NF] = (b.n_free as f64).max(1.0);
    let e = st.last.energy;
    c.r[R_ES] = e.stretching;
    c.r[R_EM] = e.bending_mean;
    c.r[R_EG] = e.bending_gauss;
    c.r[R_ER] = e.rim;
    c.r[R_EP] = e.push;
    c.r[R_REACT] = st.last.reaction;
    b.queue.write_buffer(b.buffer(Buf::Fire), 0, &c.to_bytes(b.acc));

    let (x, v, g, w, cap) = (Buf::V(st.x.0), Buf::V(st.v.0), Buf::V(st.g.0), Buf::V(st.inv_mass.0), Buf::V(st.cap.0));
    let gp = b.grid_p;
    let mut fresh = st.fresh;
    let mut done = 0;
    use Buf::{Csr, Dims, FPart, Fire, VPart};
    loop {
        let n = (steps - done).min(ITERS_PER_SUBMIT);
        let last = done + n == steps;
        let mut enc = b.encoder();
        {
            let mut pass =
                enc.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("fire"), timestamp_writes: None });
            if !fresh {
                // The reference's first evaluation (not counted as an iteration).
                b.record_eval(&mut pass, x, g, Fire);
                fresh = true;
            }
            for _ in 0..n {
                b.dispatch(&mut pass, Kernel::Norms, &[Dims, Fire, g, v, Csr, FPart], gp);
                b.dispatch(&mut pass, Kernel::FireStep, &[Dims, Fire, FPart], (1, 1));
                b.dispatch(&mut pass, Kernel::FireVelocity, &[Dims, Fire, x, v, w, g, VPart], gp);
                b.dispatch(&mut pass, Kernel::FireMix, &[Dims, Fire, VPart], (1, 1));
                b.dispatch(&mut pass, Kernel::FireMove, &[Dims, Fire, x, v, g, cap], gp);
                b.record_eval(&mut pass, x, g, Fire);
            }
            if last {
                b.dispatch(&mut pass, Kernel::Norms, &[Dims, Fire, g, v, Csr, FPart], gp);
                b.dispatch(&mut pass, Kernel::FireFinish, &[Dims, Fire, FPart], (1, 1));
            }
        }
        if last {
            let size = super::ctrl_bytes(b.acc);
            enc.copy_buffer_to_buffer(b.buffer(Fire), 0, &b.staging, 0, size);
        }
        b.queue.submit([enc.finish()]);
        done += n;
        if last {
            break;
        }
    }
    let size = super::ctrl_bytes(b.acc);
    let staging = b.staging.clone();
    let Some(bytes) = b.map_read(&staging, size) else {
        return failed_batch(st);
    };
    let c = Ctrl::from_bytes(&bytes, b.acc);
    st.s.dt = c.r[R_DT];
    st.s.alpha = c.r[R_ALPHA];
    st.s.n_pos = c.u[U_NPOS];
    st.s.n_neg = c.u[U_NNEG];
    st.s.iteration = ((c.u[U_ITER_HI] as u64) << 32) | c.u[U_ITER_LO] as u64;
    st.last = c.eval();
    st.fresh = true;
    FireBatch {
        steps: c.u[U_STEPS] as u64,
        eval: st.last,
        max_force: c.r[R_FMAX],
        rms_force: c.r[R_FRMS],
        converged: c.u[U_CONV] != 0,
        failed: c.u[U_FAILED] != 0,
    }
}
