//! The classical inextensible d-cone (Cerda & Mahadevan, PRL 80, 2358 (1998)), in the limit
//! of small deflection ε: the angular width of the region where the sheet lifts off the ring,
//! against which the relaxed sheets' buckled regions are compared (`thinsheet figures`).
//!
//! The sheet is a cone r·(cos θ, sin θ, ψ(θ)) − (0, 0, εR) with ψ = ε where it rests on
//! the ring. Its bending energy is ∝ ∮ (ψ + ψ″)² dθ (the geodesic curvature of the director
//! curve), and inextensibility keeps the director curve's length 2π: ∮ (ψ′² − ψ²) dθ = 0 to
//! second order. Minimizing with a multiplier gives (∂² + 1)(∂² + n²)ψ = 0 on the lifted
//! region |θ| < θ₁, so ψ = A cos θ + C cos nθ there; ψ, ψ′ and ψ″ continuous at θ₁ (ψ″ = 0
//! on the ring) give n tan θ₁ = tan nθ₁, A = n²ε/((n²−1) cos θ₁), C = −ε/((n²−1) cos nθ₁);
//! inextensibility fixes n. The solution does not depend on ε: n ≈ 3.81, 2θ₁ ≈ 139°.

/// The solution: n and the half-width θ₁ of the lifted region (rad).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct InextensibleDcone {
    pub n: f64,
    pub theta1: f64,
}

impl InextensibleDcone {
    /// Angular width of the region off the ring, 2θ₁ (rad).
    pub fn lifted_width(&self) -> f64 {
        2.0 * self.theta1
    }

    /// ψ(θ)/ε: the generator slope over the ring's, 1 on the ring, > 1 where it lifts off.
    pub fn slope(&self, theta: f64) -> f64 {
        let t = theta.rem_euclid(std::f64::consts::TAU);
        let t = if t > std::f64::consts::PI { t - std::f64::consts::TAU } else { t };
        if t.abs() >= self.theta1 {
            return 1.0;
        }
        let (a, c) = coefficients(self.n, self.theta1);
        a * t.cos() + c * (self.n * t).cos()
    }
}

impl InextensibleDcone {
    /// Height of the sheet above the ring at angle θ from the lifted region's centre, ÷R:
    /// ε(ψ/ε − 1) at r = R, the gap a relaxed sheet's lift-off profile is compared with.
    pub fn lift(&self, theta: f64, eps: f64) -> f64 {
        eps * (self.slope(theta) - 1.0)
    }

    /// Angular width of the part of the lifted region that stands more than `gap`·εR above
    /// the ring: what a contact rule with that height threshold would call lifted. 2θ₁ at
    /// `gap` ≤ 0, shrinking to 0 at the lift's top (ψ/ε decreases from θ = 0 to θ₁).
    pub fn width_above(&self, gap: f64) -> f64 {
        let top = self.slope(0.0) - 1.0;
        if gap <= 0.0 {
            return self.lifted_width();
        }
        if gap >= top {
            return 0.0;
        }
        2.0 * bisect(|t| self.slope(t) - 1.0 - gap, 0.0, self.theta1 * (1.0 - 1e-12)).unwrap_or(0.0)
    }
}

fn coefficients(n: f64, t1: f64) -> (f64, f64) {
    let k = n * n - 1.0;
    (n * n / (k * t1.cos()), -1.0 / (k * (n * t1).cos()))
}

/// Bisection of a sign change of `f` in [a, b].
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> Option<f64> {
    let (mut fa, fb) = (f(a), f(b));
    if !(fa * fb < 0.0) {
        return None;
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let fm = f(m);
        if fa * fm <= 0.0 {
            b = m;
        } else {
            a = m;
            fa = fm;
        }
    }
    Some(0.5 * (a + b))
}

/// θ₁(n): the root of n tan θ − tan nθ with nθ in (π, 3π/2) and θ < π/2 — the branch on
/// which ψ has one maximum in the lifted region.
fn theta1(n: f64) -> Option<f64> {
    use std::f64::consts::PI;
    let lo = PI / n + 1e-12;
    let hi = (1.5 * PI / n).min(0.5 * PI) - 1e-12;
    bisect(|t| n * t.tan() - (n * t).tan(), lo, hi)
}

/// ∮ (ψ′² − ψ²) dθ / ε² for the solution of given n (Simpson's rule on the lifted region).
fn excess_length(n: f64) -> Option<f64> {
    let t1 = theta1(n)?;
    let (a, c) = coefficients(n, t1);
    let f = |t: f64| {
        let psi = a * t.cos() + c * (n * t).cos();
        let dpsi = -a * t.sin() - n * c * (n * t).sin();
        dpsi * dpsi - psi * psi
    };
    let m = 4000;
    let h = 2.0 * t1 / m as f64;
    let mut s = f(-t1) + f(t1);
    for k in 1..m {
        s += f(-t1 + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    Some(s * h / 3.0 - (std::f64::consts::TAU - 2.0 * t1))
}

/// The inextensible d-cone: n from inextensibility, θ₁ from the matching condition.
/// A constant of the theory, solved once per process (every rim report compares with it).
pub fn solve() -> InextensibleDcone {
    static SOLUTION: std::sync::OnceLock<InextensibleDcone> = std::sync::OnceLock::new();
    *SOLUTION.get_or_init(|| {
        // excess_length changes sign once between n = 3.6 and 4 (checked by the tests).
        let n = bisect(|n| excess_length(n).unwrap_or(f64::NAN), 3.6, 4.0).expect("the d-cone root lies in [3.6, 4]");
        InextensibleDcone { n, theta1: theta1(n).expect("θ₁ exists for the root n") }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_classical_lifted_region_is_139_degrees() {
        let s = solve();
        // Cerda & Mahadevan (1998): the sheet leaves the ring over about 139°, n ≈ 3.8.
        assert!((s.lifted_width().to_degrees() - 138.9).abs() < 0.3, "{s:?}: {}°", s.lifted_width().to_degrees());
        assert!((s.n - 3.81).abs() < 0.02, "{s:?}");
        // The conditions it was solved from hold.
        assert!((s.n * s.theta1.tan() - (s.n * s.theta1).tan()).abs() < 1e-8);
        assert!(excess_length(s.n).unwrap().abs() < 1e-8);
        // ψ is continuous at θ₁ (= ε) and lifts the sheet off the ring inside.
        assert!((s.slope(s.theta1 - 1e-9) - 1.0).abs() < 1e-6);
        assert!(s.slope(0.0) > 1.0 && s.slope(3.0) == 1.0);
    }

    #[test]
    fn the_width_above_a_gap_shrinks_from_the_whole_region_to_nothing() {
        let s = solve();
        assert_eq!(s.width_above(0.0), s.lifted_width());
        assert_eq!(s.width_above(s.slope(0.0)), 0.0);
        // At the threshold's own edge the lift is the threshold, and the width decreases.
        let mut last = s.lifted_width();
        for g in [0.01, 0.05, 0.1, 0.5, 1.0, 2.0] {
            let w = s.width_above(g);
            assert!(w < last, "width above {g}: {w} not below {last}");
            assert!((s.lift(0.5 * w, 0.1) - 0.1 * g).abs() < 1e-9, "lift at the edge for {g}");
            last = w;
        }
        // Independent numbers (the closed form summed on a fine grid): 109.7° above 0.1 εR.
        assert!((s.width_above(0.1).to_degrees() - 109.7).abs() < 0.2, "{}", s.width_above(0.1).to_degrees());
    }
}
