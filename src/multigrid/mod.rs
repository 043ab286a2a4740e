//! A geometric multigrid preconditioner for the Gauss–Newton Hessian, whose memory grows
//! linearly with the lattice (issue 15): the sparse direct factor fills like n·log n and
//! needs 16 GB of values alone at a million points; the hierarchy here needs the matrix's
//! own size once more, a third of it for the coarse levels, and one direct factor of a few
//! thousand points at the bottom.
//!
//! The levels are the lattice's own: the sheet is a hexagon of n rings mapped radially
//! (`lattice::hexagon`), and the hexagon of ⌈n/2⌉ rings refines to it by Loop subdivision
//! ([`prolongation`]). Each coarse operator is the Galerkin product PᵀAP, so no coarse
//! geometry or physics is needed and the hierarchy is exact for rigid motions. Smoothing is
//! Chebyshev-accelerated point-block Jacobi (the 3×3 block of each point inverts the local
//! split between in-plane stretching and out-of-plane bending stiffness); it uses only
//! matrix–vector products and per-point blocks, the operations a GPU does well. One
//! V-cycle with the same polynomial before and after the coarse correction is a fixed,
//! symmetric positive definite operator, as L-BFGS needs of its initial inverse Hessian.

pub mod block;
pub mod cycle;
pub mod prolongation;

use crate::config::MultigridConfig;
use crate::sparse::SparseFactor;
use block::{dot, Block, BlockMatrix};
use cycle::{Chebyshev, CycleOps, Schedule, Slot};
use nalgebra::Matrix3;
use prolongation::{coarse_rings, loop_subdivision, Prolongation};
use rayon::prelude::*;
use serde::Serialize;

static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Lanczos steps that estimate the largest eigenvalue of D⁻¹A on each level.
const LANCZOS_STEPS: usize = 12;
/// Margin above the Lanczos estimate (a lower bound) for the smoother's upper end.
const LAMBDA_MARGIN: f64 = 1.1;

struct Level {
    a: BlockMatrix,
    /// Inverses of the diagonal blocks.
    dinv: Vec<Block>,
    lambda_max: f64,
    /// The smoother's coefficients for this λ_max.
    smoother: Chebyshev,
    /// Interpolation from the next coarser level (None on the coarsest).
    p: Option<Prolongation>,
    pt: Option<Prolongation>,
    rings: usize,
    // Work vectors: solution, right-hand side, residual, step, scaled residual, and on
    // the fine level the sum of several cycles.
    x: Vec<f64>,
    b: Vec<f64>,
    r: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    sol: Vec<f64>,
}

pub struct Multigrid {
    params: MultigridConfig,
    levels: Vec<Level>,
    coarse: Option<SparseFactor>,
    coarse_lower: (Vec<usize>, Vec<usize>),
    /// The coarsest operator's lower-triangle values, refilled in place at every build.
    coarse_values: Vec<f64>,
    /// The fine operator's diagonal blocks before the shift.
    fine_diagonal: Vec<Block>,
    /// Distinguishes hierarchies (`id`, unique in the process) and their values
    /// (`generation`, one more at every build), so that a device copy knows when it is stale.
    id: u64,
    generation: u64,
}

/// Where a level sits in the hierarchy, for summaries and benchmarks.
#[derive(Debug, Clone, Serialize)]
pub struct LevelInfo {
    pub rings: usize,
    pub points: usize,
    pub blocks: usize,
    pub lambda_max: f64,
}

impl Multigrid {
    /// The hierarchy for a sheet built from a hexagon of rings (`lattice::hexagon`; the
    /// ring count follows from the points), on the pattern
    /// (lower triangle, compressed columns over 3 components per point) of its Hessian.
    /// Values come with [`Multigrid::setup`]. Held points' rows are left out of the coarse
    /// levels.
    pub fn new(
        held: &[bool],
        col_ptr: &[usize],
        row_idx: &[usize],
        params: MultigridConfig,
    ) -> Result<Multigrid, String> {
        params.check().map_err(|(f, why)| format!("solver.multigrid.{f} {why}"))?;
        let n = held.len();
        // n = 3r(r + 1) + 1 for a hexagon of r rings.
        let rings = ((((12 * n.max(1) - 3) as f64).sqrt() - 3.0) / 6.0).round() as usize;
        if n != 3 * rings * (rings + 1) + 1 {
            return Err(format!(
                "the multigrid preconditioner needs the lattice's hexagon of rings: {n} points is not one"
            ));
        }
        let mut levels = vec![Level::new(BlockMatrix::pattern_from_lower(n, col_ptr, row_idx), rings)];
        let mut r = rings;
        while 3 * r * (r + 1) + 1 > params.coarse_points && r > 1 {
            let mut p = loop_subdivision(r);
            if levels.len() == 1 {
                p.drop_rows(|f| !held[f]);
            }
            let pt = p.transpose();
            let last = levels.last_mut().unwrap();
            let coarse = last.a.galerkin_pattern(&p, &pt);
            (last.p, last.pt) = (Some(p), Some(pt));
            r = coarse_rings(r);
            levels.push(Level::new(coarse, r));
        }
        let (col_ptr_c, row_idx_c, _) = levels.last().unwrap().a.to_lower();
        Ok(Multigrid {
            params,
            levels,
            coarse: None,
            coarse_lower: (col_ptr_c, row_idx_c),
            coarse_values: Vec::new(),
            fine_diagonal: Vec::new(),
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            generation: 0,
        })
    }

    /// Load the fine operator: the Hessian's lower triangle on the pattern given to `new`
    /// (the caller may drop its values afterwards; [`Multigrid::build`] uses this copy).
    pub fn load(&mut self, col_ptr: &[usize], row_idx: &[usize], values: &[f64]) {
        let fine = &mut self.levels[0].a;
        fine.fill_from_lower(col_ptr, row_idx, values);
        self.fine_diagonal = (0..fine.n).map(|v| fine.blocks[fine.find(v, v).expect("diagonal block")]).collect();
    }

    /// With the loaded operator plus the relative diagonal shift μ·|Aᵢᵢ|: every level's
    /// operator, its smoother and the coarsest factor. False if the coarsest level is not
    /// definite.
    pub fn build(&mut self, mu: f64) -> bool {
        {
            let fine = &mut self.levels[0].a;
            for (v, d0) in self.fine_diagonal.iter().enumerate() {
                let k = fine.find(v, v).expect("diagonal block");
                fine.blocks[k] = *d0;
                for c in 0..3 {
                    let d = &mut fine.blocks[k][4 * c];
                    *d += mu * d.abs() + f64::MIN_POSITIVE;
                }
            }
        }
        for l in 0..self.levels.len() {
            if l + 1 < self.levels.len() {
                let (fine, coarse) = self.levels.split_at_mut(l + 1);
                let f = &fine[l];
                f.a.galerkin_into(f.p.as_ref().unwrap(), f.pt.as_ref().unwrap(), &mut coarse[0].a);
            }
            let level = &mut self.levels[l];
            level.dinv = level.a.diagonal_blocks().iter().map(invert).collect();
            level.lambda_max = LAMBDA_MARGIN * level.largest_eigenvalue();
            level.smoother = Chebyshev::new(level.lambda_max, self.params.smoothing_range, self.params.degree);
        }
        self.generation += 1;
        let last = self.levels.last().unwrap();
        last.a.lower_values_into(&mut self.coarse_values);
        if self.coarse.is_none() {
            let (c, r) = &self.coarse_lower;
            match SparseFactor::new(3 * last.a.n, c.clone(), r.clone()) {
                Ok(f) => self.coarse = Some(f),
                Err(_) => return false,
            }
        }
        let (f, val) = (self.coarse.as_mut().unwrap(), &self.coarse_values);
        let diag: Vec<f64> = f.diagonal_slots().map(|s| val[s].abs()).collect();
        let mut eps = 1e-14;
        while eps <= 1e-6 {
            let shift: Vec<f64> = diag.iter().map(|d| eps * d + f64::MIN_POSITIVE).collect();
            if f.factor(val, &shift) {
                return true;
            }
            eps *= 100.0;
        }
        false
    }

    /// [`Multigrid::load`] and [`Multigrid::build`] in one.
    pub fn setup(&mut self, col_ptr: &[usize], row_idx: &[usize], values: &[f64], mu: f64) -> bool {
        self.load(col_ptr, row_idx, values);
        self.build(mu)
    }

    /// v ← B v, B ≈ A⁻¹ (`cycles` V-cycles from zero), on the host.
    pub fn apply(&mut self, v: &mut [f64]) {
        let schedule = self.schedule();
        if schedule.cycles > 1 && self.levels[0].sol.is_empty() {
            self.levels[0].sol = vec![0.0; v.len()];
        }
        let coarse = self.coarse.as_mut().expect("multigrid set up");
        let out = cycle::apply(&mut HostOps { levels: &mut self.levels, coarse, input: &*v }, &schedule);
        v.copy_from_slice(self.levels[0].slot_mut(out));
    }

    /// The coefficients of one application (after a build).
    pub fn schedule(&self) -> Schedule {
        let smoothers = self.levels[..self.levels.len() - 1].iter().map(|l| l.smoother.clone()).collect();
        Schedule { smoothers, cycles: self.params.cycles }
    }

    /// Solve the coarsest level's system in place (the host part of a device's cycle).
    pub fn coarse_solve(&mut self, x: &mut [f64]) {
        self.coarse.as_mut().expect("multigrid set up").solve(x);
    }

    /// The hierarchy's identity and the build its values come from.
    pub fn version(&self) -> (u64, u64) {
        (self.id, self.generation)
    }

    /// What a device needs of each level: operator, inverse diagonal blocks and
    /// transfers (finest first).
    pub fn level_views(&self) -> Vec<LevelView<'_>> {
        self.levels.iter().map(|l| LevelView { a: &l.a, dinv: &l.dinv, p: l.p.as_ref(), pt: l.pt.as_ref() }).collect()
    }

    pub fn levels(&self) -> Vec<LevelInfo> {
        self.levels
            .iter()
            .map(|l| LevelInfo { rings: l.rings, points: l.a.n, blocks: l.a.nnz_blocks(), lambda_max: l.lambda_max })
            .collect()
    }

    /// Bytes held: operators, interpolations, smoother blocks, work vectors and the
    /// coarsest factor.
    pub fn bytes(&self) -> u64 {
        let per_level: u64 = self
            .levels
            .iter()
            .map(|l| {
                l.a.bytes()
                    + l.p.as_ref().map_or(0, |p| p.bytes())
                    + l.pt.as_ref().map_or(0, |p| p.bytes())
                    + (l.dinv.len() * 72) as u64
                    + (5 * 24 * l.a.n) as u64
            })
            .sum();
        per_level + self.coarse.as_ref().map_or(0, |f| f.factor_bytes())
    }

    pub fn coarse_factor_nnz(&self) -> usize {
        self.coarse.as_ref().map_or(0, |f| f.factor_nnz())
    }
}

/// One level's matrices, as a device copies them.
pub struct LevelView<'a> {
    pub a: &'a BlockMatrix,
    pub dinv: &'a [Block],
    /// Interpolation from the next coarser level and its transpose (None on the coarsest).
    pub p: Option<&'a Prolongation>,
    pub pt: Option<&'a Prolongation>,
}

/// The cycle's operations on the host's level vectors.
struct HostOps<'a> {
    levels: &'a mut [Level],
    coarse: &'a mut SparseFactor,
    input: &'a [f64],
}

impl HostOps<'_> {
    /// f(level, the input, out) with level l's vector `out` taken out of the level, so
    /// that its other vectors can be read beside it.
    fn with_out(&mut self, l: usize, out: Slot, f: impl FnOnce(&Level, &[f64], &mut [f64])) {
        let mut v = std::mem::take(self.levels[l].slot_mut(out));
        f(&self.levels[l], self.input, &mut v);
        *self.levels[l].slot_mut(out) = v;
    }
}

fn read<'b>(level: &'b Level, input: &'b [f64], s: Slot) -> &'b [f64] {
    match s {
        Slot::X => &level.x,
        Slot::B => &level.b,
        Slot::R => &level.r,
        Slot::D => &level.d,
        Slot::Sol => &level.sol,
        Slot::In => input,
    }
}

impl CycleOps for HostOps<'_> {
    fn residual(&mut self, l: usize, x: Slot, b: Slot, r: Slot) {
        self.with_out(l, r, |lv, inp, out| lv.a.residual(read(lv, inp, x), read(lv, inp, b), out));
    }

    fn chebyshev(&mut self, l: usize, k: usize, from_zero: bool) {
        let Level { dinv, smoother, x, b, r, d, z, .. } = &mut self.levels[l];
        block_scale(dinv, if from_zero { b } else { r }, z);
        if k == 0 {
            let theta = smoother.theta;
            d.par_iter_mut().zip(z.par_iter()).for_each(|(d, z)| *d = z / theta);
        } else {
            let (s, t) = smoother.steps[k - 1];
            d.par_iter_mut().zip(z.par_iter()).for_each(|(d, z)| *d = s * *d + t * z);
        }
        if from_zero {
            x.iter_mut().for_each(|x| *x = 0.0);
        }
        x.par_iter_mut().zip(d.par_iter()).for_each(|(x, d)| *x += d);
    }

    fn restrict(&mut self, l: usize) {
        let (fine, coarse) = self.levels.split_at_mut(l + 1);
        let f = &fine[l];
        restrict(f.pt.as_ref().expect("a finer level"), &f.r, &mut coarse[0].b);
    }

    fn interpolate_add(&mut self, l: usize) {
        let (fine, coarse) = self.levels.split_at_mut(l + 1);
        let f = &mut fine[l];
        f.p.as_ref().expect("a finer level").interpolate_add(&coarse[0].x, &mut f.x);
    }

    fn coarse_solve(&mut self, l: usize) {
        let level = &mut self.levels[l];
        level.x.copy_from_slice(&level.b);
        self.coarse.solve(&mut level.x);
    }

    fn copy(&mut self, l: usize, src: Slot, dst: Slot) {
        self.with_out(l, dst, |lv, inp, out| out.copy_from_slice(read(lv, inp, src)));
    }

    fn add(&mut self, l: usize, src: Slot, dst: Slot) {
        self.with_out(l, dst, |lv, inp, out| out.iter_mut().zip(read(lv, inp, src)).for_each(|(o, s)| *o += s));
    }
}

impl Level {
    fn new(a: BlockMatrix, rings: usize) -> Level {
        let n3 = 3 * a.n;
        Level {
            a,
            dinv: Vec::new(),
            lambda_max: 0.0,
            smoother: Chebyshev::new(1.0, 2.0, 1),
            p: None,
            pt: None,
            rings,
            x: vec![0.0; n3],
            b: vec![0.0; n3],
            r: vec![0.0; n3],
            d: vec![0.0; n3],
            z: vec![0.0; n3],
            sol: Vec::new(),
        }
    }

    fn slot_mut(&mut self, s: Slot) -> &mut Vec<f64> {
        match s {
            Slot::X => &mut self.x,
            Slot::B => &mut self.b,
            Slot::R => &mut self.r,
            Slot::D => &mut self.d,
            Slot::Sol => &mut self.sol,
            Slot::In => unreachable!("the input is not a level's vector"),
        }
    }

    /// The largest eigenvalue of D⁻¹A by Lanczos in the D inner product from a fixed
    /// start vector (the same estimate on every run: resumed runs stay bit-exact).
    fn largest_eigenvalue(&mut self) -> f64 {
        let n3 = 3 * self.a.n;
        let diag = self.a.diagonal_blocks();
        let dmul = |u: &[f64], out: &mut [f64]| block_scale(&diag, u, out);
        let mut q: Vec<f64> = (0..n3).map(|i| 1.0 + 0.5 * ((i as f64 * 0.618_033_988_749).fract() - 0.5)).collect();
        let mut dq = vec![0.0; n3];
        dmul(&q, &mut dq);
        let s = dot(&q, &dq).sqrt();
        q.iter_mut().for_each(|v| *v /= s);
        let (mut q_prev, mut aq, mut u) = (vec![0.0; n3], vec![0.0; n3], vec![0.0; n3]);
        let (mut alpha, mut beta) = (Vec::new(), Vec::new());
        for _ in 0..LANCZOS_STEPS.min(n3) {
            self.a.multiply(&q, &mut aq);
            let a_j = dot(&q, &aq);
            block_scale(&self.dinv, &aq, &mut u);
            let b_prev = beta.last().copied().unwrap_or(0.0);
            u.iter_mut().zip(q.iter().zip(&q_prev)).for_each(|(u, (q, qp))| *u -= a_j * q + b_prev * qp);
            alpha.push(a_j);
            dmul(&u, &mut dq);
            let b_j = dot(&u, &dq).max(0.0).sqrt();
            if !(b_j > 1e-300) {
                break;
            }
            beta.push(b_j);
            std::mem::swap(&mut q_prev, &mut q);
            q.iter_mut().zip(&u).for_each(|(q, u)| *q = u / b_j);
        }
        let k = alpha.len();
        let t = nalgebra::DMatrix::from_fn(k, k, |i, j| {
            if i == j {
                alpha[i]
            } else if i + 1 == j || j + 1 == i {
                beta[i.min(j)]
            } else {
                0.0
            }
        });
        nalgebra::SymmetricEigen::new(t).eigenvalues.iter().copied().fold(f64::MIN_POSITIVE, f64::max)
    }
}

/// out = blockdiag(blocks) · u.
fn block_scale(blocks: &[Block], u: &[f64], out: &mut [f64]) {
    out.par_chunks_mut(3).zip(u.par_chunks(3)).zip(blocks.par_iter()).for_each(|((o, u), b)| {
        for a in 0..3 {
            o[a] = b[3 * a] * u[0] + b[3 * a + 1] * u[1] + b[3 * a + 2] * u[2];
        }
    });
}

/// coarse = Pᵀ fine, per component.
fn restrict(pt: &Prolongation, fine: &[f64], coarse: &mut [f64]) {
    coarse.par_chunks_mut(3).enumerate().for_each(|(c, xc)| {
        let mut acc = [0.0; 3];
        for (f, w) in pt.row(c) {
            for k in 0..3 {
                acc[k] += w * fine[3 * f + k];
            }
        }
        xc.copy_from_slice(&acc);
    });
}

/// The inverse of a (symmetric positive definite) diagonal block; its diagonal's inverse
/// where it is singular in rounding.
fn invert(b: &Block) -> Block {
    let m = Matrix3::from_row_slice(b);
    match m.try_inverse() {
        Some(inv) if inv.iter().all(|v| v.is_finite()) => {
            let mut out = [0.0; 9];
            for a in 0..3 {
                for c in 0..3 {
                    out[3 * a + c] = inv[(a, c)];
                }
            }
            out
        }
        _ => {
            let mut out = [0.0; 9];
            for a in 0..3 {
                out[4 * a] = if b[4 * a] != 0.0 { 1.0 / b[4 * a] } else { 0.0 };
            }
            out
        }
    }
}
