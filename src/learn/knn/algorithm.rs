//! Fitting and querying k-nearest-neighbours regression, and choosing k.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::errors::KnnError;
use super::hyperparams::{KnnParams, KnnValidParams, MAX_K, Weights};
use crate::learn::data::{check_paired, check_width};
use crate::learn::index::{IndexError, Neighbour, NeighbourIndex, Search, with_neighbours};
use crate::learn::{Learner, Novelty, ParamGuard, Regressor};
use crate::matrix::RowMatrix;

/// A fitted KNN regressor: the training rows (`n x d_in` inputs, `n x d_out`
/// outputs) and a k-d tree over the inputs.
///
/// Serialises as its parameters and training rows; the tree is rebuilt on load,
/// after the rows are validated again.
#[derive(Debug, Clone, Deserialize)]
#[serde(try_from = "KnnData")]
pub struct Knn {
    params: KnnValidParams,
    index: NeighbourIndex,
    outputs: RowMatrix,
    /// `outputs` in the index's leaf order, read by [`Neighbour::slot`].
    leaf_outputs: RowMatrix,
}

#[derive(Deserialize)]
struct KnnData {
    params: KnnParams,
    inputs: RowMatrix,
    outputs: RowMatrix,
}

#[derive(Serialize)]
struct KnnDataRef<'a> {
    params: &'a KnnValidParams,
    inputs: &'a RowMatrix,
    outputs: &'a RowMatrix,
}

impl Serialize for Knn {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        KnnDataRef {
            params: &self.params,
            inputs: self.index.points(),
            outputs: &self.outputs,
        }
        .serialize(s)
    }
}

impl TryFrom<KnnData> for Knn {
    type Error = KnnError;
    fn try_from(d: KnnData) -> Result<Self, KnnError> {
        d.params
            .check()?
            .fit_with(&d.inputs, &d.outputs, NeighbourIndex::new)
    }
}

impl Learner for KnnValidParams {
    type Model = Knn;
    type Error = KnnError;

    /// Stores the rows and builds the tree, on rayon's pool as well
    /// ([`NeighbourIndex::on_pool`]). `inputs` is `n x d_in`, `outputs` is
    /// `n x d_out`; needs `n >= k` and finite values.
    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Knn, KnnError> {
        self.fit_with(inputs, outputs, NeighbourIndex::on_pool)
    }
}

impl KnnValidParams {
    /// [`Learner::fit`] with the tree built by `index`: loading a model
    /// builds it on the calling thread and so starts no threads.
    fn fit_with(
        &self,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        index: fn(RowMatrix) -> Result<NeighbourIndex, IndexError>,
    ) -> Result<Knn, KnnError> {
        check_paired(inputs, outputs)?;
        if inputs.n_rows() < self.k() {
            return Err(KnnError::TooFewRows {
                k: self.k(),
                n_rows: inputs.n_rows(),
            });
        }
        let index = index(inputs.clone())?;
        Ok(Knn {
            params: *self,
            leaf_outputs: index.in_leaf_order(outputs),
            index,
            outputs: outputs.clone(),
        })
    }
}

impl Knn {
    pub fn params(&self) -> &KnnValidParams {
        &self.params
    }

    /// The index over the training inputs that every query searches.
    pub fn index(&self) -> &NeighbourIndex {
        &self.index
    }

    /// The training inputs, `n x d_in`.
    pub fn train_inputs(&self) -> &RowMatrix {
        self.index.points()
    }

    /// The training outputs, `n x d_out`.
    pub fn train_outputs(&self) -> &RowMatrix {
        &self.outputs
    }

    /// The same prediction as [`Regressor::predict_into`], found by scanning
    /// every training row instead of the tree: the test oracle.
    pub fn predict_brute_into(&self, input: &[f64], output: &mut [f64]) {
        self.predict_with(self.params.k(), input, output, Search::Scan);
    }

    /// Checked batch prediction: `inputs` is `n x d_in`, the result `n x d_out`.
    /// Refuses a wrong width or a non-finite value, naming its row and column.
    pub fn try_predict_batch(&self, inputs: &RowMatrix) -> Result<RowMatrix, KnnError> {
        self.index.check_queries(inputs)?;
        Ok(self.predict_batch(inputs))
    }

    fn predict_with(&self, k: usize, input: &[f64], output: &mut [f64], search: Search) {
        if input.iter().any(|v| !v.is_finite()) {
            output.fill(f64::NAN);
            return;
        }
        with_neighbours::<MAX_K, _>(k, |nb| {
            self.index.gather(input, nb, search);
            self.combine(nb, output);
        });
    }

    /// The neighbours that carry weight and whether they share it equally;
    /// `nb` is sorted nearest first.
    fn weighted<'a>(&self, nb: &'a [Neighbour]) -> (&'a [Neighbour], bool) {
        // As scikit-learn does: if any weight is infinite (a query on a training
        // input), those neighbours share the prediction equally and the rest get none.
        let exact = nb.iter().take_while(|n| weight(n).is_infinite()).count();
        match self.params.weights() {
            Weights::Uniform => (nb, true),
            Weights::Distance if exact > 0 => (&nb[..exact], true),
            Weights::Distance => (nb, false),
        }
    }

    /// Averages the neighbours' outputs; `nb` is sorted nearest first.
    fn combine(&self, nb: &[Neighbour], output: &mut [f64]) {
        output.fill(0.0);
        let (chosen, uniform) = self.weighted(nb);
        let mut total = 0.0;
        for n in chosen {
            let w = if uniform { 1.0 } else { weight(n) };
            for (o, y) in output.iter_mut().zip(self.leaf_outputs.row(n.slot)) {
                *o += w * y;
            }
            total += w;
        }
        for o in output.iter_mut() {
            *o /= total;
        }
    }

    /// The spread of the neighbours' outputs about their weighted mean
    /// `mean` (from [`combine`](Self::combine) on the same `nb`), with the
    /// prediction's own weights: `sum w_i (y_i - mean)^2 / sum w_i`.
    fn spread(&self, nb: &[Neighbour], mean: &[f64], variance: &mut [f64]) {
        variance.fill(0.0);
        let (chosen, uniform) = self.weighted(nb);
        if chosen.len() == 1 {
            // `w y / w` need not be `y` to the last bit; one output has no spread.
            return;
        }
        let mut total = 0.0;
        for n in chosen {
            let w = if uniform { 1.0 } else { weight(n) };
            for ((v, y), m) in variance
                .iter_mut()
                .zip(self.leaf_outputs.row(n.slot))
                .zip(mean)
            {
                *v += w * (y - m) * (y - m);
            }
            total += w;
        }
        for v in variance.iter_mut() {
            *v /= total;
        }
    }

    /// Like [`Regressor::predict_variance_into`], the neighbours found by
    /// scanning every training row: the test oracle.
    pub fn predict_variance_brute_into(&self, input: &[f64], variance: &mut [f64]) {
        self.variance_with(input, variance, Search::Scan);
    }

    fn variance_with(&self, input: &[f64], variance: &mut [f64], search: Search) {
        if input.iter().any(|v| !v.is_finite()) {
            variance.fill(f64::NAN);
            return;
        }
        let k = self.params.k();
        with_neighbours::<MAX_K, _>(k, |nb| {
            self.index.gather(input, nb, search);
            let d_out = variance.len();
            if d_out <= MAX_STACK_OUTPUTS {
                let mut mean = [0.0; MAX_STACK_OUTPUTS];
                self.combine(nb, &mut mean[..d_out]);
                self.spread(nb, &mean[..d_out], variance);
            } else {
                let mut mean = vec![0.0; d_out];
                self.combine(nb, &mut mean);
                self.spread(nb, &mean, variance);
            }
        });
    }
}

/// Outputs up to this many keep the mean of a variance query on the stack
/// (an `IkModel` has at most 16); wider ones allocate it.
const MAX_STACK_OUTPUTS: usize = 16;

/// Inverse distance, infinite on a training input.
fn weight(n: &Neighbour) -> f64 {
    1.0 / n.dist_sq.sqrt()
}

impl Regressor for Knn {
    fn n_inputs(&self) -> usize {
        self.index.dim()
    }

    fn n_outputs(&self) -> usize {
        self.outputs.n_cols()
    }

    /// The weighted mean of the k nearest training outputs. Allocates nothing.
    /// A non-finite query writes NaN (use [`Knn::try_predict_batch`] to have
    /// it refused instead).
    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        self.predict_with(self.params.k(), input, output, Search::Tree);
    }

    /// The weighted spread of the k neighbours' outputs about the
    /// prediction, `sum w_i (y_i - yhat)^2 / sum w_i` with the prediction's
    /// weights (so a query on a training input, which takes that row's
    /// output, has the spread of the rows sharing its input: usually 0).
    /// Allocates nothing for up to 16 outputs.
    fn predict_variance_into(&self, input: &[f64], variance: &mut [f64]) -> bool {
        self.variance_with(input, variance, Search::Tree);
        true
    }

    /// [`Novelty::NearestInputDistance`]: the Euclidean distance to the nearest
    /// training input.
    fn novelty(&self, input: &[f64]) -> Novelty {
        Novelty::NearestInputDistance(self.index.nearest(input).dist_sq.sqrt())
    }

    fn training_inputs(&self) -> Option<&RowMatrix> {
        Some(self.index.points())
    }
}

/// The validation error of one k in [`sweep_k`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KScore {
    pub k: usize,
    /// Root-mean-square error of each output column on the validation rows.
    pub rmse_per_output: Vec<f64>,
    /// The mean of `rmse_per_output`, the figure to rank k by.
    pub mean_rmse: f64,
}

/// Fits on `train_*` (`n x d_in`, `n x d_out`) once and scores every k in `ks`
/// on `val_*` (`m x d_in`, `m x d_out`), in parallel; results in the order of `ks`.
///
/// ```
/// use tendon_ik::learn::knn::{sweep_k, Weights};
/// use tendon_ik::matrix::RowMatrix;
/// let x = RowMatrix::from_vec(6, 1, vec![0., 1., 2., 3., 4., 5.]).unwrap();
/// let y = RowMatrix::from_vec(6, 1, vec![0., 1., 2., 3., 4., 5.]).unwrap();
/// let vx = RowMatrix::from_vec(1, 1, vec![2.0]).unwrap();
/// let vy = RowMatrix::from_vec(1, 1, vec![2.0]).unwrap();
/// let scores = sweep_k(&x, &y, &vx, &vy, &[1, 3], Weights::Uniform).unwrap();
/// assert_eq!(scores[0].mean_rmse, 0.0); // the query is a training row
/// assert_eq!(scores[1].mean_rmse, 0.0); // 1, 2, 3 average to 2
/// ```
pub fn sweep_k(
    train_in: &RowMatrix,
    train_out: &RowMatrix,
    val_in: &RowMatrix,
    val_out: &RowMatrix,
    ks: &[usize],
    weights: Weights,
) -> Result<Vec<KScore>, KnnError> {
    let k_max = ks.iter().copied().max().unwrap_or(1);
    for &k in ks {
        KnnParams::new(k).check()?;
    }
    let model = KnnParams::new(k_max)
        .weights(weights)
        .check()?
        .fit(train_in, train_out)?;
    check_paired(val_in, val_out)?;
    check_width("validation inputs", val_in, model.n_inputs())?;
    check_width("validation outputs", val_out, model.n_outputs())?;
    Ok(ks
        .par_iter()
        .map(|&k| {
            let mut sq = vec![0.0; model.n_outputs()];
            let mut pred = vec![0.0; model.n_outputs()];
            for (x, y) in val_in.rows().zip(val_out.rows()) {
                model.predict_with(k, x, &mut pred, Search::Tree);
                for ((s, p), t) in sq.iter_mut().zip(&pred).zip(y) {
                    *s += (p - t) * (p - t);
                }
            }
            let m = val_in.n_rows().max(1) as f64;
            let rmse_per_output: Vec<f64> = sq.iter().map(|s| (s / m).sqrt()).collect();
            let mean_rmse = rmse_per_output.iter().sum::<f64>() / rmse_per_output.len() as f64;
            KScore {
                k,
                rmse_per_output,
                mean_rmse,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Equal inputs with other outputs: k = 1 answers with the lowest
    /// training row, through the tree and by brute force alike.
    #[test]
    fn ties_between_equal_inputs_go_to_the_lowest_row() {
        let n = 200;
        let mut x: Vec<f64> = (0..n)
            .flat_map(|i| [i as f64, (i * i % 17) as f64])
            .collect();
        let mut y: Vec<f64> = (0..n).map(|i| i as f64).collect();
        // Rows 150 and 199 repeat row 40's inputs.
        for dup in [150, 199] {
            x[2 * dup] = 40.0;
            x[2 * dup + 1] = (40 * 40 % 17) as f64;
            y[dup] = -1.0;
        }
        let x = RowMatrix::from_vec(n, 2, x).unwrap();
        let y = RowMatrix::from_vec(n, 1, y).unwrap();
        for weights in [Weights::Distance, Weights::Uniform] {
            let m = KnnParams::new(1)
                .weights(weights)
                .check()
                .unwrap()
                .fit(&x, &y)
                .unwrap();
            for q in [[40.0, 2.0], [40.0, 2.0 + 1e-9]] {
                let (mut a, mut b) = ([0.0], [0.0]);
                m.predict_into(&q, &mut a);
                m.predict_brute_into(&q, &mut b);
                assert_eq!((a, b), ([40.0], [40.0]), "{weights:?} {q:?}");
            }
        }
    }
}
