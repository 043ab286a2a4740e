// Second reduction stage of an evaluation, one workgroup: sums the triangle partials
// (3 terms) and the wall partials in a fixed order (each invocation walks a fixed strided
// subset sequentially, then the tree), and stores the five energy terms and the reaction
// in the control block. In a FIRE batch it also counts the iteration.

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read_write> ctrl: Fire;
@group(0) @binding(2) var<storage, read> tpart: array<acc>;
@group(0) @binding(3) var<storage, read> rpart: array<acc>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    if lid == 0u {
        wg_flag = ctrl.u[U_ACTIVE];
    }
    if workgroupUniformLoad(&wg_flag) == 0u {
        return;
    }
    var s0 = acc(0.0);
    var s1 = acc(0.0);
    var s2 = acc(0.0);
    var s3 = acc(0.0);
    for (var j = lid; j < dims.n_wg_tri; j = j + WG) {
        s0 = s0 + tpart[3u * j];
        s1 = s1 + tpart[3u * j + 1u];
        s2 = s2 + tpart[3u * j + 2u];
    }
    for (var j = lid; j < dims.n_wg_pts; j = j + WG) {
        s3 = s3 + rpart[j];
    }
    red[lid] = s0;
    red[WG + lid] = s1;
    red[2u * WG + lid] = s2;
    red[3u * WG + lid] = s3;
    tree_reduce(lid, 4u, 0u);
    if lid == 0u {
        ctrl.r[R_ES] = red[0];
        ctrl.r[R_EM] = red[WG];
        ctrl.r[R_EG] = red[2u * WG];
        ctrl.r[R_ER] = red[3u * WG];
        ctrl.r[R_EP] = rpart[dims.n_wg_pts];
        ctrl.r[R_REACT] = rpart[dims.n_wg_pts + 1u];
        if ctrl.u[U_COUNT] != 0u {
            ctrl.u[U_STEPS] = ctrl.u[U_STEPS] + 1u;
            ctrl.u[U_ITER_LO] = ctrl.u[U_ITER_LO] + 1u;
            if ctrl.u[U_ITER_LO] == 0u {
                ctrl.u[U_ITER_HI] = ctrl.u[U_ITER_HI] + 1u;
            }
            ctrl.u[U_COUNT] = 0u;
        }
    }
}
