//! What can go wrong configuring, fitting or loading an extreme learning machine.

use super::hyperparams::{MAX_ENSEMBLE, MAX_HIDDEN};
use crate::learn::index::IndexError;

/// Errors of [`super::ElmParams`] and [`super::Elm`]; each names what to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ElmError {
    #[error(transparent)]
    Data(#[from] crate::learn::data::DataError),
    #[error("n_hidden = 0: the hidden layer needs at least one neuron (the paper used 45)")]
    ZeroHidden,
    #[error(
        "n_hidden = {0}: at most {MAX_HIDDEN} hidden neurons (H'H alone holds n_hidden^2 values; the paper used 45)"
    )]
    TooManyHidden(usize),
    #[error("ridge = {0}: the ridge penalty must be finite and >= 0 (0 = plain least squares)")]
    BadRidge(f64),
    #[error("block_rows = 0: the streaming solve needs blocks of at least one row")]
    ZeroBlockRows,
    #[error("ensemble = {0}: expected 1 to {MAX_ENSEMBLE} ELMs (1 is a single ELM)")]
    BadEnsemble(usize),
    #[error("no training rows: give at least one")]
    Empty,
    #[error("{what} is {found} where {expected} was expected: the model file is inconsistent")]
    Shape {
        what: &'static str,
        expected: String,
        found: String,
    },
    #[error(
        "the regularised normal equations are not positive definite (ridge = {ridge}): \
         increase the ridge penalty"
    )]
    NotPositiveDefinite { ridge: f64 },
    #[error("the SVD of the hidden layer's R factor did not converge: try a ridge penalty > 0")]
    SvdFailed,
    #[error("the neighbour index for novelty could not be built")]
    Index(#[from] IndexError),
}
