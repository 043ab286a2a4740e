// Second stage of `norms`, shared by `reduce4` and `fire_scalars` (appended to those two
// kernels only, since it reads their `dims` and `part` bindings): one workgroup folds the
// per-workgroup partials (max, Σ, Σ, Σ) in a fixed order into red[0], red[WG], red[2WG],
// red[3WG].

fn reduce_norms(lid: u32) {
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
}
