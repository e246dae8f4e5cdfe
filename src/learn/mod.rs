//! The learners behind one interface.
//!
//! Every algorithm lives in its own folder (as in linfa): `hyperparams.rs`, an
//! `errors.rs` whose error wraps the shared [`data::DataError`], and a file per
//! concern of the algorithm. An unchecked `XParams` builder is validated by
//! [`ParamGuard::check`] into the `XValidParams` that alone can
//! [`fit`](Learner::fit), which returns a separate fitted type, so no "is
//! fitted" flag exists.
//!
//! The algorithms themselves work on whatever numbers they are given; the
//! paper's normalisation to [-1, 1], the stored column names and the clamping to
//! the actuator range live one level up, in [`model`], so the cores can be
//! compared bit for bit with scikit-learn and gmr on the same raw data.

pub mod data;
pub mod elm;
pub mod gmr;
pub mod index;
pub mod knn;
pub mod lwr;
pub mod metrics;
pub mod model;
pub mod novelty;
pub mod select;
pub mod threads;
pub mod uncertainty;

use rayon::prelude::*;

use crate::matrix::RowMatrix;

/// Rows per rayon task in the batch predictions: enough queries per task that
/// the pool's scheduling is small beside them, few enough that a 2,000-row
/// batch still spreads over every core.
pub(crate) const BATCH_ROWS_PER_TASK: usize = 256;

/// Matching blocks of [`BATCH_ROWS_PER_TASK`] rows of `inputs` and `out` (as
/// flat slices), for the rayon pool. Both need at least one column.
pub(crate) fn par_row_blocks<'a>(
    inputs: &'a RowMatrix,
    out: &'a mut RowMatrix,
) -> impl IndexedParallelIterator<Item = (&'a [f64], &'a mut [f64])> {
    let (d, m) = (inputs.n_cols(), out.n_cols());
    inputs
        .as_slice()
        .par_chunks(BATCH_ROWS_PER_TASK * d)
        .zip(out.as_mut_slice().par_chunks_mut(BATCH_ROWS_PER_TASK * m))
}

/// How far a query lies from what the model was trained on.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Novelty {
    /// GMR: the log density of the query under the mixture's input marginal
    /// (higher is more familiar).
    InputLogDensity(f64),
    /// KNN, LWR and ELM: Euclidean distance to the nearest training input, in the
    /// units the model was fitted in.
    NearestInputDistance(f64),
    /// The model has no notion of its training data (the constant-curvature baseline).
    NotApplicable,
}

/// A fitted map from `n_inputs` to `n_outputs` numbers.
pub trait Regressor: Send + Sync {
    fn n_inputs(&self) -> usize;
    fn n_outputs(&self) -> usize;

    /// Predicts one query. `input.len() == n_inputs()`, `output.len() == n_outputs()`.
    /// Implementations allocate nothing: a 1 kHz control loop calls this.
    fn predict_into(&self, input: &[f64], output: &mut [f64]);

    /// Writes the per-output predictive variance, in the squared units of the
    /// outputs, and returns true, where the model has one (GMR's conditional
    /// variance, KNN's weighted spread of the neighbours, LWR's residual
    /// variance and leverage, the spread of an ELM ensemble); returns false and leaves `variance` alone otherwise.
    /// Allocates nothing, as [`predict_into`](Self::predict_into).
    fn predict_variance_into(&self, _input: &[f64], _variance: &mut [f64]) -> bool {
        false
    }

    /// How far `input` is from the training inputs.
    fn novelty(&self, _input: &[f64]) -> Novelty {
        Novelty::NotApplicable
    }

    /// The inputs the model was fitted on, in its units, where it keeps them
    /// (KNN, ELM): the calibrated novelty of [`model`] measures against these
    /// rows and stores them itself only for a model that does not.
    fn training_inputs(&self) -> Option<&RowMatrix> {
        None
    }

    /// Predicts every row of `inputs` (`n x n_inputs`), giving `n x n_outputs`:
    /// [`predict_into`](Self::predict_into) on blocks of rows spread over the
    /// rayon pool. Rows are independent, so the bits do not depend on the
    /// number of threads.
    fn predict_batch(&self, inputs: &RowMatrix) -> RowMatrix {
        let (d, m) = (inputs.n_cols(), self.n_outputs());
        let mut out = RowMatrix::zeros(inputs.n_rows(), m);
        if d == 0 || m == 0 || inputs.n_rows() <= BATCH_ROWS_PER_TASK {
            for (x, o) in inputs.rows().zip(out.rows_mut()) {
                self.predict_into(x, o);
            }
            return out;
        }
        par_row_blocks(inputs, &mut out).for_each(|(x, o)| {
            for (x, o) in x.chunks_exact(d).zip(o.chunks_exact_mut(m)) {
                self.predict_into(x, o);
            }
        });
        out
    }
}

/// Hyperparameters as a user sets them, checked once into the type that alone
/// can [`fit`](Learner::fit) (linfa's `ParamGuard`): every learner has an
/// unchecked `XParams` with setters and a checked `XValidParams` with getters,
/// and the setter, the getter, the serialized field and the CLI flag share one
/// name.
pub trait ParamGuard {
    /// The validated hyperparameters, which implement [`Learner`].
    type Checked;
    type Error: std::error::Error + Send + Sync + 'static;

    /// Validates what can be checked without data, borrowing.
    fn check_ref(&self) -> Result<&Self::Checked, Self::Error>;

    /// Validates what can be checked without data, consuming.
    fn check(self) -> Result<Self::Checked, Self::Error>
    where
        Self: Sized;
}

/// Validated hyperparameters that fit a [`Regressor`] from paired rows:
/// `inputs` is `n x d_in`, `outputs` is `n x d_out`, row `i` of each is one sample.
pub trait Learner {
    type Model: Regressor;
    type Error: std::error::Error + Send + Sync + 'static;

    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Self::Model, Self::Error>;
}
