//! Linearised analytic solution for the rim region of a c-cone (paper §IV "Analytical
//! solutions for c-cones" and appendix B).
//!
//! A regular cone of half opening angle θ0 is pushed at its apex with force F into a circular
//! rim of radius R. With `r` the *material* meridional distance from the apex and φ(r) the
//! rotation of the meridian tangent away from the undeformed generator, the paper's
//! Eq. (phi_partial) reads
//!
//! ```text
//!   r² φ'''' + 4 r φ''' + A1 φ = −A1 A2 / r   (r < r_c),   0   (r > r_c),
//!   A1 = 12(1−ν²) cot²θ0 / h²,   A2 = F sec²θ0 / (2π Y h),   r_c = R csc θ0,
//! ```
//!
//! and the radial (meridional) curvature is `C_rr = dφ/dr`.
//!
//! # Homogeneous solutions, and a correction to the paper's ζ
//!
//! The left-hand side factorises: with `L φ = r φ'' + φ' − φ/r` one has
//! `L²φ = r²φ'''' + 4rφ'''` (this is how appendix B builds it, Eqs. before_eliminating_T_1/2),
//! so solutions obey `Lφ = ±i√A1 φ`, a Bessel equation of order 2 in `ζ = 2 (A1 r²)^{1/4}`:
//! `φ ∈ span{Re, Im} of I_2(ζ e^{iπ/4}), K_2(ζ e^{iπ/4})`. In Kelvin functions of order 0
//! (recurrences `I_2 = I_0 − (2/w) I_1`, `K_2 = K_0 + (2/w) K_1`):
//!
//! ```text
//!   I_2(ζe^{iπ/4}) = [ber ζ − (2/ζ) bei'ζ] + i [bei ζ + (2/ζ) ber'ζ]   (= −ber_2 − i bei_2)
//!   K_2(ζe^{iπ/4}) = [ker ζ − (2/ζ) kei'ζ] + i [kei ζ + (2/ζ) ker'ζ]   (= −ker_2 − i kei_2)
//! ```
//!
//! which are exactly the four combinations printed in the paper's general solution — those
//! are right. **The printed argument is not**: the paper writes
//! `ζ = 2 (12(1−ν²) r² tan²θ0 / h²)^{1/4}`, but the ODE (with the paper's own A1 ∝ cot²θ0,
//! which appendix B confirms as `hY cot²θ0/κ`) requires
//!
//! ```text
//!   ζ = 2 (A1 r²)^{1/4} = 2 (12(1−ν²) r² cot²θ0 / h²)^{1/4}.
//! ```
//!
//! With `tan` the ODE residual is O(1) (relative) for any θ0 ≠ π/4; `tests/ccone_theory.rs`
//! shows both by residual checks. The `cot` form is also the physical one: the boundary-layer
//! width is `~ √(h R₂)` with `R₂ = r tanθ0` the azimuthal radius of curvature of the cone.
//!
//! # The rim solution (paper Eqs. after phi_partial)
//!
//! Outside (`r > r_c`) the growing ber/bei terms are dropped (B1 = B2 = 0):
//! `φ = B3 [kei + (2/ζ)ker'] + B4 [ker − (2/ζ)kei']`. Inside, the paper keeps only
//! `φ = B5 [bei + (2/ζ)ber'] + B6 [ber − (2/ζ)bei']`; the ker/kei terms (B7, B8) and the
//! particular solution `−A2/r` are neglected near the rim (the latter contributes a relative
//! `~ (h/R)^{3/2}` to C_rr there). The four matching conditions at `r = r_c` are
//!
//! 1. `φ_in(r_c) = 0`, 2. `φ_out(r_c) = 0`, 3. `φ'_out(r_c) = φ'_in(r_c)`,
//! 4. `φ''_out(r_c) − φ''_in(r_c) = J = −F / (2π sinθ0 κ R)`, `κ = Y h³ / (12(1−ν²))`.
//!
//! The magnitude of J is `N/κ`, with `N = F/(2πR sinθ0)` the normal line force the rim
//! must exert so that its axial component `N sinθ0` carried around `2πR` balances F. The
//! sign as printed follows from the paper's own appendix-B equations: restoring the term
//! `cosθ0·d(pρ²)/dρ` with `p = F δ(ρ−R)/(2πR)` (Eq. p_V), which produces a `δ'(ρ−R)` source
//! that Eq. before_eliminating_T_2 drops, gives `[φ_ρρ] = −F/(2πRκ sin³θ0)`, i.e.
//! `[φ_rr] = −F/(2π sinθ0 κ R)`. With F > 0 the curvature C_rr then has a positive cusp
//! maximum at the rim flanked by two dips, as in the paper's Fig. (ccone_vs_theory).
//!
//! # Scaled evaluation
//!
//! At the rim `ζ_c = ζ(r_c) ~ 3.6·√(r_c cotθ0 / h)`, i.e. hundreds to thousands for thin
//! sheets, so ber/bei (`~ e^{ζ/√2}`) overflow and ker/kei underflow. Everything here is
//! computed with the scaled Kelvin functions and the basis functions normalised at the rim,
//!
//! ```text
//!   P̂(ζ) = I_2(ζe^{iπ/4})·e^{−ζ_c/√2} = [I_2·e^{−ζ/√2}]·e^{(ζ−ζ_c)/√2}   (inner)
//!   Q̂(ζ) = K_2(ζe^{iπ/4})·e^{+ζ_c/√2} = [K_2·e^{+ζ/√2}]·e^{−(ζ−ζ_c)/√2}  (outer)
//! ```
//!
//! so `φ_in = b5 Im P̂ + b6 Re P̂`, `φ_out = b3 Im Q̂ + b4 Re Q̂` with the *rim-scaled*
//! coefficients `b5 = B5 e^{ζ_c/√2}`, `b6 = B6 e^{ζ_c/√2}`, `b3 = B3 e^{−ζ_c/√2}`,
//! `b4 = B4 e^{−ζ_c/√2}`, all of order `|J| r_c²/ζ_c² · √ζ_c`; no exponential is ever
//! formed except `e^{−|ζ−ζ_c|/√2}`-type decays (≤ 1 on the physical side of each branch).

use crate::config::{LatticeKind, SceneConfig};
use std::f64::consts::{FRAC_1_SQRT_2, PI};

use super::kelvin::{ber_bei_scaled, ker_kei_scaled, KelvinPair};

/// Inputs of the analytic c-cone solution (any consistent units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CconeParams {
    /// Sheet thickness `h` (> 0).
    pub thickness: f64,
    /// Container rim radius `R` (> 0).
    pub rim_radius: f64,
    /// Young's modulus `Y` (> 0).
    pub young: f64,
    /// Poisson ratio `ν`, in (−1, 1/2].
    pub poisson: f64,
    /// Half opening angle `θ0` of the cone, radians, in (0, π/2).
    pub theta0: f64,
    /// Pushing force `F` (positive pushes the apex into the container; may be 0 or < 0).
    pub force: f64,
}

/// Invalid [`CconeParams`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CconeError {
    /// A parameter is NaN or infinite.
    #[error("c-cone parameter `{0}` must be finite")]
    NonFinite(&'static str),
    /// A parameter that must be strictly positive is not.
    #[error("c-cone parameter `{0}` must be > 0")]
    NonPositive(&'static str),
    /// ν outside (−1, 1/2].
    #[error("Poisson ratio must lie in (-1, 0.5], got {0}")]
    Poisson(f64),
    /// θ0 outside (0, π/2).
    #[error("half opening angle theta0 must lie in (0, pi/2) radians, got {0}")]
    Angle(f64),
    /// The rim parameter `ζ_c` (carried) is not in `[1, ∞)`: the sheet is too thick for the
    /// paper's rim approximation (dropping B7, B8 and −A2/r), or so thin that derived
    /// quantities overflow; or the matching system came out singular.
    #[error("zeta at the rim is {0}; the rim solution needs a finite zeta_c >= 1")]
    Degenerate(f64),
}

/// Which analytic expression to evaluate: the inner one (B5, B6; physical for `r ≤ r_c`) or
/// the outer one (B3, B4; physical for `r ≥ r_c`). Both are smooth and can be evaluated on
/// either side, which is what one-sided quantities at `r_c` need.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// `r < r_c`: `φ = B5 [bei + (2/ζ)ber'] + B6 [ber − (2/ζ)bei']`.
    Inner,
    /// `r > r_c`: `φ = B3 [kei + (2/ζ)ker'] + B4 [ker − (2/ζ)kei']`.
    Outer,
}

/// The C_rr peak at the rim and its full width at half maximum (the paper's width `b`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RimPeak {
    /// Where the extremum of C_rr lies (= `r_c` except for very thick sheets).
    pub r_peak: f64,
    /// C_rr at `r_peak` (positive for F > 0).
    pub crr_peak: f64,
    /// Inner half-maximum point (`r < r_peak`).
    pub r_half_inner: f64,
    /// Outer half-maximum point (`r > r_peak`).
    pub r_half_outer: f64,
    /// `r_half_outer − r_half_inner`, the FWHM `b` (in material meridional distance).
    pub fwhm: f64,
}

/// The analytic rim solution (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct CconeSolution {
    params: CconeParams,
    /// Bending modulus κ = Y h³ / (12(1−ν²)).
    kappa: f64,
    /// A1 = 12(1−ν²) cot²θ0 / h².
    a1: f64,
    /// A2 = F sec²θ0 / (2π Y h).
    a2: f64,
    /// r_c = R csc θ0.
    r_c: f64,
    /// ζ = zeta_coef · √r, zeta_coef = 2 A1^{1/4}.
    zeta_coef: f64,
    /// ζ(r_c).
    zeta_c: f64,
    /// J = −F / (2π sinθ0 κ R).
    jump: f64,
    /// Rim-scaled coefficients [b3, b4, b5, b6].
    b: [f64; 4],
}

impl CconeParams {
    fn validate(&self) -> Result<(), CconeError> {
        let fields = [
            ("thickness", self.thickness),
            ("rim_radius", self.rim_radius),
            ("young", self.young),
            ("poisson", self.poisson),
            ("theta0", self.theta0),
            ("force", self.force),
        ];
        for (name, v) in fields {
            if !v.is_finite() {
                return Err(CconeError::NonFinite(name));
            }
        }
        for (name, v) in &fields[..3] {
            if *v <= 0.0 {
                return Err(CconeError::NonPositive(name));
            }
        }
        if !(self.poisson > -1.0 && self.poisson <= 0.5) {
            return Err(CconeError::Poisson(self.poisson));
        }
        if !(self.theta0 > 0.0 && self.theta0 < 0.5 * PI) {
            return Err(CconeError::Angle(self.theta0));
        }
        Ok(())
    }
}

impl CconeSolution {
    /// Solves the four matching conditions at `r_c` for the rim-scaled coefficients.
    ///
    /// With `p = P̂(ζ_c)`, `q = Q̂(ζ_c)` (complex), conditions 1–2 force
    /// `φ_in = α Im(p̄ P̂(ζ))`, `φ_out = β Im(q̄ Q̂(ζ))`. Because `dφ/dr = (ζ/2r) dφ/dζ` and
    /// `d²φ/dr² = (ζ² φ_ζζ − ζ φ_ζ)/(4r²)`, conditions 3–4 become `[φ_ζ] = 0` and
    /// `[φ_ζζ] = 4 r_c² J / ζ_c²`, a 2×2 system in (α, β):
    /// `α s_P − β s_Q = 0`, `β t_Q − α t_P = 4 r_c² J/ζ_c²`, with `s = Im(p̄ p')`,
    /// `t = Im(p̄ p'')` (ζ-derivatives). Then `b5 = α Re p`, `b6 = −α Im p`, `b3 = β Re q`,
    /// `b4 = −β Im q`.
    pub fn new(params: &CconeParams) -> Result<CconeSolution, CconeError> {
        params.validate()?;
        let p = *params;
        let one_m_nu2 = 1.0 - p.poisson * p.poisson;
        let (sin_t, cos_t) = p.theta0.sin_cos();
        let cot = cos_t / sin_t;
        let kappa = p.young * p.thickness.powi(3) / (12.0 * one_m_nu2);
        let a1 = 12.0 * one_m_nu2 * cot * cot / (p.thickness * p.thickness);
        let a2 = p.force / (cos_t * cos_t) / (2.0 * PI * p.young * p.thickness);
        let r_c = p.rim_radius / sin_t;
        // ζ = 2 (A1 r²)^{1/4}: the paper prints tan²θ0 inside the root; cot²θ0 is correct.
        let zeta_coef = 2.0 * a1.sqrt().sqrt();
        let zeta_c = zeta_coef * r_c.sqrt();
        let jump = -p.force / (2.0 * PI * sin_t * kappa * p.rim_radius);
        let finite = zeta_c.is_finite() && jump.is_finite() && kappa > 0.0;
        if !finite || zeta_c < 1.0 {
            return Err(CconeError::Degenerate(zeta_c));
        }

        let mut sol = CconeSolution { params: p, kappa, a1, a2, r_c, zeta_coef, zeta_c, jump, b: [0.0; 4] };
        let pin = sol.basis_zeta_derivatives(zeta_c, Branch::Inner);
        let qout = sol.basis_zeta_derivatives(zeta_c, Branch::Outer);
        let s_p = im_conj_mul(pin[0], pin[1]);
        let t_p = im_conj_mul(pin[0], pin[2]);
        let s_q = im_conj_mul(qout[0], qout[1]);
        let t_q = im_conj_mul(qout[0], qout[2]);
        let rhs = 4.0 * r_c * r_c * jump / (zeta_c * zeta_c);
        let det = s_p * t_q - s_q * t_p;
        if det == 0.0 || !det.is_finite() {
            return Err(CconeError::Degenerate(zeta_c));
        }
        let alpha = s_q * rhs / det;
        let beta = s_p * rhs / det;
        sol.b = [beta * qout[0].re, -beta * qout[0].im, alpha * pin[0].re, -alpha * pin[0].im];
        Ok(sol)
    }

    /// The inputs.
    pub fn params(&self) -> &CconeParams {
        &self.params
    }
    /// Material meridional distance of the rim from the apex, `r_c = R csc θ0`.
    pub fn rim_distance(&self) -> f64 {
        self.r_c
    }
    /// Bending modulus `κ = Y h³ / (12(1−ν²))`.
    pub fn kappa(&self) -> f64 {
        self.kappa
    }
    /// `A1 = 12(1−ν²) cot²θ0 / h²` (paper Eq. phi_partial).
    pub fn a1(&self) -> f64 {
        self.a1
    }
    /// `A2 = F sec²θ0 / (2π Y h)` (paper Eq. phi_partial; only enters the neglected `−A2/r`).
    pub fn a2(&self) -> f64 {
        self.a2
    }
    /// Kelvin argument `ζ(r) = 2 (A1 r²)^{1/4} = 2 (12(1−ν²) r² cot²θ0/h²)^{1/4}` (corrected
    /// from the paper's printed `tan²θ0`, see module docs).
    pub fn zeta(&self, r: f64) -> f64 {
        self.zeta_coef * r.sqrt()
    }
    /// `ζ_c = ζ(r_c)`.
    pub fn zeta_rim(&self) -> f64 {
        self.zeta_c
    }
    /// Boundary-layer length `ℓ = 2√2 r_c / ζ_c = (4 r_c²/A1)^{1/4}`: the inner/outer solutions
    /// decay like `e^{−|r−r_c|/ℓ}` (while oscillating with the same wavelength `2πℓ`).
    pub fn decay_length(&self) -> f64 {
        2.0 * std::f64::consts::SQRT_2 * self.r_c / self.zeta_c
    }
    /// Imposed jump `J = φ''_out(r_c) − φ''_in(r_c) = −F / (2π sinθ0 κ R)`.
    pub fn curvature_derivative_jump(&self) -> f64 {
        self.jump
    }
    /// The rim-scaled coefficients `[b3, b4, b5, b6]` actually used (see module docs):
    /// `b3 = B3 e^{−ζ_c/√2}`, `b4 = B4 e^{−ζ_c/√2}`, `b5 = B5 e^{ζ_c/√2}`, `b6 = B6 e^{ζ_c/√2}`.
    pub fn scaled_coefficients(&self) -> [f64; 4] {
        self.b
    }
    /// The paper's coefficients `[B3, B4, B5, B6]`, unscaled. They over/underflow to ±∞/0 once
    /// `ζ_c ≳ 1000` (h/R ≲ 1e-5); prefer [`Self::scaled_coefficients`].
    pub fn paper_coefficients(&self) -> [f64; 4] {
        let e = (self.zeta_c * FRAC_1_SQRT_2).exp();
        [self.b[0] * e, self.b[1] * e, self.b[2] / e, self.b[3] / e]
    }

    /// The branch that is physical at `r`: inner for `r < r_c`, outer for `r ≥ r_c`.
    pub fn branch_at(&self, r: f64) -> Branch {
        if r < self.r_c {
            Branch::Inner
        } else {
            Branch::Outer
        }
    }

    /// `[φ, φ', φ'', φ''', φ'''']` (derivatives in `r`) of the chosen branch's expression at
    /// `r > 0` (NaN for `r ≤ 0` or NaN). The branch is evaluated as written even on the other
    /// side of `r_c`; use it for one-sided values at the rim.
    ///
    /// Computed from `F = ber + i bei` (or `ker + i kei`) and `F'` alone: higher ζ-derivatives
    /// by differentiating the Kelvin equation `F'' = iF − F'/ζ`, the basis
    /// `P = F + (2i/ζ)F'` (the paper's combinations) by Leibniz' rule, and `r`-derivatives via
    /// `r d/dr = ½ ζ d/dζ`. The order-2 Bessel equation is *not* used, so the residual of the
    /// paper's ODE is an independent check.
    pub fn branch_derivatives(&self, r: f64, branch: Branch) -> [f64; 5] {
        if r.is_nan() || r <= 0.0 {
            return [f64::NAN; 5];
        }
        let zeta = self.zeta(r);
        let u = self.basis_zeta_derivatives(zeta, branch);
        // Θ = ζ d/dζ; Θ^k u = Σ S(k,m) ζ^m u^{(m)} (Stirling numbers of the 2nd kind).
        let z = zeta;
        let (z2, z3, z4) = (z * z, z * z * z, z * z * z * z);
        let th1 = u[1].scale(z);
        let th2 = th1 + u[2].scale(z2);
        let th3 = th1 + u[2].scale(3.0 * z2) + u[3].scale(z3);
        let th4 = th1 + u[2].scale(7.0 * z2) + u[3].scale(6.0 * z3) + u[4].scale(z4);
        // D = r d/dr = Θ/2; r^n d^n/dr^n = D(D−1)…(D−n+1) (signed Stirling numbers, 1st kind).
        let d1 = th1.scale(0.5);
        let d2 = th2.scale(0.25);
        let d3 = th3.scale(0.125);
        let d4 = th4.scale(0.0625);
        let r1 = d1;
        let r2 = d2 - d1;
        let r3 = d3 - d2.scale(3.0) + d1.scale(2.0);
        let r4 = d4 - d3.scale(6.0) + d2.scale(11.0) - d1.scale(6.0);
        let derivs = [
            u[0],
            r1.scale(1.0 / r),
            r2.scale(1.0 / (r * r)),
            r3.scale(1.0 / (r * r * r)),
            r4.scale(1.0 / (r * r * r * r)),
        ];
        let (b_im, b_re) = match branch {
            Branch::Inner => (self.b[2], self.b[3]),
            Branch::Outer => (self.b[0], self.b[1]),
        };
        let mut out = [0.0; 5];
        for (o, d) in out.iter_mut().zip(derivs.iter()) {
            *o = b_im * d.im + b_re * d.re;
        }
        out
    }

    /// Tangent deviation φ(r) (physical branch). The solution is a rim approximation: far
    /// inside (`r_c − r ≫ ℓ`) it decays to 0, without the neglected apex terms.
    pub fn phi(&self, r: f64) -> f64 {
        self.branch_derivatives(r, self.branch_at(r))[0]
    }

    /// Radial curvature `C_rr(r) = dφ/dr` (continuous at `r_c`).
    pub fn crr(&self, r: f64) -> f64 {
        self.branch_derivatives(r, self.branch_at(r))[1]
    }

    /// `dC_rr/dr = d²φ/dr²`; jumps by J at `r_c` (the outer value is returned at `r = r_c`).
    pub fn dcrr(&self, r: f64) -> f64 {
        self.branch_derivatives(r, self.branch_at(r))[2]
    }

    /// `n` equally spaced samples `(r, C_rr(r))` on `[r_min, r_max]` (inclusive; `n = 1`
    /// gives `r_min` only). `r` is the material meridional distance from the apex.
    pub fn profile(&self, r_min: f64, r_max: f64, n: usize) -> Vec<(f64, f64)> {
        match n {
            0 => Vec::new(),
            1 => vec![(r_min, self.crr(r_min))],
            _ => {
                let step = (r_max - r_min) / (n - 1) as f64;
                (0..n)
                    .map(|i| {
                        let r = if i + 1 == n { r_max } else { r_min + step * i as f64 };
                        (r, self.crr(r))
                    })
                    .collect()
            }
        }
    }

    /// The C_rr extremum at the rim (a maximum for F > 0, a minimum for F < 0) and its full
    /// width at half maximum, the paper's rim width `b`. `None` for F = 0 (no peak).
    ///
    /// The extremum is at `r_c` whenever `σ C_rr` (σ = sign F) rises on the inner side and
    /// falls on the outer side (always the case for thin sheets, where the profile tends to
    /// the symmetric `e^{−u}(cos u − sin u)` cusp); otherwise it is located by bisection on
    /// `dC_rr/dr`. The half-maximum points are bracketed by stepping `ℓ/32` outward and then
    /// bisected to machine precision.
    pub fn rim_peak(&self) -> Option<RimPeak> {
        if self.params.force == 0.0 {
            return None;
        }
        let sigma = self.params.force.signum();
        let l = self.decay_length();
        let slope_in = sigma * self.branch_derivatives(self.r_c, Branch::Inner)[2];
        let slope_out = sigma * self.branch_derivatives(self.r_c, Branch::Outer)[2];
        let r_peak = if slope_in >= 0.0 && slope_out <= 0.0 {
            self.r_c
        } else if slope_in < 0.0 {
            // Maximum lies inside: σC_rr' changes sign from + to − at smaller r.
            self.find_slope_zero(-1.0, sigma, l)?
        } else {
            self.find_slope_zero(1.0, sigma, l)?
        };
        let crr_peak = self.crr(r_peak);
        let half = 0.5 * crr_peak;
        let r_half_inner = self.find_half(r_peak, -1.0, half, l)?;
        let r_half_outer = self.find_half(r_peak, 1.0, half, l)?;
        Some(RimPeak { r_peak, crr_peak, r_half_inner, r_half_outer, fwhm: r_half_outer - r_half_inner })
    }

    /// Complex ζ-derivatives `[X, X', X'', X''', X'''']` of the rim-normalised basis
    /// `X = P̂` (inner) or `Q̂` (outer), `X = F + (2i/ζ) F'` with F the (scaled) Kelvin pair.
    fn basis_zeta_derivatives(&self, zeta: f64, branch: Branch) -> [Cx; 5] {
        let (pair, factor): (KelvinPair, f64) = match branch {
            Branch::Inner => (ber_bei_scaled(zeta), ((zeta - self.zeta_c) * FRAC_1_SQRT_2).exp()),
            Branch::Outer => (ker_kei_scaled(zeta), (-(zeta - self.zeta_c) * FRAC_1_SQRT_2).exp()),
        };
        // F^{(k)}, k = 0..=5, from F'' = iF − F'/ζ differentiated n times:
        // F^{(n+2)} = i F^{(n)} − Σ_j C(n,j) (1/ζ)^{(j)} F^{(n+1−j)}, (1/ζ)^{(j)} = (−1)^j j!/ζ^{j+1}.
        let mut f = [Cx::ZERO; 6];
        f[0] = Cx::new(pair.re, pair.im).scale(factor);
        f[1] = Cx::new(pair.re_p, pair.im_p).scale(factor);
        let inv_pow = |j: usize| -> f64 {
            // (1/ζ)^{(j)}
            let mut v = 1.0 / zeta;
            for m in 1..=j {
                v *= -(m as f64) / zeta;
            }
            v
        };
        for n in 0..4 {
            let mut acc = f[n].mul_i();
            for j in 0..=n {
                acc = acc - f[n + 1 - j].scale(binom(n, j) * inv_pow(j));
            }
            f[n + 2] = acc;
        }
        // X^{(n)} = F^{(n)} + 2i Σ_j C(n,j) (1/ζ)^{(j)} F^{(n+1−j)}.
        let mut x = [Cx::ZERO; 5];
        for n in 0..5 {
            let mut acc = Cx::ZERO;
            for j in 0..=n {
                acc = acc + f[n + 1 - j].scale(binom(n, j) * inv_pow(j));
            }
            x[n] = f[n] + acc.mul_i().scale(2.0);
        }
        x
    }

    /// Bisection for the zero of `σ C_rr'` on the given side of `r_c` (dir = ±1).
    fn find_slope_zero(&self, dir: f64, sigma: f64, l: f64) -> Option<f64> {
        let branch = if dir < 0.0 { Branch::Inner } else { Branch::Outer };
        let g = |r: f64| sigma * self.branch_derivatives(r, branch)[2];
        let a = self.r_c;
        let ga = g(a);
        let mut b = a;
        for _ in 0..256 {
            b += dir * l / 32.0;
            if b.is_nan() || b <= 0.0 {
                return None;
            }
            if g(b).signum() != ga.signum() {
                let (lo, hi) = (a.min(b), a.max(b));
                return bisect(g, lo, hi, g(lo) > 0.0);
            }
        }
        None
    }

    /// Point where C_rr crosses `half` starting at `r0` and stepping in direction `dir`.
    fn find_half(&self, r0: f64, dir: f64, half: f64, l: f64) -> Option<f64> {
        let h = |r: f64| (self.crr(r) - half) * half.signum();
        let mut a = r0;
        for _ in 0..4096 {
            let b = a + dir * l / 32.0;
            if b.is_nan() || b <= 0.0 {
                return None;
            }
            if h(b) <= 0.0 {
                let (lo, hi) = if dir > 0.0 { (a, b) } else { (b, a) };
                return bisect(h, lo, hi, dir > 0.0);
            }
            a = b;
        }
        None
    }
}

/// Bisection of a continuous `g` on `[lo, hi]` with a sign change; `positive_at_lo` tells
/// which end is positive. Runs to the resolution of f64.
fn bisect(g: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, positive_at_lo: bool) -> Option<f64> {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let v = g(mid);
        if !v.is_finite() {
            return None;
        }
        if (v > 0.0) == positive_at_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Binomial coefficient for the small n used here.
fn binom(n: usize, k: usize) -> f64 {
    let mut c = 1.0;
    for i in 0..k {
        c = c * (n - i) as f64 / (i + 1) as f64;
    }
    c
}

/// `Im(conj(a)·b)`.
fn im_conj_mul(a: Cx, b: Cx) -> f64 {
    a.re * b.im - a.im * b.re
}

/// Minimal complex helper (private).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cx {
    re: f64,
    im: f64,
}

impl Cx {
    const ZERO: Cx = Cx { re: 0.0, im: 0.0 };
    fn new(re: f64, im: f64) -> Cx {
        Cx { re, im }
    }
    fn scale(self, s: f64) -> Cx {
        Cx::new(self.re * s, self.im * s)
    }
    /// `i·self`.
    fn mul_i(self) -> Cx {
        Cx::new(-self.im, self.re)
    }
}

impl std::ops::Add for Cx {
    type Output = Cx;
    fn add(self, o: Cx) -> Cx {
        Cx::new(self.re + o.re, self.im + o.im)
    }
}

impl std::ops::Sub for Cx {
    type Output = Cx;
    fn sub(self, o: Cx) -> Cx {
        Cx::new(self.re - o.re, self.im - o.im)
    }
}

/// Parameters of the analytic solution for a c-cone scene and force F.
pub fn params_for(cfg: &SceneConfig, force: f64) -> Option<CconeParams> {
    if cfg.lattice.kind != LatticeKind::Cone {
        return None;
    }
    Some(CconeParams {
        thickness: cfg.material.thickness,
        rim_radius: cfg.container.as_ref()?.radius,
        young: cfg.material.young,
        poisson: cfg.material.poisson,
        theta0: cfg.lattice.half_angle_deg?.to_radians(),
        force,
    })
}
