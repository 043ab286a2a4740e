//! Continuation across a symmetry-restoring bifurcation (`continuation = "branch"`).
//!
//! On the paper lattice the whole sheet's one-fold minimum has its fold tilted off the
//! lattice's mirror line by 13.1°, 9.4° and 4.3° at R/h = 433, 866 and 1732, and on the line
//! from R/h ≈ 2150 on (README, "Iterations against thickness": a pitchfork in thickness).
//! A case started from its tilted neighbour past that point has to turn the fold back onto
//! the line, a soft mode that Newton crawls along (60 iterations at R/h = 3464 against 25
//! from the symmetrized state, to the same minimum). So where the tilt of the two cases
//! before — the mirror asymmetry of their states — extrapolates to zero by this case, the
//! case starts from the symmetric part of its neighbour's state.
//!
//! The prediction is the pitchfork's normal form: the squared tilt a² falls linearly to
//! zero at the bifurcation, so a secant of a² through the two cases before, in the
//! logarithm of the first [[vary]] parameter (thickness or R/h: the same line either way;
//! a study steps it geometrically), says whether this case lies past it. On the paper
//! lattice's chain (asymmetry 0.25, 0.19, 0.091 R at R/h 433, 866, 1732) it gives a² =
//! 0.0105 at 1732, where 0.0083 was measured, and −0.020 at 3464; a secant of a itself
//! gives 0.13 and −0.009. On fig. 3's ladder (asymmetry 0.191 and 0.133 R at R/h 870 and
//! 1379, on the line at 2186) a² gives −0.0010 at 2186, a itself +0.075: there only the
//! square sees the pitchfork (measured: 49 iterations at 2186 against 167).
//!
//! It can be wrong both ways: the measured tilt ends more abruptly than a square root
//! (about 4° from R/h 1732 to 2000, gone at 2186). Too late costs what plain continuation
//! costs; too early starts on the symmetric saddle, which Newton leaves along its negative
//! mode to the tilted minimum (1732 from 866's minimum symmetrized: 46 iterations against
//! 32, the same minimum). Either way the decision and its numbers are written to the case's
//! `branch.json` and the table's `start_symmetrized` column.

use super::spec::{Case, Study};
use serde::Serialize;
use std::path::Path;

/// The case's record of the decision.
pub const BRANCH_FILE: &str = "branch.json";

/// A state counts as symmetric already below this asymmetry (in rim radii): a symmetric
/// minimum turned rigidly by its zero mode shows ~10⁻⁵, a tilted fold 0.05 or more.
const SYMMETRIC_ALREADY: f64 = 1e-3;

#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Decision {
    /// Start from the symmetric part of the neighbour's state.
    pub symmetrized: bool,
    /// Why (or why not), in words.
    pub why: String,
    /// The two cases before this one, oldest first, and the continuation parameter's values
    /// there and here.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub from: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameter: Option<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub values: Vec<f64>,
    /// max over points |x − mirror image| / R of the two states, and the secant of its
    /// square here (< 0: the tilt is gone).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub asymmetry: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted_square: Option<f64>,
}

impl Decision {
    /// No prediction: the neighbour's state as it is, and why.
    fn plain(why: impl Into<String>) -> Decision {
        Decision { why: why.into(), ..Default::default() }
    }
}

/// The secant of a² through (ln p₀, a₀²) and (ln p₁, a₁²), at ln p₂; None unless every p
/// is a finite number > 0 and p₀ ≠ p₁.
pub fn extrapolate_square(p: [f64; 3], a: [f64; 2]) -> Option<f64> {
    if !p.iter().all(|v| v.is_finite() && *v > 0.0) || p[0] == p[1] {
        return None;
    }
    let (l0, l1, l2) = (p[0].ln(), p[1].ln(), p[2].ln());
    let (s0, s1) = (a[0] * a[0], a[1] * a[1]);
    Some(s1 + (s1 - s0) * (l2 - l1) / (l1 - l0))
}

/// Symmetrize when the neighbour is tilted, the tilt shrank from the case before, and the
/// secant of its square reaches zero by this case.
pub fn restores_symmetry(a: [f64; 2], predicted_square: f64) -> bool {
    a[1] > SYMMETRIC_ALREADY && a[1] < a[0] && predicted_square <= 0.0
}

/// The decision for `case`, whose neighbour (the state it continues from) is `prev`; the
/// case before that is the neighbour's own neighbour. Only converged minima are used.
pub fn decide(study: &Study, out: &Path, case: &Case, prev: &Case) -> Decision {
    let Some(before) = study.neighbour(prev.index) else {
        return Decision::plain("one case before this one: the tilt's trend needs two");
    };
    let minimum = |c: &Case| {
        let dir = super::sweep::case_path(out, c);
        (super::sweep::case_state(&dir).0 == super::sweep::CaseState::Converged && dir.join("state.vtu").exists())
            .then(|| dir.join("state.vtu"))
    };
    let (Some(s0), Some(s1)) = (minimum(before), minimum(prev)) else {
        return Decision::plain("the two cases before this one are not both certified minima with a state");
    };
    let value = |c: &Case| c.params.first().and_then(|p| p.value.as_float().or(p.value.as_integer().map(|i| i as f64)));
    let (Some(p0), Some(p1), Some(p2)) = (value(before), value(prev), value(case)) else {
        return Decision::plain("the continuation parameter (the first [[vary]]) is not a number");
    };
    let scene = match crate::config::SceneConfig::from_toml(&case.scene, &case.dir)
        .map_err(|e| e.to_string())
        .and_then(|c| crate::scene::Scene::build(&c).map_err(|e| e.in_file(&case.dir).to_string()))
    {
        Ok(s) => s,
        Err(e) => return Decision::plain(format!("the case's scene does not build: {e}")),
    };
    let Some(mirror) = scene.mirror() else {
        return Decision::plain("the scene has no mirror to restore (a reduction, or no ring)");
    };
    let radius = scene.config.container.as_ref().map_or(1.0, |c| c.radius);
    let tilt = |p: &Path| -> Result<f64, String> {
        let s = crate::io::state::read_start(p, &scene.lattice)?;
        Ok(2.0 * mirror.asymmetry(&s.x) / radius)
    };
    let (a0, a1) = match (tilt(&s0), tilt(&s1)) {
        (Ok(a0), Ok(a1)) => (a0, a1),
        (Err(e), _) | (_, Err(e)) => return Decision::plain(format!("a state cannot be read: {e}")),
    };
    let Some(predicted) = extrapolate_square([p0, p1, p2], [a0, a1]) else {
        return Decision::plain("the continuation parameter is not > 0 and different in the two cases before");
    };
    let symmetrized = restores_symmetry([a0, a1], predicted);
    let why = if a1 <= SYMMETRIC_ALREADY {
        "the neighbour is symmetric already".to_string()
    } else if symmetrized {
        "the tilt extrapolates to zero by this case: the symmetric branch".to_string()
    } else {
        "the tilt persists: the neighbour's branch".to_string()
    };
    Decision {
        symmetrized,
        why,
        from: vec![before.dir.clone(), prev.dir.clone()],
        parameter: case.params.first().map(|p| p.name.clone()),
        values: vec![p0, p1, p2],
        asymmetry: vec![a0, a1],
        predicted_square: Some(predicted),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper lattice's chain (README's pitchfork table: asymmetry 0.25, 0.19, 0.091 R at
    /// R/h 433, 866, 1732): 1732 keeps the tilt (a² = 0.0097 predicted, 0.0083 measured),
    /// 3464 is predicted symmetric — and the same in thickness instead of R/h. Fig. 3's
    /// ladder (factor 1.585 a step), its fold azimuths in rad standing in for the
    /// asymmetry (0.206, 0.163, 0.111 at R/h 549, 870, 1379): 1379 tilted, 2186 symmetric.
    #[test]
    fn the_paper_chains_restore_symmetry_past_the_pitchfork_only() {
        let at_1732 = extrapolate_square([433.0, 866.0, 1732.0], [0.25, 0.19]).unwrap();
        assert!((at_1732 - (2.0 * 0.0361 - 0.0625)).abs() < 1e-12, "{at_1732}");
        assert!(!restores_symmetry([0.25, 0.19], at_1732));
        let at_3464 = extrapolate_square([866.0, 1732.0, 3464.0], [0.19, 0.091]).unwrap();
        assert!(at_3464 < 0.0 && restores_symmetry([0.19, 0.091], at_3464), "{at_3464}");
        let in_h = extrapolate_square([1.0 / 866.0, 1.0 / 1732.0, 1.0 / 3464.0], [0.19, 0.091]).unwrap();
        assert!((in_h - at_3464).abs() < 1e-12);
        let ladder = |a: [f64; 2]| extrapolate_square([870.1, 1379.0, 2185.6], a).unwrap();
        assert!(restores_symmetry([0.163, 0.111], ladder([0.163, 0.111])));
        assert!(!restores_symmetry([0.206, 0.163], ladder([0.206, 0.163])));
    }

    /// A tilt that grows, or a state already symmetric, keeps the neighbour's start; no
    /// prediction without two distinct positive parameter values.
    #[test]
    fn only_a_shrinking_tilt_is_restored() {
        assert!(!restores_symmetry([0.05, 0.1], -1.0));
        assert!(!restores_symmetry([0.1, 1e-5], -1.0));
        assert!(extrapolate_square([1.0, 1.0, 2.0], [0.1, 0.05]).is_none());
        assert!(extrapolate_square([-1.0, 1.0, 2.0], [0.1, 0.05]).is_none());
    }
}
