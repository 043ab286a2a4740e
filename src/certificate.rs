//! The stability certificate of a state: the lowest eigenvalues of the exact Hessian, so a
//! converged state is known to be a minimum, a saddle or marginal, whichever method found it.
//!
//! The eigenvalues are those of the pencil (H, D), D = diag|H|, i.e. of the dimensionless
//! D^{-1/2} H D^{-1/2}: without the scaling the stiff stretching entries (∝ Yh/a²) would
//! set the scale and the soft bending modes (∝ Yh³/a⁴) that decide stability would drown.
//! They are found by shift-invert Lanczos with full reorthogonalization on a Cholesky
//! factor of H + σD (σ raised ×10 until the factorization is definite: the σ needed is
//! itself a bound, λ_min > −σ), so the few lowest modes converge in a few tens of solves.
//! Held points take no part, and the exact zero mode of every scene with a ring, rotation
//! about the axis (DESIGN, "after Gauss–Newton"), is projected out and named.

use crate::model::hessian::{HessianKind, HessianPattern};
use crate::model::Model;
use crate::sparse::SparseFactor;
use nalgebra::{DMatrix, SymmetricEigen};
use rand::Rng;
use rand::SeedableRng;
use serde::Serialize;
use std::time::Instant;

/// Lowest eigenvalues reported.
const REPORTED: usize = 6;
/// Lanczos steps (each one solve with the factor).
const STEPS: usize = 40;
/// First shift tried, relative to the diagonal.
const SIGMA0: f64 = 1e-10;
/// |λ| below this (relative to the diagonal) is marginal: about 100× the rounding level of
/// the scaled Hessian, whose O(1) entries are sums of some twenty per-triangle terms.
pub const MARGINAL: f64 = 1e-13;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stability {
    Minimum,
    Saddle,
    Marginal,
}

#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Certificate {
    pub stability: Stability,
    /// The lowest eigenvalues of D^{-1/2} H D^{-1/2}, ascending, rotation about the axis
    /// excluded.
    pub lowest_eigenvalues: Vec<f64>,
    /// Their Lanczos residual bounds (same units).
    pub residuals: Vec<f64>,
    /// |λ| ≤ this counts as marginal.
    pub marginal_tolerance: f64,
    /// The shift σ the factorization needed (λ_min > −σ).
    pub shift: f64,
    /// The rotation about the axis, removed as the exact zero mode where it is a symmetry
    /// (`rotation_generator`); its Rayleigh quotient (≈ 0) says how exact it is.
    pub rotation_mode: f64,
    pub lanczos_steps: usize,
    pub seconds: f64,
    /// The lowest mode as a displacement field (max point norm 1), for a saddle.
    #[serde(skip)]
    pub negative_mode: Option<Vec<f64>>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
fn normalize(v: &mut [f64]) -> f64 {
    let n = dot(v, v).sqrt();
    if n > 0.0 {
        v.iter_mut().for_each(|c| *c /= n);
    }
    n
}

/// Certify the state x of model m.
pub fn certify(m: &Model, x: &[f64]) -> Result<Certificate, String> {
    let pattern = HessianPattern::new(m, HessianKind::Exact);
    let h = pattern.assemble(m, x);
    let mut factor = pattern.factor()?;
    certify_with(m, x, &h, &pattern, &mut factor)
}

/// The same with the exact Hessian `h` at x already assembled on `pattern`, and a factor
/// of that pattern to reuse (Newton's, when it looks for a way off a saddle).
pub fn certify_with(
    m: &Model,
    x: &[f64],
    h: &[f64],
    pattern: &HessianPattern,
    factor: &mut SparseFactor,
) -> Result<Certificate, String> {
    let t = Instant::now();
    if h.iter().any(|v| !v.is_finite()) {
        return Err("the Hessian has non-finite entries".into());
    }
    let dim = pattern.dim;
    let diag: Vec<f64> = factor.diagonal_slots().map(|s| h[s].abs().max(f64::MIN_POSITIVE)).collect();
    let free: Vec<bool> = (0..dim).map(|i| !m.held[i / 3]).collect();
    let sq: Vec<f64> = diag.iter().map(|d| d.sqrt()).collect();

    let mut sigma = SIGMA0;
    loop {
        let shift: Vec<f64> = diag.iter().map(|d| sigma * d).collect();
        if factor.factor(h, &shift) {
            break;
        }
        if sigma >= 1.0 {
            return Err("H + D is not definite: the Hessian is far from any minimum".into());
        }
        sigma *= 10.0;
    }

    // The rotation generator e_z × x, in the scaled space (zero where rotation is not a
    // symmetry of the scene: no exact zero mode to remove).
    let mut rot: Vec<f64> = match m.rotation_generator(x) {
        Some(r) => r.iter().zip(&sq).map(|(a, s)| a * s).collect(),
        None => vec![0.0; dim],
    };
    normalize(&mut rot);
    let unscaled = |v: &[f64]| -> Vec<f64> { v.iter().zip(&sq).map(|(a, s)| a / s).collect() };
    let rotation_mode = {
        let r = unscaled(&rot);
        dot(&r, &pattern.multiply(h, &r))
    };
    let project = |v: &mut [f64]| {
        let c = dot(v, &rot);
        v.iter_mut().zip(&rot).zip(&free).for_each(|((a, r), &f)| *a = if f { *a - c * r } else { 0.0 });
    };

    // Lanczos on (Ĥ + σI)⁻¹ = D^{1/2} (H + σD)⁻¹ D^{1/2}.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let mut q: Vec<f64> = (0..dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
    project(&mut q);
    normalize(&mut q);
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(STEPS);
    let (mut alpha, mut beta) = (Vec::new(), Vec::new());
    for _ in 0..STEPS.min(dim) {
        let mut w: Vec<f64> = q.iter().zip(&sq).map(|(a, s)| a * s).collect();
        factor.solve(&mut w);
        w.iter_mut().zip(&sq).for_each(|(a, s)| *a *= s);
        project(&mut w);
        alpha.push(dot(&w, &q));
        basis.push(q);
        // Full reorthogonalization, twice (Kahan's "twice is enough").
        for _ in 0..2 {
            for b in &basis {
                let c = dot(&w, b);
                w.iter_mut().zip(b).for_each(|(a, bb)| *a -= c * bb);
            }
        }
        let bn = normalize(&mut w);
        beta.push(bn);
        if bn < 1e-300 {
            break;
        }
        q = w;
    }
    let k = alpha.len();
    let mut tm = DMatrix::zeros(k, k);
    for i in 0..k {
        tm[(i, i)] = alpha[i];
        if i + 1 < k {
            tm[(i, i + 1)] = beta[i];
            tm[(i + 1, i)] = beta[i];
        }
    }
    let eig = SymmetricEigen::new(tm);
    // θ = 1/(λ + σ): the largest θ are the lowest λ.
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut lowest = Vec::new();
    let mut residuals = Vec::new();
    for &i in order.iter().take(REPORTED) {
        let th = eig.eigenvalues[i];
        lowest.push(1.0 / th - sigma);
        // ‖(Ĥ+σ)⁻¹y − θy‖ ≤ β_k |s_k|; in λ: δλ ≈ δθ/θ².
        residuals.push(beta[k - 1] * eig.eigenvectors[(k - 1, i)].abs() / (th * th));
    }
    let l0 = lowest[0];
    let stability = if l0 < -MARGINAL {
        Stability::Saddle
    } else if l0 <= MARGINAL {
        Stability::Marginal
    } else {
        Stability::Minimum
    };
    let negative_mode = (stability == Stability::Saddle).then(|| {
        let i = order[0];
        let mut y = vec![0.0; dim];
        for (j, b) in basis.iter().enumerate() {
            let c = eig.eigenvectors[(j, i)];
            y.iter_mut().zip(b).for_each(|(a, bb)| *a += c * bb);
        }
        let mut mode = unscaled(&y);
        let mx = mode.chunks(3).map(|p| dot(p, p).sqrt()).fold(0.0, f64::max);
        if mx > 0.0 {
            mode.iter_mut().for_each(|c| *c /= mx);
        }
        mode
    });
    Ok(Certificate {
        stability,
        lowest_eigenvalues: lowest,
        residuals,
        marginal_tolerance: MARGINAL,
        shift: sigma,
        rotation_mode,
        lanczos_steps: k,
        seconds: t.elapsed().as_secs_f64(),
        negative_mode,
    })
}

/// x ← x + amplitude·(smallest local spacing)·mode: the step off a saddle.
pub fn step_along(x: &mut [f64], mode: &[f64], spacing: &[f64], held: &[bool], amplitude: f64) {
    let a = amplitude * spacing.iter().cloned().fold(f64::INFINITY, f64::min);
    for (v, (xp, mp)) in x.chunks_mut(3).zip(mode.chunks(3)).enumerate() {
        if !held[v] {
            xp.iter_mut().zip(mp).for_each(|(c, d)| *c += a * d);
        }
    }
}
