//! Fitting and querying the extreme learning machine, and sweeping its hidden size.

use std::sync::OnceLock;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::factor as qr;
use faer::{Mat, Par};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::errors::ElmError;
use super::hyperparams::{Activation, ElmParams};
use crate::learn::data::{check_matrix, check_paired, check_width};
use crate::learn::index::NeighbourIndex;
use crate::learn::{Learner, Novelty, Regressor, par_row_blocks};
use crate::matrix::RowMatrix;
use crate::simd::{
    Lanes, clear_upper_vector_state, dispatch_lanes, exp_many, reduce_sum, sigmoid_many, tanh_many,
};

/// The random hidden layer and the solved output layer: everything a
/// prediction needs. Shapes: `input_weights` is `L x d_in`, `biases` has `L`
/// entries, `output_weights` is `L x d_out`. `packed` is derived from them
/// (see [`Packed`]); build through [`Layers::new`] so it is never stale.
#[derive(Debug, Clone, PartialEq)]
struct Layers {
    activation: Activation,
    input_weights: RowMatrix,
    biases: Vec<f64>,
    output_weights: RowMatrix,
    packed: Packed,
}

/// Neurons per lane block: the 8 lanes of [`Lanes`].
const BLOCK: usize = 8;

/// Lane blocks whose activations are computed side by side (see
/// [`crate::simd::exp_many`]): independent chains hide each other's
/// latency. Measured against 2 (which share one division): 3 made a single
/// query 7% and a batch 5% faster, the fit no slower; 4 made a query 2x
/// slower and 6 no faster than 3.
const GROUP: usize = 3;

// `for_hidden_groups` finishes with at most one group of 2 and one of 1.
const _: () = assert!(GROUP <= 3);

/// Outputs accumulated per pass over the neurons in a prediction (more
/// outputs recompute the hidden layer once per group of this many): the
/// paper's two servo commands, each in one register.
const OUTPUT_GROUP: usize = 2;

/// One lane block: 8 values, 8-aligned in their parent layout.
type Chunk = [f64; BLOCK];

/// The layers neuron-major in lane blocks of 8 neurons, so that one query
/// runs across neurons in vector registers; `L` is padded to `8 * n_chunks`.
/// Block `c` has `d_in` weight chunks at `weights[c * d_in..]` (input `k`'s
/// weights for its 8 neurons), a bias chunk, a mask chunk (all-ones bits
/// for real neurons, 0 for padding ones, whose outputs are zeroed: an RBF's
/// `inf * 0` would be NaN) and `out_slots` output-weight chunks at
/// `beta[c * out_slots..]` (`d_out` rounded up to [`OUTPUT_GROUP`]). Padding
/// neurons and outputs have zero weights, bias and beta.
#[derive(Debug, Clone, PartialEq)]
struct Packed {
    n_inputs: usize,
    n_outputs: usize,
    n_hidden: usize,
    n_chunks: usize,
    out_slots: usize,
    weights: Vec<Chunk>,
    biases: Vec<Chunk>,
    mask: Vec<Chunk>,
    beta: Vec<Chunk>,
}

impl Packed {
    fn new(input_weights: &RowMatrix, biases: &[f64], output_weights: &RowMatrix) -> Packed {
        let l = biases.len();
        let n_chunks = l.div_ceil(BLOCK);
        // Per lane block, `slots` chunks: the columns of `m` for its 8 rows.
        let chunked = |m: &RowMatrix, slots: usize| {
            let mut t = vec![[0.0; BLOCK]; n_chunks * slots];
            for (i, row) in m.rows().enumerate() {
                for (k, v) in row.iter().enumerate() {
                    t[(i / BLOCK) * slots + k][i % BLOCK] = *v;
                }
            }
            t
        };
        let mut b = vec![[0.0; BLOCK]; n_chunks];
        let mut mask = vec![[0.0; BLOCK]; n_chunks];
        for (i, v) in biases.iter().enumerate() {
            b[i / BLOCK][i % BLOCK] = *v;
            mask[i / BLOCK][i % BLOCK] = f64::from_bits(u64::MAX);
        }
        let out_slots = output_weights.n_cols().div_ceil(OUTPUT_GROUP) * OUTPUT_GROUP;
        Packed {
            n_inputs: input_weights.n_cols(),
            n_outputs: output_weights.n_cols(),
            n_hidden: l,
            n_chunks,
            out_slots,
            weights: chunked(input_weights, input_weights.n_cols()),
            biases: b,
            mask,
            beta: chunked(output_weights, out_slots),
        }
    }

    /// The outputs of lane blocks `c0..c0 + K` for input `x` (padding lanes 0).
    #[inline(always)]
    fn hidden_group<S: Lanes, A: Neuron, const K: usize>(
        &self,
        s: S,
        c0: usize,
        x: &[f64],
    ) -> [S::V; K] {
        let mut h = A::blocks::<S, K>(s, self, c0, x);
        for (j, h) in h.iter_mut().enumerate() {
            *h = s.and(*h, s.load(&self.mask[c0 + j]));
        }
        h
    }

    /// Calls `f(c0, h)` for the lane blocks of input `x` in order, in groups
    /// of [`GROUP`] computed side by side, then what is left in a group of 2
    /// and one of 1.
    #[inline(always)]
    fn for_hidden_groups<S: Lanes, A: Neuron>(
        &self,
        s: S,
        x: &[f64],
        mut f: impl FnMut(usize, &[S::V]),
    ) {
        let nc = self.n_chunks;
        let mut c = 0;
        while c + GROUP <= nc {
            f(c, &self.hidden_group::<S, A, GROUP>(s, c, x));
            c += GROUP;
        }
        if c + 2 <= nc {
            f(c, &self.hidden_group::<S, A, 2>(s, c, x));
            c += 2;
        }
        if c < nc {
            f(c, &self.hidden_group::<S, A, 1>(s, c, x));
        }
    }

    /// Adds `h` times lane block `c`'s output weights for outputs
    /// `g..g + OUTPUT_GROUP` to `acc`.
    #[inline(always)]
    fn accumulate<S: Lanes>(
        &self,
        s: S,
        acc: &mut [S::V; OUTPUT_GROUP],
        h: S::V,
        c: usize,
        g: usize,
    ) {
        let at = c * self.out_slots + g;
        let beta: &[Chunk; OUTPUT_GROUP] = self.beta[at..at + OUTPUT_GROUP]
            .try_into()
            .expect("OUTPUT_GROUP chunks");
        for (acc, beta) in acc.iter_mut().zip(beta) {
            *acc = s.mul_add(h, s.load(beta), *acc);
        }
    }

    /// `out = sum_i h_i(x) beta_i` for the first `d_out` entries of `out`.
    /// Each output sums its neurons in 8 partial sums (lane `i % 8`, in
    /// neuron order), then adds the lanes in one fixed tree, so the bits do
    /// not depend on the backend.
    #[inline(always)]
    fn predict_one<S: Lanes, A: Neuron>(&self, s: S, x: &[f64], out: &mut [f64]) {
        let m = out.len().min(self.n_outputs);
        for g in (0..m).step_by(OUTPUT_GROUP) {
            let mut acc = [s.splat(0.0); OUTPUT_GROUP];
            self.for_hidden_groups::<S, A>(s, x, |c0, h| {
                for (j, h) in h.iter().enumerate() {
                    self.accumulate(s, &mut acc, *h, c0 + j, g);
                }
            });
            let gm = (m - g).min(OUTPUT_GROUP);
            for (o, a) in out[g..g + gm].iter_mut().zip(acc) {
                *o = reduce_sum(s, a);
            }
        }
    }

    /// H for the rows of `inputs` (rows of `d_in` values back to back) into
    /// `out`, rows of `width >= n_chunks` chunks; the first `n_chunks` of
    /// each row are written.
    #[inline(always)]
    fn hidden_rows<S: Lanes, A: Neuron>(
        &self,
        s: S,
        inputs: &[f64],
        width: usize,
        out: &mut [Chunk],
    ) {
        let rows = inputs.chunks_exact(self.n_inputs.max(1));
        for (x, o) in rows.zip(out.chunks_exact_mut(width.max(1))) {
            self.for_hidden_groups::<S, A>(s, x, |c0, h| {
                for (j, h) in h.iter().enumerate() {
                    s.store(*h, &mut o[c0 + j]);
                }
            });
        }
    }
}

/// One activation on `K` lane blocks at once, so each kernel is compiled for
/// one activation with no branch inside its loops.
trait Neuron {
    /// The outputs of lane blocks `c0..c0 + K` of `p` for input `x`, padding
    /// lanes included (masked by the caller).
    fn blocks<S: Lanes, const K: usize>(s: S, p: &Packed, c0: usize, x: &[f64]) -> [S::V; K];
}

struct SigmoidNeuron;
struct TanhNeuron;
struct RbfNeuron;

/// `b_i + sum_k w_ik x_k` for lane blocks `c0..c0 + K`, in fused steps in
/// input order.
#[inline(always)]
fn pre_activation<S: Lanes, const K: usize>(s: S, p: &Packed, c0: usize, x: &[f64]) -> [S::V; K] {
    let d = p.n_inputs;
    let mut a = [s.splat(0.0); K];
    for (j, a) in a.iter_mut().enumerate() {
        *a = s.load(&p.biases[c0 + j]);
    }
    for (k, &xk) in x.iter().enumerate().take(d) {
        let xk = s.splat(xk);
        for (j, a) in a.iter_mut().enumerate() {
            *a = s.mul_add(s.load(&p.weights[(c0 + j) * d + k]), xk, *a);
        }
    }
    a
}

impl Neuron for SigmoidNeuron {
    #[inline(always)]
    fn blocks<S: Lanes, const K: usize>(s: S, p: &Packed, c0: usize, x: &[f64]) -> [S::V; K] {
        sigmoid_many(s, pre_activation(s, p, c0, x))
    }
}

impl Neuron for TanhNeuron {
    #[inline(always)]
    fn blocks<S: Lanes, const K: usize>(s: S, p: &Packed, c0: usize, x: &[f64]) -> [S::V; K] {
        tanh_many(s, pre_activation(s, p, c0, x))
    }
}

impl Neuron for RbfNeuron {
    /// `exp(-gamma_i |x - c_i|^2)`.
    #[inline(always)]
    fn blocks<S: Lanes, const K: usize>(s: S, p: &Packed, c0: usize, x: &[f64]) -> [S::V; K] {
        let d = p.n_inputs;
        let mut q = [s.splat(0.0); K];
        for (k, &xk) in x.iter().enumerate().take(d) {
            let xk = s.splat(xk);
            for (j, q) in q.iter_mut().enumerate() {
                let diff = s.sub(xk, s.load(&p.weights[(c0 + j) * d + k]));
                *q = s.mul_add(diff, diff, *q);
            }
        }
        let mut z = q;
        for (j, z) in z.iter_mut().enumerate() {
            *z = s.sub(s.splat(0.0), s.mul(*z, s.load(&p.biases[c0 + j])));
        }
        exp_many(s, z)
    }
}

/// Calls `$f::<$s, A>(args)` with `A` the neuron type of `$activation`.
macro_rules! with_neuron {
    ($activation:expr, $f:ident :: <$s:ty>($($arg:expr),*)) => {
        match $activation {
            Activation::Sigmoid => $f::<$s, SigmoidNeuron>($($arg),*),
            Activation::Tanh => $f::<$s, TanhNeuron>($($arg),*),
            Activation::Rbf => $f::<$s, RbfNeuron>($($arg),*),
        }
    };
}

#[inline(always)]
fn predict_kernel<S: Lanes>(s: S, p: &Packed, a: Activation, x: &[f64], out: &mut [f64]) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, p: &Packed, x: &[f64], out: &mut [f64]) {
        p.predict_one::<S, A>(s, x, out);
    }
    with_neuron!(a, run::<S>(s, p, x, out))
}

/// [`Packed::predict_one`] for every row of `inputs` (rows of `d_in` values
/// back to back) into `out` (rows of `d_out`).
#[inline(always)]
fn predict_rows_kernel<S: Lanes>(s: S, p: &Packed, a: Activation, inputs: &[f64], out: &mut [f64]) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, p: &Packed, inputs: &[f64], out: &mut [f64]) {
        let rows = inputs.chunks_exact(p.n_inputs);
        for (x, o) in rows.zip(out.chunks_exact_mut(p.n_outputs)) {
            p.predict_one::<S, A>(s, x, o);
        }
    }
    with_neuron!(a, run::<S>(s, p, inputs, out))
}

#[inline(always)]
fn hidden_rows_kernel<S: Lanes>(
    s: S,
    p: &Packed,
    a: Activation,
    inputs: &[f64],
    width: usize,
    out: &mut [Chunk],
) {
    #[inline(always)]
    fn run<S: Lanes, A: Neuron>(s: S, p: &Packed, inputs: &[f64], width: usize, out: &mut [Chunk]) {
        p.hidden_rows::<S, A>(s, inputs, width, out);
    }
    with_neuron!(a, run::<S>(s, p, inputs, width, out))
}

/// Rows of `[H | Y]` a fit computes and consumes at a time: 64 rows of the
/// paper's 6 chunks are 24 KiB, so the Gram and residual passes over them
/// run from L1, and the scratch is small enough for malloc to reuse.
const SUB_ROWS: usize = 64;

/// `g += a'a` on and above the diagonal's tiles, for `a` given as rows of
/// `width` chunks and `g` as `8 width` rows of `width` chunks. Each tile of
/// `g` is accumulated in registers over the rows, one fused step per row in
/// row order, then added to `g`: the order of every sum is fixed by the
/// shapes alone, whatever the tile size. With 32 registers tiles are 8 rows
/// by up to three chunks side by side (24 accumulators), so each row's 8
/// broadcast values of chunk `ib` serve 24 fused steps instead of 8 and the
/// loads stop limiting; AVX2's 16 ymm hold 4 rows by one chunk (8 ymm), and
/// the 8 x 3 tile there spilled on every step (a fit took twice as long).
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
struct BlockJob<'a> {
    packed: &'a Packed,
    activation: Activation,
    inputs: &'a [f64],
    outputs: &'a [f64],
    m: usize,
    width: usize,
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
                // cost 3% of a fit.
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

impl Layers {
    fn new(
        activation: Activation,
        input_weights: RowMatrix,
        biases: Vec<f64>,
        output_weights: RowMatrix,
    ) -> Layers {
        let packed = Packed::new(&input_weights, &biases, &output_weights);
        Layers {
            activation,
            input_weights,
            biases,
            output_weights,
            packed,
        }
    }

    fn n_hidden(&self) -> usize {
        self.biases.len()
    }

    /// H for the rows of `inputs` (`d_in` values each, back to back) into
    /// `out`, rows of `width >= n_chunks` chunks of which the first
    /// `n_chunks` are written (padding neurons 0): the bits a prediction uses.
    fn hidden_rows_into(&self, inputs: &[f64], width: usize, out: &mut [Chunk]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch_lanes!(
            hidden_rows_kernel,
            p: &Packed,
            a: Activation,
            inputs: &[f64],
            width: usize,
            out: &mut [Chunk],
        );
    }

    /// H for `inputs` (`n x d_in`): `n x L`.
    fn hidden_matrix(&self, inputs: &RowMatrix) -> RowMatrix {
        let (n, l, nc) = (inputs.n_rows(), self.n_hidden(), self.packed.n_chunks);
        let mut wide = vec![[0.0; BLOCK]; n * nc];
        self.hidden_rows_into(inputs.as_slice(), nc, &mut wide);
        let mut h = RowMatrix::zeros(n, l);
        if nc > 0 {
            for (r, row) in wide.chunks_exact(nc).enumerate() {
                h.row_mut(r).copy_from_slice(&row.as_flattened()[..l]);
            }
        }
        h
    }

    fn predict_into(&self, x: &[f64], out: &mut [f64]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch_lanes!(predict_kernel, p: &Packed, a: Activation, x: &[f64], out: &mut [f64]);
    }

    /// Row by row as [`Layers::predict_into`] (the same bits: rows are
    /// independent, so splitting them over threads changes nothing), with
    /// the CPU dispatch paid once per block of rows instead of once per row.
    fn predict_batch(&self, inputs: &RowMatrix, out: &mut RowMatrix) {
        let (d, m) = (self.packed.n_inputs, self.packed.n_outputs);
        if inputs.n_cols() != d || out.n_cols() != m || d == 0 || m == 0 {
            for (r, x) in inputs.rows().enumerate() {
                self.predict_into(x, out.row_mut(r));
            }
            return;
        }
        par_row_blocks(inputs, out).for_each(|(x, o)| self.predict_block(x, o));
    }

    fn predict_block(&self, inputs: &[f64], out: &mut [f64]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch_lanes!(
            predict_rows_kernel,
            p: &Packed,
            a: Activation,
            inputs: &[f64],
            out: &mut [f64],
        );
    }
}

/// Draws the hidden layer: per neuron, `d_in` weights then one bias, each
/// uniform in [-1, 1]. For [`Activation::Rbf`] the stored bias is the inverse
/// width `gamma = 1 / (2 sigma^2)` with `sigma = 2^b`.
fn draw_hidden(params: &ElmParams, d_in: usize) -> (RowMatrix, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(params.rng_seed());
    let l = params.hidden_size();
    let mut w = RowMatrix::zeros(l, d_in);
    let mut b = Vec::with_capacity(l);
    for i in 0..l {
        for v in w.row_mut(i) {
            *v = rng.random_range(-1.0..=1.0);
        }
        let u: f64 = rng.random_range(-1.0..=1.0);
        b.push(match params.activation_fn() {
            Activation::Sigmoid | Activation::Tanh => u,
            Activation::Rbf => 0.5 * 4f64.powf(-u),
        });
    }
    (w, b)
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
/// costs less than storing it (a fresh 7 MB buffer per fit spends more in
/// page faults than computing H again) and keeps memory O(block).
struct Augmented<'a> {
    hidden: &'a Layers,
    inputs: &'a RowMatrix,
    outputs: &'a RowMatrix,
    width: usize,
    blocks: Vec<(usize, usize)>,
}

impl<'a> Augmented<'a> {
    fn new(
        hidden: &'a Layers,
        inputs: &'a RowMatrix,
        outputs: &'a RowMatrix,
        block_rows: usize,
    ) -> Self {
        let (l, m) = (hidden.n_hidden(), outputs.n_cols());
        Self {
            hidden,
            inputs,
            outputs,
            width: (l + m).div_ceil(BLOCK),
            blocks: blocks(inputs.n_rows(), block_rows),
        }
    }

    fn job(&self, b: usize) -> BlockJob<'_> {
        let (start, rows) = self.blocks[b];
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
    fn map_blocks<T: Send>(&self, f: impl Fn(&BlockJob) -> T + Sync) -> Vec<T> {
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
    /// (summing every part at the end, on one thread, was 3% of a fit).
    fn sum_blocks(&self, len: usize, f: impl Fn(&BlockJob, &mut [Chunk]) + Sync) -> Vec<f64> {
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

fn gram_block(job: &BlockJob, g: &mut [Chunk]) {
    dispatch_lanes!(gram_block_kernel, job: &BlockJob, g: &mut [Chunk]);
}

fn residual_block(job: &BlockJob, beta: &[Chunk], hr: &mut [Chunk]) {
    dispatch_lanes!(residual_block_kernel, job: &BlockJob, beta: &[Chunk], hr: &mut [Chunk]);
}

fn augmented_block(job: &BlockJob, out: &mut [Chunk]) {
    dispatch_lanes!(augmented_block_kernel, job: &BlockJob, out: &mut [Chunk]);
}

/// The normal equations' pieces: `G = H'H` (`L x L`) and `C = H'Y`
/// (`L x m`), from the upper triangle of `[H | Y]'[H | Y]`.
fn normal_equations(aug: &Augmented) -> (DMatrix<f64>, DMatrix<f64>) {
    let w = aug.width;
    let (l, m) = (aug.hidden.n_hidden(), aug.outputs.n_cols());
    let g = aug.sum_blocks(BLOCK * w * w, gram_block);
    let cols = w * BLOCK;
    let upper = |i: usize, j: usize| g[i.min(j) * cols + i.max(j)];
    (
        DMatrix::from_fn(l, l, upper),
        DMatrix::from_fn(l, m, |i, j| upper(i, l + j)),
    )
}

/// Refinement steps the least-squares solve takes at most.
const MAX_REFINEMENTS: usize = 6;

/// The refinement ends when the error it leaves, estimated as the step
/// times the contraction factor, is below this fraction of the solution.
/// For 45 sigmoids on 18,000 paper-like rows that is one step: beta within
/// 3e-10 of the QR solve's (QR and two steps agree to 7e-12), the training
/// RMSE the same to 12 digits, where the normal equations alone are 1e-5
/// off. A second step would reach the QR solve's accuracy for another full
/// pass over H, which no prediction can tell.
const CONVERGED: f64 = 1e-9;

/// Refinement that stops shrinking with corrections above this fraction of
/// the solution has not converged, and the fit solves by QR instead.
const STAGNATION_LIMIT: f64 = 1e-8;

/// Least squares `beta = H^+ Y` by the semi-normal equations with iterative
/// refinement: Cholesky of `G = H'H`, then `beta += G^-1 H'(Y - H beta)` with
/// the residual computed from H itself. Each step cuts the error by about
/// `cond(H)^2 eps` or better (5e-5 for the paper's 45 sigmoids, cond(H)
/// about 7e5), and the fixed point is the least-squares solution to the
/// accuracy of a QR solve, for one more pass over H per step instead of a
/// factorisation of it; the steps stop at [`CONVERGED`]. Returns None, and
/// the caller solves by QR, when `G` is not positive definite or the
/// corrections do not shrink (rank-deficient or badly conditioned H: beyond
/// about 1e7).
fn solve_refined(aug: &Augmented) -> Option<DMatrix<f64>> {
    let (l, m) = (aug.hidden.n_hidden(), aug.outputs.n_cols());
    let nc = aug.hidden.packed.n_chunks;
    let (g, c) = normal_equations(aug);
    let chol = g.cholesky()?;
    let diag = chol.l_dirty().diagonal();
    let (dmax, dmin) = (diag.max(), diag.min());
    // cond(G) >= (dmax / dmin)^2: past 1 / (16 eps) refinement cannot converge.
    if dmin.is_nan() || dmin <= 0.0 || (dmax / dmin).powi(2) * 16.0 * f64::EPSILON > 1.0 {
        return None;
    }
    let mut beta = chol.solve(&c);
    let slots = m.div_ceil(OUTPUT_GROUP) * OUTPUT_GROUP;
    let cond_floor = (dmax / dmin).powi(2) * f64::EPSILON;
    let (mut previous, mut contraction) = (f64::INFINITY, None);
    for _ in 0..MAX_REFINEMENTS {
        let mut beta_t = vec![[0.0; BLOCK]; nc * slots];
        for j in 0..m {
            for i in 0..l {
                beta_t[(i / BLOCK) * slots + j][i % BLOCK] = beta[(i, j)];
            }
        }
        let hr = aug.sum_blocks(nc * slots, |job, hr| residual_block(job, &beta_t, hr));
        let delta = chol.solve(&DMatrix::from_fn(l, m, |i, j| {
            hr[((i / BLOCK) * slots + j) * BLOCK + i % BLOCK]
        }));
        beta += &delta;
        let (step, size) = (delta.amax(), beta.amax());
        if !step.is_finite() || !size.is_finite() {
            return None;
        }
        // The error left is about the contraction factor times this step.
        // The factor is about cond(G) eps, which the Cholesky diagonal bounds
        // from below, and about the relative size of the first correction
        // (the initial solve's error has the same origin): take the larger.
        let factor = contraction.get_or_insert((step / size).max(cond_floor));
        if *factor * step <= CONVERGED * size {
            return Some(beta);
        }
        if step > 0.25 * previous {
            // The corrections stopped shrinking: this is the rounding floor
            // of the residual, which bounds a QR solve's accuracy too, unless
            // it is large, when G was too ill-conditioned to converge.
            return (step <= STAGNATION_LIMIT * size).then_some(beta);
        }
        previous = step;
    }
    (previous <= STAGNATION_LIMIT * beta.amax()).then_some(beta)
}

/// The `p x p` upper-triangular R of the QR factorisation of `a` (any number
/// of rows, `p` columns), computed sequentially so its bits are reproducible.
fn r_factor(mut a: Mat<f64>) -> Mat<f64> {
    let p = a.ncols();
    if a.nrows() < p {
        // Zero rows leave R unchanged and give faer a tall matrix.
        let mut tall = Mat::<f64>::zeros(p, p);
        tall.as_mut()
            .submatrix_mut(0, 0, a.nrows(), p)
            .copy_from(a.as_ref());
        a = tall;
    }
    let rows = a.nrows();
    let bs = qr::recommended_block_size::<f64>(rows, p);
    let mut coeff = Mat::<f64>::zeros(bs, p);
    let mut mem = MemBuffer::new(qr::qr_in_place_scratch::<f64>(
        rows,
        p,
        bs,
        Par::Seq,
        Default::default(),
    ));
    qr::qr_in_place(
        a.as_mut(),
        coeff.as_mut(),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    clear_upper_vector_state();
    // Below the diagonal faer leaves its Householder vectors; R is the rest.
    Mat::from_fn(p, p, |i, j| if i <= j { a[(i, j)] } else { 0.0 })
}

/// Least squares `beta = H^+ Y` with H streamed in blocks (TSQR): each block of
/// `[H | Y]` is reduced to its R factor, in parallel, and the stacked R factors,
/// in block order, are reduced once more, so no more than a block of H per
/// thread is ever held. Then `R_HH beta = R_HY` is solved through the SVD of
/// the `L x L` factor, with singular values below `max(n, L) * eps * s_max`
/// treated as zero (NumPy's rank rule), which gives the minimum-norm solution
/// when H is rank-deficient. The block layout and the reduction order depend
/// only on `n` and `block_rows`, so the result is the same on any thread count.
fn solve_qr(aug: &Augmented) -> Result<DMatrix<f64>, ElmError> {
    let (n, l, m) = (
        aug.inputs.n_rows(),
        aug.hidden.n_hidden(),
        aug.outputs.n_cols(),
    );
    let (p, w) = (l + m, aug.width * BLOCK);
    let parts: Vec<Mat<f64>> = aug.map_blocks(|job| {
        let rows = job.inputs.len() / aug.inputs.n_cols();
        let mut a = vec![[0.0; BLOCK]; rows * aug.width];
        augmented_block(job, &mut a);
        let a = a.as_flattened();
        r_factor(Mat::from_fn(rows, p, |i, j| a[i * w + j]))
    });
    let r = if parts.len() == 1 {
        parts.into_iter().next().unwrap_or_else(|| Mat::zeros(p, p))
    } else {
        let mut stacked = Mat::<f64>::zeros(p * parts.len(), p);
        for (b, part) in parts.iter().enumerate() {
            stacked
                .as_mut()
                .submatrix_mut(b * p, 0, p, p)
                .copy_from(part.as_ref());
        }
        r_factor(stacked)
    };
    let r_hh = DMatrix::from_fn(l, l, |i, j| r[(i, j)]);
    let r_hy = DMatrix::from_fn(l, m, |i, j| r[(i, l + j)]);
    let svd = nalgebra::linalg::SVD::try_new(r_hh, true, true, f64::EPSILON, 0)
        .ok_or(ElmError::SvdFailed)?;
    let s_max = svd.singular_values.max();
    let tol = n.max(l) as f64 * f64::EPSILON * s_max;
    svd.solve(&r_hy, tol).map_err(|_| ElmError::SvdFailed)
}

/// The least-squares output weights (see [`solve_refined`] and [`solve_qr`]),
/// `L x m`.
fn solve_least_squares(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    block_rows: usize,
) -> Result<RowMatrix, ElmError> {
    let aug = Augmented::new(hidden, inputs, outputs, block_rows);
    let beta = match solve_refined(&aug) {
        Some(beta) => beta,
        None => solve_qr(&aug)?,
    };
    Ok(to_row_matrix(&beta))
}

fn to_row_matrix(m: &DMatrix<f64>) -> RowMatrix {
    let (r, c) = m.shape();
    RowMatrix::from_vec(r, c, (0..r * c).map(|k| m[(k / c, k % c)]).collect())
        .expect("r x c values")
}

/// Ridge regression `(H'H + lambda I) beta = H'Y` by Cholesky, with
/// `[H | Y]'[H | Y]` accumulated per block in parallel and summed in a fixed tree.
fn solve_ridge(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    block_rows: usize,
    ridge: f64,
) -> Result<RowMatrix, ElmError> {
    let aug = Augmented::new(hidden, inputs, outputs, block_rows);
    let (mut g, c) = normal_equations(&aug);
    for i in 0..g.nrows() {
        g[(i, i)] += ridge;
    }
    let chol = g
        .cholesky()
        .ok_or(ElmError::NotPositiveDefinite { ridge })?;
    Ok(to_row_matrix(&chol.solve(&c)))
}

fn check_training(inputs: &RowMatrix, outputs: &RowMatrix) -> Result<(), ElmError> {
    if inputs.n_rows() == 0 && outputs.n_rows() == 0 {
        return Err(ElmError::Empty);
    }
    Ok(check_paired(inputs, outputs)?)
}

impl ElmParams {
    /// Draws the hidden layer and solves the output weights, without the
    /// novelty index: what both `fit` and the sweep need.
    fn fit_layers(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Layers, ElmError> {
        self.check()?;
        check_training(inputs, outputs)?;
        let (input_weights, biases) = draw_hidden(self, inputs.n_cols());
        let l = biases.len();
        let hidden = Layers::new(
            self.activation_fn(),
            input_weights,
            biases,
            RowMatrix::zeros(l, 0),
        );
        let beta = if self.ridge_penalty() == 0.0 {
            solve_least_squares(&hidden, inputs, outputs, self.rows_per_block())?
        } else {
            solve_ridge(
                &hidden,
                inputs,
                outputs,
                self.rows_per_block(),
                self.ridge_penalty(),
            )?
        };
        Ok(Layers::new(
            hidden.activation,
            hidden.input_weights,
            hidden.biases,
            beta,
        ))
    }
}

impl Learner for ElmParams {
    type Model = Elm;
    type Error = ElmError;

    /// `inputs` is `n x d_in`, `outputs` is `n x d_out`, both finite, n >= 1.
    /// H is streamed in blocks of `block_rows`, so 1,000,000 rows of 45 neurons
    /// need only a few MiB beyond the data themselves. The novelty index over
    /// the training inputs is built on the first [`Regressor::novelty`] call
    /// or by [`Elm::build_novelty_index`].
    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Elm, ElmError> {
        Ok(Elm {
            params: *self,
            layers: self.fit_layers(inputs, outputs)?,
            // A shared clone: no copy of the values (see `crate::matrix`).
            train_inputs: inputs.clone(),
            index: OnceLock::new(),
        })
    }
}

/// A fitted extreme learning machine (`d_in -> L hidden -> d_out`) and its
/// training inputs, with a k-d tree over them for [`Regressor::novelty`].
///
/// The tree is not needed to predict, so fitting does not build it (it would
/// cost more than the fit itself): [`Elm::build_novelty_index`] does, as does
/// the first novelty query, loading, and [`crate::learn::model::IkModel`].
///
/// Serialises as its parameters, both weight layers and the training inputs;
/// loading checks every shape and value and builds the tree.
#[derive(Debug, Clone, Deserialize)]
#[serde(try_from = "ElmData")]
pub struct Elm {
    params: ElmParams,
    layers: Layers,
    train_inputs: RowMatrix,
    /// None when the inputs cannot be indexed (beyond the tree's 2^32 rows).
    index: OnceLock<Option<Box<NeighbourIndex>>>,
}

#[derive(Serialize, Deserialize)]
struct ElmData {
    params: ElmParams,
    input_weights: RowMatrix,
    biases: Vec<f64>,
    output_weights: RowMatrix,
    train_inputs: RowMatrix,
}

#[derive(Serialize)]
struct ElmDataRef<'a> {
    params: &'a ElmParams,
    input_weights: &'a RowMatrix,
    biases: &'a [f64],
    output_weights: &'a RowMatrix,
    train_inputs: &'a RowMatrix,
}

impl Serialize for Elm {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        ElmDataRef {
            params: &self.params,
            input_weights: &self.layers.input_weights,
            biases: &self.layers.biases,
            output_weights: &self.layers.output_weights,
            train_inputs: &self.train_inputs,
        }
        .serialize(s)
    }
}

impl TryFrom<ElmData> for Elm {
    type Error = ElmError;
    fn try_from(d: ElmData) -> Result<Self, ElmError> {
        d.params.check()?;
        let l = d.params.hidden_size();
        let d_in = d.train_inputs.n_cols();
        let shape = |what, expected: (usize, usize), m: &RowMatrix| {
            if (m.n_rows(), m.n_cols()) == expected {
                Ok(())
            } else {
                Err(ElmError::Shape {
                    what,
                    expected: format!("{} x {}", expected.0, expected.1),
                    found: format!("{} x {}", m.n_rows(), m.n_cols()),
                })
            }
        };
        shape("input_weights", (l, d_in), &d.input_weights)?;
        shape(
            "output_weights",
            (l, d.output_weights.n_cols()),
            &d.output_weights,
        )?;
        if d.biases.len() != l {
            return Err(ElmError::Shape {
                what: "biases",
                expected: l.to_string(),
                found: d.biases.len().to_string(),
            });
        }
        check_matrix("input_weights", &d.input_weights)?;
        check_matrix("output_weights", &d.output_weights)?;
        let biases = RowMatrix::from_vec(1, l, d.biases).expect("l values");
        check_matrix("biases", &biases)?;
        Ok(Elm {
            params: d.params,
            // Rebuilds the derived neuron-major layout, which is not stored.
            layers: Layers::new(
                d.params.activation_fn(),
                d.input_weights,
                biases.into_vec(),
                d.output_weights,
            ),
            index: OnceLock::from(Some(Box::new(NeighbourIndex::new(d.train_inputs.clone())?))),
            train_inputs: d.train_inputs,
        })
    }
}

impl Elm {
    pub fn params(&self) -> &ElmParams {
        &self.params
    }

    /// The hidden layer's output H for `inputs` (`n x d_in`): `n x L`, with
    /// the same bits as the H the fit solved and the H a prediction uses.
    pub fn hidden_matrix(&self, inputs: &RowMatrix) -> RowMatrix {
        self.layers.hidden_matrix(inputs)
    }

    /// The random input weights, `L x d_in` (RBF: the centres).
    pub fn input_weights(&self) -> &RowMatrix {
        &self.layers.input_weights
    }

    /// The random biases, `L` values (RBF: the inverse widths gamma).
    pub fn biases(&self) -> &[f64] {
        &self.layers.biases
    }

    /// The solved output weights beta, `L x d_out`.
    pub fn output_weights(&self) -> &RowMatrix {
        &self.layers.output_weights
    }

    /// The training inputs the novelty is measured against, `n x d_in`.
    pub fn train_inputs(&self) -> &RowMatrix {
        &self.train_inputs
    }

    /// Builds the novelty index now if it is not built yet, so that later
    /// novelty queries allocate nothing.
    pub fn build_novelty_index(&self) {
        self.novelty_index();
    }

    fn novelty_index(&self) -> Option<&NeighbourIndex> {
        self.index
            .get_or_init(|| {
                NeighbourIndex::new(self.train_inputs.clone())
                    .ok()
                    .map(Box::new)
            })
            .as_deref()
    }

    /// Checked batch prediction: `inputs` is `n x d_in`, the result `n x d_out`.
    /// Refuses a wrong width or a non-finite value, naming its row and column.
    pub fn try_predict_batch(&self, inputs: &RowMatrix) -> Result<RowMatrix, ElmError> {
        check_width("queries", inputs, self.n_inputs())?;
        check_matrix("queries", inputs)?;
        Ok(self.predict_batch(inputs))
    }
}

impl Regressor for Elm {
    fn n_inputs(&self) -> usize {
        self.layers.input_weights.n_cols()
    }

    fn n_outputs(&self) -> usize {
        self.layers.output_weights.n_cols()
    }

    /// `sum_i g_i(x) beta_i`, vectorised across neurons (AVX-512 or AVX2 when
    /// the CPU has them, else scalar code giving the same bits): allocates
    /// nothing. A non-finite query gives NaN (use [`Elm::try_predict_batch`]
    /// to have it refused).
    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        self.layers.predict_into(input, output);
    }

    /// `inputs` is `n x d_in`, the result `n x d_out`: the bits of
    /// [`Regressor::predict_into`] row by row.
    fn predict_batch(&self, inputs: &RowMatrix) -> RowMatrix {
        let mut out = RowMatrix::zeros(inputs.n_rows(), self.n_outputs());
        self.layers.predict_batch(inputs, &mut out);
        out
    }

    /// [`Novelty::NearestInputDistance`]: the Euclidean distance to the nearest
    /// training input. Builds the index on the first call unless
    /// [`Elm::build_novelty_index`] did.
    fn novelty(&self, input: &[f64]) -> Novelty {
        match self.novelty_index() {
            Some(index) => Novelty::NearestInputDistance(index.nearest(input).dist_sq.sqrt()),
            None => Novelty::NotApplicable,
        }
    }
}

/// Mean, spread and range of one figure over repeated seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator; 0 for one run).
    pub std: f64,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    /// Summarises `values` (at least one).
    pub fn of(values: &[f64]) -> Spread {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = if values.len() > 1 {
            values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Spread {
            mean,
            std: var.sqrt(),
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// One hidden size in [`sweep_hidden`]: per-output RMSE over the repeats.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HiddenScore {
    pub n_hidden: usize,
    /// RMSE of each output column on the training rows, over the seeds.
    pub train_rmse: Vec<Spread>,
    /// RMSE of each output column on the validation rows, over the seeds.
    pub test_rmse: Vec<Spread>,
    /// Mean over outputs of the validation RMSE, over the seeds: rank by its mean.
    pub mean_test_rmse: Spread,
}

fn rmse_per_output(layers: &Layers, inputs: &RowMatrix, outputs: &RowMatrix) -> Vec<f64> {
    let m = outputs.n_cols();
    let mut sq = vec![0.0; m];
    let mut pred = vec![0.0; m];
    for (x, y) in inputs.rows().zip(outputs.rows()) {
        layers.predict_into(x, &mut pred);
        for ((s, p), t) in sq.iter_mut().zip(&pred).zip(y) {
            *s += (p - t) * (p - t);
        }
    }
    let n = inputs.n_rows().max(1) as f64;
    sq.iter().map(|s| (s / n).sqrt()).collect()
}

/// Fits an ELM for every size in `sizes` and every seed `base.seed + r`,
/// `r < repeats` (the other settings from `base`), in parallel, and scores it
/// on the training rows (`n x d_in`, `n x d_out`) and the validation rows
/// (`m x d_in`, `m x d_out`). Deterministic: the same arguments give the same
/// numbers on any number of threads. Results follow the order of `sizes`.
///
/// ```
/// use tendon_ik::learn::elm::{sweep_hidden, ElmParams};
/// use tendon_ik::matrix::RowMatrix;
/// let x = RowMatrix::from_vec(50, 1, (0..50).map(|i| i as f64 / 25.0 - 1.0).collect()).unwrap();
/// let y = RowMatrix::from_vec(50, 1, x.as_slice().iter().map(|v| (3.0 * v).sin()).collect()).unwrap();
/// let s = sweep_hidden(&x, &y, &x, &y, &[1, 20], 3, &ElmParams::default()).unwrap();
/// assert_eq!(s[1].test_rmse[0].min <= s[1].test_rmse[0].max, true);
/// assert!(s[1].mean_test_rmse.mean < s[0].mean_test_rmse.mean); // 20 neurons beat 1
/// ```
pub fn sweep_hidden(
    train_in: &RowMatrix,
    train_out: &RowMatrix,
    val_in: &RowMatrix,
    val_out: &RowMatrix,
    sizes: &[usize],
    repeats: usize,
    base: &ElmParams,
) -> Result<Vec<HiddenScore>, ElmError> {
    check_training(train_in, train_out)?;
    check_training(val_in, val_out)?;
    check_width("validation inputs", val_in, train_in.n_cols())?;
    check_width("validation outputs", val_out, train_out.n_cols())?;
    let repeats = repeats.max(1);
    let jobs: Vec<(usize, u64)> = sizes
        .iter()
        .flat_map(|&l| (0..repeats as u64).map(move |r| (l, r)))
        .collect();
    // Per job: (training RMSE per output, validation RMSE per output).
    let runs: Vec<[Vec<f64>; 2]> = jobs
        .par_iter()
        .map(|&(l, r)| {
            let params = base.n_hidden(l).seed(base.rng_seed().wrapping_add(r));
            let layers = params.fit_layers(train_in, train_out)?;
            Ok([
                rmse_per_output(&layers, train_in, train_out),
                rmse_per_output(&layers, val_in, val_out),
            ])
        })
        .collect::<Result<_, ElmError>>()?;
    let m = train_out.n_cols();
    Ok(sizes
        .iter()
        .zip(runs.chunks(repeats))
        .map(|(&n_hidden, runs)| {
            let per_output = |set: usize| -> Vec<Spread> {
                (0..m)
                    .map(|j| Spread::of(&runs.iter().map(|r| r[set][j]).collect::<Vec<_>>()))
                    .collect()
            };
            let means: Vec<f64> = runs
                .iter()
                .map(|r| r[1].iter().sum::<f64>() / m as f64)
                .collect();
            HiddenScore {
                n_hidden,
                train_rmse: per_output(0),
                test_rmse: per_output(1),
                mean_test_rmse: Spread::of(&means),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 11 neurons (one full lane group and a padded one), 3 inputs, `m` outputs.
    fn layers(activation: Activation, m: usize) -> Layers {
        let params = ElmParams::new(11).activation(activation);
        let (input_weights, biases) = draw_hidden(&params, 3);
        let beta = (0..11 * m).map(|i| ((i * 29 % 23) as f64 - 11.0) / 5.0);
        Layers::new(
            activation,
            input_weights,
            biases,
            RowMatrix::from_vec(11, m, beta.collect()).unwrap(),
        )
    }

    fn queries(n: usize) -> RowMatrix {
        RowMatrix::from_vec(
            n,
            3,
            (0..3 * n)
                .map(|i| ((i * 37 % 101) as f64 - 50.0) / 7.0)
                .collect(),
        )
        .unwrap()
    }

    const ACTIVATIONS: [Activation; 3] = [Activation::Sigmoid, Activation::Tanh, Activation::Rbf];

    /// `n x 2` outputs for the rows of `x`.
    fn targets(x: &RowMatrix) -> RowMatrix {
        let v = x
            .rows()
            .flat_map(|r| [r[0].sin() * r[1], r[2] - 0.5 * r[0]]);
        RowMatrix::from_vec(x.n_rows(), 2, v.collect()).unwrap()
    }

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

    #[test]
    fn refined_normal_equations_equal_the_qr_solve_and_defer_to_it_when_rank_deficient() {
        let x = queries(700);
        let y = targets(&x);
        let layers = layers(Activation::Sigmoid, 0);
        let aug = Augmented::new(&layers, &x, &y, 250);
        let refined = solve_refined(&aug).expect("well-conditioned: no fallback");
        let qr = solve_qr(&aug).unwrap();
        let scale = qr.amax();
        assert!(
            (&refined - &qr).amax() < 1e-9 * scale,
            "{}",
            (&refined - &qr).amax()
        );
        // 5 rows for 11 neurons: H'H is singular, only QR gives the minimum norm.
        let (x5, y5) = (queries(5), targets(&queries(5)));
        assert!(solve_refined(&Augmented::new(&layers, &x5, &y5, 250)).is_none());
    }

    #[test]
    fn the_novelty_tree_waits_for_its_first_use_and_then_answers_as_built() {
        let x = queries(40);
        let elm = ElmParams::new(5).fit(&x, &targets(&x)).unwrap();
        assert!(elm.index.get().is_none(), "fit built the tree");
        // The model keeps the caller's inputs without copying them.
        assert_eq!(elm.train_inputs.as_slice().as_ptr(), x.as_slice().as_ptr());
        let q = [0.3, -0.2, 0.1];
        let lazy = elm.novelty(&q);
        assert!(elm.index.get().is_some());
        let direct = NeighbourIndex::new(x.clone())
            .unwrap()
            .nearest(&q)
            .dist_sq
            .sqrt();
        assert_eq!(lazy, Novelty::NearestInputDistance(direct));
        let other = ElmParams::new(5).fit(&x, &targets(&x)).unwrap();
        other.build_novelty_index();
        assert!(other.index.get().is_some());
        assert_eq!(other.novelty(&q), lazy);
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

    #[test]
    fn prediction_matches_the_plain_formula_and_the_scalar_path_bit_for_bit() {
        let x = queries(200);
        for activation in ACTIVATIONS {
            // 5 outputs: more than one OUTPUT_GROUP.
            let layers = layers(activation, 5);
            let (w, b, beta) = (
                &layers.input_weights,
                &layers.biases,
                &layers.output_weights,
            );
            let (mut fast, mut scalar) = ([0.0; 5], [0.0; 5]);
            for q in x.rows() {
                layers.predict_into(q, &mut fast);
                predict_kernel(
                    crate::simd::Scalar,
                    &layers.packed,
                    activation,
                    q,
                    &mut scalar,
                );
                assert_eq!(fast.map(f64::to_bits), scalar.map(f64::to_bits));
                for (j, f) in fast.iter().enumerate() {
                    let plain: f64 = (0..11)
                        .map(|i| {
                            let s: f64 = (0..3).map(|k| w.get(i, k) * q[k]).sum();
                            let d2: f64 = (0..3).map(|k| (q[k] - w.get(i, k)).powi(2)).sum();
                            let g = match activation {
                                Activation::Sigmoid => 1.0 / (1.0 + (-(s + b[i])).exp()),
                                Activation::Tanh => (s + b[i]).tanh(),
                                Activation::Rbf => (-d2 * b[i]).exp(),
                            };
                            g * beta.get(i, j)
                        })
                        .sum();
                    assert!((f - plain).abs() < 1e-12, "{activation:?}: {f} vs {plain}");
                }
            }
        }
    }

    #[test]
    fn batch_gives_the_bits_of_single_queries() {
        // Several parallel tasks and a short last one.
        let x = queries(3 * crate::learn::BATCH_ROWS_PER_TASK + 37);
        for activation in ACTIVATIONS {
            let layers = layers(activation, 5);
            let mut batch = RowMatrix::zeros(x.n_rows(), 5);
            layers.predict_batch(&x, &mut batch);
            let mut one = [0.0; 5];
            for (r, q) in x.rows().enumerate() {
                layers.predict_into(q, &mut one);
                assert_eq!(
                    one.map(f64::to_bits).as_slice(),
                    batch.row(r).iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "{activation:?} row {r}"
                );
            }
        }
    }

    #[test]
    fn padding_neurons_never_turn_a_far_query_into_nan() {
        // (1e200 - c)^2 overflows to inf: real RBF neurons give exp(-inf) = 0,
        // an unmasked padding neuron with gamma 0 would give NaN.
        let layers = layers(Activation::Rbf, 2);
        let mut out = [1.0; 2];
        layers.predict_into(&[1e200, 0.0, 0.0], &mut out);
        // Real neurons give exp's floor e^-708 (clamped), padding ones 0.
        assert!(out.iter().all(|v| v.abs() < 1e-300), "{out:?}");
    }
}
