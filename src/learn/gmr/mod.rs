//! Gaussian mixture models and Gaussian mixture regression (paper section 3.1,
//! equations 1 to 5 and 12).
//!
//! A [`Gmm`] with full covariances is fitted by EM ([`GmmValidParams::fit`]) to
//! joint `[input, output]` rows (`n x (d_in + d_out)`), initialised by k-means
//! with k-means++ seeding; [`sweep_components`] scores a range of component
//! counts by BIC and AIC. [`Gmr`] conditions the mixture on the inputs: the
//! conditional mean is the prediction, the conditional covariance its
//! uncertainty, and the input marginal's log density its novelty.
//!
//! ```
//! use tendon_ik::learn::gmr::GmrParams;
//! use tendon_ik::learn::{Learner, ParamGuard, Regressor};
//! use tendon_ik::matrix::RowMatrix;
//!
//! // y = 2 x on [0, 1], one input and one output.
//! let xs: Vec<f64> = (0..50).map(|i| i as f64 / 49.0).collect();
//! let ys: Vec<f64> = xs.iter().map(|x| 2.0 * x).collect();
//! let inputs = RowMatrix::from_vec(50, 1, xs).unwrap();
//! let outputs = RowMatrix::from_vec(50, 1, ys).unwrap();
//! let gmr = GmrParams::new(2).seed(1).check().unwrap().fit(&inputs, &outputs).unwrap();
//! let mut y = [0.0];
//! gmr.predict_into(&[0.25], &mut y);
//! assert!((y[0] - 0.5).abs() < 1e-3);
//! ```

mod columns;
mod em;
mod errors;
mod hyperparams;
mod kmeans;
mod mixture;
pub mod mvn;
mod regression;
mod sweep;

pub use errors::GmrError;
pub use hyperparams::{GmmParams, GmmValidParams, GmrParams, GmrValidParams, Seeding};
pub use mixture::Gmm;
pub use regression::{Gmr, MAX_STACK_OUTPUTS};
pub use sweep::{ComponentScore, best_by_bic, sweep_components};
