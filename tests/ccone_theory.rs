//! Checks of the analytic c-cone rim solution (paper §IV and appendix B).
//!
//! (a) the four matching conditions at r_c = R csc θ0; (b) the homogeneous ODE
//! r²φ'''' + 4rφ''' + A1φ = 0 on both sides, with the module's analytic derivatives and,
//! independently, with finite differences of φ alone; also that the paper's printed Kelvin
//! argument (tan θ0 instead of cot θ0) violates the ODE; (c) the scaling laws of §IV:
//! peak C_rr ∝ (R/h)^{5/2} F/(Y R³) and FWHM b ∝ √(hR); (d) very thin sheets.

use std::f64::consts::{FRAC_1_SQRT_2, PI};
use thinsheet::analysis::ccone_theory::{Branch, CconeError, CconeParams, CconeSolution};
use thinsheet::analysis::kelvin::ber_bei;

fn params(h: f64, theta0: f64) -> CconeParams {
    CconeParams { thickness: h, rim_radius: 1.0, young: 1.0, poisson: 0.3, theta0, force: 1e-6 }
}

fn solve(p: &CconeParams) -> CconeSolution {
    match CconeSolution::new(p) {
        Ok(s) => s,
        Err(e) => panic!("{p:?}: {e}"),
    }
}

/// A spread of sheets: thickness over three decades, several angles and Poisson ratios.
fn cases() -> Vec<CconeParams> {
    let mut v = Vec::new();
    for &h in &[1e-2, 1e-3, 1e-4, 1e-5] {
        for &theta0 in &[0.4, 1.0, 1.45] {
            v.push(params(h, theta0));
        }
    }
    v.push(CconeParams { poisson: 0.5, force: -3.0, young: 2e9, rim_radius: 0.07, ..params(1e-5, 0.8) });
    v
}

/// Envelope of φ used to normalise "≈ 0" checks: |φ| + ℓ|φ'| + ℓ²|φ''| with ℓ the decay length.
fn envelope(d: &[f64; 5], l: f64) -> f64 {
    d[0].abs() + l * d[1].abs() + l * l * d[2].abs()
}

#[test]
fn matching_conditions_hold_at_rim() {
    for p in cases() {
        let s = solve(&p);
        let rc = s.rim_distance();
        let l = s.decay_length();
        let inner = s.branch_derivatives(rc, Branch::Inner);
        let outer = s.branch_derivatives(rc, Branch::Outer);
        let scale = l * inner[1].abs();
        assert!(scale > 0.0 && scale.is_finite());
        // 1, 2: φ = 0 on both sides of the rim.
        assert!(inner[0].abs() <= 1e-13 * scale, "{p:?}: phi_in(rc) = {:e}", inner[0]);
        assert!(outer[0].abs() <= 1e-13 * scale, "{p:?}: phi_out(rc) = {:e}", outer[0]);
        // 3: C_rr = φ' continuous.
        assert!((outer[1] - inner[1]).abs() <= 1e-12 * inner[1].abs(), "{p:?}: C_rr jump");
        // 4: φ''_out − φ''_in = J = −F/(2π sinθ0 κ R).
        let kappa = p.young * p.thickness.powi(3) / (12.0 * (1.0 - p.poisson * p.poisson));
        let j = -p.force / (2.0 * PI * p.theta0.sin() * kappa * p.rim_radius);
        assert!((s.curvature_derivative_jump() - j).abs() <= 1e-14 * j.abs());
        let jump = outer[2] - inner[2];
        assert!((jump - j).abs() <= 1e-11 * j.abs(), "{p:?}: jump {jump:e} vs {j:e}");
        // The public accessors pick the physical branch.
        assert_eq!(s.crr(rc), outer[1]);
        assert_eq!(s.dcrr(rc), outer[2]);
        assert_eq!(s.phi(rc * (1.0 - 1e-3)), s.branch_derivatives(rc * (1.0 - 1e-3), Branch::Inner)[0]);
    }
}

/// Sample points on both sides of the rim, in units of the decay length ℓ.
const OFFSETS: [f64; 8] = [-6.0, -2.5, -1.0, -0.3, 0.3, 1.0, 2.5, 6.0];

/// The largest relative residual of r²φ'''' + 4rφ''' + A1φ over every case and sample
/// point, `derivs(solution, r, ℓ)` giving (φ''', φ''''); fails where one exceeds `bound`.
fn worst_residual(derivs: &dyn Fn(&CconeSolution, f64, f64) -> (f64, f64), bound: f64, what: &str) -> f64 {
    let mut worst = 0.0_f64;
    for p in cases() {
        let s = solve(&p);
        let (rc, l, a1) = (s.rim_distance(), s.decay_length(), s.a1());
        for off in OFFSETS {
            let r = rc + off * l;
            if r < 0.1 * rc {
                continue; // thick sheet: the boundary layer reaches the apex
            }
            let (d3, d4) = derivs(&s, r, l);
            let d = s.branch_derivatives(r, s.branch_at(r));
            let res = r * r * d4 + 4.0 * r * d3 + a1 * d[0];
            let rel = res.abs() / (a1 * envelope(&d, l));
            assert!(rel < bound, "{p:?} at rc{off:+}l: {what} relative residual {rel:e}");
            worst = worst.max(rel);
        }
    }
    worst
}

#[test]
fn ode_residual_vanishes_analytic_derivatives() {
    let analytic = |s: &CconeSolution, r: f64, _: f64| {
        let d = s.branch_derivatives(r, s.branch_at(r));
        (d[3], d[4])
    };
    let worst = worst_residual(&analytic, 1e-10, "analytic");
    println!("worst relative ODE residual (analytic derivatives): {worst:e}");
}

/// 9-point central differences, O(step⁶): (φ''', φ'''') of `f` at `r`.
fn fd34(f: &dyn Fn(f64) -> f64, r: f64, step: f64) -> (f64, f64) {
    #[rustfmt::skip]
    const C3: [f64; 9] = [-7.0 / 240.0, 0.3, -169.0 / 120.0, 61.0 / 30.0, 0.0, -61.0 / 30.0, 169.0 / 120.0, -0.3, 7.0 / 240.0];
    #[rustfmt::skip]
    const C4: [f64; 9] = [7.0 / 240.0, -0.4, 169.0 / 60.0, -122.0 / 15.0, 91.0 / 8.0, -122.0 / 15.0, 169.0 / 60.0, -0.4, 7.0 / 240.0];
    let (mut d3, mut d4) = (0.0, 0.0);
    for k in 0..9 {
        let v = f(r + (k as f64 - 4.0) * step);
        d3 += C3[k] * v;
        d4 += C4[k] * v;
    }
    (d3 / step.powi(3), d4 / step.powi(4))
}

/// Independent of the module's derivative algebra: only φ(r) values of one branch.
#[test]
fn ode_residual_vanishes_finite_differences() {
    let differences = |s: &CconeSolution, r: f64, l: f64| {
        let branch = s.branch_at(r);
        fd34(&|x: f64| s.branch_derivatives(x, branch)[0], r, 0.1 * l)
    };
    let worst = worst_residual(&differences, 1e-6, "FD");
    println!("worst relative ODE residual (finite differences): {worst:e}");
}

/// The paper prints ζ = 2 (12(1−ν²) r² tan²θ0/h²)^{1/4}. Build the paper's combination
/// bei(ζ) + (2/ζ) ber'(ζ) straight from the Kelvin functions with that ζ and with cot θ0 in
/// its place, and test the ODE r²φ'''' + 4rφ''' + A1φ = 0 (A1 = 12(1−ν²)cot²θ0/h²) by
/// finite differences: only the cot form solves it (θ0 ≠ π/4, where the two coincide).
#[test]
fn paper_printed_zeta_with_tan_violates_the_ode() {
    let (h, nu, theta0) = (0.01_f64, 0.3_f64, 0.6_f64);
    let a1 = 12.0 * (1.0 - nu * nu) / (theta0.tan().powi(2) * h * h);
    let combo = |zeta: f64| {
        let k = ber_bei(zeta);
        k.im + 2.0 / zeta * k.re_p // bei + (2/ζ) ber'
    };
    let zeta_coef = |trig: f64| 2.0 * (12.0 * (1.0 - nu * nu) * trig * trig / (h * h)).powf(0.25);
    let mut rel = [0.0; 2];
    for (i, trig) in [1.0 / theta0.tan(), theta0.tan()].into_iter().enumerate() {
        let c = zeta_coef(trig);
        let phi = |r: f64| combo(c * r.sqrt());
        let r = 1.0;
        let l = 2.0 * std::f64::consts::SQRT_2 * r / (c * r.sqrt());
        let (d3, d4) = fd34(&phi, r, 0.1 * l);
        let terms = [r * r * d4, 4.0 * r * d3, a1 * phi(r)];
        rel[i] = (terms[0] + terms[1] + terms[2]).abs() / terms.iter().map(|t| t.abs()).sum::<f64>();
    }
    println!("relative residual: cot form {:e}, paper's tan form {:e}", rel[0], rel[1]);
    assert!(rel[0] < 1e-6, "cot form should solve the ODE: {:e}", rel[0]);
    assert!(rel[1] > 0.1, "tan form unexpectedly solves the ODE: {:e}", rel[1]);
}

/// Least-squares slope of log y against log x.
fn loglog_slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for &(x, y) in pts {
        let (lx, ly) = (x.ln(), y.abs().ln());
        sx += lx;
        sy += ly;
        sxx += lx * lx;
        sxy += lx * ly;
    }
    (n * sxy - sx * sy) / (n * sxx - sx * sx)
}

#[test]
fn peak_and_width_follow_section_iv_scaling() {
    for theta0 in [0.5, 1.0, 1.4] {
        let mut peaks = Vec::new();
        let mut widths = Vec::new();
        for k in 0..=4 {
            let h = 1e-4 * 10f64.powf(k as f64 / 4.0); // h/R from 1e-4 to 1e-3
            let s = solve(&params(h, theta0));
            let Some(pk) = s.rim_peak() else { panic!("no peak at h = {h}") };
            assert!(pk.crr_peak > 0.0, "F > 0 must give a positive C_rr peak");
            assert!((pk.r_peak - s.rim_distance()).abs() < 1e-12, "peak not at the rim");
            peaks.push((h, pk.crr_peak));
            widths.push((h, pk.fwhm));
        }
        let (sp, sb) = (loglog_slope(&peaks), loglog_slope(&widths));
        println!("theta0 = {theta0}: peak ∝ h^{sp:.4} (expect -2.5), b ∝ h^{sb:.4} (expect 0.5)");
        assert!((sp + 2.5).abs() < 0.03 * 2.5, "peak exponent {sp}");
        assert!((sb - 0.5).abs() < 0.03 * 0.5, "width exponent {sb}");
    }
    // Linear in F and, at fixed h/R, C_rr·R ∝ (R/h)^{5/2} F/(Y R²): scaling R by 10 at fixed h/R
    // and F/(Y R²) leaves C_rr·R unchanged; likewise b/R.
    let base = params(1e-4, 1.0);
    let s1 = solve(&base);
    let s2 = solve(&CconeParams { force: 7.0 * base.force, ..base });
    let s3 = solve(&CconeParams { rim_radius: 10.0, thickness: 1e-3, force: 100.0 * base.force, ..base });
    let (p1, p2, p3) = (s1.rim_peak(), s2.rim_peak(), s3.rim_peak());
    let (Some(p1), Some(p2), Some(p3)) = (p1, p2, p3) else { panic!("missing peak") };
    assert!((p2.crr_peak / p1.crr_peak - 7.0).abs() < 1e-10);
    assert!((p2.fwhm / p1.fwhm - 1.0).abs() < 1e-10, "b must not depend on F");
    assert!((p3.crr_peak * 10.0 / p1.crr_peak - 1.0).abs() < 1e-10);
    assert!((p3.fwhm / 10.0 / p1.fwhm - 1.0).abs() < 1e-10);
}

/// For ζ_c → ∞ the rim problem becomes a beam on an elastic foundation,
/// φ'''' + 4φ/ℓ⁴ = 0 with a jump J in φ'', whose curvature profile is
/// C_rr = (|J|ℓ/4) e^{−u}(cos u − sin u), u = |r − r_c|/ℓ. Hence peak → |J|ℓ/4 and
/// FWHM → 2u*ℓ, u* the root of e^{−u}(cos u − sin u) = 1/2. The exact solution must approach it
/// with small corrections (they come out O(1/ζ_c²)).
#[test]
fn thin_limit_is_the_beam_on_elastic_foundation_cusp() {
    // u* by bisection.
    let g = |u: f64| (-u).exp() * (u.cos() - u.sin()) - 0.5;
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let u_star = 0.5 * (lo + hi);
    for h in [1e-5, 1e-6, 1e-7] {
        let s = solve(&params(h, 1.0));
        let Some(pk) = s.rim_peak() else { panic!("no peak") };
        let l = s.decay_length();
        let peak0 = s.curvature_derivative_jump().abs() * l / 4.0;
        let b0 = 2.0 * u_star * l;
        let (e1, e2) = (pk.crr_peak / peak0 - 1.0, pk.fwhm / b0 - 1.0);
        println!("h = {h:e}: zeta_c = {:.1}, peak/limit - 1 = {e1:e}, b/limit - 1 = {e2:e}", s.zeta_rim());
        // Measured: peak/limit − 1 ≈ −1.86/ζ_c², b/limit − 1 ≈ −0.42/ζ_c².
        let zc2 = s.zeta_rim().powi(2);
        assert!(e1.abs() < 3.0 / zc2 && e2.abs() < 1.0 / zc2);
    }
}

#[test]
fn very_thin_sheets_do_not_overflow() {
    for h in [1e-5, 1e-6, 1e-7] {
        for theta0 in [0.3, 1.0, 1.5] {
            let s = solve(&params(h, theta0));
            assert!(s.zeta_rim() > 100.0);
            assert!(s.scaled_coefficients().iter().all(|b| b.is_finite() && *b != 0.0));
            let (rc, l) = (s.rim_distance(), s.decay_length());
            for (r, c) in s.profile(rc - 30.0 * l, rc + 30.0 * l, 601) {
                assert!(c.is_finite(), "h = {h}, theta0 = {theta0}: C_rr({r}) = {c}");
            }
            // Far from the rim the solution has decayed (no blow-up of either branch).
            assert!(s.crr(rc - 60.0 * l).abs() < 1e-20 * s.crr(rc).abs());
            assert!(s.crr(rc + 60.0 * l).abs() < 1e-20 * s.crr(rc).abs());
            assert!(s.crr(0.5 * rc).is_finite() && s.crr(3.0 * rc).is_finite());
            let Some(pk) = s.rim_peak() else { panic!("no peak at h = {h}") };
            assert!(pk.crr_peak.is_finite() && pk.fwhm > 0.0 && pk.fwhm < 2.0 * l);
            // Matching still exact.
            let (a, b) = (s.branch_derivatives(rc, Branch::Inner), s.branch_derivatives(rc, Branch::Outer));
            assert!(((b[2] - a[2]) / s.curvature_derivative_jump() - 1.0).abs() < 1e-10);
        }
    }
    // h/R = 1e-5 with the paper's conventions: scaled forms used, so no NaN anywhere.
    let s = solve(&params(1e-5, 1.0));
    let rc = s.rim_distance();
    let d = s.branch_derivatives(rc * 1.0001, Branch::Outer);
    assert!(d.iter().all(|x| x.is_finite()));
    // The unscaled paper coefficients exceed f64 there (documented).
    let e = (s.zeta_rim() * FRAC_1_SQRT_2).exp();
    assert!(e.is_finite() || s.paper_coefficients()[0].is_infinite());
}

#[test]
fn profile_sampling_and_degenerate_inputs() {
    let s = solve(&params(1e-3, 1.0));
    let rc = s.rim_distance();
    let prof = s.profile(rc - 0.1, rc + 0.1, 5);
    assert_eq!(prof.len(), 5);
    assert_eq!(prof[0].0, rc - 0.1);
    assert_eq!(prof[4].0, rc + 0.1);
    assert!((prof[2].0 - rc).abs() < 1e-15);
    assert_eq!(prof[2].1, s.crr(prof[2].0));
    assert!(s.profile(0.5, 1.0, 0).is_empty());
    assert_eq!(s.profile(0.5, 1.0, 1).len(), 1);
    assert!(s.crr(-1.0).is_nan() && s.crr(0.0).is_nan());

    // F = 0: no deformation, no peak.
    let z = solve(&CconeParams { force: 0.0, ..params(1e-3, 1.0) });
    assert_eq!(z.crr(rc), 0.0);
    assert!(z.rim_peak().is_none());
    // F < 0: the extremum is a minimum, same width.
    let n = solve(&CconeParams { force: -1e-6, ..params(1e-3, 1.0) });
    let (Some(pp), Some(pn)) = (s.rim_peak(), n.rim_peak()) else { panic!() };
    assert!((pn.crr_peak + pp.crr_peak).abs() < 1e-12 * pp.crr_peak);
    assert!((pn.fwhm - pp.fwhm).abs() < 1e-12 * pp.fwhm);

    let bad = |p: CconeParams| CconeSolution::new(&p).err();
    let ok = params(1e-3, 1.0);
    assert_eq!(bad(CconeParams { thickness: -1.0, ..ok }), Some(CconeError::NonPositive("thickness")));
    assert_eq!(bad(CconeParams { force: f64::NAN, ..ok }), Some(CconeError::NonFinite("force")));
    assert_eq!(bad(CconeParams { theta0: 0.5 * PI, ..ok }), Some(CconeError::Angle(0.5 * PI)));
    assert_eq!(bad(CconeParams { poisson: 0.7, ..ok }), Some(CconeError::Poisson(0.7)));
    assert!(matches!(bad(CconeParams { thickness: 100.0, ..ok }), Some(CconeError::Degenerate(_))));
}
