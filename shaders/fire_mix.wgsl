// FIRE mixing coefficients, one workgroup: |v| from the v·v partials, then
// a = −α|v|/|F|, b = 1 − α (only when |F| > 0), as in reference_steps.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read_write> fire: Fire;
@group(0) @binding(2) var<storage, read> vpart: array<acc>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    if lid == 0u {
        wg_flag = fire.u[U_ACTIVE];
    }
    if workgroupUniformLoad(&wg_flag) == 0u {
        return;
    }
    var s = acc(0.0);
    for (var j = lid; j < dims.n_wg_pts; j = j + WG) {
        s = s + vpart[j];
    }
    red[lid] = s;
    tree_reduce(lid, 1u, 0u);
    if lid == 0u {
        let vn = sqrt(red[0]);
        fire.r[R_VN] = vn;
        let gn = fire.r[R_GN];
        if gn > acc(0.0) {
            let alpha = fire.r[R_ALPHA];
            fire.r[R_MIXA] = -alpha * vn / gn;
            fire.r[R_MIXB] = acc(1.0) - alpha;
            fire.u[U_MIX] = 1u;
        }
    }
}
