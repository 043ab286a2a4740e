// Second stage of `norms` for the stand-alone dot/point_norms operations, one workgroup:
// out = (max, Σ, Σ, Σ) over the partials, in a fixed order (reduce_partials.wgsl).

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> part: array<acc>;
@group(0) @binding(2) var<storage, read_write> out: array<acc>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    reduce_norms(lid);
    if lid == 0u {
        out[0] = red[0];
        out[1] = red[WG];
        out[2] = red[2u * WG];
        out[3] = red[3u * WG];
    }
}
