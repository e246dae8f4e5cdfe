//! Locally weighted regression (Cleveland's loess; Atkeson, Moore and
//! Schaal's locally weighted learning for robot control): a KNN whose k
//! nearest training rows carry a weighted line instead of a weighted mean.
//!
//! For a query `q` the k nearest training inputs (Euclidean, on the shared
//! [`NeighbourIndex`](crate::learn::index::NeighbourIndex)) are weighted by
//! a [`Kernel`] of their distance over the bandwidth `h`, the distance of the
//! k-th; a ridge-regularised weighted least-squares line through them
//! ([`LwrParams`] documents the problem) is evaluated at `q`. Degree 0 keeps
//! only the weighted mean. The fitted line's slope is the local Jacobian
//! ([`Lwr::jacobian_into`]); its residuals and the query's leverage give a
//! predictive variance ([`Lwr::variance_into`]). A query allocates nothing:
//! neighbours, weights and the `d x d` normal equations live on the stack,
//! hence [`MAX_K`] and the width limit of [`crate::learn::model::MAX_IO`].
//!
//! One concern per file: `hyperparams.rs`, `errors.rs`, `local_fit.rs` (the
//! weights and the solve), `model.rs` (the fitted type), `variance.rs`,
//! `sweep.rs` (k on a log grid).
//!
//! ```
//! use tendon_ik::learn::lwr::LwrParams;
//! use tendon_ik::learn::{Learner, ParamGuard, Regressor};
//! use tendon_ik::matrix::RowMatrix;
//!
//! // y = 3 x0 - x1 on a 5 x 5 grid: a local line reproduces it anywhere.
//! let rows: Vec<[f64; 2]> = (0..25).map(|i| [(i % 5) as f64, (i / 5) as f64]).collect();
//! let x = RowMatrix::from_rows(2, &rows).unwrap();
//! let y = RowMatrix::from_vec(25, 1, rows.iter().map(|r| 3.0 * r[0] - r[1]).collect()).unwrap();
//! let lwr = LwrParams::new(8).ridge(0.0).check().unwrap().fit(&x, &y).unwrap();
//! let mut out = [0.0];
//! lwr.predict_into(&[1.3, 2.6], &mut out);
//! assert!((out[0] - (3.0 * 1.3 - 2.6)).abs() < 1e-12);
//! let mut jac = [0.0; 2];
//! lwr.jacobian_into(&[1.3, 2.6], &mut jac).unwrap();
//! assert!((jac[0] - 3.0).abs() < 1e-12 && (jac[1] + 1.0).abs() < 1e-12);
//! ```

mod errors;
mod hyperparams;
mod local_fit;
mod model;
mod sweep;
mod variance;

pub use errors::LwrError;
pub use hyperparams::{Kernel, LwrParams, LwrValidParams, MAX_DEGREE, MAX_K};
pub use model::Lwr;
pub use sweep::{K_GRID, k_grid, sweep_k, sweep_lwr};
