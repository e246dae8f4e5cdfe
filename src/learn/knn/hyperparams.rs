//! The KNN regressor's hyperparameters: [`KnnParams`] as a user sets them,
//! [`KnnValidParams`] once checked.

use serde::{Deserialize, Serialize};

use super::errors::KnnError;
use crate::learn::ParamGuard;

/// The largest supported k: neighbours are collected in a stack buffer of this
/// size so that a query allocates nothing.
pub const MAX_K: usize = 64;

/// How the k neighbours' outputs are averaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Weights {
    /// Weight each neighbour by the inverse of its Euclidean distance (the
    /// paper's equation 13, scikit-learn's `weights="distance"`). Neighbours at
    /// distance zero take all the weight, shared equally.
    #[default]
    #[serde(alias = "Distance")]
    Distance,
    /// The plain mean of the k outputs (scikit-learn's `weights="uniform"`).
    #[serde(alias = "Uniform")]
    Uniform,
}

/// The serialized form of both [`KnnParams`] and [`KnnValidParams`]: each
/// field named like its setter and its getter.
#[derive(Deserialize)]
struct KnnFields {
    k: usize,
    weights: Weights,
}

impl From<KnnFields> for KnnParams {
    fn from(f: KnnFields) -> Self {
        Self(KnnValidParams {
            k: f.k,
            weights: f.weights,
        })
    }
}

/// Checked hyperparameters of k-nearest-neighbours regression, the only form
/// that can [`fit`](crate::learn::Learner::fit): `1 <= k <= MAX_K`. Made by
/// [`check`](ParamGuard::check) on a [`KnnParams`]; each getter is named like
/// its setter and its serialized field. Not deserializable: what is read from
/// a file is a [`KnnParams`], checked again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct KnnValidParams {
    k: usize,
    weights: Weights,
}

impl KnnValidParams {
    /// Neighbours averaged per prediction.
    pub fn k(&self) -> usize {
        self.k
    }

    pub fn weights(&self) -> Weights {
        self.weights
    }
}

/// Hyperparameters of k-nearest-neighbours regression as a user sets them.
/// Build with [`KnnParams::new`] and the setters, then
/// [`check`](ParamGuard::check) them into the [`KnnValidParams`] that fit.
///
/// ```
/// use tendon_ik::learn::ParamGuard;
/// use tendon_ik::learn::knn::{KnnParams, Weights};
/// let p = KnnParams::new(3).weights(Weights::Uniform).check().unwrap();
/// assert_eq!((p.k(), p.weights()), (3, Weights::Uniform));
/// assert!(KnnParams::new(0).check().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "KnnFields")]
pub struct KnnParams(KnnValidParams);

impl Default for KnnParams {
    /// k = 2 with inverse-distance weights, the paper's choice.
    fn default() -> Self {
        Self(KnnValidParams {
            k: 2,
            weights: Weights::Distance,
        })
    }
}

impl KnnParams {
    /// `k` neighbours with inverse-distance weights.
    pub fn new(k: usize) -> Self {
        Self::default().k(k)
    }

    pub fn k(mut self, k: usize) -> Self {
        self.0.k = k;
        self
    }

    pub fn weights(mut self, weights: Weights) -> Self {
        self.0.weights = weights;
        self
    }
}

impl ParamGuard for KnnParams {
    type Checked = KnnValidParams;
    type Error = KnnError;

    /// Validates what can be checked without data: 1 <= k <= [`MAX_K`].
    fn check_ref(&self) -> Result<&KnnValidParams, KnnError> {
        if self.0.k == 0 {
            return Err(KnnError::ZeroK);
        }
        if self.0.k > MAX_K {
            return Err(KnnError::KTooLarge {
                k: self.0.k,
                max: MAX_K,
            });
        }
        Ok(&self.0)
    }

    fn check(self) -> Result<KnnValidParams, KnnError> {
        self.check_ref().copied()
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn the_file_form_keeps_the_setters_names_and_is_checked_on_use() {
        let p = KnnParams::new(3).weights(Weights::Uniform);
        let v = serde_json::to_value(p).unwrap();
        assert_eq!(v, json!({"k": 3, "weights": "uniform"}));
        assert_eq!(serde_json::from_value::<KnnParams>(v.clone()).unwrap(), p);
        // Files written before the values were lowercase still load.
        let old = json!({"k": 3, "weights": "Uniform"});
        assert_eq!(serde_json::from_value::<KnnParams>(old).unwrap(), p);
        assert_eq!(serde_json::to_value(p.check().unwrap()).unwrap(), v);
        let bad: KnnParams =
            serde_json::from_value(json!({"k": 0, "weights": "Distance"})).unwrap();
        assert_eq!(bad.check(), Err(KnnError::ZeroK));
    }
}
