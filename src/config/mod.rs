//! Scene files: the serde structs of the TOML configs and their validation.
//!
//! One table per concept: `[lattice]`, `[material]`, `[container]`, `[loading]`,
//! `[initial]`, `[solver]`, `[analysis]`. Unknown keys are rejected. Every rule violation becomes a
//! [`ConfigError`] naming the file, the dotted field path and the rule; the CLI maps it to
//! exit status 2. Lengths are in units of the container radius R unless a table says
//! otherwise; energies in units of Y·R³ when `young = 1`.

pub mod density;

use serde::{Deserialize, Deserializer, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The embedded default scene, the main job: `thinsheet run` without a CONFIG.
pub const DEFAULT_SCENE: &str = include_str!("../../configs/dcone-default.toml");
pub const DEFAULT_SCENE_NAME: &str = "configs/dcone-default.toml (embedded default)";
/// The small uniform d-cone (1,261 points, R/h = 33) that the iteration tables, the
/// regression tests and the stability map vary in thickness.
pub const SMALL_DCONE: &str = include_str!("../../configs/dcone.toml");
pub const SMALL_DCONE_NAME: &str = "configs/dcone.toml (embedded)";

/// Minimizers a scene or `run --method` can name (src/minimize/ has one file each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Fire,
    Cg,
    Lbfgs,
    /// Newton's method on the exact Hessian (shifted sparse Cholesky, line search).
    Newton,
    /// Chosen by the run from the frontier's measurements (`run::resolve_auto`): L-BFGS +
    /// Gauss–Newton where its factor fits the memory, else L-BFGS.
    Auto,
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Fire => "fire",
            Method::Cg => "cg",
            Method::Lbfgs => "lbfgs",
            Method::Newton => "newton",
            Method::Auto => "auto",
        }
    }
}

/// L-BFGS's initial inverse Hessian.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PreconditionerKind {
    /// Inverse diagonal stiffness per point (model::diagonal_stiffness).
    Diagonal,
    /// Factorized Gauss–Newton Hessian (stretching + bending + wall).
    GaussNewton,
    /// The Gauss–Newton Hessian inverted approximately by a multigrid V-cycle on the
    /// lattice's own hierarchy (`multigrid`): memory linear in the points.
    Multigrid,
}

impl PreconditionerKind {
    pub fn name(&self) -> &'static str {
        match self {
            PreconditionerKind::Diagonal => "diagonal",
            PreconditionerKind::GaussNewton => "gauss-newton",
            PreconditionerKind::Multigrid => "multigrid",
        }
    }
}

/// Iterations between refactorizations of the Gauss–Newton preconditioner.
pub const DEFAULT_REFRESH_ITERS: u64 = 10;

/// The one rule that ties the preconditioner to the method (the Gauss–Newton factor is
/// L-BFGS's initial inverse Hessian), checked for scene files and again after `run`'s flags
/// have overridden them; each caller names the rule in its own vocabulary (field or flag).
pub fn solver_pair_ok(method: Method, pre: PreconditionerKind) -> bool {
    pre == PreconditionerKind::Diagonal || matches!(method, Method::Lbfgs | Method::Auto)
}

/// The multigrid preconditioner's hierarchy (`[solver.multigrid]`, `multigrid`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MultigridConfig {
    /// Coarsen while a level has more points than this; the last level is factored.
    #[serde(default = "default_coarse_points")]
    pub coarse_points: usize,
    /// Degree of the Chebyshev smoother, before and after each coarse correction.
    #[serde(default = "default_degree")]
    pub degree: usize,
    /// The smoother damps the spectrum of D⁻¹A in [λ_max / smoothing_range, λ_max].
    #[serde(default = "default_range")]
    pub smoothing_range: f64,
    /// V-cycles per application.
    #[serde(default = "default_cycles")]
    pub cycles: usize,
}
fn default_coarse_points() -> usize {
    4000
}
fn default_degree() -> usize {
    3
}
fn default_range() -> f64 {
    20.0
}
fn default_cycles() -> usize {
    1
}
impl Default for MultigridConfig {
    fn default() -> Self {
        MultigridConfig {
            coarse_points: default_coarse_points(),
            degree: default_degree(),
            smoothing_range: default_range(),
            cycles: default_cycles(),
        }
    }
}

impl MultigridConfig {
    /// The rules, as (field under `solver.multigrid`, why).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.coarse_points < 7 {
            return Err((
                "coarse_points",
                format!("is {}; it must be ≥ 7 (a hexagon of one ring)", self.coarse_points),
            ));
        }
        if !(1..=20).contains(&self.degree) {
            return Err(("degree", format!("is {}; it must be in 1..=20", self.degree)));
        }
        if !(self.smoothing_range.is_finite() && self.smoothing_range > 1.0) {
            return Err((
                "smoothing_range",
                format!("is {}; it must be a finite number > 1", num(self.smoothing_range)),
            ));
        }
        if !(1..=50).contains(&self.cycles) {
            return Err(("cycles", format!("is {}; it must be in 1..=50", self.cycles)));
        }
        Ok(())
    }
}

/// The bending rigidity κ = Yh³/(12(1−ν²)) (§II, after equation (2)): the one place it is
/// computed, for the model and for the checks of `[material]`.
pub fn bending_rigidity(young: f64, poisson: f64, thickness: f64) -> f64 {
    young * thickness.powi(3) / (12.0 * (1.0 - poisson * poisson))
}

/// A bad input: which file, which field, which rule.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub file: String,
    pub field: String,
    pub rule: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: field `{}`: {}", self.file, self.field, self.rule)
    }
}
impl std::error::Error for ConfigError {}

/// A rule broken by what a scene builds from its config (the mapped lattice, the model's
/// operators, the resolved "auto" values): the field and the rule. The caller, who knows
/// which file the config came from, turns it into a [`ConfigError`] with [`SceneError::in_file`].
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError {
    pub field: String,
    pub rule: String,
}

impl SceneError {
    pub fn new(field: &str, rule: impl Into<String>) -> SceneError {
        SceneError { field: field.to_string(), rule: rule.into() }
    }
    pub fn in_file(self, file: &str) -> ConfigError {
        ConfigError { file: file.to_string(), field: self.field, rule: self.rule }
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "field `{}`: {}", self.field, self.rule)
    }
}
impl std::error::Error for SceneError {}

/// Lengths (units of R) must lie in [MIN_LENGTH, MAX_LENGTH]: wide enough for any sheet worth
/// relaxing, narrow enough that squares, cubes and ninth powers of them stay finite in f64.
pub const MIN_LENGTH: f64 = 1e-9;
pub const MAX_LENGTH: f64 = 1e6;
/// Moduli, forces and tolerances must lie in [MIN_MAGNITUDE, MAX_MAGNITUDE].
pub const MIN_MAGNITUDE: f64 = 1e-30;
pub const MAX_MAGNITUDE: f64 = 1e30;
/// A density region narrower than this fraction of the side is narrower than one lattice
/// spacing of the finest allowed lattice (`MAX_RINGS` rings), and the map check could not
/// resolve it.
pub const MIN_REGION_WIDTH: f64 = 1e-5;
/// A region may stretch the local spacing at most this many times (∂r̃/∂r ≤ 1 + s/w²).
pub const MAX_REGION_STRETCH: f64 = 1e3;
pub const MAX_RINGS: usize = 100_000;
/// Smallest deflection ε: the automatic wall constant scales as ε, and below this it would
/// vanish in f64 for thin sheets.
pub const MIN_DEFLECTION: f64 = 1e-9;

/// A number, or the word "auto" meaning "derive it as documented for this field".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
#[serde(untagged)]
pub enum AutoOr {
    #[default]
    #[serde(serialize_with = "ser_auto")]
    Auto,
    Value(f64),
}
fn ser_auto<S: serde::Serializer>(s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str("auto")
}
impl<'de> Deserialize<'de> for AutoOr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = AutoOr;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or the string \"auto\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<AutoOr, E> {
                if v == "auto" {
                    Ok(AutoOr::Auto)
                } else {
                    Err(E::custom(format!("expected a number or \"auto\", got \"{v}\"")))
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// A symmetry of the scene that the relaxation keeps exactly, solving for one point of
/// each orbit (`model::symmetry`): the mirror y → −y (the lattice line through the centre
/// along +x, where the one-fold start puts its fold), or the six-fold rotation of a c-cone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SymmetryKind {
    #[default]
    None,
    Mirror,
    Wedge,
}

impl SymmetryKind {
    pub fn is_none(&self) -> bool {
        *self == SymmetryKind::None
    }
    pub fn name(&self) -> &'static str {
        match self {
            SymmetryKind::None => "none",
            SymmetryKind::Mirror => "mirror",
            SymmetryKind::Wedge => "wedge",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LatticeKind {
    /// A flat hexagonal sheet (d-cones, plates, cylinders).
    Disk,
    /// A hexagon cut along θ = 0, compressed by θ' = sin(θ₀)·θ and joined (c-cones, §II).
    Cone,
}

impl LatticeKind {
    /// Whether the material plane is the space plane, so that a state moves between lattices
    /// of the sheet (`lattice::locate::transfer`; the built lattice's `Lattice::is_flat`).
    pub fn is_flat(self) -> bool {
        self == LatticeKind::Disk
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryBending {
    /// Triangles with a free edge carry stretching but no bending energy.
    None,
    /// A missing neighbour is a flat mirror-image ghost (hinge angle 0) in the curvature fit.
    Ghost,
}

/// One region of the radial density map of §II: g(r) = (s/w)[atan((r−r_i)/w) − atan(−r_i/w)].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityRegion {
    /// Centre r_i of the region, in the uniform (pre-map) radius, units of R.
    pub r: f64,
    /// Width w_i > 0, units of R.
    pub w: f64,
    /// Strength s_i (units of R): ∂g/∂r peaks at s/w²; negative concentrates points.
    pub s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeConfig {
    pub kind: LatticeKind,
    /// Number of hexagonal rings n around the centre point: 3n(n+1)+1 points. Required
    /// unless `resolve` chooses it.
    #[serde(default)]
    pub rings: usize,
    /// Side length ℓ of the mapped hexagon (centre-to-corner distance), units of R.
    pub side: f64,
    /// c-cones only: half opening angle θ₀ in degrees (ε = cot θ₀).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_angle_deg: Option<f64>,
    #[serde(default = "default_boundary_bending")]
    pub boundary_bending: BoundaryBending,
    #[serde(default)]
    pub density: Vec<DensityRegion>,
    /// Solve on the fundamental domain of this symmetry (outputs are of the whole sheet).
    /// Not serialized when "none", so scene hashes of existing runs stay as they were.
    #[serde(default, skip_serializing_if = "SymmetryKind::is_none")]
    pub symmetry: SymmetryKind,
    /// A lattice sized by the physics (`lattice::auto`): rings, and without `density` the
    /// map, chosen from h, R and the rim band's width b ≈ 1.5√(hR). A built scene's config
    /// holds what was chosen (rings, density) and drops this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resolve: Option<ResolveConfig>,
}

/// `[lattice] resolve = { rim_spacings_per_b = N }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResolveConfig {
    /// Rim spacings (the mean edge length at the rim, as `thinsheet lattice` reports it)
    /// across the rim band's width b: the paper's lattice has 5.8 at R/h = 866.
    pub rim_spacings_per_b: f64,
}

/// Bounds of `rim_spacings_per_b`.
pub const RIM_SPACINGS_PER_B: (f64, f64) = (1.0, 100.0);
fn default_boundary_bending() -> BoundaryBending {
    BoundaryBending::None
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Young's modulus Y.
    pub young: f64,
    /// Poisson's ratio ν, in (−1, 0.5).
    pub poisson: f64,
    /// Thickness h, units of R.
    pub thickness: f64,
    /// Gaussian rigidity κ_G; "auto" is the isotropic-plate value −(1−ν)κ.
    #[serde(default)]
    pub gaussian_rigidity: AutoOr,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerConfig {
    /// Rim radius R (the unit of length: keep it 1 unless you know why not).
    pub radius: f64,
    /// Wall constant C_p of U_rim = Σ C_p/[(ρ−R)²+z²]⁴; "auto": see `model::external`.
    #[serde(default)]
    pub wall: AutoOr,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoadingMode {
    /// Push the centre point with force F: U_force = −(z₁+a)G(x₁,y₁)F (§II).
    Force,
    /// Hold the centre point at z = εR on the axis; report its reaction force.
    Deflection,
    /// Hold the outer boundary points where the initial state puts them (plate, cylinder).
    ClampBoundary,
    /// No load (free sheet).
    None,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadingConfig {
    pub mode: LoadingMode,
    /// Pushing force F (mode = "force"), units of Y·R².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<f64>,
    /// Deflection ε = η/R (mode = "deflection").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deflection: Option<f64>,
    /// Which height `deflection` fixes (mode = "deflection"): above the ring line
    /// ("nominal") or above the ring's reaction on the sheet ("effective").
    #[serde(default, skip_serializing_if = "DeflectionHold::is_nominal")]
    pub hold: DeflectionHold,
    /// ξ of G(x,y); "auto" is 0.1·a (a = local spacing at the centre).
    #[serde(default)]
    pub xi: AutoOr,
}

/// The wall's cushion (issue 13): the r⁻⁸ wall keeps the sheet about a radial spacing below
/// the ring line, so a centre held at εR above the ring stands higher than εR above where
/// the ring supports it (rim.json's `reaction_deflection`). "effective" holds the latter: the run relaxes in passes, moving the centre by
/// the measured difference between passes (`run::DeflectionPass`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DeflectionHold {
    #[default]
    Nominal,
    Effective,
}

impl DeflectionHold {
    pub fn is_nominal(&self) -> bool {
        *self == DeflectionHold::Nominal
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialShape {
    /// The material plane, lowered by the gap below the rim.
    Flat,
    /// z = depth·(1 − ρ/R) − gap inside the rim, the same slope outside. For `kind = "cone"`
    /// lattices "cone" is the regular (unstretched) cone of half-angle θ₀.
    Cone,
    /// Uniform in-plane Green strain `strain = [exx, eyy, exy]` (planar-stress check).
    Stretched,
    /// Sheet wrapped onto a cylinder of radius `radius` with its axis along y.
    Cylinder,
    /// Sheet mapped onto a sphere of radius `radius` (azimuthal-equidistant wrap).
    Sphere,
}

impl InitialShape {
    pub fn name(&self) -> &'static str {
        match self {
            InitialShape::Flat => "flat",
            InitialShape::Cone => "cone",
            InitialShape::Stretched => "stretched",
            InitialShape::Cylinder => "cylinder",
            InitialShape::Sphere => "sphere",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialConfig {
    pub shape: InitialShape,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<f64>,
    /// One-fold start for d-cones (shape = "cone" on a disk lattice): generators within
    /// about `fold_width` rad of the +x axis drop by an extra `fold`·ρ/R, so the relaxation
    /// starts on the single buckled region of the paper's figure 1 instead of choosing
    /// among symmetric ones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fold: Option<f64>,
    #[serde(default = "default_fold_width")]
    pub fold_width: f64,
    /// Azimuth of that fold (rad from +x, counter-clockwise); 0 puts it on the lattice's
    /// mirror line, where the one-fold minimum of the paper lattice is not (it sits ±9° off).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub fold_azimuth: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain: Option<[f64; 3]>,
    /// Distance of the sheet below the rim line at the start; "auto": one local radial
    /// spacing at the rim (the equilibrium gap the auto wall constant aims for).
    #[serde(default)]
    pub gap: AutoOr,
    /// Random displacement of every free point, in units of its local spacing (seeded).
    #[serde(default)]
    pub perturb: f64,
    #[serde(default = "default_seed")]
    pub seed: u64,
}
fn default_seed() -> u64 {
    1
}
fn default_fold_width() -> f64 {
    0.6
}
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// Minimizer (the `run --method` flag overrides it); default "auto" (run::resolve_auto).
    #[serde(default)]
    pub method: Option<Method>,
    /// L-BFGS's preconditioner: "diagonal" (default) or "gauss-newton" (the factorized
    /// Gauss–Newton Hessian, for ultra-thin sheets; CPU-side sparse Cholesky).
    #[serde(default = "default_preconditioner")]
    pub preconditioner: PreconditionerKind,
    /// Iterations between refactorizations of the Gauss–Newton preconditioner.
    #[serde(default = "default_refresh_iters")]
    pub refresh_iters: usize,
    /// The hierarchy of preconditioner = "multigrid".
    #[serde(default)]
    pub multigrid: MultigridConfig,
    /// Convergence: max per-vertex force ≤ force_tol · force scale.
    #[serde(default = "default_force_tol")]
    pub force_tol: f64,
    /// Convergence: RMS per-vertex force ≤ rms_tol · force scale.
    #[serde(default = "default_rms_tol")]
    pub rms_tol: f64,
    /// Force scale; "auto": |F| in force control, κ/R otherwise.
    #[serde(default)]
    pub force_scale: AutoOr,
    #[serde(default = "default_max_iters")]
    pub max_iters: usize,
    #[serde(default = "default_max_evals")]
    pub max_evals: usize,
    /// Wall-clock limit in seconds (0 = none).
    #[serde(default)]
    pub max_seconds: f64,
    /// Checkpoint every this many iterations (0 = only at the end) …
    #[serde(default = "default_ckpt_iters")]
    pub checkpoint_iters: usize,
    /// … or every this many seconds, whichever comes first.
    #[serde(default = "default_ckpt_secs")]
    pub checkpoint_seconds: f64,
    /// Newton only: after leaving a saddle, turn the sheet's pattern about the axis to the
    /// bottom of the fold's valley (`minimize::turn`). It applies to a whole disk sheet in a
    /// ring (not a c-cone, not a symmetric reduction); elsewhere it has nothing to act on.
    #[serde(default = "default_true", skip_serializing_if = "is_true")]
    pub turn_pattern: bool,
}
fn default_true() -> bool {
    true
}
fn is_true(b: &bool) -> bool {
    *b
}
fn default_preconditioner() -> PreconditionerKind {
    PreconditionerKind::Diagonal
}
fn default_refresh_iters() -> usize {
    DEFAULT_REFRESH_ITERS as usize
}
fn default_force_tol() -> f64 {
    1e-6
}
fn default_rms_tol() -> f64 {
    1e-7
}
fn default_max_iters() -> usize {
    200_000
}
fn default_max_evals() -> usize {
    1_000_000
}
fn default_ckpt_iters() -> usize {
    5000
}
fn default_ckpt_secs() -> f64 {
    60.0
}
impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            method: None,
            preconditioner: default_preconditioner(),
            refresh_iters: default_refresh_iters(),
            multigrid: MultigridConfig::default(),
            force_tol: default_force_tol(),
            rms_tol: default_rms_tol(),
            force_scale: AutoOr::Auto,
            max_iters: default_max_iters(),
            max_evals: default_max_evals(),
            max_seconds: 0.0,
            checkpoint_iters: default_ckpt_iters(),
            checkpoint_seconds: default_ckpt_secs(),
            turn_pattern: true,
        }
    }
}

/// A whole scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub lattice: LatticeConfig,
    pub material: MaterialConfig,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub container: Option<ContainerConfig>,
    pub loading: LoadingConfig,
    pub initial: InitialConfig,
    #[serde(default)]
    pub solver: SolverConfig,
    #[serde(default, skip_serializing_if = "AnalysisConfig::is_default")]
    pub analysis: AnalysisConfig,
}

/// `[analysis]`: how the run's closing analysis (and `analyze` without `--sectors`) reads the
/// rim values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisConfig {
    /// Rim values in this many evenly spaced sectors, those in the buckled region skipped;
    /// 1 is the paper's single sector at 5π/6 from the buckled region (§II).
    #[serde(default = "default_sectors")]
    pub sectors: usize,
}
fn default_sectors() -> usize {
    1
}
impl Default for AnalysisConfig {
    fn default() -> Self {
        AnalysisConfig { sectors: default_sectors() }
    }
}
impl AnalysisConfig {
    fn is_default(&self) -> bool {
        *self == AnalysisConfig::default()
    }
}

/// Most sectors `[analysis] sectors` may ask for (each is a sector_width-wide band of the rim).
pub const MAX_SECTORS: usize = 60;
/// How many thicknesses a sheet's `lattice.side` must span at least: thin-plate theory needs
/// h ≪ size.
pub const MIN_SIDE_PER_THICKNESS: f64 = 10.0;

/// Rough resident bytes per lattice point for the CPU path (positions, operators, per-edge
/// derivative caches, minimizer vectors); used to refuse lattices that cannot fit.
pub const BYTES_PER_POINT: u64 = 2_000;

impl SceneConfig {
    /// Parse TOML text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<SceneConfig, ConfigError> {
        Self::parse(text, file, true)
    }

    /// A scene the program wrote (a study's case: its base scene with the varied values set):
    /// errors name the file and the field, but no line, since the text's lines are not the file's.
    pub fn from_generated_toml(text: &str, file: &str) -> Result<SceneConfig, ConfigError> {
        Self::parse(text, file, false)
    }

    fn parse(text: &str, file: &str, with_line: bool) -> Result<SceneConfig, ConfigError> {
        let de = toml::Deserializer::new(text);
        let cfg: SceneConfig = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            let msg = inner.message().to_string();
            let at = inner
                .span()
                .filter(|_| with_line)
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default();
            ConfigError {
                file: file.to_string(),
                field: if field == "." { "(top level)".into() } else { field },
                rule: format!("{msg}{at}"),
            }
        })?;
        cfg.validate(file)?;
        Ok(cfg)
    }

    pub fn from_file(path: &Path) -> Result<SceneConfig, ConfigError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: file.clone(),
            field: "(file)".into(),
            rule: format!("cannot be read: {e}"),
        })?;
        Self::from_toml(&text, &file)
    }

    /// The main job: `thinsheet run` without a scene.
    pub fn default_scene() -> SceneConfig {
        Self::from_toml(DEFAULT_SCENE, DEFAULT_SCENE_NAME).expect("embedded default scene is valid")
    }

    /// The small d-cone of the tables and regression tests (`configs/dcone.toml`).
    pub fn small_dcone() -> SceneConfig {
        Self::from_toml(SMALL_DCONE, SMALL_DCONE_NAME).expect("embedded small d-cone is valid")
    }

    /// Number of lattice points: 3n(n+1)+1.
    pub fn n_points(&self) -> usize {
        let n = self.lattice.rings;
        3 * n * (n + 1) + 1
    }

    /// The points the minimizer solves for: the whole hexagon's, or one per orbit of its
    /// symmetric reduction — the mirror half keeps the 2n + 1 points on the line once, the
    /// 60° wedge one point of every six and the centre (`model::symmetry`).
    pub fn solved_points(&self) -> usize {
        let n = self.lattice.rings;
        match self.lattice.symmetry {
            SymmetryKind::None => self.n_points(),
            SymmetryKind::Mirror => (self.n_points() + 2 * n + 1) / 2,
            SymmetryKind::Wedge => n * (n + 1) / 2 + 1,
        }
    }

    /// Every rule that does not need the built lattice. Density-map folding and the rim
    /// position are checked here too, since they only need the radial map; the mapped
    /// lattice itself is checked by `Lattice::build` (the lattice module).
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let r = Rules { file };
        self.validate_lattice(&r)?;
        self.validate_material(&r)?;
        self.validate_container(&r)?;
        self.validate_loading(&r)?;
        self.validate_initial(&r)?;
        self.validate_solver(&r)?;
        let k = self.analysis.sectors;
        if !(1..=MAX_SECTORS).contains(&k) {
            return Err(r.err("analysis.sectors", format!("must lie in 1..={MAX_SECTORS} (got {k})")));
        }
        Ok(())
    }

    /// `[lattice]`: ring count or resolve, side, cone angle, symmetry, density regions and the radial map.
    fn validate_lattice(&self, r: &Rules) -> Result<(), ConfigError> {
        let l = &self.lattice;
        match (&l.resolve, l.rings) {
            (None, 0) => {
                return Err(r.err("lattice.rings", "is required (≥ 1) unless lattice.resolve chooses it".into()))
            }
            (Some(_), n) if n > 0 => {
                return Err(
                    r.err("lattice.rings", format!("is chosen by lattice.resolve; drop `rings = {n}` or the resolve"))
                )
            }
            (Some(want), _) => {
                let (lo, hi) = RIM_SPACINGS_PER_B;
                if !(want.rim_spacings_per_b.is_finite() && (lo..=hi).contains(&want.rim_spacings_per_b)) {
                    return Err(r.err(
                        "lattice.resolve.rim_spacings_per_b",
                        format!("must lie in [{lo}, {hi}] (got {})", num(want.rim_spacings_per_b)),
                    ));
                }
                if self.container.is_none() {
                    return Err(r.err(
                        "lattice.resolve",
                        "needs a [container]: the lattice is sized by the rim band's width b ≈ 1.5√(hR)".into(),
                    ));
                }
            }
            _ => {}
        }
        if l.rings > MAX_RINGS {
            return Err(r.err(
                "lattice.rings",
                format!("must be ≤ {MAX_RINGS} (got {}, which would need {} points)", l.rings, n_points_for(l.rings)),
            ));
        }
        let need = self.n_points() as u64 * BYTES_PER_POINT;
        let avail = available_memory_bytes();
        if need > avail {
            return Err(r.err(
                "lattice.rings",
                format!(
                    "a lattice of {} rings ({} points) needs about {} MiB, more than the {} MiB of memory available",
                    l.rings,
                    self.n_points(),
                    need >> 20,
                    avail >> 20
                ),
            ));
        }
        r.length("lattice.side", l.side)?;
        match (l.kind, l.half_angle_deg) {
            (LatticeKind::Cone, None) => {
                return Err(r.err("lattice.half_angle_deg", "is required when kind = \"cone\"".into()))
            }
            (LatticeKind::Cone, Some(a)) if !(1.0..90.0).contains(&a) => {
                return Err(r.err("lattice.half_angle_deg", format!("must lie in [1, 90) degrees (got {})", num(a))))
            }
            (LatticeKind::Disk, Some(_)) => {
                return Err(r.err("lattice.half_angle_deg", "is only allowed when kind = \"cone\"".into()))
            }
            _ => {}
        }
        // A reduction keeps a symmetry exactly, so the scene must have it (issue 13).
        let shape = self.initial.shape;
        match l.symmetry {
            SymmetryKind::None => {}
            SymmetryKind::Wedge if l.kind != LatticeKind::Cone => {
                return Err(r.err(
                    "lattice.symmetry",
                    "\"wedge\" needs kind = \"cone\" (a c-cone): a d-cone on a disk lattice is not six-fold \
                     symmetric (use \"mirror\" for a one-fold d-cone)"
                        .into(),
                ))
            }
            SymmetryKind::Wedge if matches!(shape, InitialShape::Cylinder | InitialShape::Stretched) => {
                return Err(r.err(
                    "lattice.symmetry",
                    format!("\"wedge\" needs a six-fold symmetric start; initial.shape = \"{}\" is not", shape.name()),
                ))
            }
            SymmetryKind::Mirror
                if self.initial.fold.is_some()
                    && self.initial.fold_azimuth != 0.0
                    && self.initial.fold_azimuth.abs() != std::f64::consts::PI =>
            {
                return Err(r.err(
                    "initial.fold_azimuth",
                    format!(
                        "with lattice.symmetry = \"mirror\" (y → −y) the fold must lie on the mirror line, at 0 or ±π (got {}): off it, the reduction would average the fold away",
                        self.initial.fold_azimuth
                    ),
                ))
            }
            SymmetryKind::Mirror
                if shape == InitialShape::Stretched && self.initial.strain.is_some_and(|e| e[2] != 0.0) =>
            {
                return Err(r.err(
                    "lattice.symmetry",
                    "\"mirror\" (y → −y) needs a start symmetric about the x axis; initial.strain has a shear exy ≠ 0"
                        .into(),
                ))
            }
            _ => {}
        }
        for (i, d) in l.density.iter().enumerate() {
            let f = |k: &str| format!("lattice.density[{i}].{k}");
            if !(d.r.is_finite() && d.r >= 0.0 && d.r <= MAX_LENGTH) {
                return Err(
                    r.err(&f("r"), format!("must be a finite number in [0, {MAX_LENGTH:e}] (got {})", num(d.r)))
                );
            }
            r.length(&f("w"), d.w)?;
            if d.w < MIN_REGION_WIDTH * l.side {
                return Err(r.err(
                    &f("w"),
                    format!(
                        "must be ≥ {MIN_REGION_WIDTH:e} × lattice.side = {:e}: a narrower region is finer than one spacing of the finest lattice (got {})",
                        MIN_REGION_WIDTH * l.side,
                        num(d.w)
                    ),
                ));
            }
            if !(d.s.is_finite() && d.s.abs() <= MAX_LENGTH) {
                return Err(
                    r.err(&f("s"), format!("must be a finite number with |s| ≤ {MAX_LENGTH:e} (got {})", num(d.s)))
                );
            }
            let peak = d.s / (d.w * d.w);
            if peak > MAX_REGION_STRETCH {
                return Err(r.err(
                    &f("s"),
                    format!(
                        "stretches the spacing up to 1 + s/w² = {:.4e} times; s/w² must be ≤ {MAX_REGION_STRETCH:e} (got s = {}, w = {})",
                        1.0 + peak,
                        num(d.s),
                        num(d.w)
                    ),
                ));
            }
        }
        let map = density::RadialMap::new(&l.density);
        match map.uniform_radius_for(l.side) {
            Ok(_) => {}
            Err(density::MapError::Fold(fold)) => {
                return Err(r.err(
                    &format!("lattice.density[{}]", fold.region),
                    format!(
                        "folds the lattice: the radial map r̃(r) = r + Σg stops increasing at r = {:.4} (∂r̃/∂r = {:.3} ≤ 0) before reaching the side {}; make this region's |s|/w² smaller",
                        fold.r, fold.slope, l.side
                    ),
                ))
            }
            Err(density::MapError::Unresolved { steps }) => {
                return Err(r.err(
                    "lattice.density",
                    format!(
                        "the radial map does not reach lattice.side = {} within {steps} scan steps; make the regions wider or their |s| smaller",
                        l.side
                    ),
                ))
            }
        }
        Ok(())
    }

    /// `[material]`: Young's modulus, thickness, Poisson ratio, Gaussian rigidity.
    fn validate_material(&self, r: &Rules) -> Result<(), ConfigError> {
        let m = &self.material;
        r.magnitude("material.young", m.young)?;
        r.length("material.thickness", m.thickness)?;
        // The energy is thin-plate theory's (§II), which holds for h ≪ the sheet's size;
        // a thicker "sheet" is outside the model (and a typo such as 1e6 runs for hours).
        let thickest = self.lattice.side / MIN_SIDE_PER_THICKNESS;
        if m.thickness > thickest {
            return Err(r.err(
                "material.thickness",
                format!(
                    "must be at most lattice.side / {MIN_SIDE_PER_THICKNESS} = {}: the model is a thin sheet, h ≪ its size (got {})",
                    num(thickest),
                    num(m.thickness)
                ),
            ));
        }
        if !(m.poisson > -1.0 && m.poisson < 0.5) {
            return Err(r.err("material.poisson", format!("must lie in (−1, 0.5) (got {})", num(m.poisson))));
        }
        if let AutoOr::Value(k) = m.gaussian_rigidity {
            // ½κ(Tr C)² + κ_G Det C is positive for every curvature only for −2κ ≤ κ_G ≤ 0.
            let kappa = bending_rigidity(m.young, m.poisson, m.thickness);
            if !(k.is_finite() && k >= -2.0 * kappa && k <= 0.0) {
                return Err(r.err(
                    "material.gaussian_rigidity",
                    format!(
                        "must be \"auto\" or lie in [−2κ, 0] = [{:e}, 0] (κ = {kappa:e}), where the bending energy is bounded below (got {})",
                        -2.0 * kappa,
                        num(k)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `[container]`: rim radius, wall constant, and the rim inside the sheet.
    fn validate_container(&self, r: &Rules) -> Result<(), ConfigError> {
        let l = &self.lattice;
        if let Some(c) = &self.container {
            r.length("container.radius", c.radius)?;
            if let AutoOr::Value(w) = c.wall {
                r.within("container.wall", w, f64::MIN_POSITIVE, MAX_MAGNITUDE, "")?;
            }
            // The rim must lie inside the sheet: the inscribed circle of the hexagon has
            // radius side·√3/2.
            let inscribed = l.side * 3f64.sqrt() / 2.0;
            let (reach, how) = match (l.kind, l.half_angle_deg) {
                (LatticeKind::Cone, Some(a)) => (inscribed * a.to_radians().sin(), "lattice.side·√3/2·sin θ₀"),
                _ => (inscribed, "lattice.side·√3/2"),
            };
            if c.radius >= reach {
                return Err(r.err(
                    "container.radius",
                    format!(
                        "the rim (R = {}) lies outside the sheet: it must be < {reach:.4} = {how}, the sheet's inscribed radius in space (lattice.side = {})",
                        c.radius, l.side
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `[loading]`: the mode and the one value it needs.
    fn validate_loading(&self, r: &Rules) -> Result<(), ConfigError> {
        let ld = &self.loading;
        match ld.mode {
            LoadingMode::Force => match ld.force {
                None => return Err(r.err("loading.force", "is required when mode = \"force\"".into())),
                Some(f) => r.magnitude("loading.force", f)?,
            },
            LoadingMode::Deflection => match ld.deflection {
                None => return Err(r.err("loading.deflection", "is required when mode = \"deflection\"".into())),
                Some(e) => r.within("loading.deflection", e, MIN_DEFLECTION, 1.0, " (ε = η/R)")?,
            },
            _ => {}
        }
        if ld.mode != LoadingMode::Force && ld.force.is_some() {
            return Err(r.err("loading.force", "is only allowed when mode = \"force\"".into()));
        }
        if ld.mode != LoadingMode::Deflection && ld.deflection.is_some() {
            return Err(r.err("loading.deflection", "is only allowed when mode = \"deflection\"".into()));
        }
        if ld.mode != LoadingMode::Deflection && !ld.hold.is_nominal() {
            return Err(r.err(
                "loading.hold",
                "= \"effective\" is only allowed when mode = \"deflection\" (a force-controlled sheet finds its own depth)"
                    .into(),
            ));
        }
        if matches!(ld.mode, LoadingMode::Force | LoadingMode::Deflection) && self.container.is_none() {
            return Err(r.err("container", "is required when loading.mode is \"force\" or \"deflection\"".into()));
        }
        if let AutoOr::Value(x) = ld.xi {
            if ld.mode != LoadingMode::Force {
                return Err(r.err(
                    "loading.xi",
                    "is only allowed when mode = \"force\": it is the width of the push's G(x, y), and no other mode pushes".into(),
                ));
            }
            r.length("loading.xi", x)?;
        }
        Ok(())
    }

    /// `[initial]`: the start shape and what it needs.
    fn validate_initial(&self, r: &Rules) -> Result<(), ConfigError> {
        let l = &self.lattice;
        let ini = &self.initial;
        if let AutoOr::Value(g) = ini.gap {
            if !(g.is_finite() && (0.0..=MAX_LENGTH).contains(&g)) {
                return Err(
                    r.err("initial.gap", format!("must be a finite number in [0, {MAX_LENGTH:e}] (got {})", num(g)))
                );
            }
            if g == 0.0 && self.container.is_some() {
                return Err(r.err(
                    "initial.gap",
                    "must be > 0 when there is a container: the rim wall potential is infinite on the ring (got 0)"
                        .into(),
                ));
            }
        }
        if !(ini.perturb.is_finite() && (0.0..0.5).contains(&ini.perturb)) {
            return Err(
                r.err("initial.perturb", format!("must lie in [0, 0.5) local spacings (got {})", num(ini.perturb)))
            );
        }
        if let Some(f) = ini.fold {
            if !(ini.shape == InitialShape::Cone && l.kind == LatticeKind::Disk) {
                return Err(r.err("initial.fold", "applies only to shape = \"cone\" on a disk lattice".into()));
            }
            if !(f.is_finite() && (0.0..=1.0).contains(&f)) {
                return Err(r.err("initial.fold", format!("must lie in [0, 1] (got {})", num(f))));
            }
        }
        if !(ini.fold_width.is_finite() && ini.fold_width > 0.0 && ini.fold_width <= std::f64::consts::PI) {
            return Err(r.err("initial.fold_width", format!("must lie in (0, π] rad (got {})", num(ini.fold_width))));
        }
        if ini.fold_azimuth != 0.0 {
            if ini.fold.is_none() {
                return Err(r.err("initial.fold_azimuth", "places the fold: it needs initial.fold".into()));
            }
            if !(ini.fold_azimuth.is_finite() && ini.fold_azimuth.abs() <= std::f64::consts::PI) {
                return Err(
                    r.err("initial.fold_azimuth", format!("must lie in [−π, π] rad (got {})", num(ini.fold_azimuth)))
                );
            }
        }
        match ini.shape {
            InitialShape::Cone if l.kind == LatticeKind::Disk => match ini.depth {
                None => {
                    return Err(r.err("initial.depth", "is required when shape = \"cone\" on a disk lattice".into()))
                }
                Some(d) => {
                    if !(d.is_finite() && (0.0..=MAX_LENGTH).contains(&d)) {
                        return Err(r.err(
                            "initial.depth",
                            format!("must be a finite number in [0, {MAX_LENGTH:e}] (got {})", num(d)),
                        ));
                    }
                }
            },
            InitialShape::Cylinder | InitialShape::Sphere => match ini.radius {
                None => return Err(r.err("initial.radius", "is required for this shape".into())),
                Some(radius) => {
                    r.length("initial.radius", radius)?;
                    if radius <= l.side {
                        return Err(r.err(
                            "initial.radius",
                            format!(
                                "must exceed the sheet's side {} so the wrap does not overlap (got {})",
                                l.side,
                                num(radius)
                            ),
                        ));
                    }
                }
            },
            InitialShape::Stretched => match ini.strain {
                None => return Err(r.err("initial.strain", "is required when shape = \"stretched\"".into())),
                Some(s) => {
                    if s.iter().any(|v| !v.is_finite() || v.abs() > 0.1) {
                        return Err(r.err("initial.strain", "components must be finite with |value| ≤ 0.1".into()));
                    }
                }
            },
            _ => {}
        }
        if l.kind == LatticeKind::Cone && ini.shape != InitialShape::Cone {
            return Err(
                r.err("initial.shape", "must be \"cone\" (the regular cone) when lattice.kind = \"cone\"".into())
            );
        }
        Ok(())
    }

    /// `[solver]`: tolerances, limits, method and preconditioner.
    fn validate_solver(&self, r: &Rules) -> Result<(), ConfigError> {
        let s = &self.solver;
        r.within("solver.force_tol", s.force_tol, f64::MIN_POSITIVE, MAX_MAGNITUDE, "")?;
        r.within("solver.rms_tol", s.rms_tol, f64::MIN_POSITIVE, MAX_MAGNITUDE, "")?;
        if let AutoOr::Value(v) = s.force_scale {
            r.magnitude("solver.force_scale", v)?;
        }
        if s.max_iters == 0 {
            return Err(r.err("solver.max_iters", "must be ≥ 1".into()));
        }
        if s.refresh_iters == 0 {
            return Err(r.err("solver.refresh_iters", "must be ≥ 1".into()));
        }
        if s.method.is_some_and(|m| !solver_pair_ok(m, s.preconditioner)) {
            return Err(r.err(
                "solver.preconditioner",
                format!(
                    "\"{}\" needs solver.method = \"lbfgs\" (it is L-BFGS's initial inverse Hessian)",
                    s.preconditioner.name()
                ),
            ));
        }
        if let Err((field, why)) = s.multigrid.check() {
            return Err(r.err(&format!("solver.multigrid.{field}"), why));
        }
        if s.preconditioner == PreconditionerKind::Multigrid && self.lattice.symmetry != SymmetryKind::None {
            return Err(r.err(
                "solver.preconditioner",
                format!(
                    "\"multigrid\" works on the whole sheet; lattice.symmetry = \"{}\" solves on a reduction \
                     (use \"gauss-newton\" there)",
                    self.lattice.symmetry.name()
                ),
            ));
        }
        if !(s.max_seconds.is_finite() && s.max_seconds >= 0.0) {
            return Err(
                r.err("solver.max_seconds", format!("must be a finite number ≥ 0 (got {})", num(s.max_seconds)))
            );
        }
        if !(s.checkpoint_seconds.is_finite() && s.checkpoint_seconds > 0.0) {
            return Err(r.err(
                "solver.checkpoint_seconds",
                format!("must be a finite number > 0 (got {})", num(s.checkpoint_seconds)),
            ));
        }
        Ok(())
    }
}

/// A number for a message: plain where that is short, else in exponent form.
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Number of lattice points of `rings` hexagonal rings: 3n(n+1)+1 (saturating).
pub fn n_points_for(rings: usize) -> u128 {
    let n = rings as u128;
    3 * n * (n + 1) + 1
}

/// MemAvailable from /proc/meminfo, or a large number where it cannot be read.
pub fn available_memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(u64::MAX / 4)
}

/// Where a scene came from, for summaries.
#[derive(Debug, Clone, Serialize)]
pub struct SceneSource {
    pub path: Option<PathBuf>,
    pub name: String,
}

/// The wording of the validation rules, for one file: each names the field and the rule.
struct Rules<'a> {
    file: &'a str,
}

impl Rules<'_> {
    fn err(&self, field: &str, rule: String) -> ConfigError {
        ConfigError { file: self.file.to_string(), field: field.to_string(), rule }
    }

    fn pos(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(field, format!("must be a finite number > 0 (got {})", num(v))))
        }
    }

    /// A finite number > 0 within [lo, hi].
    fn within(&self, field: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<(), ConfigError> {
        self.pos(field, v)?;
        if v < lo || v > hi {
            return Err(self.err(field, format!("must lie in [{lo:e}, {hi:e}]{what} (got {})", num(v))));
        }
        Ok(())
    }

    fn length(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        self.within(field, v, MIN_LENGTH, MAX_LENGTH, " (a length, in units of R)")
    }

    fn magnitude(&self, field: &str, v: f64) -> Result<(), ConfigError> {
        self.within(field, v, MIN_MAGNITUDE, MAX_MAGNITUDE, "")
    }
}
