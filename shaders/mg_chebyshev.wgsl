// One Chebyshev smoothing step on a multigrid level, one invocation per point
// (multigrid/cycle.rs, `CycleOps::chebyshev`): z = D⁻¹·src (the point's inverse diagonal
// block), d = z/θ at step 0 or s_k·d + t_k·z, then x ← x + d (x read as 0 when
// op.flag = 1, a cycle's first step).

@group(1) @binding(0) var<uniform> dims: Dims;   // unused: declared for common.wgsl
@group(0) @binding(0) var<uniform> op: MgOp;
@group(0) @binding(1) var<storage, read> coef: array<real>;   // θ, then s_k, t_k
@group(0) @binding(2) var<storage, read> dinv: array<real>;   // 9 per point, row-major
@group(0) @binding(3) var<storage, read> src: array<real>;
@group(0) @binding(4) var<storage, read_write> d: array<real>;
@group(0) @binding(5) var<storage, read_write> x: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let v = linear_id(gid, nwg);
    if v >= op.n {
        return;
    }
    let u0 = src[3u * v];
    let u1 = src[3u * v + 1u];
    let u2 = src[3u * v + 2u];
    for (var a = 0u; a < 3u; a = a + 1u) {
        let o = 9u * v + 3u * a;
        let z = dinv[o] * u0 + dinv[o + 1u] * u1 + dinv[o + 2u] * u2;
        let i = 3u * v + a;
        var di: real;
        if op.k == 0u {
            di = z / coef[0];
        } else {
            di = coef[2u * op.k - 1u] * d[i] + coef[2u * op.k] * z;
        }
        d[i] = di;
        x[i] = select(x[i], real(0), op.flag == 1u) + di;
    }
}
