// r ← b − A x on one multigrid level, one invocation per point (row of 3×3 blocks, both
// triangles stored, columns ascending): the order of `BlockMatrix::residual`.

@group(1) @binding(0) var<uniform> dims: Dims;   // unused: declared for common.wgsl
@group(0) @binding(0) var<uniform> op: MgOp;
@group(0) @binding(1) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(2) var<storage, read> cols: array<u32>;
@group(0) @binding(3) var<storage, read> blocks: array<real>;   // 9 per block, row-major
@group(0) @binding(4) var<storage, read> x: array<real>;
@group(0) @binding(5) var<storage, read> b: array<real>;
@group(0) @binding(6) var<storage, read_write> r: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let v = linear_id(gid, nwg);
    if v >= op.n {
        return;
    }
    var acc = array<real, 3>(real(0), real(0), real(0));
    for (var k = row_ptr[v]; k < row_ptr[v + 1u]; k = k + 1u) {
        let w = 3u * cols[k];
        let x0 = x[w];
        let x1 = x[w + 1u];
        let x2 = x[w + 2u];
        for (var a = 0u; a < 3u; a = a + 1u) {
            let o = 9u * k + 3u * a;
            acc[a] = acc[a] + (blocks[o] * x0 + blocks[o + 1u] * x1 + blocks[o + 2u] * x2);
        }
    }
    for (var a = 0u; a < 3u; a = a + 1u) {
        r[3u * v + a] = b[3u * v + a] - acc[a];
    }
}
