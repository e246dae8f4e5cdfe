//! The extreme learning machine (paper sections 3.3 and 4.5, equations 7 to 11
//! and 14): a single hidden layer of `L` neurons with random, fixed input
//! weights and biases, and output weights solved by least squares,
//! `beta = H^+ Y` where `H` (`n x L`) holds every neuron's output for every
//! training row.
//!
//! H is never held whole: it is computed at most `block_rows` rows at a time and folded
//! into a QR factorisation of `[H | Y]` (or, with a ridge penalty, into
//! `[H | Y]'[H | Y]`), so a million training rows fit in a few MiB beyond the
//! data. Measured on the 2-core development machine (`cargo bench --bench
//! knn_elm -- elm_fit_45`, under `/usr/bin/time -v`): 1,000,000 rows of
//! 3 -> 2 with 45 neurons fit in 0.83 to 1.36 s with a peak resident set of
//! 145 MB for the whole process, data included. Blocks are reduced in
//! parallel with rayon in a fixed order, so the bits do not depend on the
//! thread count. [`sweep_hidden`] chooses the hidden size and reports the spread over
//! repeated seeds, as the paper's 100 repeated trainings do.
//!
//! ```
//! use tendon_ik::learn::elm::{Activation, ElmParams};
//! use tendon_ik::learn::{Learner, Regressor};
//! use tendon_ik::matrix::RowMatrix;
//!
//! // A 21 x 21 grid over [-1, 1]^2 (441 x 2 inputs), 441 x 1 outputs of a
//! // smooth nonlinear map.
//! let grid: Vec<[f64; 2]> = (0..441).map(|i| [(i / 21) as f64 / 10.0 - 1.0, (i % 21) as f64 / 10.0 - 1.0]).collect();
//! let x = RowMatrix::from_rows(2, &grid).unwrap();
//! let y = RowMatrix::from_vec(441, 1, x.rows().map(|r| (2.0 * r[0]).sin() * r[1]).collect()).unwrap();
//! let elm = ElmParams::new(30).activation(Activation::Sigmoid).seed(7).fit(&x, &y).unwrap();
//! assert_eq!(elm.output_weights().n_rows(), 30);
//! let mut out = [0.0];
//! elm.predict_into(&[0.5, 0.5], &mut out);
//! assert!((out[0] - 1f64.sin() * 0.5).abs() < 0.02, "{}", out[0]);
//! // Same seed, same bits.
//! let again = ElmParams::new(30).seed(7).fit(&x, &y).unwrap();
//! assert_eq!(again.output_weights(), elm.output_weights());
//! ```

mod algorithm;
mod errors;
mod hyperparams;

pub use algorithm::{Elm, HiddenScore, Spread, sweep_hidden};
pub use errors::ElmError;
pub use hyperparams::{Activation, ElmParams};
