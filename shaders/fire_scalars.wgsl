// FIRE 2.0 scalars on the device, one workgroup: the second stage of `norms` (max and RMS
// force over free points, P = F·v = −g·v, |F|²), then invocation 0 alone runs the
// iteration's decisions, mirroring src/minimize/fire.rs (`reference_steps` and
// `update_scalars`) line by line: failure of the previous step, convergence, the power
// test with its Δt/α updates, the uphill flag, and the n_neg_max stop. When the run
// stops, `active` drops to 0 and every later kernel of the recorded batch returns at once.
// `fire_finish` is the check after the last recorded iteration. `reduce_norms` comes from
// reduce_partials.wgsl.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read_write> fire: Fire;
@group(0) @binding(2) var<storage, read> part: array<acc>;

// Forces of the latest evaluation; false if that step produced a non-finite state.
fn store_norms_and_check() -> bool {
    let fmax = sqrt(red[0]);
    let frms = sqrt(red[WG] / fire.r[R_NF]);
    fire.r[R_FMAX] = fmax;
    fire.r[R_FRMS] = frms;
    if fire.u[U_STEPS] > 0u {
        let ok = finite_acc(fire.r[R_ES]) && finite_acc(fire.r[R_EM]) && finite_acc(fire.r[R_EG])
            && finite_acc(fire.r[R_ER]) && finite_acc(fire.r[R_EP]) && finite_acc(fmax);
        if !ok {
            fire.u[U_FAILED] = 1u;
            fire.u[U_ACTIVE] = 0u;
            return false;
        }
    }
    return true;
}

// Shared start of both entry points: clear the per-step flags, stop if the batch is over,
// reduce the norm partials; true (on thread 0 only) when the step goes on.
fn begin_step(lid: u32) -> bool {
    if lid == 0u {
        fire.u[U_UPHILL] = 0u;
        fire.u[U_MIX] = 0u;
        wg_flag = fire.u[U_ACTIVE];
    }
    if workgroupUniformLoad(&wg_flag) == 0u {
        return false;
    }
    reduce_norms(lid);
    if lid != 0u {
        return false;
    }
    return store_norms_and_check();
}

fn converged() -> bool {
    return fire.r[R_FMAX] <= fire.r[R_TOLMAX] && fire.r[R_FRMS] <= fire.r[R_TOLRMS];
}

@compute @workgroup_size(256)
fn fire_step(@builtin(local_invocation_index) lid: u32) {
    if !begin_step(lid) {
        return;
    }
    if converged() {
        fire.u[U_CONV] = 1u;
        fire.u[U_ACTIVE] = 0u;
        return;
    }
    let power = -red[2u * WG];
    fire.r[R_POWER] = power;
    // update_scalars
    let dt0 = fire.r[R_DT0];
    if power > acc(0.0) {
        fire.u[U_NPOS] = fire.u[U_NPOS] + 1u;
        fire.u[U_NNEG] = 0u;
        if fire.u[U_NPOS] > fire.u[U_NDELAY] {
            fire.r[R_DT] = min(fire.r[R_DT] * fire.r[R_FINC], fire.r[R_DTMAXF] * dt0);
            fire.r[R_ALPHA] = fire.r[R_ALPHA] * fire.r[R_FALPHA];
        }
    } else {
        fire.u[U_NPOS] = 0u;
        fire.u[U_NNEG] = fire.u[U_NNEG] + 1u;
        let past_delay = fire.u[U_ITER_HI] > 0u || fire.u[U_ITER_LO] >= fire.u[U_NDELAY];
        if past_delay && fire.r[R_DT] * fire.r[R_FDEC] >= fire.r[R_DTMINF] * dt0 {
            fire.r[R_DT] = fire.r[R_DT] * fire.r[R_FDEC];
        }
        fire.r[R_ALPHA] = fire.r[R_ALPHA0];
        fire.u[U_UPHILL] = 1u;
    }
    if fire.u[U_NNEG] > fire.u[U_NNEGMAX] {
        // The half step back still happens (fire_velocity checks `uphill` first), as in
        // the reference, which corrects and then stops.
        fire.u[U_FAILED] = 1u;
        fire.u[U_ACTIVE] = 0u;
        return;
    }
    fire.r[R_GN] = sqrt(red[3u * WG]);
    fire.u[U_COUNT] = 1u;
}

@compute @workgroup_size(256)
fn fire_finish(@builtin(local_invocation_index) lid: u32) {
    if !begin_step(lid) {
        return;
    }
    if converged() {
        fire.u[U_CONV] = 1u;
    }
}
