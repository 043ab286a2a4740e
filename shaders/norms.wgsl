// First reduction stage over points, four terms per workgroup:
//   max over free points of |a_p|², Σ over free points of |a_p|², Σ a·b, Σ a·a.
// point_norms(v) binds a = b = v; dot(a, b) uses the third term; FIRE binds a = g, b = v
// and gets the force norms, the power and |F|² from one pass.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> ctrl: Fire;
@group(0) @binding(2) var<storage, read> a: array<real>;
@group(0) @binding(3) var<storage, read> b: array<real>;
@group(0) @binding(4) var<storage, read> csr: array<u32>;
@group(0) @binding(5) var<storage, read_write> part: array<acc>;   // 4 per workgroup

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
        @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    if lid == 0u {
        wg_flag = ctrl.u[U_ACTIVE];
    }
    if workgroupUniformLoad(&wg_flag) == 0u {
        return;
    }
    let p = linear_id(gid, nwg);
    var m = acc(0.0);
    var ab = acc(0.0);
    var aa = acc(0.0);
    if p < dims.n_points {
        let i = 3u * p;
        let a0 = a[i];
        let a1 = a[i + 1u];
        let a2 = a[i + 2u];
        let free = select(real(1.0), real(0.0), csr[dims.held_off + p] != 0u);
        m = acc((a0 * a0 + a1 * a1 + a2 * a2) * free);
        ab = acc(a0 * b[i] + a1 * b[i + 1u] + a2 * b[i + 2u]);
        aa = acc(a0 * a0 + a1 * a1 + a2 * a2);
    }
    red[lid] = m;
    red[WG + lid] = m;
    red[2u * WG + lid] = ab;
    red[3u * WG + lid] = aa;
    tree_reduce(lid, 4u, 1u);
    if lid == 0u {
        let w = group_id(wid, nwg);
        part[4u * w] = red[0];
        part[4u * w + 1u] = red[WG];
        part[4u * w + 2u] = red[2u * WG];
        part[4u * w + 3u] = red[3u * WG];
    }
}
