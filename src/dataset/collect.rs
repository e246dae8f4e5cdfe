//! The paper's data-collection protocol (section 4.2) on the virtual TSM.
//!
//! The bend `theta` takes 13 equidistant values over `[-pi/2, pi/2]`; at each,
//! the direction `phi` turns once over `[0, 2 pi]` at 0.628 rad/s, the servo
//! commands following from the constant-curvature map
//! ([`crate::kinematics::cc::command_for`]). The whole is repeated at 5
//! equidistant stage positions over the stage travel. The samples are spread
//! evenly over the protocol's duration (`65 * 2 pi / 0.628 = 650.3 s`), so the
//! default 20,000 samples are 32.5 ms apart; the physics steps once per sample.
//!
//! Where a sweep starts the command jumps (a new bend, and at a stage move
//! from `+max_bend` to `-max_bend`); the protocol then holds the first command
//! of the sweep until the tip has settled ([`settle`]) and records nothing
//! meanwhile, so no sample is taken mid-jump. The time column counts the
//! waiting. Each row also holds the servos' encoder readings and the
//! constraint tube's position; `tube_positions_mm` repeats the protocol at
//! several tube positions.
//!
//! ```
//! use tendon_ik::dataset::collect::{collect, CollectParams, COLUMNS, SERVO_COLUMNS};
//! use tendon_ik::robot::{RobotModel, RobotParams};
//! let model = RobotModel::new(RobotParams::default()).unwrap();
//! let out = collect(&model, &CollectParams { samples: 650, ..CollectParams::default() }).unwrap();
//! assert_eq!(out.table.n_rows(), 650);
//! assert_eq!(out.table.columns, COLUMNS);
//! assert_eq!(&out.table.columns[4..6], SERVO_COLUMNS);
//! ```

use crate::dataset::Table;
use crate::kinematics::cc;
use crate::matrix::RowMatrix;
use crate::robot::{RobotError, RobotModel, RobotState, ServoCommand, SimError, StepOutput, step};

/// The collected table's columns, in order: the measured tip, the commands
/// as applied, the stage, the true tip, then the encoders' readings of the
/// servos and the constraint tube's position.
pub const COLUMNS: [&str; 13] = [
    "t_s",
    "x_mm",
    "y_mm",
    "z_mm",
    "right",
    "left",
    "insertion_mm",
    "x_true_mm",
    "y_true_mm",
    "z_true_mm",
    "right_enc",
    "left_enc",
    "tube_mm",
];

/// The measured tip's columns in [`COLUMNS`]: the learners' default inputs.
pub const TIP_MEASURED_COLUMNS: [&str; 3] = ["x_mm", "y_mm", "z_mm"];
/// The true tip's columns in [`COLUMNS`] (what the tracker's noise hides).
pub const TIP_TRUE_COLUMNS: [&str; 3] = ["x_true_mm", "y_true_mm", "z_true_mm"];
/// The servo commands' columns in [`COLUMNS`], in [`crate::robot::ServoCommand`]'s order.
pub const SERVO_COLUMNS: [&str; 2] = ["right", "left"];
/// The servo encoders' readings in [`COLUMNS`] (the paper's motor readings).
pub const ENCODER_COLUMNS: [&str; 2] = ["right_enc", "left_enc"];

/// After a jump the tip counts as settled once a step moves it less than this.
pub const SETTLED_MM: f64 = 0.01;
/// The longest the protocol waits for the tip to settle, s.
pub const MAX_SETTLE_S: f64 = 5.0;

/// The most samples one collection holds in memory (13 columns of f64 each).
pub const MAX_SAMPLES: usize = 10_000_000;

/// The protocol's knobs; the defaults are the paper's.
#[derive(Debug, Clone, PartialEq)]
pub struct CollectParams {
    /// Total samples (paper: 20,000).
    pub samples: usize,
    /// Seeds the tracker session.
    pub seed: u64,
    /// Equidistant bends over `[-max_bend, max_bend]` (paper: 13).
    pub bend_steps: usize,
    /// Largest commanded bend, rad (paper: pi/2).
    pub max_bend_rad: f64,
    /// Equidistant stage positions over the stage travel (paper: 5).
    pub insertions: usize,
    /// Speed of the direction sweep (paper: 0.628 rad/s).
    pub phi_rate_rad_per_s: f64,
    /// Which commands are sent (paper: its one-way sweep); see [`super::protocol`].
    pub protocol: super::protocol::Protocol,
    /// Constraint tube positions (mm into the section) to repeat the whole
    /// protocol at; empty: the robot's own position throughout.
    pub tube_positions_mm: Vec<f64>,
    /// Wait for the tip to settle after each jump of the command (see the module doc).
    pub settle: bool,
}

impl Default for CollectParams {
    fn default() -> Self {
        Self {
            samples: 20_000,
            seed: 0,
            bend_steps: 13,
            max_bend_rad: std::f64::consts::FRAC_PI_2,
            insertions: 5,
            phi_rate_rad_per_s: 0.628,
            protocol: super::protocol::Protocol::Paper,
            tube_positions_mm: Vec::new(),
            settle: true,
        }
    }
}

/// Why a collection could not run.
#[derive(Debug, thiserror::Error)]
pub enum CollectError {
    #[error("collect parameter `{field}` = {value}: {expected}")]
    Param {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
    #[error(
        "collect parameter `samples` = {samples}: must be at least {min}, 2 for each of the {bend_steps} bend steps x {insertions} insertions x {tubes} tube positions the protocols sweep"
    )]
    TooFewSamples {
        samples: usize,
        min: usize,
        bend_steps: usize,
        insertions: usize,
        tubes: usize,
    },
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Robot(#[from] RobotError),
}

impl CollectParams {
    /// Checks the knobs; the error says which one and what it must be.
    pub fn check(&self) -> Result<(), CollectError> {
        let bad = |field, value: String, expected| {
            Err(CollectError::Param {
                field,
                value,
                expected,
            })
        };
        if self.bend_steps < 2 {
            return bad(
                "bend_steps",
                self.bend_steps.to_string(),
                "must be at least 2",
            );
        }
        if self.insertions < 1 {
            return bad(
                "insertions",
                self.insertions.to_string(),
                "must be at least 1",
            );
        }
        if self.samples > MAX_SAMPLES {
            return bad(
                "samples",
                self.samples.to_string(),
                "must be at most 10,000,000 (a table of 800 MB)",
            );
        }
        let per_sweep = 2usize
            .saturating_mul(self.bend_steps)
            .saturating_mul(self.insertions)
            .saturating_mul(self.tubes());
        if self.samples < per_sweep {
            return Err(CollectError::TooFewSamples {
                samples: self.samples,
                min: per_sweep,
                bend_steps: self.bend_steps,
                insertions: self.insertions,
                tubes: self.tubes(),
            });
        }
        if !(self.max_bend_rad.is_finite()
            && self.max_bend_rad > 0.0
            && self.max_bend_rad <= cc::MAX_BEND_RAD)
        {
            return bad(
                "max_bend_rad",
                self.max_bend_rad.to_string(),
                "must be in (0, 2] rad",
            );
        }
        if !(self.phi_rate_rad_per_s.is_finite() && self.phi_rate_rad_per_s > 0.0) {
            return bad(
                "phi_rate_rad_per_s",
                self.phi_rate_rad_per_s.to_string(),
                "must be > 0",
            );
        }
        Ok(())
    }

    /// Duration of one direction sweep, s.
    pub fn sweep_period_s(&self) -> f64 {
        std::f64::consts::TAU / self.phi_rate_rad_per_s
    }

    /// Time between samples: the protocol's duration over the number of samples.
    pub fn sample_period_s(&self) -> f64 {
        self.sweeps() as f64 * self.sweep_period_s() / self.samples as f64
    }

    /// Repetitions of the protocol at different tube positions (at least 1).
    fn tubes(&self) -> usize {
        self.tube_positions_mm.len().max(1)
    }

    /// Direction sweeps in the whole protocol.
    fn sweeps(&self) -> usize {
        self.bend_steps * self.insertions * self.tubes()
    }
}

/// The collected data and what happened on the way.
#[derive(Debug, Clone)]
pub struct CollectOutput {
    /// `samples x 13`, columns [`COLUMNS`].
    pub table: Table,
    /// Samples whose command exceeded the servo or stage travel and was clamped.
    pub clamped: usize,
    pub sample_period_s: f64,
    /// Steps spent waiting for the tip to settle (not recorded).
    pub settle_steps: usize,
}

/// Runs the protocol on a new robot. The same model and params give the same table, bit for bit.
pub fn collect(model: &RobotModel, params: &CollectParams) -> Result<CollectOutput, CollectError> {
    let mut state = RobotState::new(model, params.seed);
    collect_with(model, params, &mut state)
}

/// Runs the protocol on the robot as `state` has it (a used robot, resumed
/// from a saved state); `state` is left as the protocol leaves the robot.
pub fn collect_with(
    model: &RobotModel,
    params: &CollectParams,
    state: &mut RobotState,
) -> Result<CollectOutput, CollectError> {
    params.check()?;
    let plan = super::protocol::Plan::new(params)?;
    for &tube in &params.tube_positions_mm {
        // Checked before the first step: a bad position must not cost a run.
        state.clone().set_constraint_tube_mm(model, tube)?;
    }
    let dt = plan.sample_period_s(params);
    let sweep = params.sweep_period_s();
    let (ins_lo, ins_hi) = model.insertion_range_mm();
    let mut data = Vec::with_capacity(params.samples * COLUMNS.len());
    let mut clamped = 0;
    let mut settle_steps = 0;
    let mut waited_s = 0.0;
    let last_segment = params.sweeps() - 1;
    let per_tube = params.bend_steps * params.insertions;
    let mut previous_segment = None;
    for k in 0..params.samples {
        let t = k as f64 * dt;
        let seg = ((t / sweep) as usize).min(last_segment);
        let (tube_i, in_tube) = (seg / per_tube, seg % per_tube);
        let (ins_i, bend_i) = (in_tube / params.bend_steps, in_tube % params.bend_steps);
        let theta = -params.max_bend_rad
            + 2.0 * params.max_bend_rad * bend_i as f64 / (params.bend_steps - 1) as f64;
        let insertion = if params.insertions == 1 {
            0.5 * (ins_lo + ins_hi)
        } else {
            ins_lo + (ins_hi - ins_lo) * ins_i as f64 / (params.insertions - 1) as f64
        };
        let phi = params.phi_rate_rad_per_s * (t - seg as f64 * sweep);
        let planned = plan.command(model, params, t);
        let cmd = planned.unwrap_or_else(|| cc::command_for(model, theta, phi, insertion));
        // The paper's protocol jumps where a sweep starts; the others where
        // their own parts start and where the tube moves between their equal
        // shares of the run.
        let segment = match planned {
            None => (seg, 0),
            Some(_) => (k * params.tubes() / params.samples, plan.block(params, t)),
        };
        if previous_segment != Some(segment) {
            let tube_i = if planned.is_none() { tube_i } else { segment.0 };
            if let Some(&tube) = params.tube_positions_mm.get(tube_i) {
                state.set_constraint_tube_mm(model, tube)?;
            }
            if params.settle {
                let n = settle(model, state, cmd, dt)?;
                settle_steps += n;
                waited_s += n as f64 * dt;
            }
            previous_segment = Some(segment);
        }
        let out = step(model, state, cmd, dt)?;
        clamped += usize::from(out.clamped);
        push_row(&mut data, t + waited_s, &out);
    }
    let data =
        RowMatrix::from_vec(params.samples, COLUMNS.len(), data).expect("rows built to width");
    Ok(CollectOutput {
        table: Table::new(
            COLUMNS.iter().map(|c| c.to_string()).collect(),
            data,
            "collect",
        ),
        clamped,
        sample_period_s: dt,
        settle_steps,
    })
}

/// Holds `cmd` until a step moves the true tip less than [`SETTLED_MM`] (at
/// most [`MAX_SETTLE_S`]); returns the steps taken. A real protocol would wait
/// a fixed time; the simulator knows when the tip has stopped.
pub fn settle(
    model: &RobotModel,
    state: &mut RobotState,
    cmd: ServoCommand,
    dt_s: f64,
) -> Result<usize, SimError> {
    let max_steps = ((MAX_SETTLE_S / dt_s).ceil() as usize).max(1);
    let mut last = step(model, state, cmd, dt_s)?.tip_true_mm;
    for n in 1..max_steps {
        let tip = step(model, state, cmd, dt_s)?.tip_true_mm;
        let moved = (0..3)
            .map(|a| (tip[a] - last[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        if moved < SETTLED_MM {
            return Ok(n + 1);
        }
        last = tip;
    }
    Ok(max_steps)
}

/// One row of [`COLUMNS`] at time `t_s`.
fn push_row(data: &mut Vec<f64>, t_s: f64, out: &StepOutput) {
    let [xm, ym, zm] = out.tip_measured_mm;
    let [xt, yt, zt] = out.tip_true_mm;
    data.extend_from_slice(&[
        t_s,
        xm,
        ym,
        zm,
        out.applied.right_deg,
        out.applied.left_deg,
        out.applied.insertion_mm,
        xt,
        yt,
        zt,
        out.encoder_deg[0],
        out.encoder_deg[1],
        out.tube_mm,
    ]);
}
