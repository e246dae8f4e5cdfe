//! Small fixtures the ELM's unit tests share.

use super::hyperparams::{Activation, ElmParams};
use super::layers::{Layers, draw_hidden};
use crate::learn::ParamGuard;
use crate::matrix::RowMatrix;

/// 11 neurons (one full lane group and a padded one), 3 inputs, `m` outputs.
pub(super) fn layers(activation: Activation, m: usize) -> Layers {
    let params = ElmParams::new(11).activation(activation).check().unwrap();
    let (input_weights, biases) = draw_hidden(&params, 3);
    let beta = (0..11 * m).map(|i| ((i * 29 % 23) as f64 - 11.0) / 5.0);
    Layers::new(
        activation,
        input_weights,
        biases,
        RowMatrix::from_vec(11, m, beta.collect()).unwrap(),
    )
}

pub(super) fn queries(n: usize) -> RowMatrix {
    RowMatrix::from_vec(
        n,
        3,
        (0..3 * n)
            .map(|i| ((i * 37 % 101) as f64 - 50.0) / 7.0)
            .collect(),
    )
    .unwrap()
}

pub(super) const ACTIVATIONS: [Activation; 3] =
    [Activation::Sigmoid, Activation::Tanh, Activation::Rbf];

/// `n x 2` outputs for the rows of `x`.
pub(super) fn targets(x: &RowMatrix) -> RowMatrix {
    let v = x
        .rows()
        .flat_map(|r| [r[0].sin() * r[1], r[2] - 0.5 * r[0]]);
    RowMatrix::from_vec(x.n_rows(), 2, v.collect()).unwrap()
}
