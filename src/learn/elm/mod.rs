//! The extreme learning machine (paper sections 3.3 and 4.5, equations 7 to 11
//! and 14): a single hidden layer of `L` neurons with random, fixed input
//! weights and biases, and output weights solved by least squares,
//! `beta = H^+ Y` where `H` (`n x L`) holds every neuron's output for every
//! training row.
//!
//! H is never held whole: each pass computes it a few dozen rows at a time,
//! vectorised across neurons, and folds it into `[H | Y]'[H | Y]`;
//! the least-squares solve then refines the normal equations' answer with
//! residuals from H itself, one pass per step (a QR factorisation of
//! `[H | Y]` takes over when H is too ill-conditioned for that). So the
//! memory a fit needs beyond the data grows with the block size, not with
//! the number of training rows. Blocks of `block_rows` rows are reduced in
//! parallel with rayon in a fixed order, so the bits do not depend on the
//! thread count. [`sweep_hidden`] chooses the hidden size and reports the
//! spread over repeated seeds, as the paper's 100 repeated trainings do.
//!
//! ```
//! use tendon_ik::learn::elm::{Activation, ElmParams};
//! use tendon_ik::learn::{Learner, ParamGuard, Regressor};
//! use tendon_ik::matrix::RowMatrix;
//!
//! // A 21 x 21 grid over [-1, 1]^2 (441 x 2 inputs), 441 x 1 outputs of a
//! // smooth nonlinear map.
//! let grid: Vec<[f64; 2]> = (0..441).map(|i| [(i / 21) as f64 / 10.0 - 1.0, (i % 21) as f64 / 10.0 - 1.0]).collect();
//! let x = RowMatrix::from_rows(2, &grid).unwrap();
//! let y = RowMatrix::from_vec(441, 1, x.rows().map(|r| (2.0 * r[0]).sin() * r[1]).collect()).unwrap();
//! let elm = ElmParams::new(30).activation(Activation::Sigmoid).seed(7).check().unwrap().fit(&x, &y).unwrap();
//! assert_eq!(elm.output_weights().n_rows(), 30);
//! let mut out = [0.0];
//! elm.predict_into(&[0.5, 0.5], &mut out);
//! assert!((out[0] - 1f64.sin() * 0.5).abs() < 0.02, "{}", out[0]);
//! // Same seed, same bits.
//! let again = ElmParams::new(30).seed(7).check().unwrap().fit(&x, &y).unwrap();
//! assert_eq!(again.output_weights(), elm.output_weights());
//! ```
//!
//! The files, one concern each: `hyperparams` (the settings and
//! their check), `packed` (the neuron-major lane layout and the neuron
//! kernels), `layers` (the drawn hidden layer and the solved output layer,
//! and predictions through them), `stream` (blocks of `[H | Y]` and the Gram
//! and residual passes over them), `gram` (the Gram matrix of a design a
//! thousand neurons wide, by faer's triangular products), `solve` (refined
//! normal equations, the QR fallback with faer's SVD, ridge), `ridge` (the penalty chosen by GCV or PRESS from
//! one eigendecomposition of the normal equations), `model` (the fitted [`Elm`], its file form and the
//! learner traits) and `sweep` ([`sweep_hidden`]).

mod ensemble;
mod errors;
mod gram;
mod hyperparams;
mod layers;
mod llt;
mod model;
mod packed;
mod ridge;
mod solve;
mod stream;
mod sweep;
#[cfg(test)]
mod testing;

pub use errors::ElmError;
pub use hyperparams::{Activation, ElmParams, ElmValidParams, MAX_ENSEMBLE, MAX_HIDDEN};
pub use model::Elm;
pub use ridge::{RIDGE_DECADES, RidgeCriterion, RidgePath, RidgeScore};
pub use sweep::{HiddenScore, Spread, sweep_hidden};
