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

    /// The whole matrix from a lower-triangle pattern in compressed columns over 3n unknowns
    /// (the Hessian's layout, `model::hessian`): the block pattern and, for each of the
    /// lower triangle's entries, where it lands.
    pub fn from_lower(n: usize, col_ptr: &[usize], row_idx: &[usize], values: &[f64]) -> BlockMatrix {
        let mut nbrs: Vec<Vec<u32>> = (0..n as u32).map(|v| vec![v]).collect();
        for c in 0..3 * n {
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
        let mut m = BlockMatrix { n, row_ptr, blocks: vec![[0.0; 9]; cols.len()], cols };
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
    /// applied to each of the three components alike), row by row with a dense
    /// accumulator per task (Gustavson's algorithm).
    pub fn galerkin(&self, p: &Prolongation) -> BlockMatrix {
        let nc = p.n_coarse;
        let pt = p.transpose();
        // Contiguous ranges of coarse rows, one dense accumulator each.
        let tasks = (4 * rayon::current_num_threads()).clamp(1, nc.max(1));
        let per = nc.div_ceil(tasks).max(1);
        let parts: Vec<(Vec<usize>, Vec<u32>, Vec<Block>)> = (0..nc.div_ceil(per))
            .into_par_iter()
            .map(|t| {
                let rows = t * per..((t + 1) * per).min(nc);
                let (mut mark, mut acc) = (vec![u32::MAX; nc], vec![[0.0; 9]; nc]);
                let (mut lens, mut cols, mut blocks) = (Vec::new(), Vec::new(), Vec::new());
                let mut touched: Vec<u32> = Vec::new();
                for ci in rows {
                    touched.clear();
                    for (f, wf) in pt.row(ci) {
                        for k in self.row_ptr[f]..self.row_ptr[f + 1] {
                            let g = self.cols[k] as usize;
                            let blk = &self.blocks[k];
                            for (cj, wg) in p.row(g) {
                                let w = wf * wg;
                                if mark[cj] != ci as u32 {
                                    mark[cj] = ci as u32;
                                    acc[cj] = [0.0; 9];
                                    touched.push(cj as u32);
                                }
                                let a = &mut acc[cj];
                                for e in 0..9 {
                                    a[e] += w * blk[e];
                                }
                            }
                        }
                    }
                    touched.sort_unstable();
                    lens.push(touched.len());
                    cols.extend_from_slice(&touched);
                    blocks.extend(touched.iter().map(|&c| acc[c as usize]));
                }
                (lens, cols, blocks)
            })
            .collect();
        let mut row_ptr = Vec::with_capacity(nc + 1);
        row_ptr.push(0);
        let total: usize = parts.iter().map(|r| r.1.len()).sum();
        let (mut cols, mut blocks) = (Vec::with_capacity(total), Vec::with_capacity(total));
        for (lens, c, b) in parts {
            for l in lens {
                row_ptr.push(row_ptr.last().unwrap() + l);
            }
            cols.extend(c);
            blocks.extend(b);
        }
        BlockMatrix { n: nc, row_ptr, cols, blocks }
    }

    /// The lower triangle in compressed columns over 3n unknowns (rows sorted, diagonal
    /// first in each column), for the direct solve of the coarsest level.
    pub fn to_lower(&self) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut col_ptr = Vec::with_capacity(3 * self.n + 1);
        col_ptr.push(0);
        let (mut row_idx, mut val) = (Vec::new(), Vec::new());
        for v in 0..self.n {
            // Column 3v+a holds rows 3w+b with w ≥ v (b ≥ a where w = v); block (w, v) is
            // the transpose of (v, w), so its entry (b, a) is (v, w)'s entry (a, b).
            for a in 0..3 {
                for k in self.row_ptr[v]..self.row_ptr[v + 1] {
                    let w = self.cols[k] as usize;
                    if w < v {
                        continue;
                    }
                    for b in if w == v { a..3 } else { 0..3 } {
                        row_idx.push(3 * w + b);
                        val.push(self.blocks[k][3 * a + b]);
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        (col_ptr, row_idx, val)
    }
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
