//! The model: everything one energy-and-gradient evaluation needs, as flat arrays that the
//! CPU backend reads directly and the GPU backend uploads once.

pub mod curvature;
pub mod external;
pub mod geometry;
pub mod hessian;
pub mod material;
pub mod operators;
pub mod symmetry;

use crate::config::{BoundaryBending, SceneError};
use crate::lattice::{Lattice, NONE};
pub use external::{Push, Wall};
pub use material::Material;
use operators::Op;

#[derive(Debug, Clone)]
pub struct Model {
    pub n_points: usize,
    /// Edge endpoints (p, q) and wings (a, b; b = NONE on the boundary).
    pub edges: Vec<[u32; 2]>,
    pub wings: Vec<[u32; 2]>,
    pub rest_length: Vec<f64>,
    /// Per triangle: its three edges (local edge k opposite vertex k).
    pub tri_edges: Vec<[u32; 3]>,
    /// Rest area A_t (stretching weight) and bending weight (A_t, or 0 where the boundary rule
    /// removes bending).
    pub area: Vec<f64>,
    pub bend_area: Vec<f64>,
    pub strain_op: Vec<Op>,
    pub curvature_op: Vec<Op>,
    /// (triangle, slot) pairs of each edge, second NONE on the boundary.
    pub edge_slots: Vec<[[u32; 2]; 2]>,
    /// CSR (edge, role) incidence per vertex.
    pub offsets: Vec<u32>,
    pub incidence: Vec<[u32; 2]>,
    pub material: Material,
    pub wall: Option<Wall>,
    pub push: Option<(usize, Push)>,
    /// Points whose positions are fixed (gradient masked to zero).
    pub held: Vec<bool>,
    /// Index of the centre point (its z reaction is reported).
    pub center: usize,
}

impl Model {
    /// Operators and connectivity from a lattice; external terms are set by the scene.
    /// A triangle that is not counter-clockwise, or whose strain or curvature fit is
    /// singular, is refused (it is blamed on the lattice fields that shape it).
    pub fn from_lattice(lat: &Lattice, material: Material, rule: BoundaryBending) -> Result<Model, SceneError> {
        let bad = |t: usize, what: &str| {
            SceneError::new(
                "lattice",
                format!(
                    "triangle {t} (ring {}) {what}; change lattice.side, lattice.rings or lattice.density",
                    lat.ring[lat.triangles[t][0] as usize]
                ),
            )
        };
        let topo = &lat.topo;
        let nt = lat.triangles.len();
        let mut area = Vec::with_capacity(nt);
        let mut bend_area = Vec::with_capacity(nt);
        let mut strain_op = Vec::with_capacity(nt);
        let mut curvature_op = Vec::with_capacity(nt);
        for (t, tri) in lat.triangles.iter().enumerate() {
            // Patch: the triangle and the opposite point across each local edge.
            let mut verts: Vec<u32> = tri.to_vec();
            let mut missing = [false; 3];
            for k in 0..3 {
                let e = topo.tri_edges[t][k] as usize;
                let o = topo.opposite[e];
                let d = if o[0] == tri[k] { o[1] } else { o[0] };
                missing[k] = d == NONE;
                verts.push(if d == NONE { tri[k] } else { d });
            }
            let c = lat.patch_coords(&verts);
            let tri_c = [c[0], c[1], c[2]];
            let a = 0.5 * ((c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0]));
            if !(a > 0.0 && a.is_finite()) {
                return Err(bad(t, &format!("is not counter-clockwise in material coordinates (signed area {a:e})")));
            }
            area.push(a);
            strain_op.push(operators::strain_operator(&tri_c).ok_or_else(|| bad(t, "has a singular strain operator"))?);
            let mut patch = [c[0], c[1], c[2], c[3], c[4], c[5]];
            for k in 0..3 {
                if missing[k] {
                    patch[3 + k] = operators::reflect(c[k], c[(k + 1) % 3], c[(k + 2) % 3]);
                }
            }
            let mut k_op = operators::curvature_operator(&patch)
                .ok_or_else(|| bad(t, "has a singular curvature fit (its patch)"))?;
            for k in 0..3 {
                if missing[k] {
                    for row in 0..3 {
                        k_op[3 * row + k] = 0.0; // θ of a flat ghost is 0
                    }
                }
            }
            let any_missing = missing.iter().any(|&m| m);
            bend_area.push(if any_missing && rule == BoundaryBending::None { 0.0 } else { a });
            curvature_op.push(k_op);
        }
        Ok(Model {
            n_points: lat.n_points(),
            edges: topo.edges.clone(),
            wings: topo.opposite.clone(),
            rest_length: lat.rest_lengths(),
            tri_edges: topo.tri_edges.clone(),
            area,
            bend_area,
            strain_op,
            curvature_op,
            edge_slots: topo.edge_slots.clone(),
            offsets: topo.offsets.clone(),
            incidence: topo.incidence.clone(),
            material,
            wall: None,
            push: None,
            held: vec![false; lat.n_points()],
            center: lat.center,
        })
    }

    /// The largest step length α along `d` at which no point of `x` moves more than half its
    /// distance to the rim circle (∞ without a wall). Energies are evaluated only at a step's
    /// ends, so a longer step can carry a point across the wall's r⁻⁸ core — through the
    /// wire — to a state below the ring that is a minimum of the energy but not of the
    /// problem (measured: Newton's stretched steps did so on the small d-cone at R/h = 300).
    pub fn wall_step_limit(&self, x: &[f64], d: &[f64]) -> f64 {
        let Some(w) = &self.wall else { return f64::INFINITY };
        (0..self.n_points)
            .map(|i| {
                let p = [x[3 * i], x[3 * i + 1], x[3 * i + 2]];
                let n = (d[3 * i].powi(2) + d[3 * i + 1].powi(2) + d[3 * i + 2].powi(2)).sqrt();
                if n > 0.0 {
                    0.5 * w.distance(p) / n
                } else {
                    f64::INFINITY
                }
            })
            .fold(f64::INFINITY, f64::min)
    }

    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }
    pub fn n_triangles(&self) -> usize {
        self.tri_edges.len()
    }
    /// Mean rest length of the edges at each point.
    pub fn local_spacing(&self) -> Vec<f64> {
        let mut sum = vec![0.0; self.n_points];
        let mut cnt = vec![0u32; self.n_points];
        for (e, &[p, q]) in self.edges.iter().enumerate() {
            for v in [p, q] {
                sum[v as usize] += self.rest_length[e];
                cnt[v as usize] += 1;
            }
        }
        sum.iter().zip(&cnt).map(|(s, &c)| s / c.max(1) as f64).collect()
    }

    /// An estimate of each point's diagonal stiffness ∂²E/∂x_v² (stretching and bending of
    /// its triangles: ~2·hY/(2(1−ν²))·A/ℓ² and ~κA/ℓ⁴ with ℓ the triangle's size). FIRE uses
    /// it as masses and CG / L-BFGS as a diagonal preconditioner, which makes time steps
    /// unitless and evens out the variable-density lattice.
    pub fn diagonal_stiffness(&self) -> Vec<f64> {
        let mut k = vec![0.0; self.n_points];
        for (t, te) in self.tri_edges.iter().enumerate() {
            let l2 = te.iter().map(|&e| self.rest_length[e as usize].powi(2)).sum::<f64>() / 3.0;
            let a = self.area[t];
            let kt = a * (4.0 * self.material.stretch / l2 + 16.0 * self.material.kappa / (l2 * l2));
            for &e in te {
                for v in self.edges[e as usize] {
                    k[v as usize] += kt / 2.0; // each point is on two of the triangle's edges
                }
            }
        }
        k
    }

    /// The rotation about the container axis, e_z × x over the free points (unit length),
    /// when it is an exact symmetry of the energy: every held point on the axis (the held
    /// centre of deflection control, or none). A clamped boundary breaks it.
    pub fn rotation_generator(&self, x: &[f64]) -> Option<Vec<f64>> {
        let on_axis = |v: usize| x[3 * v].hypot(x[3 * v + 1]) <= 1e-12;
        if (0..self.n_points).any(|v| self.held[v] && !on_axis(v)) {
            return None;
        }
        let mut r: Vec<f64> = (0..x.len())
            .map(|i| match (self.held[i / 3], i % 3) {
                (true, _) | (_, 2) => 0.0,
                (_, 0) => -x[i + 1],
                _ => x[i - 1],
            })
            .collect();
        let n = r.iter().map(|a| a * a).sum::<f64>().sqrt();
        (n > 0.0).then(|| {
            r.iter_mut().for_each(|a| *a /= n);
            r
        })
    }

    pub fn n_free(&self) -> usize {
        self.held.iter().filter(|&&h| !h).count()
    }
}

/// Energy split into the terms of §II.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energy {
    pub stretching: f64,
    pub bending_mean: f64,
    pub bending_gauss: f64,
    pub rim: f64,
    pub push: f64,
}

impl Energy {
    pub fn bending(&self) -> f64 {
        self.bending_mean + self.bending_gauss
    }
    pub fn elastic(&self) -> f64 {
        self.stretching + self.bending()
    }
    pub fn total(&self) -> f64 {
        self.elastic() + self.rim + self.push
    }
    pub fn is_finite(&self) -> bool {
        [self.stretching, self.bending_mean, self.bending_gauss, self.rim, self.push].iter().all(|v| v.is_finite())
    }
}
