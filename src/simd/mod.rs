//! Vectorised numerics shared by the learners (crate-private: the ELM and
//! GMR kernels and the matrix checks are its only users).
//!
//! - [`Lanes`] (`lanes.rs`): eight f64 lanes with the handful of operations
//!   the kernels need, on three backends: `Avx512` (one register), `Avx2`
//!   (two; both in `x86.rs`) and [`Scalar`] (an array). Every lane sees the
//!   same IEEE operations in the same order on every backend, so a kernel
//!   written once against `Lanes` gives the same bits whichever backend
//!   [`dispatch!`] picks.
//! - `exp.rs`: [`exp_many`] (a table and a short polynomial, for kernels
//!   written against `Lanes`) and the scalar [`exp`] (no table, so loops
//!   over it auto-vectorise): branch-free `e^x` within 2 ulp.
//! - `activation.rs`: [`sigmoid_many`] and [`tanh_many`] take `e^x` as a
//!   Pade ratio instead (their quotient absorbs its division, and it needs
//!   no table), with one division for two vectors.
//! - `dispatch.rs`: [`dispatch!`], the one way a kernel is compiled for the
//!   widest vector unit and chosen at run time, with or without `Lanes`.

mod activation;
mod dispatch;
mod exp;
mod lanes;
#[cfg(test)]
mod tests;
#[cfg(target_arch = "x86_64")]
mod x86;

pub(crate) use activation::{UNCLAMPED_LIMIT, sigmoid_many, tanh_many};
pub(crate) use dispatch::{clear_upper_vector_state, dispatch};
pub(crate) use exp::{exp, exp_many};
pub(crate) use lanes::{Lanes, Scalar, reduce_sum};
#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Avx512};
