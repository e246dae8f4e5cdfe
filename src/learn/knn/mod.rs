//! K-nearest-neighbours regression (paper section 3.2 and 4.4, equations 6 and 13).
//!
//! The prediction for a query is the mean of the outputs of its k nearest
//! training inputs (Euclidean distance), weighted by the inverse of the
//! distance ([`Weights::Distance`], scikit-learn's `weights="distance"`) or
//! equally ([`Weights::Uniform`]). A query that coincides with training inputs
//! returns the mean of their outputs instead of dividing by zero.
//!
//! Neighbours are found with a k-d tree ([`crate::learn::index`]) for inputs of 1 to
//! [`MAX_TREE_DIM`](crate::learn::index::MAX_TREE_DIM) dimensions and by a linear scan beyond that; the
//! scan ([`Knn::predict_brute_into`]) is also the oracle the tree is tested
//! against. A query allocates nothing; k is limited to [`MAX_K`].
//!
//! ```
//! use tendon_ik::learn::knn::{KnnParams, Weights};
//! use tendon_ik::learn::{Learner, Novelty, ParamGuard, Regressor};
//! use tendon_ik::matrix::RowMatrix;
//!
//! // 4 x 2 inputs, 4 x 1 outputs.
//! let x = RowMatrix::from_vec(4, 2, vec![0., 0., 1., 0., 0., 1., 1., 1.]).unwrap();
//! let y = RowMatrix::from_vec(4, 1, vec![0., 1., 2., 3.]).unwrap();
//! let knn = KnnParams::new(2).weights(Weights::Distance).check().unwrap().fit(&x, &y).unwrap();
//!
//! let mut out = [0.0];
//! knn.predict_into(&[0.25, 0.0], &mut out); // 0.25 from row 0, 0.75 from row 1
//! assert!((out[0] - (0.0 / 0.25 + 1.0 / 0.75) / (1.0 / 0.25 + 1.0 / 0.75)).abs() < 1e-12);
//! knn.predict_into(&[1.0, 1.0], &mut out); // exactly row 3
//! assert_eq!(out[0], 3.0);
//! assert_eq!(knn.novelty(&[1.0, 4.0]), Novelty::NearestInputDistance(3.0));
//! assert!(KnnParams::new(5).check().unwrap().fit(&x, &y).is_err()); // k above the 4 rows
//! ```

mod algorithm;
mod errors;
mod hyperparams;

pub use algorithm::{KScore, Knn, sweep_k};
pub use errors::KnnError;
pub use hyperparams::{KnnParams, KnnValidParams, MAX_K, Weights};
