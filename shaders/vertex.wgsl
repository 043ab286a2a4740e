// Pass 4, one invocation per point (mirrors pass 4 of src/backend/cpu_eval.rs): gather the
// (edge, role) terms over the point's CSR incidence list in its fixed order (no atomics),
// add the rim wall and the push, record the centre's z reaction before masking, zero held
// points, and write per-workgroup partial sums of the wall energy. The last two entries
// of `rpart` (after n_wg_pts partials) receive the push energy and the reaction.
// The wall and the push see absolute positions, anchor + u; with anchored positions the
// wall's radial gap ρ − R comes from the anchor's (model::external::Wall::gap_from_anchor).

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> ctrl: Fire;
@group(0) @binding(2) var<storage, read> prm: array<real>;
@group(0) @binding(3) var<storage, read> x: array<real>;
@group(0) @binding(4) var<storage, read> csr: array<u32>;   // offsets | held | incidence
@group(0) @binding(5) var<storage, read> dth: array<real>;
@group(0) @binding(6) var<storage, read_write> g: array<real>;
@group(0) @binding(7) var<storage, read_write> rpart: array<acc>;
@group(0) @binding(8) var<storage, read> anchor: array<real>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_index) lid: u32,
        @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    if lid == 0u {
        wg_flag = ctrl.u[U_ACTIVE];
    }
    if workgroupUniformLoad(&wg_flag) == 0u {
        return;
    }
    let v = linear_id(gid, nwg);
    var rim = acc(0.0);
    if v < dims.n_points {
        var s = vec3<real>(real(0.0));
        let j0 = csr[v];
        let j1 = csr[v + 1u];
        for (var j = j0; j < j1; j = j + 1u) {
            let ent = csr[dims.inc_off + j];
            let o = 12u * (ent >> 2u) + 3u * (ent & 3u);
            s = s + vec3<real>(dth[o], dth[o + 1u], dth[o + 2u]);
        }
        let i = 3u * v;
        let ia = 4u * v;
        var ap = vec3<real>(real(0.0));
        if dims.anchored != 0u {
            ap = vec3<real>(anchor[ia], anchor[ia + 1u], anchor[ia + 2u]);
        }
        let up = vec3<real>(x[i], x[i + 1u], x[i + 2u]);
        let p = ap + up;
        if dims.wall_on != 0u {
            let rho = sqrt(p.x * p.x + p.y * p.y);
            var dr = rho - prm[P_WALL_R];
            if dims.anchored != 0u {
                // Wall::gap_from_anchor
                dr = ((anchor[ia + 3u] + real(2.0) * (ap.x * up.x + ap.y * up.y)) + (up.x * up.x + up.y * up.y))
                    / (rho + prm[P_WALL_R]);
            }
            let w = wall_point(p, rho, dr, prm[P_WALL_CP]);
            rim = acc(w.e);
            s = s + w.grad;
        }
        if dims.push_on != 0u && v == dims.push_pt {
            let ps = push_point(p, prm[P_PUSH_XI], prm[P_PUSH_F], prm[P_PUSH_OFF]);
            rpart[dims.n_wg_pts] = acc(ps.e);
            s = s + ps.grad;
        }
        if v == dims.center {
            rpart[dims.n_wg_pts + 1u] = acc(s.z);
        }
        if csr[dims.held_off + v] != 0u {
            s = vec3<real>(real(0.0));
        }
        g[3u * v] = s.x;
        g[3u * v + 1u] = s.y;
        g[3u * v + 2u] = s.z;
    }
    red[lid] = rim;
    tree_reduce(lid, 1u, 0u);
    if lid == 0u {
        rpart[group_id(wid, nwg)] = red[0];
    }
}
