// dst ← dst + src over op.n components (the fine level's sum of several V-cycles).

@group(1) @binding(0) var<uniform> dims: Dims;   // unused: declared for common.wgsl
@group(0) @binding(0) var<uniform> op: MgOp;
@group(0) @binding(1) var<storage, read> src: array<real>;
@group(0) @binding(2) var<storage, read_write> dst: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_id(gid, nwg);
    if i >= op.n {
        return;
    }
    dst[i] = dst[i] + src[i];
}
