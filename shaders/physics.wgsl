// The energy terms of src/model/, one WGSL function each, operation for operation as the CPU
// evaluates them: the kernels (edge, triangle, vertex) gather their inputs, call these and
// scatter the results. A new energy term is a function here beside its Rust twin, called
// from the kernel that owns its element; nothing else in this file reads a binding.

// geometry::edge_strain_from_anchor: Δ = (ℓ² − ℓ₀²)/(2ℓ₀) for the edge vector E + δ, with
// q = |E|² − ℓ₀² computed apart (q = −ℓ₀² and E = 0 without an anchor).
fn edge_strain(q: real, e: vec3<real>, d: vec3<real>, l0: real) -> real {
    return ((q + real(2.0) * dot3(e, d)) + dot3(d, d)) / (real(2.0) * l0);
}

// geometry::hinge_angle from the edge vectors p→q, p→a, p→b: θ and ∂θ/∂(x_p, x_q, x_a, x_b).
struct Hinge {
    theta: real,
    gp: vec3<real>,
    gq: vec3<real>,
    ga: vec3<real>,
    gb: vec3<real>,
}
fn hinge_angle(ev: vec3<real>, ea: vec3<real>, eb: vec3<real>) -> Hinge {
    let n1 = cross3(ev, ea);
    let n2 = cross3(eb, ev);
    let le2 = dot3(ev, ev);
    let le = sqrt(le2);
    let n1n = dot3(n1, n1);
    let n2n = dot3(n2, n2);
    let sin_part = dot3(cross3(n2, n1), ev) / le;
    let cos_part = dot3(n1, n2);
    let ua = n1 * (le / n1n);
    let ub = n2 * (le / n2n);
    let aa = dot3(ea, ev) / le2;
    let ab = dot3(eb, ev) / le2;
    return Hinge(
        atan2r(sin_part, cos_part),
        -(real(1.0) - aa) * ua - (real(1.0) - ab) * ub,
        -aa * ua - ab * ub,
        ua,
        ub);
}

// material::Material::stretching: E_S(γ) and ∂E_S/∂γ (c = hY/(2(1 − ν²))).
struct Stretching {
    e: real,
    de: vec3<real>,
}
fn material_stretching(gamma: vec3<real>, poisson: real, c: real) -> Stretching {
    let nu1 = poisson - real(1.0);
    let tr = gamma.x + gamma.y;
    let det = gamma.x * gamma.y - gamma.z * gamma.z;
    return Stretching(
        c * (tr * tr + real(2.0) * nu1 * det),
        vec3<real>(c * (real(2.0) * tr + real(2.0) * nu1 * gamma.y),
                   c * (real(2.0) * tr + real(2.0) * nu1 * gamma.x),
                   real(-4.0) * c * nu1 * gamma.z));
}

// material::Material::bending: ½κ(Tr C)², κ_G Det C and ∂E_B/∂C.
struct Bending {
    mean: real,
    gauss: real,
    de: vec3<real>,
}
fn material_bending(cv: vec3<real>, kappa: real, kg: real) -> Bending {
    let trc = cv.x + cv.y;
    let detc = cv.x * cv.y - cv.z * cv.z;
    return Bending(
        real(0.5) * kappa * trc * trc,
        kg * detc,
        vec3<real>(kappa * trc + kg * cv.y, kappa * trc + kg * cv.x, real(-2.0) * kg * cv.z));
}

// An energy at one point and its gradient there.
struct PointTerm {
    e: real,
    grad: vec3<real>,
}

// external::Wall::point, U = C_p/s⁸ with s² = (ρ − R)² + z², from the radial gap dr = ρ − R
// (the caller takes it from the anchor where there is one: Wall::gap_from_anchor).
fn wall_point(p: vec3<real>, rho: real, dr: real, cp: real) -> PointTerm {
    let s2 = dr * dr + p.z * p.z;
    let s4 = s2 * s2;
    let u = cp / (s4 * s4);
    let f = real(-4.0) * u / s2;
    var radial = real(0.0);
    if rho > real(0.0) {
        radial = real(2.0) * dr / rho;
    }
    return PointTerm(u, vec3<real>(f * radial * p.x, f * radial * p.y, f * real(2.0) * p.z));
}

// external::Push::point: −F (z + a) G(x, y), G = 1/((1 + x²/ξ²)(1 + y²/ξ²)).
fn push_point(p: vec3<real>, xi: real, force: real, offset: real) -> PointTerm {
    let tx = p.x / xi;
    let ty = p.y / xi;
    let gx = real(1.0) / (real(1.0) + tx * tx);
    let gy = real(1.0) / (real(1.0) + ty * ty);
    let gg = gx * gy;
    let zc = p.z + offset;
    let dgx = real(-2.0) * p.x / (xi * xi) * gx * gx * gy;
    let dgy = real(-2.0) * p.y / (xi * xi) * gy * gy * gx;
    return PointTerm(-zc * gg * force, vec3<real>(-zc * dgx * force, -zc * dgy * force, -gg * force));
}
