// Test kernel (tests/gpu_consistency.rs): every operation and built-in the other kernels
// use, applied to pairs (a, b), for comparison with the CPU. 16 outputs per pair.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> a: array<real>;
@group(0) @binding(2) var<storage, read> b: array<real>;
@group(0) @binding(3) var<storage, read_write> out: array<real>;
@group(0) @binding(4) var<storage, read_write> out_acc: array<acc>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_id(gid, nwg);
    if i >= dims.n_comp {
        return;
    }
    let x = a[i];
    let y = b[i];
    let o = 16u * i;
    out[o] = x + y;
    out[o + 1u] = x - y;
    out[o + 2u] = x * y;
    out[o + 3u] = x / y;
    out[o + 4u] = sqrt(abs(x));
    out[o + 5u] = abs(x);
    out[o + 6u] = min(x, y);
    out[o + 7u] = max(x, y);
    out[o + 8u] = select(x, y, x < y);
    out[o + 9u] = atan2r(x, y);
    out[o + 10u] = -x;
    out[o + 11u] = dot3(vec3<real>(x, y, x), vec3<real>(y, x, y));
    let c = cross3(vec3<real>(x, y, real(1.0)), vec3<real>(y, real(2.0), x));
    out[o + 12u] = c.x;
    out[o + 13u] = c.y;
    out[o + 14u] = c.z;
    out[o + 15u] = atan_kernel(x);
    let xa = acc(x);
    let ya = acc(y);
    let oa = 4u * i;
    out_acc[oa] = xa + ya;
    out_acc[oa + 1u] = sqrt(abs(xa));
    out_acc[oa + 2u] = select(acc(0.0), acc(1.0), finite_acc(xa));
    out_acc[oa + 3u] = max(xa, ya);
}
