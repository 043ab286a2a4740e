//! How far the finest of three lattices is from the continuum: Richardson extrapolation with
//! the observed order of convergence, and Roache's grid convergence index (GCI) as the error
//! band of the finest value — the procedure of Celik et al., "Procedure for estimation and
//! reporting of uncertainty due to discretization in CFD applications", J. Fluids Eng. 130,
//! 078001 (2008), which allows unequal refinement ratios. It is only meaningful where the
//! three values are in the asymptotic range (changes shrinking geometrically, one sign);
//! where they are not, it says so instead of giving a number.

use serde::Serialize;

/// Roache's safety factor for a three-level study with an observed order.
pub const SAFETY: f64 = 1.25;

/// Below this observed order the changes shrink too slowly to extrapolate: with p → 0 the
/// extrapolated value runs off and the GCI grows without bound, so they would say more about
/// the formula than about the sheet (the lattice's own order is 1–2: measured on the R/h = 433
/// held check, the one-sector rim ratio converges with p = 2.0).
pub const MIN_ORDER: f64 = 0.5;

/// How an observable behaves over three levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Behaviour {
    /// Changes of one sign, shrinking: an order, an extrapolation and a GCI.
    Converging,
    /// Changes of one sign shrinking with an order below [`MIN_ORDER`]: not yet in the
    /// asymptotic range; no extrapolation.
    Slow,
    /// The changes alternate in sign: no order.
    Oscillating,
    /// The finer step moved the value as much as the coarser one or more: the lattices are not
    /// in the asymptotic range, and the finest level's error is at least its last change.
    NotShrinking,
    /// A value is missing (NaN) or the two finest agree exactly.
    Undetermined,
}

impl Behaviour {
    /// As the report's table writes it.
    pub fn label(self) -> &'static str {
        match self {
            Behaviour::Converging => "converging",
            Behaviour::Slow => "slow",
            Behaviour::Oscillating => "oscillating",
            Behaviour::NotShrinking => "not shrinking",
            Behaviour::Undetermined => "undetermined",
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Extrapolation {
    pub behaviour: Behaviour,
    /// Observed order p: the error falls as spacing^p (None unless converging).
    pub order: Option<f64>,
    /// The value at zero spacing, (r₂₁ᵖφ₁ − φ₂)/(r₂₁ᵖ − 1).
    pub extrapolated: Option<f64>,
    /// GCI of the finest level, relative: 1.25·|φ₁ − φ₂|/|φ₁| / (r₂₁ᵖ − 1).
    pub gci_fine: Option<f64>,
    /// The relative change between the two finest levels, |φ₁ − φ₂|/|φ₁| (a lower bound of
    /// the finest level's error where the changes do not shrink).
    pub last_change: f64,
}

/// The extrapolation of `phi` (finest first) at spacings `h` (finest first, increasing).
pub fn richardson(h: [f64; 3], phi: [f64; 3]) -> Extrapolation {
    let [h1, h2, h3] = h;
    let [p1, p2, p3] = phi;
    let last_change = ((p1 - p2) / p1).abs();
    let none = |behaviour| Extrapolation { behaviour, order: None, extrapolated: None, gci_fine: None, last_change };
    let (e21, e32) = (p2 - p1, p3 - p2);
    if !(h.iter().chain(&phi).all(|v| v.is_finite()) && h1 > 0.0 && h2 > h1 && h3 > h2) || e21 == 0.0 {
        return none(Behaviour::Undetermined);
    }
    let s = (e32 / e21).signum();
    if s < 0.0 {
        return none(Behaviour::Oscillating);
    }
    let ratio = (e32 / e21).abs();
    if ratio <= 1.0 {
        return none(Behaviour::NotShrinking);
    }
    let (r21, r32) = (h2 / h1, h3 / h2);
    // p = |ln|ε₃₂/ε₂₁| + q(p)| / ln r₂₁ with q(p) = ln((r₂₁ᵖ − s)/(r₃₂ᵖ − s)), by fixed point
    // (q = 0 for equal ratios); it settles in a few steps for ratios near √2.
    let mut p = ratio.ln() / r21.ln();
    for _ in 0..100 {
        let q = ((r21.powf(p) - s) / (r32.powf(p) - s)).ln();
        let next = (ratio.ln() + q).abs() / r21.ln();
        let done = (next - p).abs() <= 1e-12 * p.abs().max(1.0);
        p = next;
        if done || !p.is_finite() {
            break;
        }
    }
    if !p.is_finite() {
        return none(Behaviour::Undetermined);
    }
    if p < MIN_ORDER {
        return Extrapolation { order: Some(p), ..none(Behaviour::Slow) };
    }
    let rp = r21.powf(p);
    Extrapolation {
        behaviour: Behaviour::Converging,
        order: Some(p),
        extrapolated: Some((rp * p1 - p2) / (rp - 1.0)),
        gci_fine: Some(SAFETY * last_change / (rp - 1.0)),
        last_change,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_power_law_gives_back_its_order_and_limit_at_unequal_ratios() {
        // φ(h) = 2 + 3h², sampled at spacings 1, 1.41 and 2 (ratios 1.41 and 1.418).
        let h = [0.01, 0.0141, 0.02];
        let phi = h.map(|h| 2.0 + 3.0 * h * h);
        let e = richardson(h, phi);
        assert_eq!(e.behaviour, Behaviour::Converging);
        assert!((e.order.unwrap() - 2.0).abs() < 1e-9, "order {:?}", e.order);
        assert!((e.extrapolated.unwrap() - 2.0).abs() < 1e-12, "{:?}", e.extrapolated);
        // The GCI bounds the finest level's true error (3h² / φ₁) with Roache's margin.
        let err = (phi[0] - 2.0).abs() / phi[0];
        assert!((e.gci_fine.unwrap() - SAFETY * err).abs() < 1e-9 * err, "{:?} against {err}", e.gci_fine);
        // Decreasing values work the same (the sign of the changes does not matter).
        let down = richardson(h, h.map(|h| 2.0 - 0.5 * h.powf(1.3)));
        assert!((down.order.unwrap() - 1.3).abs() < 1e-9, "{down:?}");
    }

    #[test]
    fn changes_that_do_not_shrink_or_alternate_give_no_order() {
        let h = [1.0, 1.41, 2.0];
        // R/h = 866's one-sector rim ratio on 150, 206, 287 rings (README): +1.34%, then +1.42%.
        let e = richardson(h, [1.4548, 1.4345, 1.4156]);
        assert_eq!((e.behaviour, e.order, e.gci_fine), (Behaviour::NotShrinking, None, None));
        assert!((e.last_change - 0.0203 / 1.4548).abs() < 1e-12);
        assert_eq!(richardson(h, [1.0, 1.1, 1.05]).behaviour, Behaviour::Oscillating);
        // R/h = 866's back mean: +1.10%, then +1.05% — shrinking, but at p ≈ 0.1.
        let slow = richardson([0.004385, 0.006222, 0.008728], [1.4114, 1.3967, 1.3815]);
        assert_eq!((slow.behaviour, slow.extrapolated, slow.gci_fine), (Behaviour::Slow, None, None));
        assert!(slow.order.unwrap() < MIN_ORDER, "{slow:?}");
        assert_eq!(richardson(h, [1.0, f64::NAN, 1.05]).behaviour, Behaviour::Undetermined);
        assert_eq!(richardson(h, [1.0, 1.0, 1.05]).behaviour, Behaviour::Undetermined);
        assert_eq!(richardson([2.0, 1.41, 1.0], [1.0, 1.1, 1.15]).behaviour, Behaviour::Undetermined);
    }
}
