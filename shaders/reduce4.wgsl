// Second stage of `norms` for the stand-alone dot/point_norms operations, one workgroup:
// out = (max, Σ, Σ, Σ) over the partials, in a fixed order.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> part: array<acc>;
@group(0) @binding(2) var<storage, read_write> out: array<acc>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    var s0 = acc(0.0);
    var s1 = acc(0.0);
    var s2 = acc(0.0);
    var s3 = acc(0.0);
    for (var j = lid; j < dims.n_wg_pts; j = j + WG) {
        s0 = max(s0, part[4u * j]);
        s1 = s1 + part[4u * j + 1u];
        s2 = s2 + part[4u * j + 2u];
        s3 = s3 + part[4u * j + 3u];
    }
    red[lid] = s0;
    red[WG + lid] = s1;
    red[2u * WG + lid] = s2;
    red[3u * WG + lid] = s3;
    tree_reduce(lid, 4u, 1u);
    if lid == 0u {
        out[0] = red[0];
        out[1] = red[WG];
        out[2] = red[2u * WG];
        out[3] = red[3u * WG];
    }
}
