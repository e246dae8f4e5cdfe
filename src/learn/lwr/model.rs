//! The fitted locally weighted regressor: its file form, `Learner` and
//! `Regressor`, and the local Jacobian.

use serde::{Deserialize, Serialize};

use super::errors::LwrError;
use super::hyperparams::{LwrParams, LwrValidParams, MAX_K};
use super::local_fit::{LocalFit, MAX_WIDTH};
use crate::learn::data::{check_paired, check_row};
use crate::learn::index::{IndexError, Neighbour, NeighbourIndex, Rows, Search, with_neighbours};
use crate::learn::{Learner, Novelty, ParamGuard, Regressor};
use crate::matrix::RowMatrix;

/// A fitted locally weighted regressor: the training rows (`n x d_in`
/// inputs, `n x d_out` outputs) and a k-d tree over the inputs; every query
/// fits its own weighted line through its k nearest rows.
///
/// Serialises as its parameters and training rows; the tree is rebuilt on
/// load, after the rows are validated again.
#[derive(Debug, Clone, Deserialize)]
#[serde(try_from = "LwrData")]
pub struct Lwr {
    params: LwrValidParams,
    index: NeighbourIndex,
    outputs: RowMatrix,
    /// `outputs` in the index's leaf order, read by [`Neighbour::slot`]
    /// beside the index's leaf-ordered inputs.
    leaf_outputs: RowMatrix,
}

#[derive(Deserialize)]
struct LwrData {
    params: LwrParams,
    inputs: RowMatrix,
    outputs: RowMatrix,
}

#[derive(Serialize)]
struct LwrDataRef<'a> {
    params: &'a LwrValidParams,
    inputs: &'a RowMatrix,
    outputs: &'a RowMatrix,
}

impl Serialize for Lwr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        LwrDataRef {
            params: &self.params,
            inputs: self.index.points(),
            outputs: &self.outputs,
        }
        .serialize(s)
    }
}

impl TryFrom<LwrData> for Lwr {
    type Error = LwrError;
    fn try_from(d: LwrData) -> Result<Self, LwrError> {
        d.params
            .check()?
            .fit_with(&d.inputs, &d.outputs, NeighbourIndex::new)
    }
}

impl Learner for LwrValidParams {
    type Model = Lwr;
    type Error = LwrError;

    /// Stores the rows and builds the tree, on rayon's pool as well
    /// ([`NeighbourIndex::on_pool`]). `inputs` is `n x d_in`, `outputs` is
    /// `n x d_out`, both at most `MAX_WIDTH` wide; needs `n >= k` and
    /// finite values.
    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Lwr, LwrError> {
        self.fit_with(inputs, outputs, NeighbourIndex::on_pool)
    }
}

impl LwrValidParams {
    /// [`Learner::fit`] with the tree built by `index`: loading a model
    /// builds it on the calling thread and so starts no threads.
    fn fit_with(
        &self,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        index: fn(RowMatrix) -> Result<NeighbourIndex, IndexError>,
    ) -> Result<Lwr, LwrError> {
        check_paired(inputs, outputs)?;
        for (what, m) in [("inputs", inputs), ("outputs", outputs)] {
            if m.n_cols() > MAX_WIDTH {
                return Err(LwrError::TooWide {
                    what,
                    found: m.n_cols(),
                    max: MAX_WIDTH,
                });
            }
        }
        if inputs.n_rows() < self.k() {
            return Err(LwrError::TooFewRows {
                k: self.k(),
                n_rows: inputs.n_rows(),
            });
        }
        let index = index(inputs.clone())?;
        Ok(Lwr {
            params: *self,
            leaf_outputs: index.in_leaf_order(outputs),
            index,
            outputs: outputs.clone(),
        })
    }
}

impl Lwr {
    pub fn params(&self) -> &LwrValidParams {
        &self.params
    }

    /// The training inputs, `n x d_in`.
    pub fn train_inputs(&self) -> &RowMatrix {
        self.index.points()
    }

    /// The training outputs, `n x d_out`.
    pub fn train_outputs(&self) -> &RowMatrix {
        &self.outputs
    }

    /// The same prediction as [`Regressor::predict_into`] with the neighbours
    /// found by scanning every training row instead of the tree: the oracle.
    pub fn predict_brute_into(&self, input: &[f64], output: &mut [f64]) {
        self.predict_with(self.params.k(), input, output, Search::Scan);
    }

    /// Checked batch prediction: `inputs` is `n x d_in`, the result `n x d_out`.
    /// Refuses a wrong width or a non-finite value, naming its row and column.
    pub fn try_predict_batch(&self, inputs: &RowMatrix) -> Result<RowMatrix, LwrError> {
        self.index.check_queries(inputs)?;
        Ok(self.predict_batch(inputs))
    }

    /// The local Jacobian at `input`: `jac` (`d_out x d_in`, row-major) holds
    /// d(output j)/d(input i) of the weighted line fitted through the query's
    /// neighbours, what a controller linearises about. With degree 0 the
    /// same line is fitted for it, so the Jacobian exists for every model;
    /// it is the local model's slope, not the derivative of the prediction
    /// as the neighbours' weights move with the query. Zero where the
    /// neighbours span too few directions for a slope (and no ridge).
    /// Allocates nothing.
    pub fn jacobian_into(&self, input: &[f64], jac: &mut [f64]) -> Result<(), LwrError> {
        check_row("query", input, self.n_inputs())?;
        if jac.len() != self.n_inputs() * self.n_outputs() {
            return Err(crate::learn::data::DataError::WidthMismatch {
                what: "Jacobian buffer (d_out x d_in values)",
                expected: self.n_inputs() * self.n_outputs(),
                found: jac.len(),
            }
            .into());
        }
        let k = self.params.k();
        with_neighbours::<MAX_K, _>(k, |nb| {
            self.index.gather(input, nb, Search::Tree);
            let (inputs, outputs) = self.leaf_rows();
            LocalFit::new(&self.params, inputs, outputs, nb, true).jacobian_into(jac);
        });
        Ok(())
    }

    /// The local fit of `input` on its `k` nearest rows (`k <= params.k()`).
    pub(super) fn local_fit(&self, k: usize, input: &[f64], search: Search) -> LocalFit {
        with_neighbours::<MAX_K, _>(k, |nb| {
            self.index.gather(input, nb, search);
            self.fit_on(nb)
        })
    }

    /// The local fit on the given neighbours (sorted nearest first).
    pub(super) fn fit_on(&self, nb: &[Neighbour]) -> LocalFit {
        let (inputs, outputs) = self.leaf_rows();
        LocalFit::new(&self.params, inputs, outputs, nb, self.params.degree() >= 1)
    }

    /// The training inputs and outputs in the index's leaf order, the
    /// matrices a local fit reads its neighbours' rows from by
    /// [`Neighbour::slot`].
    pub(super) fn leaf_rows(&self) -> (Rows<'_>, Rows<'_>) {
        (self.index.leaf_points(), Rows::from(&self.leaf_outputs))
    }

    /// The index over the training inputs that every query searches.
    pub fn index(&self) -> &NeighbourIndex {
        &self.index
    }

    fn predict_with(&self, k: usize, input: &[f64], output: &mut [f64], search: Search) {
        if input.iter().any(|v| !v.is_finite()) {
            output.fill(f64::NAN);
            return;
        }
        self.local_fit(k, input, search).predict_into(input, output);
    }
}

impl Regressor for Lwr {
    fn n_inputs(&self) -> usize {
        self.index.dim()
    }

    fn n_outputs(&self) -> usize {
        self.outputs.n_cols()
    }

    /// The local fit's value at the query. Allocates nothing. A non-finite
    /// query writes NaN (use [`Lwr::try_predict_batch`] to have it refused).
    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        self.predict_with(self.params.k(), input, output, Search::Tree);
    }

    /// The local fit's predictive variance (see [`Lwr::variance_into`]).
    fn predict_variance_into(&self, input: &[f64], variance: &mut [f64]) -> bool {
        if input.iter().any(|v| !v.is_finite()) {
            return false;
        }
        self.variance_into(input, variance);
        true
    }

    /// [`Novelty::NearestInputDistance`]: the Euclidean distance to the nearest
    /// training input.
    fn novelty(&self, input: &[f64]) -> Novelty {
        Novelty::NearestInputDistance(self.index.nearest(input).dist_sq.sqrt())
    }
}
