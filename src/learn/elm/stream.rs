//! `[H | Y]` in blocks of training rows, never held whole, and the two
//! passes a fit makes over it: the Gram matrix `[H | Y]'[H | Y]` and the
//! residual product `H'(Y - H beta)`, each summed over blocks in an order
//! fixed by the shapes alone.

use rayon::prelude::*;

use super::hyperparams::Activation;
use super::layers::Layers;
use super::packed::{BLOCK, Chunk, Neuron, OUTPUT_GROUP, Packed, with_neuron};
use crate::matrix::RowMatrix;
use crate::simd::{Lanes, dispatch, reduce_sum};

/// Rows of `[H | Y]` a fit computes and consumes at a time: 64 rows of the
/// paper's 6 chunks are 24 KiB, so the Gram and residual passes over them
/// run from L1, and the scratch is small enough for malloc to reuse.
pub(super) const SUB_ROWS: usize = 64;

/// `g += a'a` on and above the diagonal's tiles, for `a` given as rows of
/// `width` chunks and `g` as `8 width` rows of `width` chunks. Each tile of
/// `g` is accumulated in registers over the rows, one fused step per row in
/// row order, then added to `g`: the order of every sum is fixed by the
/// shapes alone, whatever the tile size. With 32 registers tiles are 8 rows
/// by up to three chunks side by side (24 accumulators), so each row's 8
/// broadcast values of chunk `ib` serve 24 fused steps instead of 8 and the
/// loads stop limiting; AVX2's 16 ymm hold 4 rows by one chunk (8 ymm),
/// since the 8 x 3 tile there would spill to the stack on every step.
#[inline(always)]
fn gram_kernel<S: Lanes>(s: S, a: &[Chunk], width: usize, g: &mut [Chunk]) {
    if S::REGISTERS >= 32 {
        gram_kernel_tiled::<S, 8, 3>(s, a, width, g);
    } else {
        // 16 ymm: 4 rows of one chunk are 8 accumulators, beside the two
        // halves of the column chunk and a broadcast.
        gram_kernel_tiled::<S, 4, 1>(s, a, width, g);
    }
}

/// [`gram_kernel`] in tiles of `R` rows (of a chunk of 8) by `J` chunks.
#[inline(always)]
fn gram_kernel_tiled<S: Lanes, const R: usize, const J: usize>(
    s: S,
    a: &[Chunk],
    width: usize,
    g: &mut [Chunk],
) {
    const { assert!(BLOCK.is_multiple_of(R) && J >= 1) };
    for ib in 0..width {
        for t0 in (0..BLOCK).step_by(R) {
            let mut jb = ib;
            while jb + J <= width {
                gram_tiles::<S, R, J>(s, a, width, (ib, t0), jb, g);
                jb += J;
            }
            if J > 2 && jb + 2 <= width {
                gram_tiles::<S, R, 2>(s, a, width, (ib, t0), jb, g);
                jb += 2;
            }
            while jb < width {
                gram_tiles::<S, R, 1>(s, a, width, (ib, t0), jb, g);
                jb += 1;
            }
        }
    }
}

/// Tiles `(rows t0..t0 + R of chunk ib, chunks jb..jb + J)` of [`gram_kernel`].
#[inline(always)]
fn gram_tiles<S: Lanes, const R: usize, const J: usize>(
    s: S,
    a: &[Chunk],
    width: usize,
    (ib, t0): (usize, usize),
    jb: usize,
    g: &mut [Chunk],
) {
    let mut acc = [[s.splat(0.0); J]; R];
    for row in a.chunks_exact(width) {
        let mut v = [s.splat(0.0); J];
        for (v, c) in v.iter_mut().zip(&row[jb..jb + J]) {
            *v = s.load(c);
        }
        for (acc, l) in acc.iter_mut().zip(&row[ib][t0..t0 + R]) {
            let l = s.splat(*l);
            for (acc, v) in acc.iter_mut().zip(&v) {
                *acc = s.mul_add(l, *v, *acc);
            }
        }
    }
    for (t, acc) in acc.iter().enumerate() {
        for (j, acc) in acc.iter().enumerate() {
            let g = &mut g[(ib * BLOCK + t0 + t) * width + jb + j];
            s.store(s.add(s.load(g), *acc), g);
        }
    }
}

/// `hr += H'(Y - H beta)` for rows of `[H | Y]` (`width` chunks each: H in
/// the first `nc`, which may hold Y from column `l` on, and Y at
/// `l..l + m`). `beta` is laid out as [`Packed::beta`] (`nc x slots`
/// chunks, `slots` = `m` rounded up to [`OUTPUT_GROUP`], zeros from neuron
/// `l`), and so is `hr`; `r` is scratch for the residuals of [`SUB_ROWS`] rows (`SUB_ROWS x slots`).
/// Accumulators come in fixed groups of [`OUTPUT_GROUP`] so they stay in
/// registers.
#[inline(always)]
fn residual_kernel<S: Lanes>(
    s: S,
    a: &[Chunk],
    job: &BlockJob,
    beta: &[Chunk],
    r: &mut [f64],
    hr: &mut [Chunk],
) {
    let (width, l, m) = (job.width, job.packed.n_hidden, job.m);
    let slots = m.div_ceil(OUTPUT_GROUP) * OUTPUT_GROUP;
    let nc = beta.len() / slots;
    let r = &mut r[..a.len() / width * slots];
    for (row, r) in a.chunks_exact(width).zip(r.chunks_exact_mut(slots)) {
        for g in (0..slots).step_by(OUTPUT_GROUP) {
            let mut acc = [s.splat(0.0); OUTPUT_GROUP];
            for (h, beta) in row[..nc].iter().zip(beta.chunks_exact(slots)) {
                let h = s.load(h);
                for (acc, b) in acc.iter_mut().zip(&beta[g..g + OUTPUT_GROUP]) {
                    *acc = s.mul_add(h, s.load(b), *acc);
                }
            }
            for (t, acc) in acc.iter().enumerate() {
                let j = g + t;
                r[j] = if j < m {
                    row[(l + j) / BLOCK][(l + j) % BLOCK] - reduce_sum(s, *acc)
                } else {
                    0.0
                };
            }
        }
    }
    for (c, hr) in hr.chunks_exact_mut(slots).enumerate() {
        for g in (0..slots).step_by(OUTPUT_GROUP) {
            let mut acc = [s.splat(0.0); OUTPUT_GROUP];
            for (row, r) in a.chunks_exact(width).zip(r.chunks_exact(slots)) {
                let v = s.load(&row[c]);
                for (acc, r) in acc.iter_mut().zip(&r[g..g + OUTPUT_GROUP]) {
                    *acc = s.mul_add(s.splat(*r), v, *acc);
                }
            }
            for (hr, acc) in hr[g..g + OUTPUT_GROUP].iter_mut().zip(&acc) {
                s.store(s.add(s.load(hr), *acc), hr);
            }
        }
    }
}

/// One row block of a fit: the hidden layer, the block's inputs (`rows x
/// d_in`) and outputs (`rows x m`), and the width of `[H | Y]` in chunks.
pub(super) struct BlockJob<'a> {
    pub(super) packed: &'a Packed,
    pub(super) activation: Activation,
    pub(super) inputs: &'a [f64],
    pub(super) outputs: &'a [f64],
    pub(super) m: usize,
    pub(super) width: usize,
}

impl BlockJob<'_> {
    /// Calls `consume(rows)` with `[H | Y]` for each run of up to
    /// [`SUB_ROWS`] rows of the block, in row order.
    #[inline(always)]
    fn for_sub_blocks<S: Lanes, A: Neuron>(&self, s: S, mut consume: impl FnMut(&[Chunk])) {
        let (p, d, m, w) = (self.packed, self.packed.n_inputs, self.m, self.width);
        let l = p.n_hidden;
        let mut scratch = vec![[0.0; BLOCK]; SUB_ROWS * w];
        let subs = self
            .inputs
            .chunks(SUB_ROWS * d)
            .zip(self.outputs.chunks(SUB_ROWS * m));
        for (x, y) in subs {
            let a = &mut scratch[..x.len() / d * w];
            p.hidden_rows::<S, A>(s, x, w, a);
            for (row, y) in a.chunks_exact_mut(w).zip(y.chunks_exact(m)) {
                // Element by element: a copy call per row of two values
                // costs more than the copy.
                for (o, y) in row.as_flattened_mut()[l..l + m].iter_mut().zip(y) {
                    *o = *y;
                }
            }
            consume(a);
        }
    }
}

/// `g += [H | Y]'[H | Y]` (upper tiles) for one block; see [`gram_kernel`].
#[inline(always)]
fn gram_block_kernel<S: Lanes>(s: S, job: &BlockJob, g: &mut [Chunk]) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, job: &BlockJob, g: &mut [Chunk]) {
        job.for_sub_blocks::<S, A>(s, |a| gram_kernel(s, a, job.width, g));
    }
    with_neuron!(job.activation, run::<S>(s, job, g))
}

/// `hr += H'(Y - H beta)` for one block; see [`residual_kernel`].
#[inline(always)]
fn residual_block_kernel<S: Lanes>(s: S, job: &BlockJob, beta: &[Chunk], hr: &mut [Chunk]) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, job: &BlockJob, beta: &[Chunk], hr: &mut [Chunk]) {
        let slots = job.m.div_ceil(OUTPUT_GROUP) * OUTPUT_GROUP;
        let mut r = vec![0.0; SUB_ROWS * slots];
        job.for_sub_blocks::<S, A>(s, |a| residual_kernel(s, a, job, beta, &mut r, hr));
    }
    with_neuron!(job.activation, run::<S>(s, job, beta, hr))
}

/// `[H | Y]` for one block into `out` (`rows x width` chunks).
#[inline(always)]
fn augmented_block_kernel<S: Lanes>(s: S, job: &BlockJob, out: &mut [Chunk]) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, job: &BlockJob, out: &mut [Chunk]) {
        let mut at = 0;
        job.for_sub_blocks::<S, A>(s, |a| {
            out[at..at + a.len()].copy_from_slice(a);
            at += a.len();
        });
    }
    with_neuron!(job.activation, run::<S>(s, job, out))
}

/// The row blocks `(start, rows)` H is computed in: as few as `block_rows`
/// allows, of nearly equal size so that parallel blocks finish together, and
/// fixed by `n` and `block_rows` alone, so the arithmetic never depends on
/// the thread count.
fn blocks(n: usize, block_rows: usize) -> Vec<(usize, usize)> {
    let size = n.div_ceil(n.div_ceil(block_rows).max(1)).max(1);
    (0..n)
        .step_by(size)
        .map(|start| (start, size.min(n - start)))
        .collect()
}

/// `[H | Y]` for the training rows, one row block at a time: H in columns
/// `0..L` (padding neurons 0 up to the next whole chunk), Y in `L..L + m`,
/// rows of `width` chunks (`L + m` rounded up to [`BLOCK`]). It is never
/// held whole: each pass recomputes it [`SUB_ROWS`] rows at a time, which
/// costs less than storing it (a fresh buffer of all of H per fit spends
/// more in page faults than computing H again) and keeps memory O(block).
pub(super) struct Augmented<'a> {
    pub(super) hidden: &'a Layers,
    pub(super) inputs: &'a RowMatrix,
    pub(super) outputs: &'a RowMatrix,
    pub(super) width: usize,
    pub(super) blocks: Vec<(usize, usize)>,
}

impl<'a> Augmented<'a> {
    pub(super) fn new(
        hidden: &'a Layers,
        inputs: &'a RowMatrix,
        outputs: &'a RowMatrix,
        block_rows: usize,
    ) -> Self {
        let (l, m) = (hidden.n_hidden(), outputs.n_cols());
        // Every block sums into a partial Gram matrix of (L + m)^2 values
        // (and the QR fallback factors each block padded to that many rows),
        // so blocks far shorter than `[H | Y]` is wide spend more on
        // allocating, zeroing and adding partials, or factoring padding,
        // than on their rows. The floor depends on the shapes alone.
        let rows = block_rows.max(2 * (l + m));
        Self {
            hidden,
            inputs,
            outputs,
            width: (l + m).div_ceil(BLOCK),
            blocks: blocks(inputs.n_rows(), rows),
        }
    }

    pub(super) fn job(&self, b: usize) -> BlockJob<'_> {
        let (start, rows) = self.blocks[b];
        self.rows_job(start, rows)
    }

    /// The job of training rows `start..start + rows`, whatever the blocks.
    pub(super) fn rows_job(&self, start: usize, rows: usize) -> BlockJob<'_> {
        let (d, m) = (self.inputs.n_cols(), self.outputs.n_cols());
        BlockJob {
            packed: &self.hidden.packed,
            activation: self.hidden.activation,
            inputs: &self.inputs.as_slice()[start * d..(start + rows) * d],
            outputs: &self.outputs.as_slice()[start * m..(start + rows) * m],
            m,
            width: self.width,
        }
    }

    /// `f(job)` for every block in parallel, results in block order.
    pub(super) fn map_blocks<T: Send>(&self, f: impl Fn(&BlockJob) -> T + Sync) -> Vec<T> {
        (0..self.blocks.len())
            .into_par_iter()
            .map(|b| f(&self.job(b)))
            .collect()
    }

    /// The sum over blocks of what `f(job, part)` adds to a zeroed `part`
    /// of `len` chunks, in parallel. Blocks are summed pairwise in a fixed
    /// tree (each range split at its middle), so the order of every sum
    /// depends on the number of blocks alone, never on the thread count; and
    /// the sums run on the worker threads, on parts still in their caches
    /// (rather than all at the end, on one thread).
    pub(super) fn sum_blocks(
        &self,
        len: usize,
        f: impl Fn(&BlockJob, &mut [Chunk]) + Sync,
    ) -> Vec<f64> {
        fn tree(
            aug: &Augmented,
            range: std::ops::Range<usize>,
            len: usize,
            f: &(impl Fn(&BlockJob, &mut [Chunk]) + Sync),
        ) -> Vec<Chunk> {
            if range.len() <= 1 {
                let mut part = vec![[0.0; BLOCK]; len];
                if !range.is_empty() {
                    f(&aug.job(range.start), &mut part);
                }
                return part;
            }
            let mid = range.start + range.len() / 2;
            let (mut left, right) = rayon::join(
                || tree(aug, range.start..mid, len, f),
                || tree(aug, mid..range.end, len, f),
            );
            for (l, r) in left.as_flattened_mut().iter_mut().zip(right.as_flattened()) {
                *l += r;
            }
            left
        }
        tree(self, 0..self.blocks.len(), len, &f).into_flattened()
    }
}

pub(super) fn gram_block(job: &BlockJob, g: &mut [Chunk]) {
    dispatch!(lanes gram_block_kernel, job: &BlockJob, g: &mut [Chunk]);
}

pub(super) fn residual_block(job: &BlockJob, beta: &[Chunk], hr: &mut [Chunk]) {
    dispatch!(lanes residual_block_kernel, job: &BlockJob, beta: &[Chunk], hr: &mut [Chunk]);
}

pub(super) fn augmented_block(job: &BlockJob, out: &mut [Chunk]) {
    dispatch!(lanes augmented_block_kernel, job: &BlockJob, out: &mut [Chunk]);
}

#[cfg(test)]
mod tests {
    use nalgebra::DMatrix;

    use super::*;
    use crate::learn::elm::solve::normal_equations;
    use crate::learn::elm::testing::*;

    #[test]
    fn fit_passes_see_the_prediction_hidden_layer_and_the_outputs() {
        // 150 rows: two whole sub-blocks and a short one.
        let x = queries(150);
        let y = targets(&x);
        for activation in ACTIVATIONS {
            let layers = layers(activation, 0);
            let aug = Augmented::new(&layers, &x, &y, 1024);
            assert_eq!((aug.blocks.len(), aug.width), (1, 2));
            let mut a = vec![[0.0; BLOCK]; 150 * aug.width];
            augmented_block(&aug.job(0), &mut a);
            let h = layers.hidden_matrix(&x);
            for (r, row) in a.chunks_exact(aug.width).enumerate() {
                let row = row.as_flattened();
                for (i, v) in row[..11].iter().enumerate() {
                    assert_eq!(v.to_bits(), h.get(r, i).to_bits(), "{activation:?} {r} {i}");
                }
                assert_eq!(&row[11..13], y.row(r));
                assert!(row[13..].iter().all(|v| *v == 0.0));
            }
        }
    }

    /// Every tile shape gives the same bits, the plain sums on and above the
    /// diagonal's tiles, whatever the width's remainder after whole groups
    /// (the 8 x 3 shape of 32 registers runs here even without AVX-512).
    #[test]
    fn gram_tiles_of_every_shape_give_the_same_bits_and_the_plain_sums() {
        fn gram<const R: usize, const J: usize>(a: &[Chunk], width: usize) -> Vec<u64> {
            let mut g = vec![[0.0; BLOCK]; BLOCK * width * width];
            gram_kernel_tiled::<crate::simd::Scalar, R, J>(crate::simd::Scalar, a, width, &mut g);
            g.as_flattened().iter().map(|v| v.to_bits()).collect()
        }
        for width in [1, 4, 5, 6, 7] {
            let rows = 70;
            let a: Vec<Chunk> = (0..rows * width)
                .map(|i| std::array::from_fn(|t| (((i * 8 + t) * 37 % 101) as f64 - 50.0) / 7.0))
                .collect();
            let wide = gram::<8, 3>(&a, width);
            assert_eq!(gram::<4, 1>(&a, width), wide, "width {width}");
            assert_eq!(gram::<8, 1>(&a, width), wide, "width {width}");
            assert_eq!(gram::<2, 2>(&a, width), wide, "width {width}");
            let cols = BLOCK * width;
            let value = |r: usize, i: usize| a[r * width + i / BLOCK][i % BLOCK];
            for i in 0..cols {
                for j in 0..cols {
                    let got = f64::from_bits(wide[i * cols + j]);
                    if j / BLOCK >= i / BLOCK {
                        let plain: f64 = (0..rows).map(|r| value(r, i) * value(r, j)).sum();
                        assert!((got - plain).abs() < 1e-9 * plain.abs().max(1.0), "{i} {j}");
                    } else {
                        assert_eq!(got, 0.0, "below the diagonal's tiles: {i} {j}");
                    }
                }
            }
        }
    }

    /// Blocks far shorter than `[H | Y]` is wide would each carry a whole
    /// partial Gram matrix: the block size has a floor of twice the width,
    /// and the sums stay the plain ones.
    #[test]
    fn blocks_are_at_least_twice_as_long_as_h_and_y_are_wide() {
        let x = queries(700);
        let y = targets(&x);
        let layers = layers(Activation::Sigmoid, 0);
        // 11 neurons and 2 outputs: blocks of up to 26 rows, not 4.
        let narrow = Augmented::new(&layers, &x, &y, 4);
        assert_eq!(narrow.blocks.len(), 700usize.div_ceil(26));
        assert!(narrow.blocks.iter().all(|&(_, rows)| rows > 20));
        let (g, c) = normal_equations(&narrow);
        let (g1, c1) = normal_equations(&Augmented::new(&layers, &x, &y, 1024));
        assert!((&g - &g1).amax() < 1e-12 * g1.amax());
        assert!((&c - &c1).amax() < 1e-12 * c1.amax());
    }

    #[test]
    fn gram_and_residual_passes_equal_plain_sums_over_blocks() {
        let x = queries(700);
        let y = targets(&x);
        let layers = layers(Activation::Sigmoid, 0);
        // Three blocks of about 234 rows, each several sub-blocks.
        let aug = Augmented::new(&layers, &x, &y, 250);
        assert_eq!(aug.blocks.len(), 3);
        let h = layers.hidden_matrix(&x);
        let (g, c) = normal_equations(&aug);
        let beta = DMatrix::from_fn(11, 2, |i, j| (i as f64 - 5.0) / (3.0 + j as f64));
        let nc = layers.packed.n_chunks;
        let mut beta_t = vec![[0.0; BLOCK]; nc * OUTPUT_GROUP];
        for j in 0..2 {
            for i in 0..11 {
                beta_t[(i / BLOCK) * OUTPUT_GROUP + j][i % BLOCK] = beta[(i, j)];
            }
        }
        let hr = aug.sum_blocks(nc * OUTPUT_GROUP, |job, hr| {
            residual_block(job, &beta_t, hr)
        });
        for i in 0..11 {
            for j in 0..11 {
                let plain: f64 = (0..700).map(|r| h.get(r, i) * h.get(r, j)).sum();
                assert!((g[(i, j)] - plain).abs() < 1e-12 * plain.abs().max(1.0));
            }
            for j in 0..2 {
                let plain: f64 = (0..700).map(|r| h.get(r, i) * y.get(r, j)).sum();
                assert!((c[(i, j)] - plain).abs() < 1e-12 * plain.abs().max(1.0));
                let residual = |r: usize| {
                    y.get(r, j) - (0..11).map(|k| h.get(r, k) * beta[(k, j)]).sum::<f64>()
                };
                let plain: f64 = (0..700).map(|r| h.get(r, i) * residual(r)).sum();
                let ours = hr[((i / BLOCK) * OUTPUT_GROUP + j) * BLOCK + i % BLOCK];
                assert!(
                    (ours - plain).abs() < 1e-10 * plain.abs().max(1.0),
                    "{ours} vs {plain}"
                );
            }
        }
    }
}
