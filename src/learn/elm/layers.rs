//! The drawn hidden layer and the solved output layer of a fitted ELM, and
//! predictions through them, dispatched to the widest vector unit.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::hyperparams::{Activation, ElmValidParams};
use super::packed::{
    BLOCK, Chunk, Packed, hidden_rows_kernel, predict_kernel, predict_rows_kernel,
};
use crate::learn::par_row_blocks;
use crate::matrix::RowMatrix;
use crate::simd::dispatch;

/// The random hidden layer and the solved output layer: everything a
/// prediction needs. Shapes: `input_weights` is `L x d_in`, `biases` has `L`
/// entries, `output_weights` is `L x d_out`. `packed` is derived from them
/// (see [`Packed`]); build through [`Layers::new`] so it is never stale.
/// `linear_weights` (`d_in + 1 x d_out`), when present, weigh the inputs
/// themselves, passed through beside the neurons, and a constant (the last row).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Layers {
    pub(super) activation: Activation,
    pub(super) input_weights: RowMatrix,
    pub(super) biases: Vec<f64>,
    pub(super) output_weights: RowMatrix,
    pub(super) linear_weights: Option<RowMatrix>,
    pub(super) packed: Packed,
}

impl Layers {
    pub(super) fn new(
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
            linear_weights: None,
            packed,
        }
    }

    /// The same layers with the linear part's weights (`d_in + 1 x d_out`).
    pub(super) fn with_linear(mut self, linear_weights: Option<RowMatrix>) -> Layers {
        self.linear_weights = linear_weights;
        self
    }

    /// `out += [x, 1] W_lin`, in input order: the one place the linear
    /// part is added, so a single query and a batch get the same bits.
    #[inline]
    fn add_linear(&self, x: &[f64], out: &mut [f64]) {
        if let Some(w) = &self.linear_weights {
            for (xk, wk) in x.iter().chain(&[1.0]).zip(w.rows()) {
                for (o, w) in out.iter_mut().zip(wk) {
                    *o += xk * w;
                }
            }
        }
    }

    pub(super) fn n_hidden(&self) -> usize {
        self.biases.len()
    }

    /// H for the rows of `inputs` (`d_in` values each, back to back) into
    /// `out`, rows of `width >= n_chunks` chunks of which the first
    /// `n_chunks` are written (padding neurons 0): the bits a prediction uses.
    pub(super) fn hidden_rows_into(&self, inputs: &[f64], width: usize, out: &mut [Chunk]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch!(
            lanes hidden_rows_kernel,
            p: &Packed,
            a: Activation,
            inputs: &[f64],
            width: usize,
            out: &mut [Chunk],
        );
    }

    /// H for `inputs` (`n x d_in`): `n x L`.
    pub(super) fn hidden_matrix(&self, inputs: &RowMatrix) -> RowMatrix {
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

    pub(super) fn predict_into(&self, x: &[f64], out: &mut [f64]) {
        self.neurons_into(x, out);
        self.add_linear(x, out);
    }

    /// `out = H(x) beta`; apart from [`Layers::predict_into`] because the
    /// dispatch returns from the function it is in.
    fn neurons_into(&self, x: &[f64], out: &mut [f64]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch!(lanes predict_kernel, p: &Packed, a: Activation, x: &[f64], out: &mut [f64]);
    }

    /// Row by row as [`Layers::predict_into`] (the same bits: rows are
    /// independent, so splitting them over threads changes nothing), with
    /// the CPU dispatch paid once per block of rows instead of once per row.
    pub(super) fn predict_batch(&self, inputs: &RowMatrix, out: &mut RowMatrix) {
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
        self.neurons_block(inputs, out);
        if self.linear_weights.is_some() {
            let (d, m) = (self.packed.n_inputs, self.packed.n_outputs);
            for (x, o) in inputs.chunks_exact(d).zip(out.chunks_exact_mut(m)) {
                self.add_linear(x, o);
            }
        }
    }

    /// The neurons' part of [`Layers::predict_block`] (the dispatch returns).
    fn neurons_block(&self, inputs: &[f64], out: &mut [f64]) {
        let (p, a) = (&self.packed, self.activation);
        dispatch!(
            lanes predict_rows_kernel,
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
pub(super) fn draw_hidden(params: &ElmValidParams, d_in: usize) -> (RowMatrix, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed());
    let l = params.n_hidden();
    let mut w = RowMatrix::zeros(l, d_in);
    let mut b = Vec::with_capacity(l);
    for i in 0..l {
        for v in w.row_mut(i) {
            *v = rng.random_range(-1.0..=1.0);
        }
        let u: f64 = rng.random_range(-1.0..=1.0);
        b.push(match params.activation() {
            Activation::Sigmoid | Activation::Tanh => u,
            Activation::Rbf => 0.5 * 4f64.powf(-u),
        });
    }
    (w, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::elm::testing::*;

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

    /// Rows within `unclamped_input` skip the activations' clamps: their
    /// hidden outputs keep the bits of the clamped kernel, and so do the
    /// rows beyond it, which keep the clamps (weights scaled up so that
    /// the queries fall on both sides, the far ones past the clamps).
    #[test]
    fn rows_without_the_clamps_keep_the_bits_of_the_clamped_kernel() {
        let x = RowMatrix::from_vec(
            300,
            3,
            // Row r scaled by r / 100: from near 0 to past the clamps.
            queries(300)
                .as_slice()
                .iter()
                .enumerate()
                .map(|(i, v)| v * (i / 3) as f64 / 100.0)
                .collect(),
        )
        .unwrap();
        for activation in [Activation::Sigmoid, Activation::Tanh] {
            let base = layers(activation, 2);
            let w = RowMatrix::from_vec(
                11,
                3,
                base.input_weights
                    .as_slice()
                    .iter()
                    .map(|v| v * 30.0)
                    .collect(),
            )
            .unwrap();
            let fast = Layers::new(
                activation,
                w,
                base.biases.clone(),
                base.output_weights.clone(),
            );
            let limit = fast.packed.unclamped_input;
            let within = x
                .rows()
                .filter(|r| r.iter().all(|v| v.abs() <= limit))
                .count();
            assert!(
                (10..=290).contains(&within),
                "{activation:?}: {within} rows within {limit}"
            );
            let mut clamped = fast.clone();
            clamped.packed.unclamped_input = -1.0;
            let bits = |l: &Layers| {
                l.hidden_matrix(&x)
                    .as_slice()
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&fast), bits(&clamped), "{activation:?}");
            let w = &fast.input_weights;
            let beyond = x.rows().any(|r| {
                (0..11).any(|i| {
                    let a: f64 = fast.biases[i] + (0..3).map(|k| w.get(i, k) * r[k]).sum::<f64>();
                    a.abs() > 354.0
                })
            });
            assert!(beyond, "{activation:?}: no query reached the clamps");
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
