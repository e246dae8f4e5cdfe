//! The mutable side of the simulation: actuator history, friction direction,
//! the Newton warm start, the tracker session and the per-joint scratch.

use super::model::RobotModel;
use super::tracker::Tracker;

/// Everything that changes from step to step. Buffers are sized once here so
/// [`super::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct RobotState {
    pub(crate) step: u64,
    /// Servo output angle after the backlash play, `[right, left]` in degrees.
    pub(crate) servo_out_deg: [f64; 2],
    /// Tendon pull at the servo end after the lag, per tendon, mm.
    pub(crate) pull_mm: [f64; 4],
    /// Friction direction per tendon in [-1, 1]: +1 fully sliding while pulled
    /// (tension falls toward the tip), -1 fully sliding while released.
    pub(crate) friction_dir: [f64; 4],
    /// Servo-end tensions, N: the warm start of the next solve.
    pub(crate) tension_n: [f64; 4],
    /// Per-joint bend `[toward +y, toward +z]`, rad (`n_joints` entries).
    pub(crate) bend_rad: Vec<[f64; 2]>,
    pub(crate) tracker: Tracker,
}

impl RobotState {
    /// A straight robot at rest; the tracker's session bias is drawn from `seed`.
    pub fn new(model: &RobotModel, seed: u64) -> Self {
        let p = model.params();
        let (bias, jitter) = if p.effects.tracker_noise {
            (p.tracker_bias_rms_mm, p.tracker_jitter_rms_mm)
        } else {
            (0.0, 0.0)
        };
        Self {
            step: 0,
            servo_out_deg: [0.0; 2],
            pull_mm: [0.0; 4],
            friction_dir: [0.0; 4],
            tension_n: [p.tendon_pretension_n; 4],
            bend_rad: vec![[0.0; 2]; model.n_joints()],
            tracker: Tracker::new(bias, jitter, seed),
        }
    }

    /// Steps taken so far.
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// Per-joint bend `[toward +y, toward +z]` in rad after the last step.
    pub fn bend_rad(&self) -> &[[f64; 2]] {
        &self.bend_rad
    }

    /// Servo-end tensions of the tendons at 0, 90, 180, 270 degrees, N.
    pub fn tension_n(&self) -> [f64; 4] {
        self.tension_n
    }

    /// The tracker's bias for this session, mm.
    pub fn tracker_bias_mm(&self) -> [f64; 3] {
        self.tracker.bias_mm()
    }
}
