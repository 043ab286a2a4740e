//! Lattices: points in material coordinates, counter-clockwise triangles, and topology.

pub mod cone;
pub mod density;
pub mod hexagon;
pub mod topology;

use crate::config::{LatticeConfig, LatticeKind};
use density::RadialMap;
pub use topology::{Topology, NONE};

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
    /// Build from a validated lattice config (the map was checked not to fold).
    pub fn build(cfg: &LatticeConfig) -> Lattice {
        let hex = hexagon::hexagon(cfg.rings);
        let map = RadialMap::new(&cfg.density);
        let corner = map.uniform_radius_for(cfg.side).expect("validated map");
        let a = corner / cfg.rings as f64;
        let identity = cfg.density.is_empty();
        let (period, half_angle) = match cfg.kind {
            LatticeKind::Disk => (None, None),
            LatticeKind::Cone => {
                let t0 = cfg.half_angle_deg.expect("validated").to_radians();
                (Some(std::f64::consts::TAU * t0.sin()), Some(t0))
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
        Lattice {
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
        }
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
