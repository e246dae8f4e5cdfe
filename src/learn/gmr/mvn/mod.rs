//! Gaussian algebra as small free functions (in the manner of gmr's `mvn.py`):
//! log-sum-exp, log-densities through a Cholesky factor, and conditioning a
//! joint Gaussian on its leading coordinates.
//!
//! ```
//! use tendon_ik::learn::gmr::mvn::logsumexp;
//! // exp(1000) overflows, the log of the sum does not.
//! let v = logsumexp(&[1000.0, 1000.0]);
//! assert!((v - (1000.0 + 2f64.ln())).abs() < 1e-12);
//! ```
//!
//! One file per concern: [`logsumexp`](self::logsumexp()) and the softmax of
//! log-weights (the numerical guards), the [`GaussianFactor`] log density,
//! [`condition`]ing, and the kernels' dimension dispatch.

mod condition;
mod dim;
mod gaussian;
mod logsumexp;

pub use condition::{Conditional, condition, regression_coefficients};
pub use dim::LANES;
pub(crate) use dim::dispatch_dim;
pub use gaussian::GaussianFactor;
pub use logsumexp::{
    NEGLIGIBLE_LOG_RATIO, OnlineLogSumExp, logsumexp, normalise_log_weight_columns,
    normalise_log_weights,
};
