//! Lattices: points in material coordinates, counter-clockwise triangles, and topology.

pub mod auto;
pub mod cone;
/// The radial map lives with the `[[lattice.density]]` entries it gives meaning to.
pub use crate::config::density;
pub mod hexagon;
pub mod locate;
pub mod topology;

use crate::config::{LatticeConfig, LatticeKind, SceneError};
use density::{MapError, RadialMap};
pub use topology::{Topology, NONE};

/// Worst triangle shape a lattice may have: 4√3·A/(ℓ₁²+ℓ₂²+ℓ₃²), 1 for an equilateral
/// triangle, about 2/aspect for a thin one (the shipped scenes stay above 0.33).
pub const MIN_TRIANGLE_QUALITY: f64 = 1e-3;
/// Largest ratio of the longest to the shortest rest edge (the shipped scenes stay below 7).
pub const MAX_SPACING_RATIO: f64 = 1e3;

/// Shape figures of a mapped lattice, from [`Lattice::shape_stats`].
#[derive(Debug, Clone, Copy)]
pub struct ShapeStats {
    /// Worst triangle quality and the triangle that has it.
    pub min_quality: f64,
    pub worst_triangle: usize,
    /// Smallest signed rest area and its triangle.
    pub min_area: f64,
    pub min_area_triangle: usize,
    pub min_edge: f64,
    pub max_edge: f64,
}

#[derive(Debug, Clone)]
pub struct Lattice {
    /// Material (rest) coordinates; for c-cones, of the compressed sector.
    pub rest: Vec<[f64; 2]>,
    pub triangles: Vec<[u32; 3]>,
    pub topo: Topology,
    /// Angular period of the material plane: Some(2π sin θ₀) for c-cones.
    pub period: Option<f64>,
    /// Half opening angle θ₀ (radians) for c-cones.
    pub half_angle: Option<f64>,
    /// Spacing a of the uniform lattice before the density map (units of R).
    pub uniform_spacing: f64,
    /// Ring number of each point (0 = centre).
    pub ring: Vec<u32>,
    pub rings: usize,
    pub map: RadialMap,
    /// Index of the centre (pushing) point.
    pub center: usize,
}

impl Lattice {
    /// Whether the material plane is the space plane (a disk), so that displacement fields
    /// turn about the axis and move between lattices of the sheet; a c-cone's compressed
    /// sector is not.
    pub fn is_flat(&self) -> bool {
        self.half_angle.is_none()
    }

    /// Build from a lattice config and check the mapped lattice: every point finite, no
    /// folded or degenerate triangle, spacings within [`MAX_SPACING_RATIO`] of each other.
    /// The config should have passed [`crate::config::SceneConfig::validate`] (which bounds
    /// `rings` before anything is allocated); what it cannot see is refused here.
    pub fn build(cfg: &LatticeConfig) -> Result<Lattice, SceneError> {
        if cfg.rings == 0 {
            let why = match cfg.resolve {
                Some(_) => {
                    "is 0: a lattice with `resolve` gets its rings from `lattice::auto::resolve` (Scene::build does it)"
                }
                None => "must be ≥ 1",
            };
            return Err(SceneError::new("lattice.rings", why));
        }
        let hex = hexagon::hexagon(cfg.rings);
        let map = RadialMap::new(&cfg.density);
        let corner = match map.uniform_radius_for(cfg.side) {
            Ok(c) => c,
            Err(MapError::Fold(f)) => {
                return Err(SceneError::new(
                    &format!("lattice.density[{}]", f.region),
                    format!("folds the lattice at r = {:.4} (∂r̃/∂r = {:.3} ≤ 0)", f.r, f.slope),
                ))
            }
            Err(MapError::Unresolved { steps }) => {
                return Err(SceneError::new(
                    "lattice.density",
                    format!("the radial map does not reach lattice.side = {} within {steps} scan steps", cfg.side),
                ))
            }
        };
        let a = corner / cfg.rings as f64;
        let identity = cfg.density.is_empty();
        let (period, half_angle) = match (cfg.kind, cfg.half_angle_deg) {
            (LatticeKind::Disk, _) => (None, None),
            (LatticeKind::Cone, Some(deg)) => {
                let t0 = deg.to_radians();
                (Some(std::f64::consts::TAU * t0.sin()), Some(t0))
            }
            (LatticeKind::Cone, None) => {
                return Err(SceneError::new("lattice.half_angle_deg", "is required when kind = \"cone\""))
            }
        };
        let rest: Vec<[f64; 2]> = hex
            .points
            .iter()
            .map(|&p| {
                let u = [p[0] * a, p[1] * a];
                let r = (u[0] * u[0] + u[1] * u[1]).sqrt();
                match half_angle {
                    None if identity => u,
                    None => {
                        if r == 0.0 {
                            u
                        } else {
                            let s = map.map(r) / r;
                            [u[0] * s, u[1] * s]
                        }
                    }
                    Some(t0) => cone::compress(map.map(r), cone::angle(u), t0.sin()),
                }
            })
            .collect();
        let topo = Topology::build(rest.len(), &hex.triangles);
        let lat = Lattice {
            rest,
            triangles: hex.triangles,
            topo,
            period,
            half_angle,
            uniform_spacing: a,
            ring: hex.ring,
            rings: cfg.rings,
            map,
            center: 0,
        };
        lat.check(cfg)?;
        Ok(lat)
    }

    /// The field a bad mapped lattice is blamed on: the density map if there is one, else
    /// the cone's angle, else the side.
    fn culprit(cfg: &LatticeConfig) -> &'static str {
        match (cfg.density.is_empty(), cfg.kind) {
            (false, _) => "lattice.density",
            (true, LatticeKind::Cone) => "lattice.half_angle_deg",
            (true, LatticeKind::Disk) => "lattice.side",
        }
    }

    fn check(&self, cfg: &LatticeConfig) -> Result<(), SceneError> {
        let field = Self::culprit(cfg);
        if !self.uniform_spacing.is_finite() || self.uniform_spacing <= 0.0 {
            return Err(SceneError::new(
                field,
                format!("gives a uniform spacing of {} before the map (side {})", self.uniform_spacing, cfg.side),
            ));
        }
        if let Some(v) = self.rest.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(SceneError::new(
                field,
                format!("maps point {v} (ring {}) to a non-finite position {:?}", self.ring[v], self.rest[v]),
            ));
        }
        let st = self.shape_stats();
        if st.min_area.is_nan() || st.min_area <= 0.0 {
            let t = st.min_area_triangle;
            return Err(SceneError::new(
                field,
                format!(
                    "folds the lattice: triangle {t} (ring {}) is inverted or flat in material coordinates (signed area {:e})",
                    self.ring[self.triangles[t][0] as usize],
                    st.min_area
                ),
            ));
        }
        if st.min_quality.is_nan() || st.min_quality < MIN_TRIANGLE_QUALITY {
            let t = st.worst_triangle;
            return Err(SceneError::new(
                field,
                format!(
                    "squashes triangle {t} (ring {}) to a shape quality of {:.3e} (1 is equilateral; must be ≥ {MIN_TRIANGLE_QUALITY:e})",
                    self.ring[self.triangles[t][0] as usize],
                    st.min_quality
                ),
            ));
        }
        let ratio = st.max_edge / st.min_edge;
        if !(st.min_edge > 0.0 && ratio <= MAX_SPACING_RATIO) {
            return Err(SceneError::new(
                field,
                format!(
                    "spreads the rest edge lengths over [{:e}, {:e}], a ratio of {ratio:.3e}; it must stay ≤ {MAX_SPACING_RATIO:e}",
                    st.min_edge, st.max_edge
                ),
            ));
        }
        Ok(())
    }

    /// Worst triangle quality, smallest signed area and the edge length range of the rest
    /// lattice.
    pub fn shape_stats(&self) -> ShapeStats {
        let mut st = ShapeStats {
            min_quality: f64::INFINITY,
            worst_triangle: 0,
            min_area: f64::INFINITY,
            min_area_triangle: 0,
            min_edge: f64::INFINITY,
            max_edge: 0.0,
        };
        // NaN counts as the worst value of each figure.
        let low = |x: f64| if x.is_nan() { f64::NEG_INFINITY } else { x };
        for (t, tri) in self.triangles.iter().enumerate() {
            let c = self.patch_coords(tri);
            let area = 0.5 * ((c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0]));
            let mut l2 = 0.0;
            for k in 0..3 {
                let (p, q) = (c[k], c[(k + 1) % 3]);
                let e2 = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                l2 += e2;
                let e = e2.sqrt();
                st.min_edge = st.min_edge.min(if e.is_nan() { 0.0 } else { e });
                st.max_edge = st.max_edge.max(if e.is_nan() { f64::INFINITY } else { e });
            }
            let q = low(4.0 * 3f64.sqrt() * area / l2);
            if q < st.min_quality {
                st.min_quality = q;
                st.worst_triangle = t;
            }
            if low(area) < st.min_area {
                st.min_area = low(area);
                st.min_area_triangle = t;
            }
        }
        st
    }

    pub fn n_points(&self) -> usize {
        self.rest.len()
    }

    /// Rest coordinates of `verts`, unwrapped around the first point off the axis so that a
    /// patch straddling the c-cone seam is the flat unfolded sector.
    pub fn patch_coords(&self, verts: &[u32]) -> Vec<[f64; 2]> {
        let pts: Vec<[f64; 2]> = verts.iter().map(|&v| self.rest[v as usize]).collect();
        match self.period {
            None => pts,
            Some(period) => {
                let reference = pts.iter().find(|p| p[0] != 0.0 || p[1] != 0.0).map(|&p| cone::angle(p)).unwrap_or(0.0);
                pts.iter().map(|&p| cone::unwrap_near(p, reference, period)).collect()
            }
        }
    }

    /// Rest length of every edge.
    pub fn rest_lengths(&self) -> Vec<f64> {
        self.topo
            .edges
            .iter()
            .map(|&[p, q]| {
                let c = self.patch_coords(&[p, q]);
                ((c[1][0] - c[0][0]).powi(2) + (c[1][1] - c[0][1]).powi(2)).sqrt()
            })
            .collect()
    }

    /// Mean rest length of the edges at each point.
    pub fn local_spacing(&self) -> Vec<f64> {
        let mut sum = vec![0.0; self.n_points()];
        let mut cnt = vec![0u32; self.n_points()];
        for (&[p, q], l) in self.topo.edges.iter().zip(self.rest_lengths()) {
            for v in [p, q] {
                sum[v as usize] += l;
                cnt[v as usize] += 1;
            }
        }
        sum.iter().zip(&cnt).map(|(s, &c)| s / c.max(1) as f64).collect()
    }

    /// The rim spacing: the mean local spacing of the points within 1.5 spacings (the
    /// centre's or the uniform lattice's, whichever is larger) of material radius `rr`.
    pub fn rim_spacing(&self, rr: f64) -> f64 {
        let spacing = self.local_spacing();
        let band = 1.5 * spacing[self.center].max(self.uniform_spacing);
        let (mut s, mut n) = (0.0, 0usize);
        for (v, sp) in spacing.iter().enumerate() {
            if (self.rest_radius(v) - rr).abs() < band {
                s += sp;
                n += 1;
            }
        }
        if n == 0 {
            self.uniform_spacing
        } else {
            s / n as f64
        }
    }

    /// Material radius of each point.
    pub fn rest_radius(&self, v: usize) -> f64 {
        let p = self.rest[v];
        (p[0] * p[0] + p[1] * p[1]).sqrt()
    }

    /// Rest area of the whole sheet.
    pub fn rest_area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let c = self.patch_coords(t);
                0.5 * ((c[1][0] - c[0][0]) * (c[2][1] - c[0][1]) - (c[1][1] - c[0][1]) * (c[2][0] - c[0][0]))
            })
            .sum()
    }

    /// Local point density relative to the sheet's mean density, at material radius r̃
    /// (from the map: ρ_init/(r̃′ r̃/r) over N/area).
    pub fn density_ratio_at(&self, rt: f64) -> f64 {
        let a = self.uniform_spacing;
        let rho_init = 2.0 / (3f64.sqrt() * a * a);
        let mean = self.n_points() as f64 / self.rest_area();
        // c-cones compress angles by sin θ₀, raising the density by 1/sin θ₀.
        let ang = self.half_angle.map(|t| 1.0 / t.sin()).unwrap_or(1.0);
        rho_init * ang * self.map.density_ratio(self.map.inverse(rt)) / mean
    }
}
