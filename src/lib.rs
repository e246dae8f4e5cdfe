//! # tendon-ik
//!
//! Learn the inverse kinematics of tendon-driven surgical manipulators from data,
//! after Xu, Chen, Lau and Ren (2016): Gaussian mixture regression, k-nearest-
//! neighbours regression and an extreme learning machine map the measured 3-D tip
//! position to the servo commands. A virtual tendon-driven serpentine manipulator
//! ([`robot`]) stands in for the hardware; [`kinematics`] holds the closed-form
//! constant-curvature baseline.
//!
//! Data flows `robot` -> [`dataset`] (collect, filter, split, scale) -> [`learn`]
//! -> [`control`] (tracking on the virtual robot) -> [`experiment`] -> [`report`];
//! [`workflow`] holds what the command-line tool runs (train, select, evaluate,
//! predict) as library functions returning typed results.

pub mod control;
pub mod dataset;
pub mod experiment;
pub mod fsutil;
pub mod kinematics;
pub mod learn;
pub mod matrix;
pub mod message;
pub mod report;
pub mod robot;
pub(crate) mod simd;
pub mod workflow;
