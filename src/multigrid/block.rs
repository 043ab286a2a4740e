//! Symmetric matrices of 3×3 blocks over points, stored whole (both triangles) in compressed
//! rows: the operators of the multigrid hierarchy. Whole storage costs twice the memory of
//! a triangle but makes every product a row-parallel loop with no write conflicts, which is
//! what both the CPU threads here and a GPU kernel want. Every product sums each row in a
//! fixed order, so results do not depend on the thread count (bit-exact resume).

use super::prolongation::Prolongation;
use rayon::prelude::*;

pub type Block = [f64; 9];

/// Rows of points per parallel task: large enough to amortize scheduling.
const ROWS_PER_TASK: usize = 512;

#[derive(Debug, Clone)]
pub struct BlockMatrix {
    /// Points (rows and columns of blocks).
    pub n: usize,
    pub row_ptr: Vec<usize>,
    /// Column points of each row, ascending (the diagonal among them).
    pub cols: Vec<u32>,
    /// Row-major 3×3 blocks: `blocks[k][3a + b]` is the entry (3·row + a, 3·cols[k] + b).
    pub blocks: Vec<Block>,
}

impl BlockMatrix {
    pub fn nnz_blocks(&self) -> usize {
        self.cols.len()
    }

    pub fn bytes(&self) -> u64 {
        (self.blocks.len() * std::mem::size_of::<Block>() + self.cols.len() * 4 + self.row_ptr.len() * 8) as u64
    }

    /// Index of block (row, col), if it is in the pattern.
    pub fn find(&self, row: usize, col: usize) -> Option<usize> {
        let span = self.row_ptr[row]..self.row_ptr[row + 1];
        self.cols[span.clone()].binary_search(&(col as u32)).ok().map(|k| span.start + k)
    }

    /// The whole matrix's pattern (zero blocks) from a lower-triangle pattern in compressed
    /// columns over 3n unknowns (the Hessian's layout, `model::hessian`).
    pub fn pattern_from_lower(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> BlockMatrix {
        let mut nbrs: Vec<Vec<u32>> = (0..n as u32).map(|v| vec![v]).collect();
        for c in (0..3 * n).step_by(3) {
            for &r in &row_idx[col_ptr[c]..col_ptr[c + 1]] {
                let (v, w) = (c / 3, r / 3);
                if v != w {
                    nbrs[v].push(w as u32);
                    nbrs[w].push(v as u32);
                }
            }
        }
        let mut row_ptr = Vec::with_capacity(n + 1);
        row_ptr.push(0);
        let mut cols = Vec::new();
        for list in &mut nbrs {
            list.sort_unstable();
            list.dedup();
            cols.extend_from_slice(list);
            row_ptr.push(cols.len());
            *list = Vec::new();
        }
        BlockMatrix { n, row_ptr, blocks: vec![[0.0; 9]; cols.len()], cols }
    }

    /// The whole matrix of a lower triangle.
    pub fn from_lower(n: usize, col_ptr: &[usize], row_idx: &[usize], values: &[f64]) -> BlockMatrix {
        let mut m = BlockMatrix::pattern_from_lower(n, col_ptr, row_idx);
        m.fill_from_lower(col_ptr, row_idx, values);
        m
    }

    /// Overwrite the values from a lower triangle on the pattern this matrix was built from.
    pub fn fill_from_lower(&mut self, col_ptr: &[usize], row_idx: &[usize], values: &[f64]) {
        for b in &mut self.blocks {
            *b = [0.0; 9];
        }
        for c in 0..3 * self.n {
            let (v, a) = (c / 3, c % 3);
            let mut last = (usize::MAX, 0, 0);
            for s in col_ptr[c]..col_ptr[c + 1] {
                let r = row_idx[s];
                let (w, b) = (r / 3, r % 3);
                if last.0 != w {
                    let wv = self.find(w, v).expect("block of the pattern");
                    let vw = self.find(v, w).expect("block of the pattern");
                    last = (w, wv, vw);
                }
                let (_, wv, vw) = last;
                self.blocks[wv][3 * b + a] = values[s];
                self.blocks[vw][3 * a + b] = values[s];
            }
        }
    }

    /// y = A x.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.par_chunks_mut(3 * ROWS_PER_TASK).enumerate().for_each(|(t, yc)| {
            let first = t * ROWS_PER_TASK;
            for (i, yi) in yc.chunks_exact_mut(3).enumerate() {
                let v = first + i;
                let mut acc = [0.0; 3];
                for k in self.row_ptr[v]..self.row_ptr[v + 1] {
                    let w = self.cols[k] as usize;
                    let b = &self.blocks[k];
                    let xw = &x[3 * w..3 * w + 3];
                    for a in 0..3 {
                        acc[a] += b[3 * a] * xw[0] + b[3 * a + 1] * xw[1] + b[3 * a + 2] * xw[2];
                    }
                }
                yi.copy_from_slice(&acc);
            }
        });
    }

    /// r = b − A x.
    pub fn residual(&self, x: &[f64], b: &[f64], r: &mut [f64]) {
        self.multiply(x, r);
        r.par_iter_mut().zip(b.par_iter()).for_each(|(ri, bi)| *ri = bi - *ri);
    }

    /// The diagonal block of each row.
    pub fn diagonal_blocks(&self) -> Vec<Block> {
        (0..self.n).map(|v| self.blocks[self.find(v, v).expect("diagonal block")]).collect()
    }

    /// The Galerkin operator PᵀAP on the coarse points of `p` (a scalar interpolation
    /// applied to each of the three components alike).
    pub fn galerkin(&self, p: &Prolongation) -> BlockMatrix {
        let pt = p.transpose();
        let mut out = self.galerkin_pattern(p, &pt);
        self.galerkin_into(p, &pt, &mut out);
        out
    }

    /// The pattern of PᵀAP (zero blocks): coarse I couples to J where some fine f of I's
    /// support couples to some g of J's.
    pub fn galerkin_pattern(&self, p: &Prolongation, pt: &Prolongation) -> BlockMatrix {
        let nc = p.n_coarse;
        let rows: Vec<Vec<u32>> = split_rows(nc)
            .into_par_iter()
            .map(|rows| {
                let mut mark = vec![u32::MAX; nc];
                let mut out = Vec::new();
                for ci in rows {
                    let mut touched = Vec::new();
                    for (f, _) in pt.row(ci) {
                        for &g in &self.cols[self.row_ptr[f]..self.row_ptr[f + 1]] {
                            for (cj, _) in p.row(g as usize) {
                                if mark[cj] != ci as u32 {
                                    mark[cj] = ci as u32;
                                    touched.push(cj as u32);
                                }
                            }
                        }
                    }
                    touched.sort_unstable();
                    out.push(touched);
                }
                out
            })
            .flatten()
            .collect();
        let mut row_ptr = Vec::with_capacity(nc + 1);
        row_ptr.push(0);
        let mut cols = Vec::with_capacity(rows.iter().map(|r| r.len()).sum());
        for r in rows {
            cols.extend(r);
            row_ptr.push(cols.len());
        }
        BlockMatrix { n: nc, row_ptr, blocks: vec![[0.0; 9]; cols.len()], cols }
    }

    /// out ← PᵀAP on out's pattern (from [`BlockMatrix::galerkin_pattern`]), row by row with
    /// a dense accumulator per task (Gustavson's algorithm), in place: a refresh allocates
    /// no second copy of the coarse operator.
    pub fn galerkin_into(&self, p: &Prolongation, pt: &Prolongation, out: &mut BlockMatrix) {
        let nc = p.n_coarse;
        // Disjoint slices of out's blocks, one per task's rows.
        let mut tasks = Vec::new();
        let mut rest: &mut [Block] = &mut out.blocks;
        let mut taken = 0;
        for rows in split_rows(nc) {
            let end = out.row_ptr[rows.end];
            let (mine, tail) = std::mem::take(&mut rest).split_at_mut(end - taken);
            taken = end;
            rest = tail;
            tasks.push((rows, mine));
        }
        let (row_ptr, cols) = (&out.row_ptr, &out.cols);
        tasks.into_par_iter().for_each(|(rows, blocks)| {
            let mut acc = vec![[0.0; 9]; nc];
            let base = row_ptr[rows.start];
            for ci in rows {
                let span = row_ptr[ci]..row_ptr[ci + 1];
                for &c in &cols[span.clone()] {
                    acc[c as usize] = [0.0; 9];
                }
                for (f, wf) in pt.row(ci) {
                    for k in self.row_ptr[f]..self.row_ptr[f + 1] {
                        let g = self.cols[k] as usize;
                        let blk = &self.blocks[k];
                        for (cj, wg) in p.row(g) {
                            let w = wf * wg;
                            let a = &mut acc[cj];
                            for e in 0..9 {
                                a[e] += w * blk[e];
                            }
                        }
                    }
                }
                for k in span {
                    blocks[k - base] = acc[cols[k] as usize];
                }
            }
        });
    }

    /// The lower triangle in compressed columns over 3n unknowns (rows sorted, diagonal
    /// first in each column), for the direct solve of the coarsest level.
    pub fn to_lower(&self) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut col_ptr = Vec::with_capacity(3 * self.n + 1);
        col_ptr.push(0);
        let (mut row_idx, mut val) = (Vec::new(), Vec::new());
        self.visit_lower(|col_end, row, value| {
            if let Some(r) = row {
                row_idx.push(r);
                val.push(value);
            } else {
                debug_assert_eq!(col_end, row_idx.len());
                col_ptr.push(row_idx.len());
            }
        });
        (col_ptr, row_idx, val)
    }

    /// The values of [`BlockMatrix::to_lower`] alone, into `val` (its pattern is fixed):
    /// what a refactorization needs without rebuilding the pattern.
    pub fn lower_values_into(&self, val: &mut Vec<f64>) {
        val.clear();
        self.visit_lower(|_, row, value| {
            if row.is_some() {
                val.push(value);
            }
        });
    }

    /// The lower triangle column by column: `f(entries so far, Some(row), value)` per
    /// entry and `f(entries so far, None, 0)` at the end of each column. Column 3v+a holds
    /// rows 3w+b with w ≥ v (b ≥ a where w = v); block (w, v) is the transpose of (v, w),
    /// so its entry (b, a) is (v, w)'s entry (a, b).
    fn visit_lower(&self, mut f: impl FnMut(usize, Option<usize>, f64)) {
        let mut count = 0;
        for v in 0..self.n {
            for a in 0..3 {
                for k in self.row_ptr[v]..self.row_ptr[v + 1] {
                    let w = self.cols[k] as usize;
                    if w < v {
                        continue;
                    }
                    for b in if w == v { a..3 } else { 0..3 } {
                        f(count, Some(3 * w + b), self.blocks[k][3 * a + b]);
                        count += 1;
                    }
                }
                f(count, None, 0.0);
            }
        }
    }
}

/// Contiguous ranges of rows, a few per thread, for tasks with their own accumulator.
fn split_rows(n: usize) -> Vec<std::ops::Range<usize>> {
    let tasks = (4 * rayon::current_num_threads()).clamp(1, n.max(1));
    let per = n.div_ceil(tasks).max(1);
    (0..n.div_ceil(per)).map(|t| t * per..((t + 1) * per).min(n)).collect()
}

/// Σ aᵢbᵢ in a fixed order (chunk sums, then their sum), whatever the thread count.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(3 * ROWS_PER_TASK)
        .zip(b.par_chunks(3 * ROWS_PER_TASK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    parts.iter().sum()
}
