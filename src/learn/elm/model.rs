//! The fitted extreme learning machine: fitting it from checked
//! hyperparameters, its model-file form, and the [`Learner`] and
//! [`Regressor`] traits.

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use super::ensemble::{self, MemberData};
use super::errors::ElmError;
use super::hyperparams::{ElmParams, ElmValidParams};
use super::layers::{Layers, draw_hidden};
use super::solve::{solve_least_squares, solve_ridge, solve_with_linear};
use crate::learn::data::{check_matrix, check_paired, check_width};
use crate::learn::index::NeighbourIndex;
use crate::learn::{Learner, Novelty, ParamGuard, Regressor};
use crate::matrix::RowMatrix;

pub(super) fn check_training(inputs: &RowMatrix, outputs: &RowMatrix) -> Result<(), ElmError> {
    if inputs.n_rows() == 0 && outputs.n_rows() == 0 {
        return Err(ElmError::Empty);
    }
    Ok(check_paired(inputs, outputs)?)
}

impl ElmValidParams {
    /// Draws the hidden layer and solves the output weights, without the
    /// novelty index: what both `fit` and the sweep need.
    pub(super) fn fit_layers(
        &self,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
    ) -> Result<Layers, ElmError> {
        check_training(inputs, outputs)?;
        let (input_weights, biases) = draw_hidden(self, inputs.n_cols());
        let l = biases.len();
        let hidden = Layers::new(
            self.activation(),
            input_weights,
            biases,
            RowMatrix::zeros(l, 0),
        );
        let (beta, linear) = if self.linear() {
            let (beta, lin) =
                solve_with_linear(&hidden, inputs, outputs, self.block_rows(), self.ridge())?;
            (beta, Some(lin))
        } else if self.ridge() == 0.0 {
            let beta = solve_least_squares(&hidden, inputs, outputs, self.block_rows())?;
            (beta, None)
        } else {
            let beta = solve_ridge(&hidden, inputs, outputs, self.block_rows(), self.ridge())?;
            (beta, None)
        };
        Ok(
            Layers::new(hidden.activation, hidden.input_weights, hidden.biases, beta)
                .with_linear(linear),
        )
    }
}

impl Learner for ElmValidParams {
    type Model = Elm;
    type Error = ElmError;

    /// `inputs` is `n x d_in`, `outputs` is `n x d_out`, both finite, n >= 1.
    /// H is streamed in blocks of `block_rows`, so the memory beyond the data
    /// is O(block_rows x n_hidden) per thread. The novelty index over
    /// the training inputs is built on the first [`Regressor::novelty`] call
    /// or by [`Elm::build_novelty_index`].
    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Elm, ElmError> {
        // The whole fit on one worker of the pool: its passes over H are
        // then joins inside the pool, not jobs handed in from outside, each
        // of which would wake a worker and put the calling thread to sleep.
        rayon::scope(|_| {
            Ok(Elm {
                params: *self,
                layers: self.fit_layers(inputs, outputs)?,
                members: self.fit_members(inputs, outputs)?,
                // A shared clone: no copy of the values (see `crate::matrix`).
                train_inputs: inputs.clone(),
                index: OnceLock::new(),
            })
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
    params: ElmValidParams,
    layers: Layers,
    /// Ensemble members beyond the first (`ensemble.rs`); empty for one ELM.
    members: Vec<Layers>,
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
    /// The linear part's weights, `d_in + 1 x d_out` (the inputs', then the
    /// constant's): only with `linear`.
    #[serde(default)]
    linear_weights: Option<RowMatrix>,
    train_inputs: RowMatrix,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    members: Vec<MemberData>,
}

#[derive(Serialize)]
struct ElmDataRef<'a> {
    params: &'a ElmValidParams,
    input_weights: &'a RowMatrix,
    biases: &'a [f64],
    output_weights: &'a RowMatrix,
    #[serde(skip_serializing_if = "Option::is_none")]
    linear_weights: Option<&'a RowMatrix>,
    train_inputs: &'a RowMatrix,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    members: Vec<MemberData>,
}

impl Serialize for Elm {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        ElmDataRef {
            params: &self.params,
            input_weights: &self.layers.input_weights,
            biases: &self.layers.biases,
            output_weights: &self.layers.output_weights,
            linear_weights: self.layers.linear_weights.as_ref(),
            train_inputs: &self.train_inputs,
            members: self.members.iter().map(MemberData::of).collect(),
        }
        .serialize(s)
    }
}

impl TryFrom<ElmData> for Elm {
    type Error = ElmError;
    fn try_from(d: ElmData) -> Result<Self, ElmError> {
        let params = d.params.check()?;
        let l = params.n_hidden();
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
        match (&d.linear_weights, params.linear()) {
            (Some(w), true) => {
                shape("linear_weights", (d_in + 1, d.output_weights.n_cols()), w)?;
                check_matrix("linear_weights", w)?;
            }
            (None, false) => {}
            (found, _) => {
                return Err(ElmError::Shape {
                    what: "linear_weights",
                    expected: if params.linear() {
                        format!(
                            "{d_in} x {} (params.linear is true)",
                            d.output_weights.n_cols()
                        )
                    } else {
                        "none (params.linear is false)".into()
                    },
                    found: match found {
                        Some(w) => format!("{} x {}", w.n_rows(), w.n_cols()),
                        None => "none".into(),
                    },
                });
            }
        }
        check_matrix("input_weights", &d.input_weights)?;
        check_matrix("output_weights", &d.output_weights)?;
        let biases = RowMatrix::from_vec(1, l, d.biases).expect("l values");
        check_matrix("biases", &biases)?;
        // Rebuilds the derived neuron-major layout, which is not stored.
        let layers = Layers::new(
            params.activation(),
            d.input_weights,
            biases.into_vec(),
            d.output_weights,
        )
        .with_linear(d.linear_weights);
        Ok(Elm {
            params,
            members: ensemble::members_from_file(&params, &layers, d.members)?,
            layers,
            index: OnceLock::from(Some(Box::new(NeighbourIndex::new(d.train_inputs.clone())?))),
            train_inputs: d.train_inputs,
        })
    }
}

impl Elm {
    pub fn params(&self) -> &ElmValidParams {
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

    /// Member 0's layers (the whole model for one ELM).
    pub(super) fn first_layers(&self) -> &Layers {
        &self.layers
    }

    /// The ensemble's members beyond the first.
    pub(super) fn ensemble_members(&self) -> &[Layers] {
        &self.members
    }

    /// This ELM as member 0 of an ensemble with `members` after it.
    pub(super) fn with_members(self, params: ElmValidParams, members: Vec<Layers>) -> Elm {
        Elm {
            params,
            members,
            ..self
        }
    }

    /// The linear part's weights, `d_in + 1 x d_out` (the inputs', then the
    /// constant's), when the model has one (`linear`).
    pub fn linear_weights(&self) -> Option<&RowMatrix> {
        self.layers.linear_weights.as_ref()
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

    /// The k-d tree over the training inputs that the novelty queries
    /// search, built now if it is not yet (`None` if the inputs cannot be
    /// indexed); a model's novelty calibration searches it too.
    pub fn index(&self) -> Option<&NeighbourIndex> {
        self.novelty_index()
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
        ensemble::predict_mean_into(&self.layers, &self.members, input, output);
    }

    /// An ensemble's spread over its members (`ensemble >= 2`); a single ELM
    /// has none and returns false.
    fn predict_variance_into(&self, input: &[f64], variance: &mut [f64]) -> bool {
        ensemble::variance_into(&self.layers, &self.members, input, variance)
    }

    /// `inputs` is `n x d_in`, the result `n x d_out`: the bits of
    /// [`Regressor::predict_into`] row by row.
    fn predict_batch(&self, inputs: &RowMatrix) -> RowMatrix {
        let mut out = RowMatrix::zeros(inputs.n_rows(), self.n_outputs());
        ensemble::predict_mean_batch(&self.layers, &self.members, inputs, &mut out);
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

    fn training_inputs(&self) -> Option<&RowMatrix> {
        Some(&self.train_inputs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::elm::testing::*;

    #[test]
    fn the_novelty_tree_waits_for_its_first_use_and_then_answers_as_built() {
        let x = queries(40);
        let elm = ElmParams::new(5)
            .check()
            .unwrap()
            .fit(&x, &targets(&x))
            .unwrap();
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
        let other = ElmParams::new(5)
            .check()
            .unwrap()
            .fit(&x, &targets(&x))
            .unwrap();
        other.build_novelty_index();
        assert!(other.index.get().is_some());
        assert_eq!(other.novelty(&q), lazy);
    }
}
