// FIRE velocity update, one invocation per point, plus per-workgroup partials of v·v:
//   uphill:  x ← x − ½Δt·v, v ← 0·v          (axpby(−½Δt, v, 1, x); axpby(0, v, 0, v))
//   active:  v ← v + (−Δt·m⁻¹)∘g              (axpy_weighted(−Δt, inv_mass, g, v))

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> fire: Fire;
@group(0) @binding(2) var<storage, read_write> x: array<real>;
@group(0) @binding(3) var<storage, read_write> v: array<real>;
@group(0) @binding(4) var<storage, read> w: array<real>;
@group(0) @binding(5) var<storage, read> g: array<real>;
@group(0) @binding(6) var<storage, read_write> vpart: array<acc>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
        @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    if lid == 0u {
        wg_flag = fire.u[U_ACTIVE] | fire.u[U_UPHILL];
    }
    if workgroupUniformLoad(&wg_flag) == 0u {
        return;
    }
    let p = linear_id(gid, nwg);
    var vv = acc(0.0);
    if p < dims.n_points {
        let uphill = fire.u[U_UPHILL] != 0u;
        let running = fire.u[U_ACTIVE] != 0u;
        let back = real(acc(-0.5) * fire.r[R_DT]);
        let mdt = real(-fire.r[R_DT]);
        var vn = vec3<real>(real(0.0));
        for (var k = 0u; k < 3u; k = k + 1u) {
            let i = 3u * p + k;
            var vk = v[i];
            if uphill {
                x[i] = back * vk + real(1.0) * x[i];
                vk = vk * real(0.0);
            }
            if running {
                vk = vk + mdt * w[i] * g[i];
            }
            v[i] = vk;
            vn[k] = vk;
        }
        vv = acc(vn.x * vn.x + vn.y * vn.y + vn.z * vn.z);
    }
    red[lid] = vv;
    tree_reduce(lid, 1u, 0u);
    if lid == 0u {
        vpart[group_id(wid, nwg)] = red[0];
    }
}
