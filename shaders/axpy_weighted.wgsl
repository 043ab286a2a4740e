// y ← y + (a·w)·x elementwise, one invocation per component (Backend::axpy_weighted).

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> opp: array<real>;   // a
@group(0) @binding(2) var<storage, read> w: array<real>;
@group(0) @binding(3) var<storage, read> x: array<real>;
@group(0) @binding(4) var<storage, read_write> y: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_id(gid, nwg);
    if i >= dims.n_comp {
        return;
    }
    y[i] = y[i] + opp[0] * w[i] * x[i];
}
