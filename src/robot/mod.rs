//! The virtual tendon-driven serpentine manipulator (TSM) of the paper's section 2.1.
//!
//! [`RobotModel`] is the immutable, validated robot ([`RobotParams`], TOML);
//! [`RobotState`] carries the history; [`step`] advances one quasi-static step
//! with friction, tendon elasticity and slack, backlash, lag and tracker noise,
//! gravity, the constraint tube, creep, stick-slip, friction variation, servo
//! quantisation and encoders, joint friction and coupling and the tracker's
//! distortion field, each switchable in [`Effects`]. docs/ROBOT.md derives
//! every equation.
//!
//! ```
//! use tendon_ik::robot::{step, Effects, RobotModel, RobotParams, RobotState, ServoCommand};
//! let model = RobotModel::new(RobotParams::default()).unwrap();
//! let mut state = RobotState::new(&model, 7);
//! let cmd = ServoCommand { right_deg: 30.0, left_deg: 0.0, insertion_mm: 20.0 };
//! let mut out = step(&model, &mut state, cmd, 0.03).unwrap();
//! for _ in 0..100 {
//!     out = step(&model, &mut state, cmd, 0.03).unwrap();
//! }
//! // A positive right command bends the tip toward +y; the default robot is
//! // horizontal with gravity along -z, so the tip also sags toward -z.
//! assert!(out.tip_true_mm[1] > 5.0 && out.tip_true_mm[2] < -0.5);
//! assert!(out.tension_n.iter().all(|&t| t >= 0.0));
//!
//! // A zero-length field is refused, naming the field.
//! let bad = RobotParams { joint_pitch_mm: 0.0, ..RobotParams::default() };
//! assert!(RobotModel::new(bad).unwrap_err().to_string().contains("joint_pitch_mm"));
//! # let _ = Effects::none();
//! ```

mod creep;
mod distortion;
mod dual;
mod errors;
mod gravity;
mod guide_friction;
mod joints;
mod model;
mod params;
mod physics;
mod servo;
mod solver;
mod state;
mod state_file;
mod tracker;
mod tube;

pub use errors::{RobotError, SimError, StateSnapshot};
pub use model::RobotModel;
pub use params::{EFFECT_NAMES, Effects, MAX_FRICTION_GAIN, MAX_LENGTH_MM, RobotParams};
pub use physics::{MAX_DT_S, ServoCommand, StepOutput, step};
pub use state::RobotState;
pub use tracker::Tracker;

pub use creep::TendonCreepParams;
pub use distortion::TrackerDistortionParams;
pub use gravity::{GravityParams, STANDARD_GRAVITY_N_PER_G};
pub use guide_friction::{FrictionVariationParams, StickSlipParams};
pub use joints::JointParams;
pub use servo::ServoParams;
pub use state_file::{MAX_STATE_STEPS, SavedState, StateFileError};
pub use tube::ConstraintTubeParams;
