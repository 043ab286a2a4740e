// Shared declarations of every thinsheet kernel. The Rust side prepends a header
//     alias real = f32|f64;   // storage and arithmetic type of the kernel
//     alias acc  = f32|f64;   // accumulation type of reductions and FIRE scalars
//     const REAL_MAX / ACC_MAX
//     const U_*, R_*, P_*     // slots shared with Rust, from its tables (kernels::header)
// and then this file, then the kernel's own source (see src/backend/gpu/kernels.rs).
// f64 needs no `enable` directive in naga's WGSL: the SHADER_F64 device feature alone
// allows the type.
//
// Only exactly rounded operations appear in the kernels: + - * / sqrt abs min max select
// (lavapipe's f64 sin/exp/log/pow are garbage and its f64 atan2/acos single precision, so
// atan2 is written here from those operations). tests/gpu_consistency.rs checks each of
// them against the CPU and scans the sources for any other built-in.

const WG: u32 = 256u;
const NONE: u32 = 0xffffffffu;

// Anchored positions. A vector of positions holds u = x − X, where the anchor X (f32
// values, chosen and moved by the host: src/backend/gpu/anchor.rs) is kept apart. Nearby
// points then differ by E + δ, E the anchor's edge vector and δ = u_q − u_p both small
// against |x|, so f32 loses rounding of |δ| and |E|, not of |x| (the f32 floor of issue 11).
// `eref` holds, for E edges: ℓ₀ of every edge, then |E(p→q)|² − ℓ₀², then E(p→q), E(p→a),
// E(p→b) (9 reals per edge); `anchor` holds per point X, Y, Z and X² + Y² − R² of the rim
// wall (host f64, then rounded). Without an anchor (f64: dims.anchored = 0) the kernels read
// only ℓ₀ and compute what the CPU computes, operation for operation.
fn eref_l0(e: u32) -> u32 {
    return e;
}
fn eref_q(e: u32) -> u32 {
    return dims.n_edges + e;
}
fn eref_vec(e: u32, k: u32) -> u32 {
    return 2u * dims.n_edges + 9u * e + 3u * k;
}

// Uniform block of sizes and offsets (layout mirrored by `Dims` in layout.rs).
struct Dims {
    n_points: u32,
    n_edges: u32,
    n_tris: u32,
    n_comp: u32,
    center: u32,
    wall_on: u32,
    push_on: u32,
    push_pt: u32,
    held_off: u32,   // csr: held flags start here
    inc_off: u32,    // csr: incidence entries (edge << 2 | role) start here
    n_wg_tri: u32,   // workgroups dispatched over triangles (= partials written)
    n_wg_pts: u32,   // workgroups dispatched over points
    n_free: u32,
    anchored: u32,   // positions are anchored (f32): the wall takes its gap from the anchor
    pad1: u32,
    pad2: u32,
}

// FIRE scalars and evaluation results (layout mirrored by fire.rs). Also used, with
// active = 1 and count = 0, as the control block of a stand-alone evaluation.
struct Fire {
    u: array<u32, 16>,
    r: array<acc, 32>,
}
// Its slots U_* (u32) and R_* (accumulators) are constants generated from the Rust table
// fire::CTRL_INDICES and prepended with the type header (kernels::header).

// Material and external parameters: the prm buffer (type real), slots P_* generated from
// layout::PRM_INDICES.

// Invocation index on a 2-D grid of workgroups (more than 65535 workgroups are laid out
// as rows of nwg.x).
fn linear_id(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}
fn group_id(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.x + wid.y * nwg.x;
}

// Finite test without isnan/isinf (WGSL has neither): NaN fails every comparison.
fn finite_acc(v: acc) -> bool {
    return abs(v) <= ACC_MAX;
}

// Sums and products in the order of the CPU code (src/model/geometry.rs), so that the f64
// kernels round like the reference; WGSL's dot/cross built-ins leave the order open.
fn dot3(a: vec3<real>, b: vec3<real>) -> real {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
fn cross3(a: vec3<real>, b: vec3<real>) -> vec3<real> {
    return vec3<real>(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

// atan on |t| <= tan(pi/8): fdlibm's degree-11 odd polynomial (s_atan.c, valid to 7/16,
// error below 1 ulp).
fn atan_kernel(t: real) -> real {
    let z = t * t;
    let w = z * z;
    let s1 = z * (real(3.33333333333329318027e-01) + w * (real(1.42857142725034663711e-01)
        + w * (real(9.09088713343650656196e-02) + w * (real(6.66107313738753120669e-02)
        + w * (real(4.97687799461593236017e-02) + w * real(1.62858201153657823623e-02))))));
    let s2 = w * (real(-1.99999999998764832476e-01) + w * (real(-1.11111104054623557880e-01)
        + w * (real(-7.69187620504482999495e-02) + w * (real(-5.83357013379057348645e-02)
        + w * real(-3.65315727442169155270e-02)))));
    return t - t * (s1 + s2);
}

// atan2(y, x) from + - * / abs min max only. Reduce to r = atan(min/max) in [0, pi/4];
// above tan(pi/8) use atan(t) = pi/4 + atan((t-1)/(t+1)) computed as (mn-mx)/(mn+mx);
// then reflect by octant. pi/4, pi/2 and pi are split hi + lo. Accuracy about 2 ulp
// relative (checked against the CPU's atan2 in tests/gpu_consistency.rs). atan2(0, 0) = 0.
fn atan2r(y: real, x: real) -> real {
    let ax = abs(x);
    let ay = abs(y);
    let mx = max(ax, ay);
    let mn = min(ax, ay);
    var r = real(0.0);
    if mx > real(0.0) {
        if mn <= real(0.41421356237309503) * mx {
            r = atan_kernel(mn / mx);
        } else {
            let t = (mn - mx) / (mn + mx);
            r = real(7.85398163397448278999e-01) + (atan_kernel(t) + real(3.06161699786838301793e-17));
        }
    }
    if ay > ax {
        r = (real(1.57079632679489655800e+00) - r) + real(6.12323399573676603587e-17);
    }
    if x < real(0.0) {
        r = (real(3.14159265358979311600e+00) - r) + real(1.2246467991473531772e-16);
    }
    return select(r, -r, y < real(0.0));
}

// Workgroup reductions: `red` holds up to 4 terms of WG values (term k at k*WG + lid).
// A fixed pairing tree (s = 128, 64, ..., 1), so results are bitwise reproducible.
// Bit k of maxmask selects max instead of sum for term k. Every invocation of the
// workgroup must call it (it contains barriers).
var<workgroup> red: array<acc, 1024>;
var<workgroup> wg_flag: u32;

fn tree_reduce(lid: u32, nt: u32, maxmask: u32) {
    for (var s = WG / 2u; s > 0u; s = s / 2u) {
        workgroupBarrier();
        if lid < s {
            for (var k = 0u; k < nt; k = k + 1u) {
                let i = k * WG + lid;
                let a = red[i];
                let b = red[i + s];
                if ((maxmask >> k) & 1u) == 1u {
                    red[i] = max(a, b);
                } else {
                    red[i] = a + b;
                }
            }
        }
    }
    workgroupBarrier();
}

// The per-point displacement d shortened to length at most c (Backend::step_capped and
// FIRE's move share it).
fn capped(d: vec3<real>, c: real) -> vec3<real> {
    let n = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    if n > c {
        return (c / n) * d;
    }
    return d;
}

// One multigrid operation's sizes and switches (layout mirrored by `MgOp` in
// src/backend/gpu/multigrid.rs): the level's rows (points), the Chebyshev step, a flag.
struct MgOp {
    n: u32,
    k: u32,
    flag: u32,
    pad: u32,
}
