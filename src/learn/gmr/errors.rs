//! Everything that can go wrong when fitting, building or querying a mixture.

/// Errors from [`GmmParams`](super::GmmParams), [`Gmm`](super::Gmm) and [`Gmr`](super::Gmr).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GmrError {
    /// A hyperparameter is out of range; `expected` says what to set instead.
    #[error("invalid hyperparameter {field} = {value}: {expected}")]
    InvalidParam {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
    /// Fewer rows than mixture components.
    #[error(
        "{rows} training rows cannot fit {n_components} components: use at least {n_components} rows or fewer components"
    )]
    TooFewRows { rows: usize, n_components: usize },
    /// A shape or finiteness problem in the rows given to fit or query.
    #[error(transparent)]
    Data(#[from] crate::learn::data::DataError),
    /// A covariance lost positive definiteness during EM.
    #[error(
        "covariance of component {component} is not positive definite at EM iteration {iteration}: increase reg_covar (now {reg_covar}) or scale the data"
    )]
    NotPositiveDefinite {
        component: usize,
        iteration: usize,
        reg_covar: f64,
    },
    /// Mixture parameters given directly (or read from a file) are inconsistent.
    #[error("invalid mixture parameters: {0}")]
    InvalidParts(String),
}
