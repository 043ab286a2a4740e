//! The CPU evaluation of energy and gradient, in f64, parallel over the cores.
//! The same four passes as the GPU kernels (DESIGN, "energy as a function of edge lengths
//! and hinge angles"):
//!  1. per edge: strain measure Δ_e, hinge angle θ_e and ∂θ_e/∂x of its four points;
//!  2. per triangle: γ = O_tΔ, C = K_tθ, energy densities, ∂E/∂Δ and ∂E/∂θ of its edges;
//!  3. per edge: sum the (at most two) triangle contributions;
//!  4. per vertex: gather over the fixed-order incidence list, add external terms, mask
//!     held points.
//!
//! Partial sums are reduced in fixed-size chunks in a fixed order, so results are bitwise
//! reproducible regardless of thread scheduling.

use crate::lattice::topology::{NONE, ROLE_A, ROLE_B, ROLE_P, ROLE_Q};
use crate::model::geometry::{edge_strain, hinge_angle, V3};
use crate::model::operators::{apply, apply_t};
use crate::model::{Energy, Model};
use rayon::prelude::*;

const CHUNK: usize = 4096;

/// Result of one evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Eval {
    pub energy: Energy,
    /// ∂E/∂z of the centre point before masking: the force a holder must apply (deflection
    /// control), or the residual of the push (force control).
    pub reaction: f64,
}

/// Work arrays, allocated once per model.
#[derive(Debug, Clone)]
pub struct Scratch {
    strain: Vec<f64>,
    theta: Vec<f64>,
    dtheta: Vec<[V3; 4]>,
    tri_grad: Vec<[f64; 6]>,
    edge_grad: Vec<[f64; 2]>,
}

impl Scratch {
    pub fn new(m: &Model) -> Scratch {
        Scratch {
            strain: vec![0.0; m.n_edges()],
            theta: vec![0.0; m.n_edges()],
            dtheta: vec![[[0.0; 3]; 4]; m.n_edges()],
            tri_grad: vec![[0.0; 6]; m.n_triangles()],
            edge_grad: vec![[0.0; 2]; m.n_edges()],
        }
    }
}

#[inline]
fn pt(x: &[f64], v: u32) -> V3 {
    let i = 3 * v as usize;
    [x[i], x[i + 1], x[i + 2]]
}

/// Per-triangle strain γ and curvature C (xx, yy, xy) at positions x (for outputs/analysis).
pub fn triangle_tensors(m: &Model, x: &[f64]) -> Vec<([f64; 3], [f64; 3])> {
    let (strain, theta): (Vec<f64>, Vec<f64>) = (0..m.n_edges())
        .into_par_iter()
        .map(|e| {
            let [p, q] = m.edges[e];
            let (d, _) = edge_strain(pt(x, p), pt(x, q), m.rest_length[e]);
            let [a, b] = m.wings[e];
            let th = if b == NONE { 0.0 } else { hinge_angle(pt(x, p), pt(x, q), pt(x, a), pt(x, b)).0 };
            (d, th)
        })
        .unzip();
    (0..m.n_triangles())
        .into_par_iter()
        .map(|t| {
            let te = m.tri_edges[t];
            let d = [strain[te[0] as usize], strain[te[1] as usize], strain[te[2] as usize]];
            let th = [theta[te[0] as usize], theta[te[1] as usize], theta[te[2] as usize]];
            (apply(&m.strain_op[t], d), apply(&m.curvature_op[t], th))
        })
        .collect()
}

/// Energy at x and its gradient into g (len 3N; held points get zero).
pub fn evaluate(m: &Model, x: &[f64], g: &mut [f64], s: &mut Scratch) -> Eval {
    // Pass 1: edges.
    s.strain.par_iter_mut().zip(s.theta.par_iter_mut()).zip(s.dtheta.par_iter_mut()).enumerate().for_each(
        |(e, ((d, th), dth))| {
            let [p, q] = m.edges[e];
            let (v, _) = edge_strain(pt(x, p), pt(x, q), m.rest_length[e]);
            *d = v;
            let [a, b] = m.wings[e];
            if b != NONE {
                let (t, grad) = hinge_angle(pt(x, p), pt(x, q), pt(x, a), pt(x, b));
                *th = t;
                *dth = grad;
            } else {
                *th = 0.0;
            }
        },
    );
    // Pass 2: triangles, with chunked energy sums.
    let (strain, theta) = (&s.strain, &s.theta);
    let mat = m.material;
    let parts: Vec<[f64; 3]> = s
        .tri_grad
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut acc = [0.0; 3];
            for (i, out) in chunk.iter_mut().enumerate() {
                let t = c * CHUNK + i;
                let te = m.tri_edges[t];
                let d = [strain[te[0] as usize], strain[te[1] as usize], strain[te[2] as usize]];
                let gamma = apply(&m.strain_op[t], d);
                let (es, des) = mat.stretching(gamma);
                let a = m.area[t];
                let gd = apply_t(&m.strain_op[t], des);
                acc[0] += a * es;
                let ab = m.bend_area[t];
                let mut gt = [0.0; 3];
                if ab > 0.0 {
                    let th = [theta[te[0] as usize], theta[te[1] as usize], theta[te[2] as usize]];
                    let c = apply(&m.curvature_op[t], th);
                    let (em, eg, deb) = mat.bending(c);
                    acc[1] += ab * em;
                    acc[2] += ab * eg;
                    gt = apply_t(&m.curvature_op[t], deb);
                }
                *out = [a * gd[0], a * gd[1], a * gd[2], ab * gt[0], ab * gt[1], ab * gt[2]];
            }
            acc
        })
        .collect();
    let mut energy = Energy::default();
    for p in &parts {
        energy.stretching += p[0];
        energy.bending_mean += p[1];
        energy.bending_gauss += p[2];
    }
    // Pass 3: edges gather their triangles' slots.
    let tri_grad = &s.tri_grad;
    s.edge_grad.par_iter_mut().enumerate().for_each(|(e, out)| {
        let mut acc = [0.0; 2];
        for [t, k] in m.edge_slots[e] {
            if t != NONE {
                let tg = &tri_grad[t as usize];
                acc[0] += tg[k as usize];
                acc[1] += tg[3 + k as usize];
            }
        }
        *out = acc;
    });
    // Pass 4: vertices.
    let (edge_grad, dtheta) = (&s.edge_grad, &s.dtheta);
    let wall = m.wall;
    let ext: Vec<f64> = g
        .par_chunks_mut(3 * CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut rim = 0.0;
            for (i, gv) in chunk.chunks_mut(3).enumerate() {
                let v = c * CHUNK + i;
                let mut acc = [0.0; 3];
                for &[e, role] in &m.incidence[m.offsets[v] as usize..m.offsets[v + 1] as usize] {
                    let e = e as usize;
                    let [gd, gt] = edge_grad[e];
                    let grad_theta = dtheta[e][role as usize];
                    let w = if m.wings[e][1] != NONE { gt } else { 0.0 };
                    match role {
                        ROLE_P | ROLE_Q => {
                            let [p, q] = m.edges[e];
                            let (_, dq) = edge_strain(pt(x, p), pt(x, q), m.rest_length[e]);
                            let sgn = if role == ROLE_Q { gd } else { -gd };
                            for k in 0..3 {
                                acc[k] += sgn * dq[k] + w * grad_theta[k];
                            }
                        }
                        ROLE_A | ROLE_B => {
                            for k in 0..3 {
                                acc[k] += w * grad_theta[k];
                            }
                        }
                        _ => unreachable!(),
                    }
                }
                if let Some(wl) = wall {
                    let (u, gw) = wl.point(pt(x, v as u32));
                    rim += u;
                    for k in 0..3 {
                        acc[k] += gw[k];
                    }
                }
                gv.copy_from_slice(&acc);
            }
            rim
        })
        .collect();
    energy.rim = ext.iter().sum();
    if let Some((c, push)) = m.push {
        let (u, gp) = push.point(pt(x, c as u32));
        energy.push = u;
        for k in 0..3 {
            g[3 * c + k] += gp[k];
        }
    }
    let reaction = g[3 * m.center + 2];
    for (v, &h) in m.held.iter().enumerate() {
        if h {
            g[3 * v..3 * v + 3].fill(0.0);
        }
    }
    Eval { energy, reaction }
}
