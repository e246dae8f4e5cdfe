//! Trajectories and open-loop tracking on the virtual robot (paper section 4.6).
//!
//! [`track`] drives the servos with any [`crate::learn::Regressor`] that maps a
//! tip target `(x, y, z)` to `(right, left)` (equation 15, a feedforward
//! controller) while a proportional controller on the measured x drives the
//! stage. A [`Controller`] decides which target the IK is fed; the open-loop
//! one feeds the reference itself.
//!
//! ```
//! use tendon_ik::control::{track, Circle, TrackingConfig};
//! use tendon_ik::kinematics::cc::CcIk;
//! use tendon_ik::robot::{Effects, RobotModel, RobotParams};
//! let model = RobotModel::new(RobotParams { effects: Effects::none(), ..RobotParams::default() }).unwrap();
//! let cfg = TrackingConfig { laps: 2, ..TrackingConfig::default() };
//! let res = track(&model, &CcIk::new(&model), &Circle::paper(), &cfg, 0).unwrap();
//! // On the ideal robot CC-IK is exact; only the stage's P controller lags a little.
//! assert!(res.rmse_true_mm < 0.5, "{}", res.rmse_true_mm);
//! ```

mod columns;
mod errors;
pub mod feedback;
mod named;
mod shapes;
mod tracking;
mod trajectory;
mod trajectory_file;

pub use columns::{ColumnMap, Mapped, check_robot_columns};
pub use errors::{ColumnMapError, TrajectoryError};
pub use feedback::{FeedbackConfig, PiFeedback};
pub use named::{ShapeParams, TRAJECTORY_NAMES, Trajectory, default_period_s, paper_period_s};
pub use shapes::{FigureEight, Lines, Spiral};
pub use tracking::{
    Controller, MAX_TRACKED_STEPS, OpenLoop, TRACKING_COLUMNS, TrackingConfig, TrackingResult,
    track, track_cc, track_learned, track_on, track_on_with_history, track_with,
    track_with_history,
};
pub use trajectory::{
    Circle, PAPER_ANGULAR_SPEED_RAD_PER_S, PAPER_CENTER_MM, PAPER_RADIUS_MM, Reference,
};
pub use trajectory_file::{Sampled, TRAJECTORY_COLUMNS};
