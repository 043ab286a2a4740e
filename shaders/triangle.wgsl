// Pass 2, one invocation per triangle (mirrors pass 2 of src/backend/cpu_eval.rs):
// γ = O_t Δ, C = K_t θ, energy densities, ∂E/∂Δ and ∂E/∂θ of the three edges, and the
// per-workgroup partial sums of the three elastic energy terms (fixed-order tree).

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> ctrl: Fire;
@group(0) @binding(2) var<storage, read> prm: array<real>;
@group(0) @binding(3) var<storage, read> tri_edges: array<u32>;      // 3 per triangle
@group(0) @binding(4) var<storage, read> tri_data: array<real>;      // 20 per triangle
@group(0) @binding(5) var<storage, read> edge_val: array<real>;
@group(0) @binding(6) var<storage, read_write> tri_grad: array<real>; // 6 per triangle
@group(0) @binding(7) var<storage, read_write> tpart: array<acc>;     // 3 per workgroup

// Row-major 3x3 operator at tri_data[o..o+9]: apply and transposed apply (operators.rs).
fn apply(o: u32, v: vec3<real>) -> vec3<real> {
    return vec3<real>(
        tri_data[o] * v.x + tri_data[o + 1u] * v.y + tri_data[o + 2u] * v.z,
        tri_data[o + 3u] * v.x + tri_data[o + 4u] * v.y + tri_data[o + 5u] * v.z,
        tri_data[o + 6u] * v.x + tri_data[o + 7u] * v.y + tri_data[o + 8u] * v.z);
}
fn apply_t(o: u32, w: vec3<real>) -> vec3<real> {
    return vec3<real>(
        tri_data[o] * w.x + tri_data[o + 3u] * w.y + tri_data[o + 6u] * w.z,
        tri_data[o + 1u] * w.x + tri_data[o + 4u] * w.y + tri_data[o + 7u] * w.z,
        tri_data[o + 2u] * w.x + tri_data[o + 5u] * w.y + tri_data[o + 8u] * w.z);
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
        @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    if lid == 0u {
        wg_flag = ctrl.u[U_ACTIVE];
    }
    if workgroupUniformLoad(&wg_flag) == 0u {
        return;
    }
    let t = linear_id(gid, nwg);
    var es = acc(0.0);
    var em = acc(0.0);
    var eg = acc(0.0);
    if t < dims.n_tris {
        let te0 = tri_edges[3u * t];
        let te1 = tri_edges[3u * t + 1u];
        let te2 = tri_edges[3u * t + 2u];
        let base = 20u * t;
        let d = vec3<real>(edge_val[2u * te0], edge_val[2u * te1], edge_val[2u * te2]);
        let gamma = apply(base + 2u, d);
        let st = material_stretching(gamma, prm[P_POISSON], prm[P_STRETCH]);
        let a = tri_data[base];
        let gd = apply_t(base + 2u, st.de);
        es = acc(a * st.e);
        let ab = tri_data[base + 1u];
        var gt = vec3<real>(real(0.0));
        if ab > real(0.0) {
            let th = vec3<real>(edge_val[2u * te0 + 1u], edge_val[2u * te1 + 1u], edge_val[2u * te2 + 1u]);
            let cv = apply(base + 11u, th);
            let bd = material_bending(cv, prm[P_KAPPA], prm[P_KAPPAG]);
            em = acc(ab * bd.mean);
            eg = acc(ab * bd.gauss);
            gt = apply_t(base + 11u, bd.de);
        }
        let o = 6u * t;
        tri_grad[o] = a * gd.x;
        tri_grad[o + 1u] = a * gd.y;
        tri_grad[o + 2u] = a * gd.z;
        tri_grad[o + 3u] = ab * gt.x;
        tri_grad[o + 4u] = ab * gt.y;
        tri_grad[o + 5u] = ab * gt.z;
    }
    red[lid] = es;
    red[WG + lid] = em;
    red[2u * WG + lid] = eg;
    tree_reduce(lid, 3u, 0u);
    if lid == 0u {
        let w = group_id(wid, nwg);
        tpart[3u * w] = red[0];
        tpart[3u * w + 1u] = red[WG];
        tpart[3u * w + 2u] = red[2u * WG];
    }
}
