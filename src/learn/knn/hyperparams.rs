//! The KNN regressor's hyperparameters.

use serde::{Deserialize, Serialize};

use super::errors::KnnError;

/// The largest supported k: neighbours are collected in a stack buffer of this
/// size so that a query allocates nothing.
pub const MAX_K: usize = 64;

/// How the k neighbours' outputs are averaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Weights {
    /// Weight each neighbour by the inverse of its Euclidean distance (the
    /// paper's equation 13, scikit-learn's `weights="distance"`). Neighbours at
    /// distance zero take all the weight, shared equally.
    #[default]
    Distance,
    /// The plain mean of the k outputs (scikit-learn's `weights="uniform"`).
    Uniform,
}

/// Hyperparameters of k-nearest-neighbours regression. Build with
/// [`KnnParams::new`] and the setters, validate with [`KnnParams::check`]
/// (`fit` calls it too).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct KnnParams {
    k: usize,
    weights: Weights,
}

impl Default for KnnParams {
    /// k = 2 with inverse-distance weights, the paper's choice.
    fn default() -> Self {
        Self {
            k: 2,
            weights: Weights::Distance,
        }
    }
}

impl KnnParams {
    /// `k` neighbours with inverse-distance weights.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            ..Self::default()
        }
    }

    pub fn k(mut self, k: usize) -> Self {
        self.k = k;
        self
    }

    pub fn weights(mut self, weights: Weights) -> Self {
        self.weights = weights;
        self
    }

    pub fn n_neighbours(&self) -> usize {
        self.k
    }

    pub fn weighting(&self) -> Weights {
        self.weights
    }

    /// Validates what can be checked without data: 1 <= k <= [`MAX_K`].
    pub fn check(&self) -> Result<&Self, KnnError> {
        if self.k == 0 {
            return Err(KnnError::ZeroK);
        }
        if self.k > MAX_K {
            return Err(KnnError::KTooLarge {
                k: self.k,
                max: MAX_K,
            });
        }
        Ok(self)
    }
}
