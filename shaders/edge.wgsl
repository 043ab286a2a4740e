// Pass 1, one invocation per edge (mirrors pass 1 of src/backend/cpu_eval.rs):
// strain measure Δ = (ℓ² − ℓ₀²)/(2ℓ₀), hinge angle θ and ∂θ/∂(x_p, x_q, x_a, x_b).
// Edge vectors are differences of positions taken here, so f32 loses no more than the
// rounding of the positions themselves (no large intermediate is cancelled).

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> ctrl: Fire;
@group(0) @binding(2) var<storage, read> x: array<real>;
@group(0) @binding(3) var<storage, read> edge_pts: array<vec4<u32>>;   // p, q, a, b
@group(0) @binding(4) var<storage, read> rest: array<real>;
@group(0) @binding(5) var<storage, read_write> edge_val: array<real>;  // Δ, θ per edge
@group(0) @binding(6) var<storage, read_write> dth: array<real>;       // 12 per edge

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
    let ed = edge_pts[e];
    let xp = pt(ed.x);
    let xq = pt(ed.y);
    let l0 = rest[e];
    let ev = xq - xp;
    let l2 = dot3(ev, ev);
    edge_val[2u * e] = (l2 - l0 * l0) / (real(2.0) * l0);

    var theta = real(0.0);
    var g: array<vec3<real>, 4>;
    g[0] = vec3<real>(real(0.0));
    g[1] = g[0];
    g[2] = g[0];
    g[3] = g[0];
    if ed.w != NONE {
        // geometry::hinge_angle, operation for operation.
        let xa = pt(ed.z);
        let xb = pt(ed.w);
        let n1 = cross3(ev, xa - xp);
        let n2 = cross3(xb - xp, ev);
        let le2 = dot3(ev, ev);
        let le = sqrt(le2);
        let n1n = dot3(n1, n1);
        let n2n = dot3(n2, n2);
        let sin_part = dot3(cross3(n2, n1), ev) / le;
        let cos_part = dot3(n1, n2);
        theta = atan2r(sin_part, cos_part);
        let ua = n1 * (le / n1n);
        let ub = n2 * (le / n2n);
        let aa = dot3(xa - xp, ev) / le2;
        let ab = dot3(xb - xp, ev) / le2;
        g[0] = -(real(1.0) - aa) * ua - (real(1.0) - ab) * ub;
        g[1] = -aa * ua - ab * ub;
        g[2] = ua;
        g[3] = ub;
    }
    edge_val[2u * e + 1u] = theta;
    let base = 12u * e;
    for (var r = 0u; r < 4u; r = r + 1u) {
        dth[base + 3u * r] = g[r].x;
        dth[base + 3u * r + 1u] = g[r].y;
        dth[base + 3u * r + 2u] = g[r].z;
    }
}
