// y ← s·y, one invocation per component (Backend::axpby with x = y: the CPU computes
// y·(a + b); the host passes s = a + b). A buffer cannot be bound both read-only and
// read-write in one dispatch, hence a kernel of its own.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> opp: array<real>;   // s
@group(0) @binding(2) var<storage, read_write> y: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_id(gid, nwg);
    if i >= dims.n_comp {
        return;
    }
    y[i] = y[i] * opp[0];
}
