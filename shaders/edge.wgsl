// Pass 1, one invocation per edge (mirrors pass 1 of src/backend/cpu_eval.rs):
// strain measure Δ = (ℓ² − ℓ₀²)/(2ℓ₀), hinge angle θ and ∂θ/∂(x_p, x_q, x_a, x_b).
//
// Positions are an anchor plus the stored vector: x = X + u (common.wgsl, "anchored
// positions"). Edge vectors are the anchor's edge vector plus the difference of the u's,
// e = E + δ, and the strain is taken without cancelling large terms:
//     ℓ² − ℓ₀² = (|E|² − ℓ₀²) + 2E·δ + δ·δ,
// with |E|² − ℓ₀² computed by the host in f64. With a zero anchor (f64) this is the CPU's
// (ℓ² − ℓ₀²)/(2ℓ₀) operation for operation.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> ctrl: Fire;
@group(0) @binding(2) var<storage, read> x: array<real>;
@group(0) @binding(3) var<storage, read> edge_pts: array<vec4<u32>>;   // p, q, a, b
@group(0) @binding(4) var<storage, read> eref: array<real>;           // EREF reals per edge
@group(0) @binding(5) var<storage, read_write> edge_val: array<real>;  // Δ, θ per edge
@group(0) @binding(6) var<storage, read_write> dth: array<real>;       // 12 per edge

fn pt(v: u32) -> vec3<real> {
    let i = 3u * v;
    return vec3<real>(x[i], x[i + 1u], x[i + 2u]);
}
// The anchor's edge vector k of edge e (0: p→q, 1: p→a, 2: p→b); zero without an anchor.
fn ref_vec(e: u32, k: u32) -> vec3<real> {
    if dims.anchored == 0u {
        return vec3<real>(real(0.0));
    }
    let i = eref_vec(e, k);
    return vec3<real>(eref[i], eref[i + 1u], eref[i + 2u]);
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let e = linear_id(gid, nwg);
    if e >= dims.n_edges || ctrl.u[U_ACTIVE] == 0u {
        return;
    }
    let ed = edge_pts[e];
    let up = pt(ed.x);
    let d = pt(ed.y) - up;
    let ref_e = ref_vec(e, 0u);
    let ev = ref_e + d;
    let l0 = eref[eref_l0(e)];
    var q = -(l0 * l0);
    if dims.anchored != 0u {
        q = eref[eref_q(e)];
    }
    edge_val[2u * e] = edge_strain(q, ref_e, d, l0);

    var theta = real(0.0);
    var g: array<vec3<real>, 4>;
    g[0] = vec3<real>(real(0.0));
    g[1] = g[0];
    g[2] = g[0];
    g[3] = g[0];
    if ed.w != NONE {
        let ea = ref_vec(e, 1u) + (pt(ed.z) - up);   // x_a − x_p
        let eb = ref_vec(e, 2u) + (pt(ed.w) - up);   // x_b − x_p
        let h = hinge_angle(ev, ea, eb);
        theta = h.theta;
        g[0] = h.gp;
        g[1] = h.gq;
        g[2] = h.ga;
        g[3] = h.gb;
    }
    edge_val[2u * e + 1u] = theta;
    let base = 12u * e;
    for (var r = 0u; r < 4u; r = r + 1u) {
        dth[base + 3u * r] = g[r].x;
        dth[base + 3u * r + 1u] = g[r].y;
        dth[base + 3u * r + 2u] = g[r].z;
    }
}
