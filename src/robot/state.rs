//! The mutable side of the simulation: actuator history, friction state,
//! the tendons' creep, the Newton warm start, the tracker session and the
//! per-joint scratch.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::errors::RobotError;
use super::model::RobotModel;
use super::tracker::Tracker;
use super::tube;

/// Everything that changes from step to step. Buffers are sized once here so
/// [`super::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct RobotState {
    pub(crate) step: u64,
    /// Simulated time of use, s (the clock of creep and friction variation).
    pub(crate) elapsed_s: f64,
    /// Servo output angle after the backlash play, `[right, left]` in degrees.
    pub(crate) servo_out_deg: [f64; 2],
    /// Tendon pull at the servo end after the lag, per tendon, mm.
    pub(crate) pull_mm: [f64; 4],
    /// Friction direction per tendon in [-1, 1]: +1 fully sliding while pulled
    /// (tension falls toward the tip), -1 fully sliding while released.
    pub(crate) friction_dir: [f64; 4],
    /// Stick state per tendon in [0, 1] (1: the static bond fully formed).
    pub(crate) stick: [f64; 4],
    /// Relative wander of each tendon's guide friction.
    pub(crate) friction_var: [f64; 4],
    /// Length each tendon has gained by creep and wear, mm.
    pub(crate) creep_mm: [f64; 4],
    /// Servo-end tensions, N: the warm start of the next solve.
    pub(crate) tension_n: [f64; 4],
    /// How far the constraint tube reaches into the section, mm.
    pub(crate) tube_mm: f64,
    /// Last encoder readings `[right, left]`, deg.
    pub(crate) encoder_deg: [f64; 2],
    /// Per-joint bend `[toward +y, toward +z]`, rad (`n_joints` entries):
    /// the solver's scratch, the converged shape after a step.
    pub(crate) bend_rad: Vec<[f64; 2]>,
    /// The converged shape of the last step (joint friction holds it).
    pub(crate) bend_prev: Vec<[f64; 2]>,
    /// Generalised gravity torque per joint, N mm.
    pub(crate) gravity_nmm: Vec<[f64; 2]>,
    /// The gravity torques the step before last converged to, N mm: with
    /// `gravity_nmm` they extrapolate the next step's first guess.
    pub(crate) gravity_prev_nmm: Vec<[f64; 2]>,
    /// Free fraction of each joint outside the constraint tube.
    pub(crate) free: Vec<f64>,
    /// Joint origins and frames of the last shape (gravity's scratch).
    pub(crate) origin_mm: Vec<[f64; 3]>,
    pub(crate) frame: Vec<[[f64; 3]; 3]>,
    pub(crate) tracker: Tracker,
    /// Encoder noise and friction variation.
    pub(crate) rng: ChaCha8Rng,
}

/// Mixed into the seed of the robot's own noise so it is independent of the
/// tracker's stream.
const ROBOT_NOISE_STREAM: u64 = 0x5eed_0f7e_4d0b_0001;

impl RobotState {
    /// A straight, new robot at rest; the tracker's session bias is drawn from `seed`.
    pub fn new(model: &RobotModel, seed: u64) -> Self {
        let p = model.params();
        let (bias, jitter) = if p.effects.tracker_noise {
            (p.tracker_bias_rms_mm, p.tracker_jitter_rms_mm)
        } else {
            (0.0, 0.0)
        };
        let n = model.n_joints();
        let mut s = Self {
            step: 0,
            elapsed_s: 0.0,
            servo_out_deg: [0.0; 2],
            pull_mm: [0.0; 4],
            friction_dir: [0.0; 4],
            stick: [0.0; 4],
            friction_var: [0.0; 4],
            creep_mm: [0.0; 4],
            tension_n: [p.tendon_pretension_n; 4],
            tube_mm: p.constraint_tube.position_mm,
            encoder_deg: [0.0; 2],
            bend_rad: vec![[0.0; 2]; n],
            bend_prev: vec![[0.0; 2]; n],
            gravity_nmm: vec![[0.0; 2]; n],
            gravity_prev_nmm: vec![[0.0; 2]; n],
            free: vec![1.0; n],
            origin_mm: vec![[0.0; 3]; n],
            frame: vec![[[0.0; 3]; 3]; n],
            tracker: Tracker::new(bias, jitter, seed),
            rng: ChaCha8Rng::seed_from_u64(seed ^ ROBOT_NOISE_STREAM),
        };
        s.update_free(model);
        s
    }

    pub(crate) fn update_free(&mut self, model: &RobotModel) {
        if model.effects().constraint_tube {
            tube::free_fractions(self.tube_mm, model.params().joint_pitch_mm, &mut self.free);
        } else {
            self.free.fill(1.0);
        }
    }

    /// Moves the constraint tube so its end reaches `position_mm` into the
    /// section (it acts from the next step on; with the effect off it is
    /// recorded and has no effect).
    pub fn set_constraint_tube_mm(
        &mut self,
        model: &RobotModel,
        position_mm: f64,
    ) -> Result<(), RobotError> {
        tube::check_position(position_mm, model.bending_length_mm())?;
        self.tube_mm = position_mm;
        self.update_free(model);
        Ok(())
    }

    /// Where the constraint tube's end is, mm into the section.
    pub fn constraint_tube_mm(&self) -> f64 {
        self.tube_mm
    }

    /// Steps taken so far.
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// Simulated time of use so far, s (carried over a saved state).
    pub fn elapsed_s(&self) -> f64 {
        self.elapsed_s
    }

    /// Length each tendon (0, 90, 180, 270 degrees) has gained by creep and wear, mm.
    pub fn creep_mm(&self) -> [f64; 4] {
        self.creep_mm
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
