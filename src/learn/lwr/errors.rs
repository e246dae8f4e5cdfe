//! What can go wrong configuring, fitting or loading locally weighted regression.

use super::hyperparams::MAX_DEGREE;
use crate::learn::index::IndexError;

/// Errors of [`super::LwrParams`] and [`super::Lwr`]; each names what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LwrError {
    #[error(transparent)]
    Data(#[from] crate::learn::data::DataError),
    #[error("k = 0: each local fit needs at least one neighbour")]
    ZeroK,
    #[error("k = {k} exceeds the supported maximum of {max}: choose k <= {max}")]
    KTooLarge { k: usize, max: usize },
    #[error("k = {k} but only {n_rows} training rows: k must not exceed the number of rows")]
    TooFewRows { k: usize, n_rows: usize },
    #[error("ridge = {0}: the ridge penalty must be finite and >= 0")]
    BadRidge(f64),
    #[error(
        "degree = {0}: the local polynomial degree must be 0 (weighted mean) to {MAX_DEGREE} (linear)"
    )]
    BadDegree(usize),
    #[error("unknown kernel '{0}': expected tricube or gaussian")]
    UnknownKernel(String),
    #[error("{what} have {found} columns: locally weighted regression supports at most {max}")]
    TooWide {
        what: &'static str,
        found: usize,
        max: usize,
    },
    #[error("the neighbour index could not be built")]
    Index(#[from] IndexError),
}
