//! Holding the effective deflection (`loading.hold = "effective"`, issue 13's wall cushion).
//!
//! The r⁻⁸ wall keeps the sheet about a radial spacing below the ring line, so the centre
//! held at εR above the ring stands εR + (cushion) above where the ring supports it. The
//! support is measured as the height of the ring's reaction (the wall-force-weighted mean
//! height, [`reaction_height`]), which moves smoothly with the state. The
//! cushion is set by the wall and the contact force, so it is known only after a
//! relaxation: the run relaxes in passes, and between passes moves the held centre by the
//! measured miss (a secant step once two passes are known), with a cone-shaped shift of the
//! whole state so that the next pass starts beside its minimum.

use crate::scene::Scene;
use serde::{Deserialize, Serialize};

/// The held centre's height may miss the effective target by this fraction of it (the
/// reaction height is smooth in the state, so the secant meets it in a pass or two more).
pub const HOLD_TOLERANCE: f64 = 1e-4;

/// Relaxations per run at most; measured, three or four meet the tolerance.
pub const MAX_PASSES: usize = 6;

/// One relaxation of a held-effective run: where the centre was held and where that put it
/// above the contact line (both ÷R), and the pass's iterations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DeflectionPass {
    pub nominal: f64,
    /// None when the scene has no ring.
    pub effective: Option<f64>,
    pub iterations: u64,
}

/// summary.json's account of a held-effective run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeflectionHoldReport {
    /// The effective deflection asked for (`loading.deflection`).
    pub target: f64,
    /// Whether the last pass met it within `tolerance` (relative).
    pub met: bool,
    pub tolerance: f64,
    pub passes: Vec<DeflectionPass>,
}

/// What to do after a converged pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NextPass {
    /// The last pass holds the target: the run ends here.
    Held,
    /// Relax again with the centre at this height (÷R).
    MoveTo(f64),
    /// The target cannot be held: the sheet does not touch the ring, or the passes are spent.
    GiveUp,
}

/// The next centre height from the passes so far (the last one just converged).
pub fn next_pass(passes: &[DeflectionPass], target: f64) -> NextPass {
    let Some(last) = passes.last() else {
        return NextPass::GiveUp;
    };
    let Some(eff) = last.effective else {
        return NextPass::GiveUp;
    };
    let miss = target - eff;
    if miss.abs() <= HOLD_TOLERANCE * target {
        return NextPass::Held;
    }
    if passes.len() >= MAX_PASSES {
        return NextPass::GiveUp;
    }
    // The effective deflection follows the nominal one nearly one to one (the cushion
    // changes only with the contact force, as its ninth root): a unit step first, then the
    // secant through the last two passes where it is in that range.
    let slope = match passes.len().checked_sub(2).map(|k| passes[k]) {
        Some(DeflectionPass { nominal, effective: Some(e), .. }) if nominal != last.nominal => {
            let s = (eff - e) / (last.nominal - nominal);
            if (0.5..=2.0).contains(&s) {
                s
            } else {
                1.0
            }
        }
        _ => 1.0,
    };
    NextPass::MoveTo(last.nominal + miss / slope)
}

/// The height of the ring's reaction: the mean height of the sheet's points weighted by the
/// r⁻⁸ wall's force on each, ∝ d⁻⁹ (d the distance from the ring line). Unlike the bins'
/// closest approaches it is a smooth function of the state. None when no point is near.
pub fn reaction_height(x: &[f64], rim: f64) -> Option<f64> {
    let d = |p: &[f64]| ((p[0] * p[0] + p[1] * p[1]).sqrt() - rim).hypot(p[2]);
    let dmin = x.chunks(3).map(d).fold(f64::INFINITY, f64::min);
    // Weights relative to the closest point's, so that d⁻⁹ cannot overflow.
    let (mut sw, mut swz) = (0.0, 0.0);
    for p in x.chunks(3) {
        let w = (dmin / d(p)).powi(9);
        sw += w;
        swz += w * p[2];
    }
    (dmin.is_finite() && dmin > 0.0 && sw > 0.0).then(|| swz / sw)
}

/// The centre's height above the [`reaction_height`] of state `x`, ÷R: the effective
/// deflection that `loading.hold = "effective"` holds (rim.json's `reaction_deflection`).
/// None when the scene has no ring.
pub fn reaction_deflection(scene: &Scene, x: &[f64]) -> Option<f64> {
    let rim = scene.config.container.as_ref()?.radius;
    Some((x[3 * scene.model.center + 2] - reaction_height(x, rim)?) / rim)
}

/// Moves the centre of state `x` (whole sheet, x y z per point) up by `dz`, with the cone's
/// generators through the fixed ring: each point rises by dz(1 − ρ/R), ρ its distance from
/// the axis, so the ring line stays where it is and the sheet outside the ring keeps its
/// slope's continuation.
pub fn shift_centre(x: &mut [f64], dz: f64, rim: f64) {
    for p in x.chunks_mut(3) {
        let rho = p[0].hypot(p[1]);
        p[2] += dz * (1.0 - rho / rim);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pass(nominal: f64, effective: f64) -> DeflectionPass {
        DeflectionPass { nominal, effective: Some(effective), iterations: 10 }
    }

    #[test]
    fn a_pass_that_misses_moves_the_centre_by_the_miss_then_by_the_secant() {
        // Cushion 0.02: the first pass at the target nominal 0.1 stands at 0.12.
        let first = [pass(0.1, 0.12)];
        let NextPass::MoveTo(z) = next_pass(&first, 0.1) else { panic!("a miss of 20% must move the centre") };
        assert!((z - 0.08).abs() < 1e-15, "{z}");
        // The second stands at 0.1012 (the cushion grew with the force): the secant slope is
        // (0.12 − 0.1012)/(0.1 − 0.08) = 0.94.
        let NextPass::MoveTo(z) = next_pass(&[first[0], pass(0.08, 0.1012)], 0.1) else {
            panic!("a miss of 1.2% must move the centre");
        };
        assert!((z - (0.08 - 0.0012 / 0.94)).abs() < 1e-12, "{z}");
        // Within the tolerance it holds; just outside it, it moves again.
        let within = 0.1 * (1.0 + 0.5 * HOLD_TOLERANCE);
        assert_eq!(next_pass(&[first[0], pass(0.08, within)], 0.1), NextPass::Held);
        let outside = 0.1 * (1.0 + 2.0 * HOLD_TOLERANCE);
        assert!(matches!(next_pass(&[first[0], pass(0.08, outside)], 0.1), NextPass::MoveTo(_)));
    }

    #[test]
    fn no_contact_or_spent_passes_give_up_and_a_wild_secant_is_not_trusted() {
        let none = DeflectionPass { nominal: 0.1, effective: None, iterations: 3 };
        assert_eq!(next_pass(&[none], 0.1), NextPass::GiveUp);
        assert_eq!(next_pass(&[], 0.1), NextPass::GiveUp);
        let spent: Vec<_> = (0..MAX_PASSES).map(|k| pass(0.1 - 0.001 * k as f64, 0.12)).collect();
        assert_eq!(next_pass(&spent, 0.1), NextPass::GiveUp);
        // A slope of 10 (bin noise between passes) falls back to the unit step.
        let NextPass::MoveTo(z) = next_pass(&[pass(0.1, 0.12), pass(0.099, 0.11)], 0.1) else { panic!("must move") };
        assert!((z - 0.089).abs() < 1e-15, "{z}");
    }

    #[test]
    fn the_shift_keeps_the_ring_line_and_raises_the_centre() {
        let mut x = vec![0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 2.0, -0.1];
        shift_centre(&mut x, 0.05, 1.0);
        let want = [0.0, 0.0, 0.15, 1.0, 0.0, 0.0, 0.0, 2.0, -0.15];
        assert!(x.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-15), "{x:?}");
    }
}
