//! What can go wrong configuring, fitting or loading a KNN regressor.

use crate::learn::index::IndexError;

/// Errors of [`super::KnnParams`] and [`super::Knn`]; each names what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KnnError {
    #[error(transparent)]
    Data(#[from] crate::learn::data::DataError),
    #[error("k = 0: k must be at least 1 (the paper used k = 2)")]
    ZeroK,
    #[error("k = {k} exceeds the supported maximum of {max}: choose k <= {max}")]
    KTooLarge { k: usize, max: usize },
    #[error("k = {k} but only {n_rows} training rows: k must not exceed the number of rows")]
    TooFewRows { k: usize, n_rows: usize },
    #[error("the neighbour index could not be built")]
    Index(#[from] IndexError),
}
