//! Closed-form kinematics of the robot: the constant-curvature (CC) model, the
//! paper's baseline IK (its reference 36), in [`cc`].
//!
//! For a chain of `N` equal spherical joints, constant curvature means every
//! joint bends by the same `theta / N`; the tip then has a closed form (see
//! [`cc::forward`]). With every effect of the simulator off, the simulated tip
//! equals this model.
//!
//! ```
//! use tendon_ik::kinematics::cc;
//! use tendon_ik::robot::{RobotModel, RobotParams, ServoCommand};
//! let model = RobotModel::new(RobotParams::default()).unwrap();
//! let target = [45.0, 30.0, 0.0];
//! let sol = cc::inverse(&model, target).unwrap();
//! let back = cc::forward(&model, sol.command);
//! assert!((0..3).all(|i| (back[i] - target[i]).abs() < 1e-9));
//! assert!(cc::inverse(&model, [45.0, 500.0, 0.0]).is_err());
//! ```

pub mod cc;
