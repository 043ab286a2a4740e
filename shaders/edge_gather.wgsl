// Pass 3, one invocation per edge (mirrors pass 3 of src/backend/cpu_eval.rs): sum the
// (at most two) triangle slots into ∂E/∂Δ_e and ∂E/∂θ_e, in slot order, then apply the
// chain rule for the edge's four stencil points: the per-(edge, role) gradient terms that
// pass 4 gathers, written over ∂θ/∂x in `dth` (same 12 reals per edge, role-major).
// Doing the chain rule per edge keeps pass 4 within 8 storage bindings and lets it read
// one vec3 per incidence entry; each term is the CPU's `sgn·∂Δ/∂x + w·∂θ/∂x` with the same
// operation order.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> ctrl: Fire;
@group(0) @binding(2) var<storage, read> x: array<real>;
@group(0) @binding(3) var<storage, read> edge_pts: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> eref: array<real>;
@group(0) @binding(5) var<storage, read> edge_slots: array<vec2<u32>>;  // 6t + k, or NONE
@group(0) @binding(6) var<storage, read> tri_grad: array<real>;
@group(0) @binding(7) var<storage, read_write> dth: array<real>;

fn pt(v: u32) -> vec3<real> {
    let i = 3u * v;
    return vec3<real>(x[i], x[i + 1u], x[i + 2u]);
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let e = linear_id(gid, nwg);
    if e >= dims.n_edges || ctrl.u[U_ACTIVE] == 0u {
        return;
    }
    let sl = edge_slots[e];
    var gd = real(0.0);
    var gt = real(0.0);
    if sl.x != NONE {
        gd = gd + tri_grad[sl.x];
        gt = gt + tri_grad[sl.x + 3u];
    }
    if sl.y != NONE {
        gd = gd + tri_grad[sl.y];
        gt = gt + tri_grad[sl.y + 3u];
    }
    let ed = edge_pts[e];
    let w = select(real(0.0), gt, ed.w != NONE);
    // geometry::edge_strain: ∂Δ/∂x_q = (x_q − x_p)/ℓ₀, the edge vector anchored as in pass 1.
    var ev = pt(ed.y) - pt(ed.x);
    if dims.anchored != 0u {
        let o = eref_vec(e, 0u);
        ev = vec3<real>(eref[o], eref[o + 1u], eref[o + 2u]) + ev;
    }
    let dq = ev * (real(1.0) / eref[eref_l0(e)]);
    let base = 12u * e;
    for (var r = 0u; r < 4u; r = r + 1u) {
        let o = base + 3u * r;
        let gth = vec3<real>(dth[o], dth[o + 1u], dth[o + 2u]);
        var term = w * gth;
        if r == 0u {
            term = -gd * dq + w * gth;
        } else if r == 1u {
            term = gd * dq + w * gth;
        }
        dth[o] = term.x;
        dth[o + 1u] = term.y;
        dth[o + 2u] = term.z;
    }
}
