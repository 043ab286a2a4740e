//! Connectivity of a triangulated sheet: edges, hinges, triangle neighbours, and the
//! per-vertex incidence lists the gather pass walks in a fixed order.
//!
//! Conventions (shared by the CPU and GPU paths):
//! - triangle (v0, v1, v2) is counter-clockwise in material coordinates; its local edge k is
//!   (v_{k+1}, v_{k+2}), opposite v_k;
//! - edge e = (p, q) is oriented as in its first triangle, whose third point is `opposite[e][0]`
//!   (to the left of p→q); a hinge is an edge with a second triangle, whose third point
//!   `opposite[e][1]` lies to the right. Boundary edges have `NONE` there.

pub const NONE: u32 = u32::MAX;

/// Roles of a vertex in an edge's stencil: the edge's two ends and the hinge's two wings.
pub const ROLE_P: u32 = 0;
pub const ROLE_Q: u32 = 1;
pub const ROLE_A: u32 = 2;
pub const ROLE_B: u32 = 3;

#[derive(Debug, Clone)]
pub struct Topology {
    pub edges: Vec<[u32; 2]>,
    pub opposite: Vec<[u32; 2]>,
    /// The (triangle, local edge slot) pairs of each edge; second is (NONE, NONE) on the boundary.
    pub edge_slots: Vec<[[u32; 2]; 2]>,
    /// Edge index of each triangle's local edge k.
    pub tri_edges: Vec<[u32; 3]>,
    /// Neighbouring triangle across local edge k, or NONE.
    pub tri_neighbors: Vec<[u32; 3]>,
    /// CSR incidence: for vertex v, entries `incidence[offsets[v]..offsets[v+1]]` are
    /// (edge, role) pairs, sorted by edge then role — a fixed gather order.
    pub offsets: Vec<u32>,
    pub incidence: Vec<[u32; 2]>,
    /// Points on the free outer boundary.
    pub boundary: Vec<bool>,
}

impl Topology {
    pub fn build(n_points: usize, triangles: &[[u32; 3]]) -> Topology {
        use std::collections::HashMap;
        let mut index: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3 / 2 + 8);
        let mut edges: Vec<[u32; 2]> = Vec::new();
        let mut opposite: Vec<[u32; 2]> = Vec::new();
        let mut edge_slots: Vec<[[u32; 2]; 2]> = Vec::new();
        let mut tri_edges = vec![[NONE; 3]; triangles.len()];
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                let p = tri[(k + 1) % 3];
                let q = tri[(k + 2) % 3];
                let key = (p.min(q), p.max(q));
                match index.get(&key) {
                    Some(&e) => {
                        let e = e as usize;
                        assert!(
                            opposite[e][1] == NONE && edges[e] == [q, p],
                            "non-manifold or inconsistently oriented mesh at edge ({p},{q})"
                        );
                        opposite[e][1] = tri[k];
                        edge_slots[e][1] = [t as u32, k as u32];
                        tri_edges[t][k] = e as u32;
                    }
                    None => {
                        let e = edges.len() as u32;
                        index.insert(key, e);
                        edges.push([p, q]);
                        opposite.push([tri[k], NONE]);
                        edge_slots.push([[t as u32, k as u32], [NONE, NONE]]);
                        tri_edges[t][k] = e;
                    }
                }
            }
        }
        let mut tri_neighbors = vec![[NONE; 3]; triangles.len()];
        for (t, te) in tri_edges.iter().enumerate() {
            for k in 0..3 {
                let s = edge_slots[te[k] as usize];
                let other = if s[0][0] == t as u32 { s[1][0] } else { s[0][0] };
                tri_neighbors[t][k] = other;
            }
        }
        let mut boundary = vec![false; n_points];
        for (e, o) in opposite.iter().enumerate() {
            if o[1] == NONE {
                boundary[edges[e][0] as usize] = true;
                boundary[edges[e][1] as usize] = true;
            }
        }
        // Incidence lists.
        let mut lists: Vec<Vec<[u32; 2]>> = vec![Vec::new(); n_points];
        for (e, (pq, o)) in edges.iter().zip(&opposite).enumerate() {
            let e = e as u32;
            lists[pq[0] as usize].push([e, ROLE_P]);
            lists[pq[1] as usize].push([e, ROLE_Q]);
            if o[1] != NONE {
                lists[o[0] as usize].push([e, ROLE_A]);
                lists[o[1] as usize].push([e, ROLE_B]);
            }
        }
        let mut offsets = Vec::with_capacity(n_points + 1);
        let mut incidence = Vec::new();
        offsets.push(0u32);
        for mut l in lists {
            l.sort();
            incidence.extend_from_slice(&l);
            offsets.push(incidence.len() as u32);
        }
        Topology { edges, opposite, edge_slots, tri_edges, tri_neighbors, offsets, incidence, boundary }
    }

    pub fn is_hinge(&self, e: usize) -> bool {
        self.opposite[e][1] != NONE
    }

    pub fn n_hinges(&self) -> usize {
        self.opposite.iter().filter(|o| o[1] != NONE).count()
    }
}
