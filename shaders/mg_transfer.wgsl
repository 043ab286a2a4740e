// A multigrid transfer, one invocation per output point: out = Σ w·in over the row's
// (point, weight) pairs, per component — restriction by the rows of Pᵀ (op.flag = 0), or
// interpolation added to the output by the rows of P (op.flag = 1), in the order of
// multigrid/mod.rs's `restrict` and `Prolongation::interpolate_add`.

@group(1) @binding(0) var<uniform> dims: Dims;   // unused: declared for common.wgsl
@group(0) @binding(0) var<uniform> op: MgOp;
@group(0) @binding(1) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(2) var<storage, read> cols: array<u32>;
@group(0) @binding(3) var<storage, read> weights: array<real>;
@group(0) @binding(4) var<storage, read> inp: array<real>;
@group(0) @binding(5) var<storage, read_write> out: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let v = linear_id(gid, nwg);
    if v >= op.n {
        return;
    }
    var acc = array<real, 3>(real(0), real(0), real(0));
    if op.flag == 1u {
        acc = array<real, 3>(out[3u * v], out[3u * v + 1u], out[3u * v + 2u]);
    }
    for (var k = row_ptr[v]; k < row_ptr[v + 1u]; k = k + 1u) {
        let w = weights[k];
        let c = 3u * cols[k];
        acc[0] = acc[0] + w * inp[c];
        acc[1] = acc[1] + w * inp[c + 1u];
        acc[2] = acc[2] + w * inp[c + 2u];
    }
    out[3u * v] = acc[0];
    out[3u * v + 1u] = acc[1];
    out[3u * v + 2u] = acc[2];
}
