// FIRE move, one invocation per point: v ← a·g + b·v (when mixing), then the capped
// semi-implicit Euler step x ← x + s·Δt·v with s = min(1, cap/|Δt·v|) (step_capped).

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> fire: Fire;
@group(0) @binding(2) var<storage, read_write> x: array<real>;
@group(0) @binding(3) var<storage, read_write> v: array<real>;
@group(0) @binding(4) var<storage, read> g: array<real>;
@group(0) @binding(5) var<storage, read> cap: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let p = linear_id(gid, nwg);
    if p >= dims.n_points || fire.u[U_ACTIVE] == 0u {
        return;
    }
    let i = 3u * p;
    var vp = vec3<real>(v[i], v[i + 1u], v[i + 2u]);
    if fire.u[U_MIX] != 0u {
        let a = real(fire.r[R_MIXA]);
        let b = real(fire.r[R_MIXB]);
        vp = a * vec3<real>(g[i], g[i + 1u], g[i + 2u]) + b * vp;
        v[i] = vp.x;
        v[i + 1u] = vp.y;
        v[i + 2u] = vp.z;
    }
    let dt = real(fire.r[R_DT]);
    let d = dt * vp;
    let m = capped(d, cap[i]);
    x[i] = x[i] + m.x;
    x[i + 1u] = x[i + 1u] + m.y;
    x[i + 2u] = x[i + 2u] + m.z;
}
