// x ← x + s·Δt·v with s = min(1, cap_p/|Δt·v_p|), one invocation per point
// (Backend::step_capped; cap is read from the point's first component).

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> opp: array<real>;   // dt
@group(0) @binding(2) var<storage, read_write> x: array<real>;
@group(0) @binding(3) var<storage, read> v: array<real>;
@group(0) @binding(4) var<storage, read> cap: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = linear_id(gid, nwg);
    if p >= dims.n_points {
        return;
    }
    let i = 3u * p;
    let dt = opp[0];
    let d = vec3<real>(dt * v[i], dt * v[i + 1u], dt * v[i + 2u]);
    let m = capped(d, cap[i]);
    x[i] = x[i] + m.x;
    x[i + 1u] = x[i + 1u] + m.y;
    x[i + 2u] = x[i + 2u] + m.z;
}
