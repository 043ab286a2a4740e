//! Kelvin (Thomson) functions `ber`, `bei`, `ker`, `kei` of order zero and their first
//! derivatives, for real argument `x > 0`, plus exponentially scaled forms for large `x`.
//!
//! Conventions (Abramowitz & Stegun §9.9, DLMF §10.61), with `w = x·e^{iπ/4}`:
//!
//! ```text
//!   ber x + i bei x = J0(x e^{3πi/4}) = I0(w)
//!   ker x + i kei x = K0(w)
//! ```
//!
//! e.g. ber 1 = 0.98438178…, bei 1 = 0.24956604…, ker 1 = 0.28670621…, kei 1 = −0.49499464….
//! Both complex combinations `f = ber + i bei` and `g = ker + i kei` satisfy the Kelvin
//! equation `f'' + f'/x = i f`, which [`KelvinPair::second_derivatives`] uses.
//!
//! # Algorithms and accuracy
//!
//! The complex pairs are evaluated together (one evaluation gives value and derivative of both
//! the real and the imaginary part):
//!
//! * `I0(w)` (ber, bei): the power series `Σ (i x²/4)^k / (k!)²` for `x ≤ 18`. Its terms grow
//!   like `I0(x) ~ e^x` while the sum is `~ e^{x/√2}`, so it loses `~ 0.29·x/ln 10` digits
//!   (2.3 digits at `x = 18`). Above that, the Hankel asymptotic expansion (DLMF 10.40.5) with
//!   the exponentially small second exponential kept: `I0(w) ≈ e^w/√(2πw) Σ (−1)^k a_k(0)/w^k
//!   + (i/π)·K0(w)` (A&S 9.10.1–2, where that term is written `−kei x/π`, `+ker x/π`). The
//!   correction is `e^{−√2 x}` relative, i.e. 9e-12 at `x = 18`, so it must be kept there.
//!   The truncation error of the divergent series at its smallest term is `~ e^{−2x}`.
//! * `K0(w)` (ker, kei): the power series `−(ln(w/2)+γ) I0(w) + Σ H_k (w²/4)^k/(k!)²` only for
//!   `x ≤ 2`: its terms are `~ e^x` while the sum is `~ e^{−x/√2}`, so the cancellation costs
//!   `~ 1.7·x/ln 10` digits. The large-`x` expansion `K0(w) ~ √(π/2w) e^{−w} Σ a_k(0)/w^k`
//!   has a smallest term `~ e^{−2x}`, which is only ~2e-10 at `x = 10` and reaches 1e-16 near
//!   `x ≈ 18`; it is used for `x ≥ 18`. In between (and this is the reason the two expansions
//!   alone cannot give 1e-12) the integral `K0(w) = ∫_0^∞ e^{−w cosh t} dt` (DLMF 10.32.9,
//!   valid for `Re w > 0`) is evaluated by the trapezoidal rule, which converges
//!   exponentially for this analytic, doubly-exponentially decaying integrand (error
//!   `~ e^{−2πd/Δt}` with strip half-width `d = π/4`).
//!
//! Measured against mpmath (30 digits) on a 715-point logarithmic grid of `0.01 ≤ x ≤ 50`
//! and on the tables of `tests/kelvin.rs`: the error of each complex pair, relative to its
//! modulus `|ber + i bei|`, `|ker + i kei|` (and likewise for the derivative pair), stays
//! below 1e-14 (worst 8e-15). Note that each of ber, bei, … has infinitely many zeros, so a *componentwise*
//! relative error is meaningless next to a zero; the modulus is the natural envelope.
//!
//! # Scaled forms
//!
//! ber, bei grow like `e^{x/√2}/√(2πx)` and ker, kei decay like `e^{−x/√2}·√(π/2x)`, so the
//! unscaled values overflow (underflow) beyond `x ≈ 1000`. [`ber_bei_scaled`] returns the
//! values *and derivatives* multiplied by `e^{−x/√2}`, [`ker_kei_scaled`] multiplied by
//! `e^{+x/√2}`; these stay `O(x^{−1/2})` and are accurate for `x` up to `1e4` and beyond
//! (the phase `x/√2` is computed in f64, so the absolute phase error grows like `1e-16·x`).

use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_4, PI};
use std::ops::{Add, Mul, Neg, Sub};

/// Euler–Mascheroni constant γ.
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

/// At or below this, ber/bei use the power series; above, the asymptotic expansion.
/// (Measured vs mpmath: series error 6e-15 at x = 18 and growing like e^{0.29x}, 3e-11 at
/// x = 50; asymptotic error ≤ 3e-15 for x ≥ 16.)
const I0_SERIES_MAX: f64 = 18.0;
/// At or below this, ker/kei use the power series (error 1e-15 at x = 2, 1e-13 at x = 4.6).
const K0_SERIES_MAX: f64 = 2.0;
/// At or above this, ker/kei use the asymptotic expansion (error ≤ 2e-15 for x ≥ 16, but
/// 2e-10 at x = 10); between the two, the trapezoidal integral (error ≤ 2e-15 on
/// 0.05 ≤ x ≤ 22, then growing as |w| approaches the aliasing frequency 2π/step).
const K0_ASYMPTOTIC_MIN: f64 = 18.0;
/// Trapezoidal step for the K0 integral (error ~ exp(−π²/(2·step)) ≈ 1e-21 nominally).
const K0_TRAPEZOID_STEP: f64 = 0.1;

// ---------------------------------------------------------------------------------------------
// A minimal complex number (the crate has no complex-number dependency).
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
struct C64 {
    re: f64,
    im: f64,
}

impl C64 {
    const ZERO: C64 = C64 { re: 0.0, im: 0.0 };
    const ONE: C64 = C64 { re: 1.0, im: 0.0 };
    const I: C64 = C64 { re: 0.0, im: 1.0 };

    const fn new(re: f64, im: f64) -> C64 {
        C64 { re, im }
    }
    /// `e^{iθ}`.
    fn cis(theta: f64) -> C64 {
        let (s, c) = theta.sin_cos();
        C64::new(c, s)
    }
    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    fn scale(self, s: f64) -> C64 {
        C64::new(self.re * s, self.im * s)
    }
}

impl Add for C64 {
    type Output = C64;
    fn add(self, o: C64) -> C64 {
        C64::new(self.re + o.re, self.im + o.im)
    }
}
impl Sub for C64 {
    type Output = C64;
    fn sub(self, o: C64) -> C64 {
        C64::new(self.re - o.re, self.im - o.im)
    }
}
impl Mul for C64 {
    type Output = C64;
    fn mul(self, o: C64) -> C64 {
        C64::new(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)
    }
}
impl Neg for C64 {
    type Output = C64;
    fn neg(self) -> C64 {
        C64::new(-self.re, -self.im)
    }
}

// ---------------------------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------------------------

/// Values and first derivatives (d/dx) of a Kelvin pair at one argument `x`.
///
/// For the first kind ([`ber_bei`], [`ber_bei_scaled`]) `re = ber`, `im = bei`; for the
/// second kind ([`ker_kei`], [`ker_kei_scaled`]) `re = ker`, `im = kei`. The `_p` fields are
/// the derivatives. In the scaled variants *every* field is multiplied by the same factor
/// (`e^{∓x/√2}`): `re_p` is `ber'(x)·e^{−x/√2}`, not the derivative of the scaled function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KelvinPair {
    /// `ber x` or `ker x` (times the scale factor, if scaled).
    pub re: f64,
    /// `bei x` or `kei x` (times the scale factor, if scaled).
    pub im: f64,
    /// `ber' x` or `ker' x` (times the scale factor, if scaled).
    pub re_p: f64,
    /// `bei' x` or `kei' x` (times the scale factor, if scaled).
    pub im_p: f64,
}

impl KelvinPair {
    fn from_complex(value: C64, deriv: C64) -> KelvinPair {
        KelvinPair { re: value.re, im: value.im, re_p: deriv.re, im_p: deriv.im }
    }

    const NAN: KelvinPair = KelvinPair { re: f64::NAN, im: f64::NAN, re_p: f64::NAN, im_p: f64::NAN };

    /// Second derivatives `(re'', im'')` at the same `x`, from the Kelvin equation
    /// `f'' = i f − f'/x` (f = ber + i bei or ker + i kei), i.e.
    /// `ber'' = −bei − ber'/x`, `bei'' = ber − bei'/x` (same for ker, kei).
    /// The equation is linear, so this also holds for the scaled pairs (same factor).
    pub fn second_derivatives(&self, x: f64) -> (f64, f64) {
        (-self.im - self.re_p / x, self.re - self.im_p / x)
    }
}

/// `ber x`, `bei x`, `ber' x`, `bei' x`. Overflows to ±∞ beyond `x ≈ 1000` (use
/// [`ber_bei_scaled`] there). `x = 0` gives 1, 0, 0, 0; NaN for `x < 0` or NaN.
pub fn ber_bei(x: f64) -> KelvinPair {
    first_kind(x, false)
}

/// `ker x`, `kei x`, `ker' x`, `kei' x`. Underflows to 0 beyond `x ≈ 1000` (use
/// [`ker_kei_scaled`] there). `x = 0` gives ker = +∞, kei = −π/4, ker' = −∞, kei' = 0;
/// NaN for `x < 0` or NaN.
pub fn ker_kei(x: f64) -> KelvinPair {
    second_kind(x, false)
}

/// `ber, bei, ber', bei'` all multiplied by `e^{−x/√2}`: bounded (`~ 1/√(2πx)` for large
/// `x`), no overflow for any finite `x`. NaN for `x < 0` or NaN.
pub fn ber_bei_scaled(x: f64) -> KelvinPair {
    first_kind(x, true)
}

/// `ker, kei, ker', kei'` all multiplied by `e^{+x/√2}` (`~ √(π/2x)` for large `x`), no
/// underflow for any finite `x`. NaN for `x < 0` or NaN; `x = 0` as in [`ker_kei`].
pub fn ker_kei_scaled(x: f64) -> KelvinPair {
    second_kind(x, true)
}

/// ber/bei pair, optionally scaled by `e^{−x/√2}`; picks the algorithm by `x`.
fn first_kind(x: f64, scaled: bool) -> KelvinPair {
    if x.is_nan() || x < 0.0 {
        return KelvinPair::NAN;
    }
    // Each algorithm returns either the plain or the scaled pair; `exponent` is what must
    // still be applied, as a power of e^{x/√2}.
    let ((f, fp), exponent) = if x <= I0_SERIES_MAX {
        (i0_by_series(x), if scaled { -1.0 } else { 0.0 })
    } else {
        (i0_by_asymptotic_scaled(x), if scaled { 0.0 } else { 1.0 })
    };
    let factor = (exponent * x * FRAC_1_SQRT_2).exp();
    KelvinPair::from_complex(f.scale(factor), fp.scale(factor))
}

/// ker/kei pair, optionally scaled by `e^{+x/√2}`; picks the algorithm by `x`.
fn second_kind(x: f64, scaled: bool) -> KelvinPair {
    if x.is_nan() || x < 0.0 {
        return KelvinPair::NAN;
    }
    if x == 0.0 {
        // ker x ~ −ln(x/2) − γ, kei x → −π/4, ker' ~ −1/x, kei' ~ −(x/4)·ln x → 0.
        return KelvinPair { re: f64::INFINITY, im: -FRAC_PI_4, re_p: f64::NEG_INFINITY, im_p: 0.0 };
    }
    let ((g, gp), exponent) = if x <= K0_SERIES_MAX {
        (k0_by_series(x), if scaled { 1.0 } else { 0.0 })
    } else if x < K0_ASYMPTOTIC_MIN {
        (k0_by_integral_scaled(x), if scaled { 0.0 } else { -1.0 })
    } else {
        (k0_by_asymptotic_scaled(x), if scaled { 0.0 } else { -1.0 })
    };
    let factor = (exponent * x * FRAC_1_SQRT_2).exp();
    KelvinPair::from_complex(g.scale(factor), gp.scale(factor))
}

/// Kelvin function `ber x` (x ≥ 0).
pub fn ber(x: f64) -> f64 {
    ber_bei(x).re
}
/// Kelvin function `bei x` (x ≥ 0).
pub fn bei(x: f64) -> f64 {
    ber_bei(x).im
}
/// Kelvin function `ker x` (x > 0).
pub fn ker(x: f64) -> f64 {
    ker_kei(x).re
}
/// Kelvin function `kei x` (x > 0).
pub fn kei(x: f64) -> f64 {
    ker_kei(x).im
}
/// Derivative `d ber x / dx` (x ≥ 0).
pub fn ber_p(x: f64) -> f64 {
    ber_bei(x).re_p
}
/// Derivative `d bei x / dx` (x ≥ 0).
pub fn bei_p(x: f64) -> f64 {
    ber_bei(x).im_p
}
/// Derivative `d ker x / dx` (x > 0).
pub fn ker_p(x: f64) -> f64 {
    ker_kei(x).re_p
}
/// Derivative `d kei x / dx` (x > 0).
pub fn kei_p(x: f64) -> f64 {
    ker_kei(x).im_p
}

// ---------------------------------------------------------------------------------------------
// Power series
// ---------------------------------------------------------------------------------------------

/// `(f, f')` with `f(x) = I0(x e^{iπ/4}) = Σ_k t^k/(k!)²`, `t = i x²/4`, and
/// `f'(x) = (i x/2) Σ_k t^k/(k!(k+1)!)` (term-wise derivative, no division by x).
fn i0_by_series(x: f64) -> (C64, C64) {
    let t = C64::new(0.0, 0.25 * x * x);
    let mut term = C64::ONE; // t^k/(k!)²
    let mut dterm = C64::ONE; // t^k/(k!(k+1)!)
    let mut f = C64::ONE;
    let mut g = C64::ONE;
    let mut k = 1.0_f64;
    // The terms peak near k ≈ x/2; stop once they are negligible past the peak.
    loop {
        term = term * t.scale(1.0 / (k * k));
        dterm = dterm * t.scale(1.0 / (k * (k + 1.0)));
        f = f + term;
        g = g + dterm;
        if k > 0.5 * x && term.abs() <= 1e-18 * f.abs() && dterm.abs() <= 1e-18 * g.abs() {
            break;
        }
        if k > 500.0 {
            break; // unreachable for x ≤ I0_SERIES_MAX; a hard guard only
        }
        k += 1.0;
    }
    let fp = C64::new(0.0, 0.5 * x) * g;
    (f, fp)
}

/// `(g, g')` with `g(x) = K0(x e^{iπ/4}) = ker x + i kei x` by the power series
/// (A&S 9.9.12 in complex form, DLMF 10.31.2):
/// `g = −(ln(x/2) + γ + iπ/4) f + Σ_{k≥1} H_k t^k/(k!)²`, `t = i x²/4`, `H_k = Σ_{j≤k} 1/j`,
/// `g' = −f/x − (ln(x/2) + γ + iπ/4) f' + (2/x) Σ_{k≥1} k H_k t^k/(k!)²`.
fn k0_by_series(x: f64) -> (C64, C64) {
    let (f, fp) = i0_by_series(x);
    let t = C64::new(0.0, 0.25 * x * x);
    let mut term = C64::ONE; // t^k/(k!)²
    let mut harmonic = 0.0;
    let mut s = C64::ZERO;
    let mut sd = C64::ZERO;
    let mut k = 1.0_f64;
    loop {
        term = term * t.scale(1.0 / (k * k));
        harmonic += 1.0 / k;
        let a = term.scale(harmonic);
        s = s + a;
        sd = sd + a.scale(k);
        if k > 0.5 * x && a.abs() * k <= 1e-18 * (s.abs() + 1e-300) {
            break;
        }
        if k > 500.0 {
            break;
        }
        k += 1.0;
    }
    let log_term = C64::new((0.5 * x).ln() + EULER_GAMMA, FRAC_PI_4);
    let g = s - log_term * f;
    let gp = sd.scale(2.0 / x) - f.scale(1.0 / x) - log_term * fp;
    (g, gp)
}

// ---------------------------------------------------------------------------------------------
// Large and intermediate arguments (scaled)
// ---------------------------------------------------------------------------------------------

/// Sums of the Hankel asymptotic series `S_±(ν) = Σ_k (±1)^k a_k(ν)/w^k` for ν = 0 and 1,
/// `w = x e^{iπ/4}`, with `a_k(ν) = Π_{j≤k} (4ν² − (2j−1)²) / (k! 8^k)` (DLMF 10.17.1).
/// Summation stops at the first term below 1e-17 or at the smallest term (optimal truncation
/// of the divergent series). Returns `(S_+(0), S_+(1), S_−(0), S_−(1))`.
fn hankel_sums(x: f64) -> (C64, C64, C64, C64) {
    let inv_w = C64::cis(-FRAC_PI_4).scale(1.0 / x);
    let mut t0 = C64::ONE; // a_k(0)/w^k
    let mut t1 = C64::ONE; // a_k(1)/w^k
    let (mut p0, mut p1, mut m0, mut m1) = (C64::ONE, C64::ONE, C64::ONE, C64::ONE);
    let mut last = f64::INFINITY;
    let mut sign = 1.0;
    for k in 1..200 {
        let kf = k as f64;
        let odd = (2.0 * kf - 1.0) * (2.0 * kf - 1.0);
        let n0 = t0 * inv_w.scale(-odd / (8.0 * kf));
        let n1 = t1 * inv_w.scale((4.0 - odd) / (8.0 * kf));
        let size = n0.abs().max(n1.abs());
        if size > last {
            break; // the series started to diverge: optimal truncation
        }
        last = size;
        t0 = n0;
        t1 = n1;
        sign = -sign;
        p0 = p0 + t0;
        p1 = p1 + t1;
        m0 = m0 + t0.scale(sign);
        m1 = m1 + t1.scale(sign);
        if size < 1e-17 {
            break;
        }
    }
    (p0, p1, m0, m1)
}

/// Scaled `K0(w)`, `K1(w)` (times `e^{w}`) from the asymptotic series: `√(π/2w) S_+(ν)`.
fn k01_asymptotic_exp_scaled(x: f64) -> (C64, C64) {
    let (p0, p1, _, _) = hankel_sums(x);
    let pref = C64::cis(-PI / 8.0).scale((0.5 * PI / x).sqrt()); // √(π/(2w))
    (pref * p0, pref * p1)
}

/// Converts `(e^{w}K0(w), e^{w}K1(w))` into the scaled pair `(g, g')·e^{x/√2}` for
/// `g = ker + i kei`: `g = K0(w)`, `g' = e^{iπ/4} K0'(w) = −e^{iπ/4} K1(w)`, and
/// `e^{x/√2} = e^{w}·e^{−ix/√2}` with `w = x e^{iπ/4}`.
fn k_pair_from_exp_scaled(x: f64, k0: C64, k1: C64) -> (C64, C64) {
    let phase = C64::cis(-x * FRAC_1_SQRT_2);
    (phase * k0, -(phase * C64::cis(FRAC_PI_4) * k1))
}

/// `(g, g')·e^{x/√2}`, `g = ker + i kei`, from the asymptotic expansion (large x).
fn k0_by_asymptotic_scaled(x: f64) -> (C64, C64) {
    let (k0, k1) = k01_asymptotic_exp_scaled(x);
    k_pair_from_exp_scaled(x, k0, k1)
}

/// `(g, g')·e^{x/√2}`, `g = ker + i kei`, from the integral representation (moderate x).
fn k0_by_integral_scaled(x: f64) -> (C64, C64) {
    let (k0, k1) = k01_trapezoid_exp_scaled(x);
    k_pair_from_exp_scaled(x, k0, k1)
}

/// `e^{w}K0(w)` and `e^{w}K1(w)`, `w = x e^{iπ/4}`, from
/// `K_ν(w) = ∫_0^∞ e^{−w cosh t} cosh(νt) dt` (DLMF 10.32.9, Re w > 0), i.e.
/// `e^{w}K_ν(w) = ∫_0^∞ e^{−w·2sinh²(t/2)} cosh(νt) dt`, by the trapezoidal rule.
/// The modulus of the integrand is `e^{−(x/√2)(cosh t − 1)}`; the sum stops once that is
/// below e^{−50}·(1 + cosh t).
fn k01_trapezoid_exp_scaled(x: f64) -> (C64, C64) {
    let dt = K0_TRAPEZOID_STEP;
    let a = x * FRAC_1_SQRT_2; // Re w = Im w
                               // t = 0 (half weight): the integrand is 1 for both ν.
    let mut s0 = C64::new(0.5, 0.0);
    let mut s1 = C64::new(0.5, 0.0);
    for j in 1..10_000 {
        let t = j as f64 * dt;
        let sh = (0.5 * t).sinh();
        let u = 2.0 * sh * sh; // cosh t − 1, without cancellation
        let decay = (-a * u).exp();
        let ch = 1.0 + u;
        if a * u > 50.0 + ch.ln() {
            break;
        }
        // e^{−w u} = e^{−a u}(cos(a u) − i sin(a u))
        let e = C64::cis(-a * u).scale(decay);
        s0 = s0 + e;
        s1 = s1 + e.scale(ch);
    }
    (s0.scale(dt), s1.scale(dt))
}

/// `(f, f')·e^{−x/√2}` for `f = ber + i bei`, large x, from DLMF 10.40.5 (ν = 0, 1; the
/// second exponential is included, see the module docs):
/// `I0(w) = e^{w}/√(2πw) S_−(0) + (i/π) K0(w)`, `I1(w) = e^{w}/√(2πw) S_−(1) − (i/π) K1(w)`,
/// `f = I0(w)`, `f' = e^{iπ/4} I1(w)`, and `e^{−x/√2} = e^{−w} e^{ix/√2}`.
fn i0_by_asymptotic_scaled(x: f64) -> (C64, C64) {
    let (p0, p1, m0, m1) = hankel_sums(x);
    let rot = C64::cis(FRAC_PI_4);
    let phase = C64::cis(x * FRAC_1_SQRT_2); // e^{w}·e^{−x/√2}
    let pref = C64::cis(-PI / 8.0).scale(1.0 / (2.0 * PI * x).sqrt()); // 1/√(2πw)
    let main0 = phase * pref * m0;
    let main1 = phase * pref * m1;
    // The second-exponential terms: (i/π)K(w)·e^{−x/√2} = (i/π)[e^{w}K(w)]·e^{−w}e^{−x/√2},
    // and e^{−w}e^{−x/√2} = e^{−√2x}·e^{−ix/√2}. Relative to the main terms they are
    // ~e^{−√2x}: 9e-12 at x = 18, below f64 resolution from x ≈ 26, zero (skipped) for
    // x ≳ 527.
    let small = (-std::f64::consts::SQRT_2 * x).exp();
    let (i0c, i1c) = if small > 0.0 {
        let kpref = C64::cis(-PI / 8.0).scale((0.5 * PI / x).sqrt()); // √(π/(2w))
        let kphase = C64::cis(-x * FRAC_1_SQRT_2).scale(small); // e^{−w}·e^{−x/√2}
        let i_over_pi = C64::I.scale(1.0 / PI);
        (i_over_pi * kphase * kpref * p0, -(i_over_pi * kphase * kpref * p1))
    } else {
        (C64::ZERO, C64::ZERO)
    };
    let f = main0 + i0c;
    let fp = rot * (main1 + i1c);
    (f, fp)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (C64, C64), b: (C64, C64), tol: f64) -> bool {
        (a.0 - b.0).abs() <= tol * a.0.abs() && (a.1 - b.1).abs() <= tol * a.1.abs()
    }

    #[test]
    fn abramowitz_stegun_values_at_one() {
        let k = ber_bei(1.0);
        assert!((k.re - 0.984_381_78).abs() < 1e-8);
        assert!((k.im - 0.249_566_04).abs() < 1e-8);
        let g = ker_kei(1.0);
        assert!((g.re - 0.286_706_21).abs() < 1e-8);
        assert!((g.im + 0.494_994_64).abs() < 1e-8);
    }

    /// The algorithms overlap: at each switch point both neighbours agree to ~1e-14.
    #[test]
    fn algorithms_agree_at_switch_points() {
        for x in [0.5, K0_SERIES_MAX, 3.0] {
            let e = (x * FRAC_1_SQRT_2).exp();
            let (g, gp) = k0_by_series(x);
            assert!(close((g.scale(e), gp.scale(e)), k0_by_integral_scaled(x), 1e-14), "{x}");
        }
        for x in [16.0, K0_ASYMPTOTIC_MIN, 20.0] {
            assert!(close(k0_by_integral_scaled(x), k0_by_asymptotic_scaled(x), 1e-14), "{x}");
        }
        for x in [16.0, I0_SERIES_MAX] {
            let e = (-x * FRAC_1_SQRT_2).exp();
            let (f, fp) = i0_by_series(x);
            assert!(close((f.scale(e), fp.scale(e)), i0_by_asymptotic_scaled(x), 2e-14), "{x}");
        }
    }

    #[test]
    fn domain_edges() {
        assert!(ber(-1.0).is_nan() && ker(f64::NAN).is_nan());
        assert_eq!(ber_bei(0.0), KelvinPair { re: 1.0, im: 0.0, re_p: 0.0, im_p: 0.0 });
        assert_eq!(kei(0.0), -FRAC_PI_4);
        assert!(ker(1e-300).is_finite() && (kei(1e-300) + FRAC_PI_4).abs() < 1e-15);
    }
}
