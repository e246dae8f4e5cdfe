//! Fitting and querying the extreme learning machine, and sweeping its hidden size.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::qr::no_pivoting::factor as qr;
use faer::{Accum, Mat, Par};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::errors::ElmError;
use super::hyperparams::{Activation, ElmParams};
use crate::learn::data::{check_matrix, check_paired, check_width};
use crate::learn::knn::index::NeighbourIndex;
use crate::learn::{Learner, Novelty, Regressor};
use crate::matrix::RowMatrix;
use crate::simd::{clear_upper_vector_state, dispatch, exp};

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

/// Neurons per lane group in [`Packed`]: two AVX-512 registers of f64, four
/// AVX2 ones. More than one register, because each neuron's exp is a long
/// dependency chain and independent chains side by side hide its latency.
const LANES: usize = 16;

/// Outputs accumulated per pass over the neurons in a prediction (more
/// outputs recompute the hidden layer once per group of this many).
const OUTPUT_GROUP: usize = 4;

/// The layers neuron-major and padded to whole lanes, so that a single query
/// runs across neurons in vector registers. `padded` is `L` rounded up to
/// [`LANES`]; `weights` is `d_in x padded` (input `k`'s weights for all
/// neurons at `k * padded..`), `biases` has `padded` entries, `beta` is
/// `d_out x padded`. Padding neurons have zero weights, bias and beta, and
/// their outputs are masked to 0 (an RBF's `0 * inf` would be NaN).
#[derive(Debug, Clone, PartialEq)]
struct Packed {
    n_inputs: usize,
    n_outputs: usize,
    n_hidden: usize,
    padded: usize,
    weights: Vec<f64>,
    biases: Vec<f64>,
    beta: Vec<f64>,
}

impl Packed {
    fn new(input_weights: &RowMatrix, biases: &[f64], output_weights: &RowMatrix) -> Packed {
        let l = biases.len();
        let padded = l.div_ceil(LANES) * LANES;
        let transpose = |m: &RowMatrix| {
            let mut t = vec![0.0; m.n_cols() * padded];
            for (i, row) in m.rows().enumerate() {
                for (k, v) in row.iter().enumerate() {
                    t[k * padded + i] = *v;
                }
            }
            t
        };
        let mut b = biases.to_vec();
        b.resize(padded, 0.0);
        Packed {
            n_inputs: input_weights.n_cols(),
            n_outputs: output_weights.n_cols(),
            n_hidden: l,
            padded,
            weights: transpose(input_weights),
            biases: b,
            beta: transpose(output_weights),
        }
    }

    /// The outputs of neurons `base..base + LANES` for input `x` (padding
    /// lanes 0). Per neuron: `s = 0; s += w_k x_k` in input order, then the
    /// activation of `s + b` (RBF: `s += (x_k - c_k)^2`, then `exp(-s gamma)`),
    /// the same operations in the same order as [`column`], so the fit's H and
    /// a prediction's H have the same bits.
    #[inline(always)]
    fn hidden_lanes<A: Neuron>(&self, x: &[f64], base: usize) -> [f64; LANES] {
        let n = self.padded;
        let mut s = [0.0; LANES];
        for (k, &xk) in x.iter().enumerate().take(self.n_inputs) {
            let w = lanes(&self.weights, k * n + base);
            for (s, w) in s.iter_mut().zip(w) {
                *s = A::accumulate(*s, *w, xk);
            }
        }
        let b = lanes(&self.biases, base);
        let mut h = [0.0; LANES];
        for ((h, s), b) in h.iter_mut().zip(&s).zip(b) {
            *h = A::activate(*s, *b);
        }
        let valid = self.n_hidden - base;
        for (lane, h) in h.iter_mut().enumerate() {
            if lane >= valid {
                *h = 0.0;
            }
        }
        h
    }

    /// H for every row of `inputs` into `h` (`n x L`).
    #[inline(always)]
    fn hidden_rows<A: Neuron>(&self, inputs: &RowMatrix, h: &mut RowMatrix) {
        for (r, x) in inputs.rows().enumerate() {
            for (c, hs) in h.row_mut(r).chunks_mut(LANES).enumerate() {
                let chunk = self.hidden_lanes::<A>(x, c * LANES);
                hs.copy_from_slice(&chunk[..hs.len()]);
            }
        }
    }

    /// `out = sum_i h_i(x) beta_i` for the first `d_out` entries of `out`.
    /// Each output sums its neurons in [`LANES`] partial sums (lane
    /// `i % LANES`, in neuron order), then adds the lanes in one fixed tree,
    /// so the bits do not depend on the vector width.
    #[inline(always)]
    fn predict_with<A: Neuron>(&self, x: &[f64], out: &mut [f64]) {
        let n = self.padded;
        let m = out.len().min(self.n_outputs);
        for g in (0..m).step_by(OUTPUT_GROUP) {
            let gm = (m - g).min(OUTPUT_GROUP);
            let mut acc = [[0.0; LANES]; OUTPUT_GROUP];
            for base in (0..n).step_by(LANES) {
                let h = self.hidden_lanes::<A>(x, base);
                for (j, acc) in acc.iter_mut().enumerate().take(gm) {
                    let beta = lanes(&self.beta, (g + j) * n + base);
                    for ((a, h), b) in acc.iter_mut().zip(&h).zip(beta) {
                        *a += h * b;
                    }
                }
            }
            for (o, a) in out[g..g + gm].iter_mut().zip(&acc) {
                *o = reduce(a);
            }
        }
    }

    #[inline(always)]
    fn predict(&self, activation: Activation, x: &[f64], out: &mut [f64]) {
        match activation {
            Activation::Sigmoid => self.predict_with::<SigmoidNeuron>(x, out),
            Activation::Tanh => self.predict_with::<TanhNeuron>(x, out),
            Activation::Rbf => self.predict_with::<RbfNeuron>(x, out),
        }
    }
}

/// The sum of the lanes in a fixed tree: halves added lane-wise, as a
/// vector reduction would, down to one value.
#[inline(always)]
fn reduce(a: &[f64; LANES]) -> f64 {
    let mut v = *a;
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        for i in 0..width {
            v[i] += v[i + width];
        }
    }
    v[0]
}

/// The `LANES` values of `v` from `start`.
#[inline(always)]
fn lanes(v: &[f64], start: usize) -> &[f64; LANES] {
    v[start..start + LANES]
        .try_into()
        .expect("a slice of LANES values")
}

/// One activation's two steps, so each kernel is compiled for one activation
/// with no branch inside its loops.
trait Neuron {
    /// Adds input `x`'s term (weight or centre coordinate `w`) to `s`.
    fn accumulate(s: f64, w: f64, x: f64) -> f64;
    /// The neuron's output from its sum `s` and its bias (RBF: gamma) `b`.
    fn activate(s: f64, b: f64) -> f64;
}

struct SigmoidNeuron;
struct TanhNeuron;
struct RbfNeuron;

impl Neuron for SigmoidNeuron {
    #[inline(always)]
    fn accumulate(s: f64, w: f64, x: f64) -> f64 {
        s + w * x
    }
    #[inline(always)]
    fn activate(s: f64, b: f64) -> f64 {
        sigmoid(s + b)
    }
}

impl Neuron for TanhNeuron {
    #[inline(always)]
    fn accumulate(s: f64, w: f64, x: f64) -> f64 {
        s + w * x
    }
    #[inline(always)]
    fn activate(s: f64, b: f64) -> f64 {
        (s + b).tanh()
    }
}

impl Neuron for RbfNeuron {
    #[inline(always)]
    fn accumulate(s: f64, c: f64, x: f64) -> f64 {
        s + (x - c) * (x - c)
    }
    #[inline(always)]
    fn activate(s: f64, gamma: f64) -> f64 {
        (-s * gamma).exp()
    }
}

/// H for every row of `inputs` into `h` (`n x L`).
#[inline(always)]
fn hidden_rows(p: &Packed, activation: Activation, inputs: &RowMatrix, h: &mut RowMatrix) {
    match activation {
        Activation::Sigmoid => p.hidden_rows::<SigmoidNeuron>(inputs, h),
        Activation::Tanh => p.hidden_rows::<TanhNeuron>(inputs, h),
        Activation::Rbf => p.hidden_rows::<RbfNeuron>(inputs, h),
    }
}

/// [`Packed::predict_with`] for every row of `inputs` (rows of `d_in`
/// values back to back) into `out` (rows of `d_out`).
#[inline(always)]
fn predict_rows(p: &Packed, activation: Activation, inputs: &[f64], out: &mut [f64]) {
    #[inline(always)]
    fn rows<A: Neuron>(p: &Packed, inputs: &[f64], out: &mut [f64]) {
        let rows = inputs.chunks_exact(p.n_inputs);
        for (x, o) in rows.zip(out.chunks_exact_mut(p.n_outputs)) {
            p.predict_with::<A>(x, o);
        }
    }
    match activation {
        Activation::Sigmoid => rows::<SigmoidNeuron>(p, inputs, out),
        Activation::Tanh => rows::<TanhNeuron>(p, inputs, out),
        Activation::Rbf => rows::<RbfNeuron>(p, inputs, out),
    }
}

/// Rows per parallel task in a batch prediction: enough that a task costs
/// far more than handing it to a thread.
const ROWS_PER_TASK: usize = 256;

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

    /// Neuron `i`'s output for a block of rows into `out`: one column of H.
    /// `xt` holds the block's inputs transposed (`d_in x rows`, input `k` at
    /// `xt[k * rows..]`), so every pass runs down contiguous columns and
    /// vectorises; per row it does the same operations in the same order as
    /// [`Packed::hidden_chunk`].
    fn neuron_column(&self, i: usize, xt: &[f64], out: &mut [f64]) {
        let w = self.input_weights.row(i);
        let b = self.biases[i];
        let a = self.activation;
        dispatch!(column, a: Activation, w: &[f64], b: f64, xt: &[f64], out: &mut [f64]);
    }

    fn n_hidden(&self) -> usize {
        self.biases.len()
    }

    /// H for `inputs` (`n x d_in`): `n x L`.
    fn hidden_matrix(&self, inputs: &RowMatrix) -> RowMatrix {
        let mut h = RowMatrix::zeros(inputs.n_rows(), self.packed.n_hidden);
        self.hidden_into(inputs, &mut h);
        h
    }

    fn hidden_into(&self, inputs: &RowMatrix, h: &mut RowMatrix) {
        let (p, a) = (&self.packed, self.activation);
        dispatch!(hidden_rows, p: &Packed, a: Activation, inputs: &RowMatrix, h: &mut RowMatrix);
    }

    fn predict_into(&self, x: &[f64], out: &mut [f64]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch!(Packed::predict, p: &Packed, a: Activation, x: &[f64], out: &mut [f64]);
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
        inputs
            .as_slice()
            .par_chunks(ROWS_PER_TASK * d)
            .zip(out.as_mut_slice().par_chunks_mut(ROWS_PER_TASK * m))
            .for_each(|(x, o)| self.predict_block(x, o));
    }

    fn predict_block(&self, inputs: &[f64], out: &mut [f64]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch!(predict_rows, p: &Packed, a: Activation, inputs: &[f64], out: &mut [f64]);
    }
}

/// One neuron (`w`: `d_in` weights or centre, `b`: bias or gamma) over a
/// transposed block `xt` into `out`; see [`Layers::neuron_column`].
#[inline(always)]
fn column(activation: Activation, w: &[f64], b: f64, xt: &[f64], out: &mut [f64]) {
    let rows = out.len();
    out.fill(0.0);
    for (k, &wk) in w.iter().enumerate() {
        let xk = &xt[k * rows..(k + 1) * rows];
        match activation {
            Activation::Sigmoid | Activation::Tanh => {
                for (o, x) in out.iter_mut().zip(xk) {
                    *o += wk * x;
                }
            }
            Activation::Rbf => {
                for (o, x) in out.iter_mut().zip(xk) {
                    *o += (x - wk) * (x - wk);
                }
            }
        }
    }
    match activation {
        Activation::Sigmoid => {
            for o in out.iter_mut() {
                *o = sigmoid(*o + b);
            }
        }
        Activation::Tanh => {
            for o in out.iter_mut() {
                *o = (*o + b).tanh();
            }
        }
        Activation::Rbf => {
            for o in out.iter_mut() {
                *o = (-*o * b).exp();
            }
        }
    }
}

/// `1 / (1 + e^-a)`, with [`exp`] so that a column of it vectorises.
#[inline]
fn sigmoid(a: f64) -> f64 {
    1.0 / (1.0 + exp(-a))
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

/// `[H | Y]` for one block of rows, as a faer matrix (`rows x (L + d_out)`),
/// filled column by column.
fn augmented_block(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    (start, rows): (usize, usize),
) -> Mat<f64> {
    let l = hidden.n_hidden();
    let d = inputs.n_cols();
    let mut xt = vec![0.0; d * rows];
    for r in 0..rows {
        for (k, x) in inputs.row(start + r).iter().enumerate() {
            xt[k * rows + r] = *x;
        }
    }
    let mut a = Mat::<f64>::zeros(rows, l + outputs.n_cols());
    for i in 0..l {
        hidden.neuron_column(i, &xt, a.col_as_slice_mut(i));
    }
    for j in 0..outputs.n_cols() {
        for (r, v) in a.col_as_slice_mut(l + j).iter_mut().enumerate() {
            *v = outputs.get(start + r, j);
        }
    }
    a
}

/// Least squares `beta = H^+ Y` with H streamed in blocks (TSQR): each block of
/// `[H | Y]` is reduced to its R factor, in parallel, and the stacked R factors,
/// in block order, are reduced once more, so no more than a block of H per
/// thread is ever held. Then `R_HH beta = R_HY` is solved through the SVD of
/// the `L x L` factor, with singular values below `max(n, L) * eps * s_max`
/// treated as zero (NumPy's rank rule), which gives the minimum-norm solution
/// when H is rank-deficient. The block layout and the reduction order depend
/// only on `n` and `block_rows`, so the result is the same on any thread count.
fn solve_least_squares(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    block_rows: usize,
) -> Result<RowMatrix, ElmError> {
    let (n, l, m) = (inputs.n_rows(), hidden.n_hidden(), outputs.n_cols());
    let p = l + m;
    let parts: Vec<Mat<f64>> = blocks(n, block_rows)
        .into_par_iter()
        .map(|blk| r_factor(augmented_block(hidden, inputs, outputs, blk)))
        .collect();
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
    let beta = svd.solve(&r_hy, tol).map_err(|_| ElmError::SvdFailed)?;
    Ok(
        RowMatrix::from_vec(l, m, (0..l * m).map(|k| beta[(k / m, k % m)]).collect())
            .expect("l x m values"),
    )
}

/// Ridge regression `(H'H + lambda I) beta = H'Y` by Cholesky, with
/// `[H | Y]'[H | Y]` accumulated per block in parallel and summed in block order.
fn solve_ridge(
    hidden: &Layers,
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    block_rows: usize,
    ridge: f64,
) -> Result<RowMatrix, ElmError> {
    let (n, l, m) = (inputs.n_rows(), hidden.n_hidden(), outputs.n_cols());
    let p = l + m;
    let parts: Vec<Mat<f64>> = blocks(n, block_rows)
        .into_par_iter()
        .map(|blk| {
            let a = augmented_block(hidden, inputs, outputs, blk);
            let mut gram = Mat::<f64>::zeros(p, p);
            faer::linalg::matmul::matmul(
                gram.as_mut(),
                Accum::Replace,
                a.as_ref().transpose(),
                a.as_ref(),
                1.0,
                Par::Seq,
            );
            clear_upper_vector_state();
            gram
        })
        .collect();
    let mut gram = Mat::<f64>::zeros(p, p);
    for part in &parts {
        for j in 0..p {
            for i in 0..p {
                gram[(i, j)] += part[(i, j)];
            }
        }
    }
    let g = DMatrix::from_fn(l, l, |i, j| gram[(i, j)] + if i == j { ridge } else { 0.0 });
    let c = DMatrix::from_fn(l, m, |i, j| gram[(i, l + j)]);
    let chol = g
        .cholesky()
        .ok_or(ElmError::NotPositiveDefinite { ridge })?;
    let beta = chol.solve(&c);
    Ok(
        RowMatrix::from_vec(l, m, (0..l * m).map(|k| beta[(k / m, k % m)]).collect())
            .expect("l x m values"),
    )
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
    /// need only a few MiB beyond the data themselves.
    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Elm, ElmError> {
        // The tree does not depend on the solve: build it alongside.
        let (layers, index) = rayon::join(
            || self.fit_layers(inputs, outputs),
            || NeighbourIndex::new(inputs.clone()),
        );
        Ok(Elm {
            params: *self,
            layers: layers?,
            index: index?,
        })
    }
}

/// A fitted extreme learning machine (`d_in -> L hidden -> d_out`), with a
/// k-d tree over its training inputs for [`Regressor::novelty`].
///
/// Serialises as its parameters, both weight layers and the training inputs;
/// loading checks every shape and value and rebuilds the tree.
#[derive(Debug, Clone, Deserialize)]
#[serde(try_from = "ElmData")]
pub struct Elm {
    params: ElmParams,
    layers: Layers,
    index: NeighbourIndex,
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
            train_inputs: self.index.points(),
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
            index: NeighbourIndex::new(d.train_inputs)?,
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
        self.index.points()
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
    /// training input.
    fn novelty(&self, input: &[f64]) -> Novelty {
        Novelty::NearestInputDistance(self.index.nearest(input).dist_sq.sqrt())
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

    #[test]
    fn exp_matches_libm_to_two_ulp_over_its_whole_range() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -708.0 + 1417.0 * i as f64 / 200_000.0;
            let (ours, libm) = (exp(x), x.exp());
            worst = worst.max(((ours - libm) / libm).abs());
        }
        assert!(
            worst <= 2.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(-1e6), exp(-708.0));
    }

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

    #[test]
    fn column_kernel_gives_the_bits_of_the_prediction_hidden_layer() {
        let x = queries(301);
        let mut xt = vec![0.0; 903];
        for r in 0..301 {
            for k in 0..3 {
                xt[k * 301 + r] = x.get(r, k);
            }
        }
        for activation in ACTIVATIONS {
            let layers = layers(activation, 1);
            let h = layers.hidden_matrix(&x);
            let mut col = vec![0.0; 301];
            for i in 0..11 {
                layers.neuron_column(i, &xt, &mut col);
                for (r, v) in col.iter().enumerate() {
                    assert_eq!(
                        v.to_bits(),
                        h.get(r, i).to_bits(),
                        "{activation:?} neuron {i} row {r}"
                    );
                }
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
                // Called outside `dispatch!`: compiled for the baseline CPU only.
                layers.packed.predict(activation, q, &mut scalar);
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
        let x = queries(3 * ROWS_PER_TASK + 37);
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
        assert_eq!(out, [0.0, 0.0]);
    }

    #[test]
    fn sigmoid_matches_the_libm_formula() {
        for i in 0..=2000 {
            let a = (i as f64 - 1000.0) / 37.0;
            assert!(
                (sigmoid(a) - 1.0 / (1.0 + (-a).exp())).abs() <= 4.0 * f64::EPSILON,
                "at {a}"
            );
        }
    }
}
