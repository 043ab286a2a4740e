//! Study files: a base scene and the parameters to vary, expanded into cases.
//!
//! ```toml
//! name = "fig3"
//! scene = "../configs/dcone-paper.toml"   # relative to the study file
//! combine = "product"                      # or "zip": the i-th values of every parameter
//!
//! [[vary]]
//! field = "r_over_h"                       # R/h: sets material.thickness = R / value
//! range = { from = 433, to = 3464, count = 6, spacing = "log" }
//!
//! [[vary]]
//! field = "loading.deflection"             # any dotted field of the scene
//! values = [0.10, 0.15]
//!
//! [run]                                    # how every case is run (`thinsheet run` flags)
//! method = "lbfgs"
//! preconditioner = "gauss-newton"
//!
//! [analysis]
//! sectors = 8                              # rim values in 8 sectors: mean and spread
//! ```
//!
//! Everything is checked before any case runs: unknown keys, empty lists, fields that are not
//! fields of the scene, values out of the scene's ranges (each value on its own, then each
//! case's whole scene), so that a mistake costs seconds, not a night of a cluster.

use crate::config::{num, ConfigError, Method, PreconditionerKind, SceneConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Parameters that are not scene fields but set one: `r_over_h` sets `material.thickness`
/// = R/value; `force_over_kappa` sets `loading.force` = value·κ/R, the pushing force in the
/// units the d-cone force F_d is quoted in (46–60 κ/R at R/h = 433–1732).
pub const DERIVED: &[(&str, &str)] = &[("r_over_h", "material.thickness"), ("force_over_kappa", "loading.force")];
/// Most cases a study may expand to: a guard against a product that explodes by mistake.
pub const MAX_CASES: usize = 10_000;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    name: Option<String>,
    scene: PathBuf,
    #[serde(default)]
    combine: Combine,
    vary: Vec<Vary>,
    #[serde(default)]
    run: RunSettings,
    #[serde(default)]
    analysis: AnalysisSettings,
    #[serde(default)]
    continuation: Continuation,
}

/// Where a case starts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Continuation {
    /// From the scene's own initial state.
    #[default]
    None,
    /// From the relaxed state of its neighbour along the first [[vary]] (the case before it
    /// with every other parameter equal), when that one has finished: continuation in h, F
    /// or the lattice's resolution. A flat sheet's state moves to another lattice by
    /// interpolation (`run --start`); a cone's only to the same lattice. Cases then run one
    /// at a time, in order.
    Previous,
    /// As `previous`, and across a symmetry-restoring bifurcation: where the fold's tilt off
    /// the mirror line, measured on the two cases before, extrapolates to zero by this case
    /// (`super::branch`), the case starts from the symmetrized state (`run
    /// --symmetrize-start`). The certificate guards a wrong prediction: a symmetric saddle is
    /// escaped to the tilted minimum.
    Branch,
}

impl Continuation {
    /// Whether a case starts from its neighbour's state.
    pub fn follows(self) -> bool {
        self != Continuation::None
    }

    /// As written in a study file.
    pub fn name(self) -> &'static str {
        match self {
            Continuation::None => "none",
            Continuation::Previous => "previous",
            Continuation::Branch => "branch",
        }
    }
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Combine {
    /// Every combination of the parameters' values.
    #[default]
    Product,
    /// The i-th value of every parameter together (all lists of one length).
    Zip,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Vary {
    /// A field, or several set together (`field = ["r_over_h", "lattice.rings"]`, each value
    /// an array of as many values: a thickness and the lattice that resolves it).
    field: Fields,
    values: Option<Vec<toml::Value>>,
    range: Option<Range>,
    /// Further scene fields that take the same value (`also = ["initial.depth"]` beside
    /// `loading.deflection`: the start cone as deep as the deflection it is held at).
    #[serde(default)]
    also: Vec<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum Fields {
    One(String),
    Many(Vec<String>),
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Range {
    from: f64,
    to: f64,
    count: usize,
    #[serde(default)]
    spacing: Spacing,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum Spacing {
    #[default]
    Linear,
    Log,
}

/// How each case is run: the `thinsheet run` flags every case gets.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSettings {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<Method>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preconditioner: Option<PreconditionerKind>,
    /// "cpu" (default) or "gpu".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backend: Option<String>,
    /// "f64" (default) or "f32" (GPU only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub precision: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_iters: Option<usize>,
    /// Certify each converged state (default true): the table's `stability` column.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certify: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub escape: Option<u32>,
}

impl RunSettings {
    /// The `thinsheet run` arguments after `SCENE --out DIR`.
    pub fn args(&self) -> Vec<String> {
        let mut a = Vec::new();
        let mut flag = |k: &str, v: String| {
            a.push(k.to_string());
            a.push(v);
        };
        if let Some(m) = self.method {
            flag("--method", m.name().into());
        }
        if let Some(p) = self.preconditioner {
            flag("--preconditioner", p.name().into());
        }
        if let Some(b) = &self.backend {
            flag("--backend", b.clone());
        }
        if let Some(p) = &self.precision {
            flag("--precision", p.clone());
        }
        if let Some(n) = self.max_iters {
            flag("--max-iters", n.to_string());
        }
        if let Some(n) = self.escape {
            flag("--escape", n.to_string());
        }
        if self.certify == Some(false) {
            a.push("--no-certify".into());
        }
        a
    }
}

/// What the results table computes beyond each run's own analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisSettings {
    /// Rim values in this many evenly spaced sectors (skipping the buckled region): their
    /// mean and spread go into the table beside the paper's single 5π/6 sector.
    #[serde(default = "default_sectors")]
    pub sectors: usize,
}
fn default_sectors() -> usize {
    8
}
impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings { sectors: default_sectors() }
    }
}

/// One value of one parameter, as the study names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// As written in the study (`r_over_h`, `loading.deflection`).
    pub name: String,
    pub value: toml::Value,
    /// Scene fields set to the same value (the study's `also`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub also: Vec<String>,
}

/// One case: its parameters and the whole scene they make.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    pub index: usize,
    /// Directory name under OUT/cases/: the index and the parameters.
    pub dir: String,
    pub params: Vec<Param>,
    /// The case's scene as TOML (written to OUT/cases/DIR/scene.toml).
    pub scene: String,
}

/// A study file read, checked and expanded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Study {
    pub name: String,
    /// The study file, as given.
    pub file: String,
    /// The base scene, resolved against the study file's directory.
    pub scene_file: String,
    pub combine: Combine,
    /// Names of the varied parameters, in the study's order (the table's first columns).
    pub parameters: Vec<String>,
    pub run: RunSettings,
    pub analysis: AnalysisSettings,
    #[serde(default)]
    pub continuation: Continuation,
    pub cases: Vec<Case>,
}

impl Study {
    pub fn from_file(path: &Path) -> Result<Study, ConfigError> {
        let file = path.display().to_string();
        let err = |field: &str, rule: String| ConfigError { file: file.clone(), field: field.into(), rule };
        let text = std::fs::read_to_string(path).map_err(|e| err("(file)", format!("cannot be read: {e}")))?;
        let de = toml::Deserializer::new(&text);
        let spec: StudyFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            err(if field == "." { "(top level)" } else { &field }, e.into_inner().message().to_string())
        })?;
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&spec.scene);
        let base_text = std::fs::read_to_string(&base_path)
            .map_err(|e| err("scene", format!("{}: cannot be read: {e}", base_path.display())))?;
        let base_name = base_path.display().to_string();
        // The base scene must be valid on its own: its errors name its own file.
        let base_cfg = SceneConfig::from_toml(&base_text, &base_name)?;
        let base: toml::Table = base_text.parse().map_err(|e| err("scene", format!("{base_name}: {e}")))?;
        check_run(&spec.run, &err)?;
        // The same bound as a scene's [analysis] sectors: each case's run analyses with it.
        let k = spec.analysis.sectors;
        if !(1..=crate::config::MAX_SECTORS).contains(&k) {
            return Err(err("analysis.sectors", format!("must lie in 1..={} (got {k})", crate::config::MAX_SECTORS)));
        }
        if spec.vary.is_empty() {
            return Err(err("vary", "must name at least one parameter ([[vary]] field = ..., values = [...])".into()));
        }
        let radius = base_cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
        // One list per [[vary]]: its values, each the parameters it sets.
        let mut lists: Vec<Vec<Vec<Param>>> = Vec::new();
        let mut names: Vec<String> = Vec::new();
        for (i, v) in spec.vary.iter().enumerate() {
            let at = |f: &str| format!("vary[{i}].{f}");
            let fields: Vec<String> = match &v.field {
                Fields::One(f) => vec![f.clone()],
                Fields::Many(f) if f.is_empty() => return Err(err(&at("field"), "names no field".into())),
                Fields::Many(f) => f.clone(),
            };
            for f in &fields {
                if names.contains(f) {
                    return Err(err(&at("field"), format!("`{f}` is varied twice")));
                }
                names.push(f.clone());
            }
            let integer = lookup(&base, &scene_path(&fields[0])).is_some_and(|x| x.is_integer());
            let values = match (&v.values, &v.range) {
                (Some(_), Some(_)) => return Err(err(&at("values"), "give `values` or `range`, not both".into())),
                (None, None) => {
                    return Err(err(&at("values"), "missing: give `values = [...]` or `range = {...}`".into()))
                }
                (Some(list), None) => list.clone(),
                (None, Some(_)) if fields.len() > 1 => {
                    return Err(err(&at("range"), "a range sets one field; give `values` as arrays for several".into()))
                }
                (None, Some(r)) => range_values(r, integer).map_err(|rule| err(&at("range"), rule))?,
            };
            if values.is_empty() {
                return Err(err(&at("values"), "is empty: a parameter needs at least one value".into()));
            }
            // In a product a repeated value is a repeated case; a zip may repeat values.
            for (k, a) in values.iter().enumerate().filter(|_| spec.combine == Combine::Product) {
                if values[..k].contains(a) {
                    return Err(err(&at(&format!("values[{k}]")), format!("repeats the value {a}")));
                }
            }
            let mut list = Vec::with_capacity(values.len());
            for (k, value) in values.iter().enumerate() {
                let here = at(&format!("values[{k}]"));
                let parts: Vec<toml::Value> = match (fields.len(), value) {
                    (1, v) => vec![v.clone()],
                    (n, toml::Value::Array(a)) if a.len() == n => a.clone(),
                    (n, v) => {
                        return Err(err(&here, format!("must be an array of {n} values, one per field (got {v})")))
                    }
                };
                let group: Vec<Param> = fields
                    .iter()
                    .zip(parts)
                    .map(|(f, value)| Param { name: f.clone(), value, also: v.also.clone() })
                    .collect();
                // Each value alone on the base scene: a bad value is blamed on its own index.
                apply(&base, &group, radius)
                    .and_then(|t| validate_case(&t, &base_name))
                    .map_err(|rule| err(&here, format!("{}: {rule}", describe(&group))))?;
                list.push(group);
            }
            lists.push(list);
        }
        let combos = combine(&lists, spec.combine).map_err(|rule| err("combine", rule))?;
        let mut cases = Vec::with_capacity(combos.len());
        for (index, params) in combos.into_iter().enumerate() {
            let table = apply(&base, &params, radius).map_err(|rule| err("vary", rule))?;
            let scene = validate_case(&table, &base_name).map_err(|rule| {
                err("vary", format!("case {index} ({}) gives a scene that breaks a rule: {rule}", describe(&params)))
            })?;
            cases.push(Case { index, dir: case_dir(index, &params), params, scene });
        }
        let name = spec.name.clone().unwrap_or_else(|| {
            path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "study".into())
        });
        // The default output directory is sweeps/NAME: a name that is a path would put it
        // elsewhere ("../../x") or nowhere of its own ("").
        if name.trim().is_empty() || name == "." || name == ".." || name.contains(['/', '\\']) {
            return Err(err(
                "name",
                format!("must be a plain directory name, non-empty, without / or \\ (got {name:?})"),
            ));
        }
        Ok(Study {
            name,
            file,
            scene_file: base_name,
            combine: spec.combine,
            parameters: names,
            run: spec.run,
            analysis: spec.analysis,
            continuation: spec.continuation,
            cases,
        })
    }
}

impl Study {
    /// The case `index` continues from under continuation ([`Continuation::follows`]): the nearest
    /// earlier case whose parameters other than the first [[vary]]'s are all equal and, for
    /// a cone, whose lattice is the same (a flat sheet's state is interpolated onto another
    /// lattice of it; a cone's lattices share no material plane).
    pub fn neighbour(&self, index: usize) -> Option<&Case> {
        if !self.continuation.follows() {
            return None;
        }
        let first = self.parameters.first()?;
        let case = &self.cases[index];
        let others = |c: &Case| c.params.iter().filter(|p| p.name != *first).cloned().collect::<Vec<_>>();
        let lattice = |c: &Case| c.scene.parse::<toml::Table>().ok().and_then(|t| t.get("lattice").cloned());
        let flat =
            |c: &Case| crate::config::SceneConfig::from_toml(&c.scene, "case").is_ok_and(|s| s.lattice.kind.is_flat());
        let fits = |c: &Case| lattice(c) == lattice(case) || (flat(c) && flat(case));
        self.cases[..index].iter().rev().find(|c| others(c) == others(case) && fits(c))
    }
}

/// `field = value, ...` of a case, for messages and logs.
pub fn describe(params: &[Param]) -> String {
    params.iter().map(|p| format!("{} = {}", p.name, p.value)).collect::<Vec<_>>().join(", ")
}

fn check_run(run: &RunSettings, err: &dyn Fn(&str, String) -> ConfigError) -> Result<(), ConfigError> {
    if let Some(b) = &run.backend {
        if b != "cpu" && b != "gpu" {
            return Err(err("run.backend", format!("must be \"cpu\" or \"gpu\" (got \"{b}\")")));
        }
    }
    if let Some(p) = &run.precision {
        if p != "f32" && p != "f64" {
            return Err(err("run.precision", format!("must be \"f32\" or \"f64\" (got \"{p}\")")));
        }
    }
    // As `run` refuses it: the CPU backend computes in f64 whatever f32 asks.
    if run.precision.as_deref() == Some("f32") && run.backend.as_deref().unwrap_or("cpu") == "cpu" {
        return Err(err("run.precision", "\"f32\" is the GPU's precision: it needs backend = \"gpu\"".into()));
    }
    if run.max_iters == Some(0) {
        return Err(err("run.max_iters", "must be ≥ 1".into()));
    }
    if let (Some(m), Some(p)) = (run.method, run.preconditioner) {
        if !crate::config::solver_pair_ok(m, p) {
            return Err(err("run.preconditioner", format!("\"{}\" needs method lbfgs (got {})", p.name(), m.name())));
        }
    }
    Ok(())
}

/// The scene field a study parameter sets.
fn scene_path(name: &str) -> String {
    DERIVED.iter().find(|(d, _)| *d == name).map(|(_, f)| f.to_string()).unwrap_or_else(|| name.to_string())
}

fn lookup<'a>(t: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let mut parts = path.split('.');
    let mut cur = t.get(parts.next()?)?;
    for p in parts {
        cur = cur.as_table()?.get(p)?;
    }
    Some(cur)
}

fn range_values(r: &Range, integer: bool) -> Result<Vec<toml::Value>, String> {
    if !(r.from.is_finite() && r.to.is_finite()) {
        return Err("`from` and `to` must be finite".into());
    }
    if r.count == 0 || r.count > MAX_CASES {
        return Err(format!("`count` must lie in [1, {MAX_CASES}] (got {})", r.count));
    }
    if r.spacing == Spacing::Log && !(r.from > 0.0 && r.to > 0.0) {
        return Err(format!("spacing \"log\" needs `from` and `to` > 0 (got {} and {})", num(r.from), num(r.to)));
    }
    let t = |k: usize| if r.count == 1 { 0.0 } else { k as f64 / (r.count - 1) as f64 };
    let values: Vec<f64> = (0..r.count)
        .map(|k| match r.spacing {
            Spacing::Linear => r.from + (r.to - r.from) * t(k),
            Spacing::Log => (r.from.ln() + (r.to.ln() - r.from.ln()) * t(k)).exp(),
        })
        .collect();
    Ok(values
        .into_iter()
        .map(|v| if integer { toml::Value::Integer(v.round() as i64) } else { toml::Value::Float(tidy(v)) })
        .collect())
}

/// A range value with 12 significant digits: `433.00000000000006` would otherwise name a
/// directory and a table cell.
fn tidy(v: f64) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    format!("{v:.11e}").parse().unwrap_or(v)
}

fn combine(lists: &[Vec<Vec<Param>>], how: Combine) -> Result<Vec<Vec<Param>>, String> {
    match how {
        Combine::Zip => {
            let n = lists[0].len();
            if let Some((i, l)) = lists.iter().enumerate().find(|(_, l)| l.len() != n) {
                return Err(format!(
                    "\"zip\" needs lists of one length: vary[0] has {n} values, vary[{i}] has {}",
                    l.len()
                ));
            }
            Ok((0..n).map(|k| lists.iter().flat_map(|l| l[k].iter().cloned()).collect()).collect())
        }
        Combine::Product => {
            let total = lists.iter().try_fold(1usize, |a, l| a.checked_mul(l.len()).filter(|&n| n <= MAX_CASES));
            if total.is_none() {
                return Err(format!("the product of the lists has more than {MAX_CASES} cases"));
            }
            let mut out: Vec<Vec<Param>> = vec![Vec::new()];
            for l in lists {
                out = out
                    .into_iter()
                    .flat_map(|prefix| {
                        l.iter().map(move |group| {
                            let mut p = prefix.clone();
                            p.extend(group.iter().cloned());
                            p
                        })
                    })
                    .collect();
            }
            Ok(out)
        }
    }
}

/// The base scene with the parameters set. A parameter must name a table of the scene
/// schema that the base scene has, or that the schema allows (the final key may be new,
/// e.g. `loading.force` on a scene in deflection mode); the schema check is the scene's own
/// parser, run by [`validate_case`]. Derived parameters are set after the plain ones, in the
/// order of [`DERIVED`], so that `force_over_kappa` uses the case's own thickness.
fn apply(base: &toml::Table, params: &[Param], radius: f64) -> Result<toml::Table, String> {
    let mut t = base.clone();
    let is_derived = |p: &&Param| DERIVED.iter().any(|(d, _)| *d == p.name);
    for p in params.iter().filter(|p| !is_derived(p)) {
        for field in std::iter::once(&p.name).chain(&p.also) {
            set(&mut t, field, p.value.clone())?;
        }
    }
    for (name, target) in DERIVED {
        for p in params.iter().filter(|p| p.name == *name) {
            let v = p.value.as_float().or_else(|| p.value.as_integer().map(|i| i as f64));
            let v = match v {
                Some(v) if v.is_finite() && v > 0.0 => v,
                _ => return Err(format!("must be a number > 0 (got {})", p.value)),
            };
            let value = match *name {
                "r_over_h" => radius / v,
                _ => {
                    // force_over_kappa: F = v·κ/R with κ = Yh³/(12(1−ν²)) of the case.
                    let m = |k: &str| lookup(&t, &format!("material.{k}")).and_then(toml_number);
                    let (y, nu, h) = (m("young"), m("poisson"), m("thickness"));
                    match (y, nu, h) {
                        (Some(y), Some(nu), Some(h)) => v * crate::config::bending_rigidity(y, nu, h) / radius,
                        _ => return Err("needs material.young, poisson and thickness as numbers".into()),
                    }
                }
            };
            for field in std::iter::once(&target.to_string()).chain(&p.also) {
                set(&mut t, field, toml::Value::Float(value))?;
            }
        }
    }
    Ok(t)
}

fn toml_number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Set the dotted field `path` of the scene table.
fn set(t: &mut toml::Table, path: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|s| s.is_empty()) {
        return Err(format!("`{path}` is not a dotted field name (e.g. material.thickness)"));
    }
    let mut cur = t;
    for (k, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| {
            format!("`{}` is not a table of the scene, so `{path}` is not a field", parts[..=k].join("."))
        })?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// The case's scene text, parsed and validated as `thinsheet run` will.
fn validate_case(t: &toml::Table, base_name: &str) -> Result<String, String> {
    let text = toml::to_string(t).map_err(|e| format!("cannot be written as TOML: {e}"))?;
    SceneConfig::from_generated_toml(&text, base_name).map_err(|e| format!("field `{}`: {}", e.field, e.rule))?;
    Ok(text)
}

/// `003-r_over_h=866-deflection=0.1`: the index keeps the order, the parameters say what it is.
fn case_dir(index: usize, params: &[Param]) -> String {
    let mut s = format!("{index:03}");
    for p in params {
        let short = p.name.rsplit('.').next().unwrap_or(&p.name);
        let v = match &p.value {
            toml::Value::String(s) => s.clone(),
            v => v.to_string(),
        };
        s.push('-');
        s.push_str(short);
        s.push('=');
        s.extend(v.chars().map(|c| if c.is_ascii_alphanumeric() || "._+-".contains(c) { c } else { '_' }));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(text: &str) -> Result<Study, ConfigError> {
        study_of("dcone.toml", text)
    }

    fn study_of(config: &str, text: &str) -> Result<Study, ConfigError> {
        let dir = tempfile::tempdir().unwrap();
        let base = std::fs::read_to_string(format!("{}/configs/{config}", env!("CARGO_MANIFEST_DIR"))).unwrap();
        std::fs::write(dir.path().join("base.toml"), base).unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(&p, text).unwrap();
        Study::from_file(&p)
    }

    /// Continuation across lattices: a flat sheet's case continues from the case on the
    /// coarser lattice (its state is interpolated); a cone's does not (its lattices share no
    /// material plane), but it does along a parameter that keeps the lattice.
    #[test]
    fn continuation_crosses_lattices_of_flat_sheets_only() {
        let rings = "scene = \"base.toml\"\ncontinuation = \"previous\"\n[[vary]]\nfield = \"lattice.rings\"\nvalues = [10, 14]\n";
        let disk = study_of("dcone.toml", rings).unwrap();
        assert_eq!(disk.neighbour(1).map(|c| c.index), Some(0));
        let cone = study_of("ccone-small.toml", rings).unwrap();
        assert!(cone.neighbour(1).is_none(), "a cone's case continued across lattices");
        let cone = study_of(
            "ccone-small.toml",
            "scene = \"base.toml\"\ncontinuation = \"previous\"\n[[vary]]\nfield = \"material.thickness\"\nvalues = [0.002, 0.001]\n",
        )
        .unwrap();
        assert_eq!(cone.neighbour(1).map(|c| c.index), Some(0));
    }

    #[test]
    fn product_zip_ranges_and_derived_parameters() {
        let s = study(
            "scene = \"base.toml\"\n[[vary]]\nfield = \"r_over_h\"\nrange = { from = 33, to = 100, count = 3, spacing = \"log\" }\n\
             [[vary]]\nfield = \"loading.deflection\"\nvalues = [0.1, 0.15]\n",
        )
        .unwrap();
        assert_eq!(s.cases.len(), 6);
        let c = &s.cases[5];
        assert_eq!(c.dir, "005-r_over_h=100.0-deflection=0.15");
        let cfg = SceneConfig::from_toml(&c.scene, "case").unwrap();
        assert!((cfg.material.thickness - 0.01).abs() < 1e-15);
        assert_eq!(cfg.loading.deflection, Some(0.15));
        // the middle of a log range is the geometric mean
        let mid = s.cases[2].params[0].value.as_float().unwrap();
        assert!((mid - (33.0f64 * 100.0).sqrt()).abs() < 1e-9, "{mid}");
        let z = study(
            "scene = \"base.toml\"\ncombine = \"zip\"\n[[vary]]\nfield = \"material.thickness\"\nvalues = [0.03, 0.02]\n\
             [[vary]]\nfield = \"lattice.rings\"\nrange = { from = 10, to = 20, count = 2 }\n",
        )
        .unwrap();
        assert_eq!(z.cases.len(), 2);
        assert_eq!(SceneConfig::from_toml(&z.cases[1].scene, "c").unwrap().lattice.rings, 20);
    }

    #[test]
    fn several_fields_vary_together() {
        let s = study(
            "scene = \"base.toml\"\n[[vary]]\nfield = [\"r_over_h\", \"lattice.rings\"]\nvalues = [[33, 10], [100, 17]]\n\
             [[vary]]\nfield = \"initial.seed\"\nvalues = [1, 2]\n",
        )
        .unwrap();
        assert_eq!(s.cases.len(), 4);
        assert_eq!(s.parameters, ["r_over_h", "lattice.rings", "initial.seed"]);
        let cfg = SceneConfig::from_toml(&s.cases[3].scene, "c").unwrap();
        assert_eq!((cfg.lattice.rings, cfg.initial.seed), (17, 2));
        assert!((cfg.material.thickness - 0.01).abs() < 1e-15);
        let e = study("scene = \"base.toml\"\n[[vary]]\nfield = [\"r_over_h\", \"lattice.rings\"]\nvalues = [[33]]\n")
            .unwrap_err();
        assert_eq!(e.field, "vary[0].values[0]");
        assert!(e.rule.contains("array of 2 values"), "{e}");
    }

    #[test]
    fn bad_studies_name_the_field_and_the_rule() {
        let cases = [
            ("scene = \"base.toml\"\nvary = []\n", "vary", "at least one"),
            ("scene = \"base.toml\"\nfoo = 1\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33]\n", "foo", "unknown field"),
            ("scene = \"base.toml\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = []\n", "vary[0].values", "empty"),
            ("scene = \"base.toml\"\n[[vary]]\nfield = \"material.thick\"\nvalues = [0.1]\n", "vary[0].values[0]", "unknown field"),
            ("scene = \"base.toml\"\n[[vary]]\nfield = \"material.thickness\"\nvalues = [0.1, -1.0]\n", "vary[0].values[1]", "material.thickness"),
            ("scene = \"base.toml\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [0]\n", "vary[0].values[0]", "> 0"),
            ("scene = \"base.toml\"\n[[vary]]\nfield = \"r_over_h\"\nrange = { from = 0, to = 10, count = 3, spacing = \"log\" }\n", "vary[0].range", "log"),
            ("scene = \"nope.toml\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33]\n", "scene", "cannot be read"),
            ("scene = \"base.toml\"\ncombine = \"zip\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33, 34]\n[[vary]]\nfield = \"initial.seed\"\nvalues = [1]\n", "combine", "one length"),
            ("scene = \"base.toml\"\n[run]\nmethod = \"fire\"\npreconditioner = \"gauss-newton\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33]\n", "run.preconditioner", "lbfgs"),
            ("scene = \"base.toml\"\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33, 33]\n", "vary[0].values[1]", "repeats"),
        ];
        for (text, field, rule) in cases {
            let e = study(text).expect_err(text);
            assert_eq!(e.field, field, "{text}: {e}");
            assert!(e.rule.contains(rule), "{text}: {e}");
        }
        // A value of the wrong type is found in the case's generated text, whose line numbers
        // are not the study file's (it once said "line 24" of a 4-line file).
        let text = "scene = \"base.toml\"\n[[vary]]\nfield = \"material.thickness\"\nvalues = [\"abc\"]\n";
        let e = study(text).expect_err(text);
        assert_eq!(e.field, "vary[0].values[0]", "{e}");
        assert!(e.rule.contains("invalid type") && !e.rule.contains("line"), "{e}");
        // Each case's run analyses with the study's sectors: the scene's bound holds.
        let text = "scene = \"base.toml\"\n[analysis]\nsectors = 61\n[[vary]]\nfield = \"r_over_h\"\nvalues = [33]\n";
        let e = study(text).expect_err(text);
        assert_eq!(e.field, "analysis.sectors", "{e}");
        assert!(e.rule.contains("1..=60"), "{e}");
    }
}
