//! A scene: config → lattice → model (with its external terms) → initial state.
//! Every "auto" of the config is resolved here, once, and recorded in [`Resolved`].

use crate::config::{AutoOr, InitialShape, LatticeKind, LoadingMode, SceneConfig, SceneError};
use crate::lattice::Lattice;
use crate::model::{Material, Model, Push, Wall};
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// Estimate of a d-cone's pushing force in units of κε/R, for the automatic wall constant
/// in deflection control: measured F = 24, 30, 37 κ/R at ε = 0.1 and R/h = 33, 50, 100
/// (README), so about 300 κε/R. The gap depends on it only as F^(-1/9).
pub const FORCE_PER_KAPPA_EPSILON: f64 = 300.0;

/// The derived parameters behind every "auto", written into summaries.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Resolved {
    pub n_points: usize,
    pub n_triangles: usize,
    pub n_edges: usize,
    pub uniform_spacing: f64,
    pub kappa: f64,
    pub kappa_g: f64,
    /// Local edge length at the centre and at the rim (mean over points near it).
    pub spacing_center: f64,
    pub spacing_rim: Option<f64>,
    pub wall_cp: Option<f64>,
    pub xi: Option<f64>,
    pub push_offset: Option<f64>,
    pub gap: f64,
    pub force_scale: f64,
    /// Local point density relative to the mean, at the centre and at the rim (fig. 1b).
    pub density_ratio_center: f64,
    pub density_ratio_rim: Option<f64>,
    /// Material radius that sits on the rim in the unloaded shape (R, or R/sin θ₀ for cones).
    pub rim_material_radius: Option<f64>,
}

#[derive(Clone)]
pub struct Scene {
    pub config: SceneConfig,
    pub lattice: Lattice,
    pub model: Model,
    /// The symmetric reduction `lattice.symmetry` asks for (None: the whole sheet).
    pub symmetry: Option<std::sync::Arc<crate::model::symmetry::Symmetry>>,
    pub initial: Vec<f64>,
    pub resolved: Resolved,
}

impl Scene {
    /// The lattice's mirror y → −y on a whole sheet in a ring (None on a reduction, whose
    /// states are symmetric already, and without a ring): the ring, the push and the lattice
    /// are invariant under it (the rule of `lattice.symmetry = "mirror"`, whose other
    /// conditions concern the initial state), so a symmetric state stays symmetric under
    /// exact steps.
    pub fn mirror(&self) -> Option<std::sync::Arc<crate::model::symmetry::Symmetry>> {
        if self.symmetry.is_some() || self.config.container.is_none() {
            return None;
        }
        crate::model::symmetry::Symmetry::build(&self.lattice, crate::config::SymmetryKind::Mirror)
            .map(std::sync::Arc::new)
    }

    /// Build a scene from a config that passed [`SceneConfig::validate`] (every config
    /// read by [`SceneConfig::from_toml`] did; the `unwrap`s below on optional fields rely on
    /// it). What validation cannot see without building — the mapped lattice, the model's
    /// operators, the resolved "auto" values and the initial state — is checked here and
    /// refused with the field to blame.
    pub fn build(config: &SceneConfig) -> Result<Scene, SceneError> {
        let mut cfg = config.clone();
        // A lattice sized by the physics: its rings and map are fixed here, and the scene's
        // config (summaries, hashes) holds them.
        cfg.lattice = crate::lattice::auto::resolve(config)?;
        let lat = Lattice::build(&cfg.lattice)?;
        let m = &cfg.material;
        let kg = match m.gaussian_rigidity {
            AutoOr::Auto => None,
            AutoOr::Value(v) => Some(v),
        };
        let material = Material::new(m.young, m.poisson, m.thickness, kg);
        if !(material.kappa.is_finite() && material.kappa > 0.0 && material.kappa_g.is_finite()) {
            return Err(SceneError::new(
                "material",
                format!(
                    "gives a bending rigidity κ = {:e} (κ_G = {:e}); it must be finite and > 0 (young, thickness)",
                    material.kappa, material.kappa_g
                ),
            ));
        }
        let mut model = Model::from_lattice(&lat, material, cfg.lattice.boundary_bending)?;
        let spacing = model.local_spacing();
        let spacing_center = spacing[lat.center];
        let sin0 = lat.half_angle.map(|t| t.sin()).unwrap_or(1.0);

        // Rim: material radius that meets the ring, and the local spacing there.
        let rim_r = cfg.container.as_ref().map(|c| c.radius / sin0);
        let spacing_rim = rim_r.map(|rr| lat.rim_spacing(rr));
        let radial_gap = spacing_rim.map(|s| s * 3f64.sqrt() / 2.0);
        let gap = match cfg.initial.gap {
            AutoOr::Value(g) => g,
            AutoOr::Auto => radial_gap.unwrap_or(0.0),
        };

        let ld = &cfg.loading;
        // validate: mode = "force" has `force`, mode = "deflection" has `deflection`.
        let force_ref = match ld.mode {
            LoadingMode::Force => ld.force.unwrap(),
            LoadingMode::Deflection => {
                FORCE_PER_KAPPA_EPSILON * material.kappa * ld.deflection.unwrap()
                    / cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0)
            }
            _ => material.kappa,
        };
        let mut wall_cp = None;
        if let Some(c) = &cfg.container {
            let cp = match c.wall {
                AutoOr::Value(v) => v,
                AutoOr::Auto => {
                    // Both are Some when there is a container.
                    let s = radial_gap.unwrap();
                    let n_contact = 2.0 * std::f64::consts::PI * c.radius / spacing_rim.unwrap();
                    force_ref * s.powi(9) / (8.0 * n_contact)
                }
            };
            model.wall = Some(Wall { radius: c.radius, cp });
            wall_cp = Some(cp);
        }
        let (mut xi, mut offset) = (None, None);
        match ld.mode {
            LoadingMode::Force => {
                let x = match ld.xi {
                    AutoOr::Value(v) => v,
                    AutoOr::Auto => 0.1 * spacing_center,
                };
                xi = Some(x);
                offset = Some(spacing_center);
                // validate: mode = "force" has `force`.
                model.push = Some((lat.center, Push { force: ld.force.unwrap(), xi: x, offset: spacing_center }));
            }
            LoadingMode::Deflection => model.held[lat.center] = true,
            LoadingMode::ClampBoundary => {
                for v in 0..lat.n_points() {
                    model.held[v] = lat.topo.boundary[v];
                }
            }
            LoadingMode::None => {}
        }
        let force_scale = match cfg.solver.force_scale {
            AutoOr::Value(v) => v,
            AutoOr::Auto => match ld.mode {
                LoadingMode::Force => ld.force.unwrap(), // validated, as above
                _ => material.kappa / cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0),
            },
        };

        let initial = initial_positions(&cfg, &lat, gap, &model.held, &spacing);
        check_resolved(spacing_center, wall_cp, xi, gap, force_scale, &spacing)?;
        if let Some(v) = initial.chunks(3).position(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(SceneError::new(
                "initial",
                format!("puts point {v} at a non-finite position {:?}", &initial[3 * v..3 * v + 3]),
            ));
        }
        if model.diagonal_stiffness().iter().any(|k| !(k.is_finite() && *k > 0.0)) {
            return Err(SceneError::new(
                "material",
                "gives a point a stiffness that is not a finite number > 0 (young, thickness against the spacing)",
            ));
        }
        let resolved = Resolved {
            n_points: lat.n_points(),
            n_triangles: model.n_triangles(),
            n_edges: model.n_edges(),
            uniform_spacing: lat.uniform_spacing,
            kappa: material.kappa,
            kappa_g: material.kappa_g,
            spacing_center,
            spacing_rim,
            wall_cp,
            xi,
            push_offset: offset,
            gap,
            force_scale,
            density_ratio_center: lat.density_ratio_at(0.0),
            density_ratio_rim: rim_r.map(|r| lat.density_ratio_at(r)),
            rim_material_radius: rim_r,
        };
        let ratios = [Some(resolved.density_ratio_center), resolved.density_ratio_rim];
        if ratios.iter().flatten().any(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(SceneError::new(
                "lattice.density",
                format!("gives a local density ratio that is not a finite number > 0 ({ratios:?})"),
            ));
        }
        let symmetry = crate::model::symmetry::Symmetry::build(&lat, cfg.lattice.symmetry).map(std::sync::Arc::new);
        Ok(Scene { config: cfg, lattice: lat, model, symmetry, initial, resolved })
    }
}

/// The resolved "auto" values must be finite (and > 0 where they are scales).
fn check_resolved(
    spacing_center: f64,
    wall_cp: Option<f64>,
    xi: Option<f64>,
    gap: f64,
    force_scale: f64,
    spacing: &[f64],
) -> Result<(), SceneError> {
    let scale = |v: f64| v.is_finite() && v > 0.0;
    if !scale(spacing_center) || !spacing.iter().all(|&s| scale(s)) {
        return Err(SceneError::new("lattice", "gives a local spacing that is not a finite number > 0"));
    }
    if let Some(cp) = wall_cp.filter(|&c| !scale(c)) {
        return Err(SceneError::new(
            "container.wall",
            format!(
                "resolves to a wall constant C_p = {cp:e}, which is not a finite number > 0 (C_p ∝ the force estimate from loading.force or loading.deflection and material); give it a value"
            ),
        ));
    }
    if let Some(x) = xi.filter(|&x| !scale(x)) {
        return Err(SceneError::new("loading.xi", format!("resolves to ξ = {x:e}, not a finite number > 0")));
    }
    if !gap.is_finite() {
        return Err(SceneError::new("initial.gap", format!("resolves to a gap of {gap}, not finite")));
    }
    if !scale(force_scale) {
        return Err(SceneError::new(
            "solver.force_scale",
            format!("resolves to {force_scale:e}, not a finite number > 0 (κ/R with κ from young and thickness); give it a value"),
        ));
    }
    Ok(())
}

impl Scene {
    /// The state a run starts from: the configured initial state with the load applied
    /// (in deflection control the held centre point is put at z = εR on the axis).
    /// `eval` reports the configured initial state itself.
    pub fn loaded(&self, mut x: Vec<f64>) -> Vec<f64> {
        if self.config.loading.mode == LoadingMode::Deflection {
            // validate: mode = "deflection" has `deflection`.
            let c = self.lattice.center;
            let rim = self.config.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
            x[3 * c] = 0.0;
            x[3 * c + 1] = 0.0;
            x[3 * c + 2] = self.config.loading.deflection.unwrap() * rim;
        }
        x
    }
}

/// Initial 3D positions (x, y, z per point) from `[initial]`.
fn initial_positions(cfg: &SceneConfig, lat: &Lattice, gap: f64, held: &[bool], spacing: &[f64]) -> Vec<f64> {
    let ini = &cfg.initial;
    let rim = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
    let mut x = Vec::with_capacity(3 * lat.n_points());
    for (v, p) in lat.rest.iter().enumerate() {
        let r = lat.rest_radius(v);
        let pos = match (ini.shape, lat.half_angle) {
            (InitialShape::Cone, Some(t0)) => {
                // Regular cone of half-angle θ₀: the unstretched embedding of the sector.
                let psi = crate::lattice::cone::angle(*p) / t0.sin();
                let rho = r * t0.sin();
                [rho * psi.cos(), rho * psi.sin(), (rim - rho) / t0.tan() - gap]
            }
            (InitialShape::Cone, None) => {
                // validate: shape = "cone" on a disk lattice has `depth`, "stretched" has
                // `strain`, "cylinder" and "sphere" have `radius`.
                let d = ini.depth.unwrap();
                let fold = ini.fold.map_or(0.0, |f| {
                    let mut phi = p[1].atan2(p[0]);
                    if ini.fold_azimuth != 0.0 {
                        // (only then: the default start stays bit-identical)
                        use std::f64::consts::{PI, TAU};
                        phi = (phi - ini.fold_azimuth + PI).rem_euclid(TAU) - PI;
                    }
                    f * (r / rim) * (-(phi / ini.fold_width).powi(2)).exp()
                });
                [p[0], p[1], d * (1.0 - r / rim) - gap - fold]
            }
            (InitialShape::Flat, _) => [p[0], p[1], -gap],
            (InitialShape::Stretched, _) => {
                let f = stretch_gradient(ini.strain.unwrap());
                [f[0] * p[0] + f[1] * p[1], f[2] * p[0] + f[3] * p[1], 0.0]
            }
            (InitialShape::Cylinder, _) => {
                let rc = ini.radius.unwrap();
                let a = p[0] / rc;
                [rc * a.sin(), p[1], rc * (a.cos() - 1.0)]
            }
            (InitialShape::Sphere, _) => {
                let rs = ini.radius.unwrap();
                let a = r / rs;
                let (c, s) = if r > 0.0 { (p[0] / r, p[1] / r) } else { (1.0, 0.0) };
                [rs * a.sin() * c, rs * a.sin() * s, rs * (a.cos() - 1.0)]
            }
        };
        x.extend_from_slice(&pos);
    }
    if ini.perturb > 0.0 {
        perturb(&mut x, held, spacing, ini.perturb, ini.seed);
    }
    let _ = LatticeKind::Disk;
    x
}

/// Displace every free point by a random vector, uniform in a ball of radius
/// `amplitude` × its local spacing (seeded, reproducible).
pub fn perturb(x: &mut [f64], held: &[bool], spacing: &[f64], amplitude: f64, seed: u64) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    for v in 0..held.len() {
        let d = loop {
            let d: [f64; 3] = [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)];
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= 1.0 {
                break d;
            }
        };
        if !held[v] {
            for k in 0..3 {
                x[3 * v + k] += amplitude * spacing[v] * d[k];
            }
        }
    }
}

/// Symmetric deformation gradient F = (I + 2E)^{1/2} (row-major 2×2) whose Green strain is
/// E = [[exx, exy], [exy, eyy]].
pub fn stretch_gradient(e: [f64; 3]) -> [f64; 4] {
    let c = nalgebra::Matrix2::new(1.0 + 2.0 * e[0], 2.0 * e[2], 2.0 * e[2], 1.0 + 2.0 * e[1]);
    let eig = c.symmetric_eigen();
    let d = nalgebra::Matrix2::from_diagonal(&eig.eigenvalues.map(|l| l.sqrt()));
    let f = eig.eigenvectors * d * eig.eigenvectors.transpose();
    [f[(0, 0)], f[(0, 1)], f[(1, 0)], f[(1, 1)]]
}

/// A uniform d-cone of `rings` hexagonal rings (3n(n+1)+1 points), rim at R = 1, held at
/// ε = 0.1 from a perturbed cone (seed 1): the lattice of every benchmark and of the tests
/// that need a sheet of a given size.
pub fn uniform_dcone(rings: usize, thickness: f64) -> Scene {
    Scene::build(&uniform_dcone_config(rings, thickness).expect("bench scene")).expect("bench scene builds")
}

/// The configuration of [`uniform_dcone`], validated as a scene file's would be: a command
/// that takes ring counts or thicknesses from its user checks them here first.
pub fn uniform_dcone_config(rings: usize, thickness: f64) -> Result<SceneConfig, crate::config::ConfigError> {
    let text = format!(
        "name = \"bench\"\n[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = {thickness}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.1\n[initial]\nshape = \"cone\"\ndepth = 0.1\nperturb = 0.01\nseed = 1\n"
    );
    crate::config::SceneConfig::from_toml(&text, "bench")
}
