//! The V-cycle as a sequence of level operations, written once and run wherever the
//! operations are: on the host ([`super::Multigrid::apply`], rayon over rows) or on a GPU
//! next to the evaluation (`backend::gpu::multigrid`, one kernel per operation). Both run
//! the same operations in the same order with the same coefficients, so they differ only
//! by the device's rounding.
//!
//! Every operation is row-parallel with a fixed summation order and fused where a GPU
//! would otherwise write and re-read a vector: the Chebyshev step scales by the inverse
//! diagonal blocks, updates the step and the iterate in one pass per point.

/// A work vector of a level (3 reals per point of the level).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slot {
    /// Solution of the level's correction equation.
    X,
    /// Its right-hand side.
    B,
    /// Residual.
    R,
    /// Chebyshev step.
    D,
    /// Fine level only: the sum of the cycles so far (`cycles` > 1).
    Sol,
    /// Fine level only: the vector the preconditioner is applied to (read only).
    In,
}

/// What one application needs to know of a hierarchy.
#[derive(Debug, Clone)]
pub struct Schedule {
    /// Chebyshev coefficients per level (all but the coarsest).
    pub smoothers: Vec<Chebyshev>,
    /// V-cycles per application.
    pub cycles: usize,
}

/// The coefficients of Chebyshev iteration on D⁻¹A over [λ_max/range, λ_max] (Saad,
/// Iterative Methods, §12.3): the first step is d = z/θ, step k ≥ 1 is d ← s_k·d + t_k·z,
/// with z = D⁻¹r, and every step ends with x ← x + d.
#[derive(Debug, Clone, PartialEq)]
pub struct Chebyshev {
    pub theta: f64,
    /// (s_k, t_k) for k = 1 … degree − 1.
    pub steps: Vec<(f64, f64)>,
}

impl Chebyshev {
    pub fn new(lambda_max: f64, range: f64, degree: usize) -> Chebyshev {
        let (hi, lo) = (lambda_max, lambda_max / range);
        let (theta, delta) = (0.5 * (hi + lo), 0.5 * (hi - lo));
        let sigma = theta / delta;
        let mut rho = 1.0 / sigma;
        let steps = (1..degree)
            .map(|_| {
                let rho_new = 1.0 / (2.0 * sigma - rho);
                let st = (rho_new * rho, 2.0 * rho_new / delta);
                rho = rho_new;
                st
            })
            .collect();
        Chebyshev { theta, steps }
    }

    pub fn degree(&self) -> usize {
        self.steps.len() + 1
    }

    /// The coefficient table a device reads: θ, then s_k, t_k.
    pub fn table(&self) -> Vec<f64> {
        std::iter::once(self.theta).chain(self.steps.iter().flat_map(|&(s, t)| [s, t])).collect()
    }
}

/// The operations of a V-cycle on the levels of one hierarchy (level 0 the finest).
pub trait CycleOps {
    /// r ← b − A_l x.
    fn residual(&mut self, l: usize, x: Slot, b: Slot, r: Slot);
    /// Chebyshev step k on level l: z = D_l⁻¹·src with src = B when `from_zero` (then x = 0
    /// and r = b), else R; D and X updated as [`Chebyshev`] says (X read as zero when
    /// `from_zero`).
    fn chebyshev(&mut self, l: usize, k: usize, from_zero: bool);
    /// B_{l+1} ← Pᵀ R_l.
    fn restrict(&mut self, l: usize);
    /// X_l ← X_l + P X_{l+1}.
    fn interpolate_add(&mut self, l: usize);
    /// X_l ← A_l⁻¹ B_l on the coarsest level (the direct factor, on the host).
    fn coarse_solve(&mut self, l: usize);
    /// dst ← src on level l.
    fn copy(&mut self, l: usize, src: Slot, dst: Slot);
    /// dst ← dst + src on level l.
    fn add(&mut self, l: usize, src: Slot, dst: Slot);
}

/// One application: the fine level's X (or Sol, returned) ← B·In, B ≈ A⁻¹ by
/// `cycles` V-cycles from zero; each later cycle corrects from the residual of the sum.
pub fn apply<O: CycleOps>(ops: &mut O, s: &Schedule) -> Slot {
    ops.copy(0, Slot::In, Slot::B);
    v_cycle(ops, s, 0);
    if s.cycles == 1 {
        return Slot::X;
    }
    ops.copy(0, Slot::X, Slot::Sol);
    for _ in 1..s.cycles {
        ops.residual(0, Slot::Sol, Slot::In, Slot::B);
        v_cycle(ops, s, 0);
        ops.add(0, Slot::X, Slot::Sol);
    }
    Slot::Sol
}

/// X_l from zero for B_l: smooth, restrict the residual, correct from the coarser level,
/// smooth again with the same polynomial (so that the cycle is symmetric).
fn v_cycle<O: CycleOps>(ops: &mut O, s: &Schedule, l: usize) {
    if l == s.smoothers.len() {
        ops.coarse_solve(l);
        return;
    }
    let degree = s.smoothers[l].degree();
    for k in 0..degree {
        if k > 0 {
            ops.residual(l, Slot::X, Slot::B, Slot::R);
        }
        ops.chebyshev(l, k, k == 0);
    }
    ops.residual(l, Slot::X, Slot::B, Slot::R);
    ops.restrict(l);
    v_cycle(ops, s, l + 1);
    ops.interpolate_add(l);
    for k in 0..degree {
        ops.residual(l, Slot::X, Slot::B, Slot::R);
        ops.chebyshev(l, k, false);
    }
}
