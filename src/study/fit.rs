//! Least-squares fits with standard errors, for the study figures: straight lines, power laws
//! (straight lines in log–log) and the logarithmic law a + c·ln x.

use serde::Serialize;

/// y = intercept + slope·x fitted by ordinary least squares.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fit {
    pub n: usize,
    pub slope: f64,
    /// Standard error of the slope, √(s²/Sxx) with s² = SSR/(n−2); None for n = 2.
    pub slope_se: Option<f64>,
    pub intercept: f64,
    pub intercept_se: Option<f64>,
    /// Residual sum of squares (in the fitted variables).
    pub ssr: f64,
}

/// The straight-line fit of the finite pairs; None with fewer than two distinct x (apart by
/// more than rounding).
pub fn linear(x: &[f64], y: &[f64]) -> Option<Fit> {
    let pts: Vec<(f64, f64)> =
        x.iter().zip(y).map(|(a, b)| (*a, *b)).filter(|(a, b)| a.is_finite() && b.is_finite()).collect();
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    // x values equal but for rounding (one thickness written twice, the logarithms then
    // apart in the last bits) fit no line: their slope's error came out as 10¹⁵.
    let scale = pts.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    if !(sxx > 0.0 && (sxx / nf).sqrt() > 1e-10 * scale) {
        return None;
    }
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ssr: f64 = pts.iter().map(|p| (p.1 - intercept - slope * p.0).powi(2)).sum();
    let (slope_se, intercept_se) = if n > 2 {
        let s2 = ssr / (nf - 2.0);
        (Some((s2 / sxx).sqrt()), Some((s2 * (1.0 / nf + mx * mx / sxx)).sqrt()))
    } else {
        (None, None)
    };
    Some(Fit { n, slope, slope_se, intercept, intercept_se, ssr })
}

/// y = A·x^p: the line through (ln x, ln y); slope = p, intercept = ln A. Non-positive
/// values are left out.
pub fn power_law(x: &[f64], y: &[f64]) -> Option<Fit> {
    let (lx, ly): (Vec<f64>, Vec<f64>) =
        x.iter().zip(y).filter(|(a, b)| **a > 0.0 && **b > 0.0).map(|(a, b)| (a.ln(), b.ln())).unzip();
    linear(&lx, &ly)
}

/// y = a + c·ln x: the line through (ln x, y).
pub fn log_law(x: &[f64], y: &[f64]) -> Option<Fit> {
    let (lx, ly): (Vec<f64>, Vec<f64>) = x.iter().zip(y).filter(|(a, _)| **a > 0.0).map(|(a, b)| (a.ln(), *b)).unzip();
    linear(&lx, &ly)
}

/// Which of a power law and a logarithmic law describes y(x) better, measured alike for
/// both: the RMS of ln(y_fit/y), the relative misfit. Both laws have two parameters, so
/// the smaller misfit is the better law without a penalty term.
#[derive(Debug, Clone, Serialize)]
pub struct LawComparison {
    pub power_law: Fit,
    pub log_law: Fit,
    pub power_law_rms_relative: f64,
    pub log_law_rms_relative: f64,
    /// "power law" or "logarithm".
    pub preferred: &'static str,
    /// Larger misfit over smaller (≥ 1).
    pub misfit_ratio: f64,
}

pub fn compare_laws(x: &[f64], y: &[f64]) -> Option<LawComparison> {
    let p = power_law(x, y)?;
    let l = log_law(x, y)?;
    let pairs: Vec<(f64, f64)> = x.iter().zip(y).map(|(a, b)| (*a, *b)).filter(|(a, b)| *a > 0.0 && *b > 0.0).collect();
    let rms = |f: &dyn Fn(f64) -> f64| {
        let s: f64 = pairs.iter().map(|(a, b)| (f(*a) / b).ln().powi(2)).sum();
        (s / pairs.len() as f64).sqrt()
    };
    let rp = rms(&|a| (p.intercept + p.slope * a.ln()).exp());
    let rl = rms(&|a| (l.intercept + l.slope * a.ln()).max(f64::MIN_POSITIVE));
    let (preferred, ratio) = if rp <= rl { ("power law", rl / rp) } else { ("logarithm", rp / rl) };
    Some(LawComparison {
        power_law: p,
        log_law: l,
        power_law_rms_relative: rp,
        log_law_rms_relative: rl,
        preferred,
        misfit_ratio: ratio,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_lines_and_known_standard_errors() {
        let f = linear(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-14 && (f.intercept - 1.0).abs() < 1e-14);
        assert!(f.slope_se.unwrap() < 1e-14);
        // y = x + (+1, −2, +1)/…: residuals (1, −2, 1)·0.1, Sxx = 2, s² = 0.06, se = √0.03.
        let f = linear(&[0.0, 1.0, 2.0], &[0.1, 0.8, 2.1]).unwrap();
        assert!((f.slope - 1.0).abs() < 1e-12, "{f:?}");
        assert!((f.slope_se.unwrap() - 0.03f64.sqrt()).abs() < 1e-12, "{f:?}");
        let p = power_law(&[1.0, 10.0, 100.0], &[2.0, 2.0 * 10f64.powf(0.36), 2.0 * 100f64.powf(0.36)]).unwrap();
        assert!((p.slope - 0.36).abs() < 1e-12);
        assert!(linear(&[1.0, 1.0], &[0.0, 1.0]).is_none());
        // Equal but for the last bits: no line either (the slope's error was 4·10¹⁵).
        let x = 0.01f64.ln();
        assert!(linear(&[x, f64::from_bits(x.to_bits() + 1), x], &[0.1, 0.2, 0.3]).is_none());
    }

    #[test]
    fn the_law_that_made_the_data_is_preferred() {
        let x: Vec<f64> = [433.0, 866.0, 1732.0, 3464.0, 6928.0].to_vec();
        let logy: Vec<f64> = x.iter().map(|a| 10.0 + 6.0 * a.ln()).collect();
        let powy: Vec<f64> = x.iter().map(|a| 3.0 * a.powf(0.5)).collect();
        assert_eq!(compare_laws(&x, &logy).unwrap().preferred, "logarithm");
        assert_eq!(compare_laws(&x, &powy).unwrap().preferred, "power law");
    }
}
