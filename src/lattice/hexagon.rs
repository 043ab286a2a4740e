//! The uniform triangular lattice of spacing a filling a regular hexagon of n rings, centred
//! on a lattice point (§II, first stage). Points are numbered ring by ring from the centre
//! (index 0), counter-clockwise from θ = 0 within a ring, which keeps neighbours close in
//! memory. The positive x axis (θ = 0, the c-cone cut line) runs through lattice points.

/// Points in lattice units (a = 1), their ring number, and CCW triangles.
pub struct Hexagon {
    pub points: Vec<[f64; 2]>,
    pub ring: Vec<u32>,
    pub triangles: Vec<[u32; 3]>,
}

/// Axial coordinates (i, j) ↦ i·e₁ + j·e₂ with e₁ = (1, 0), e₂ = (½, √3/2).
fn position(i: i64, j: i64) -> [f64; 2] {
    [i as f64 + 0.5 * j as f64, 0.5 * 3f64.sqrt() * j as f64]
}

fn ring_of(i: i64, j: i64) -> i64 {
    i.abs().max(j.abs()).max((i + j).abs())
}

pub fn hexagon(n: usize) -> Hexagon {
    let n = n as i64;
    let side = (2 * n + 1) as usize;
    let mut cells: Vec<(i64, f64, i64, i64)> = Vec::with_capacity((3 * n * (n + 1) + 1) as usize);
    for i in -n..=n {
        for j in -n..=n {
            let k = ring_of(i, j);
            if k <= n {
                let p = position(i, j);
                let mut t = p[1].atan2(p[0]);
                if t < 0.0 {
                    t += std::f64::consts::TAU;
                }
                cells.push((k, t, i, j));
            }
        }
    }
    cells.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.partial_cmp(&b.1).unwrap()));
    let mut index = vec![u32::MAX; side * side];
    let at = |i: i64, j: i64| ((i + n) as usize) * side + (j + n) as usize;
    let mut points = Vec::with_capacity(cells.len());
    let mut ring = Vec::with_capacity(cells.len());
    for (idx, &(k, _, i, j)) in cells.iter().enumerate() {
        index[at(i, j)] = idx as u32;
        points.push(position(i, j));
        ring.push(k as u32);
    }
    let inside = |i: i64, j: i64| i.abs() <= n && j.abs() <= n && ring_of(i, j) <= n;
    let mut triangles = Vec::with_capacity((6 * n * n) as usize);
    // Each rhombus {0, e₁, e₂, e₁+e₂} holds an up triangle (0, e₁, e₂) and a down triangle
    // (e₁, e₁+e₂, e₂), both counter-clockwise. Triangles are emitted in the order of their
    // first point's index, again for locality.
    let mut by_first: Vec<(u32, [u32; 3])> = Vec::new();
    for i in -n..=n {
        for j in -n..=n {
            let up = [(i, j), (i + 1, j), (i, j + 1)];
            let down = [(i + 1, j), (i + 1, j + 1), (i, j + 1)];
            for tri in [up, down] {
                if tri.iter().all(|&(a, b)| inside(a, b)) {
                    let t =
                        [index[at(tri[0].0, tri[0].1)], index[at(tri[1].0, tri[1].1)], index[at(tri[2].0, tri[2].1)]];
                    by_first.push((*t.iter().min().unwrap(), t));
                }
            }
        }
    }
    by_first.sort_by_key(|&(m, t)| (m, t));
    triangles.extend(by_first.into_iter().map(|(_, t)| t));
    Hexagon { points, ring, triangles }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn counts() {
        for n in [1usize, 2, 5, 150] {
            let h = hexagon(n);
            assert_eq!(h.points.len(), 3 * n * (n + 1) + 1);
            assert_eq!(h.triangles.len(), 6 * n * n);
            assert_eq!(h.points[0], [0.0, 0.0]);
        }
    }
    #[test]
    fn triangles_are_ccw() {
        let h = hexagon(4);
        for t in &h.triangles {
            let [a, b, c] = t.map(|i| h.points[i as usize]);
            let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            assert!((cross - 3f64.sqrt() / 2.0).abs() < 1e-12);
        }
    }
}
