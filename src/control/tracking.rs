//! Open-loop tracking: IK feedforward on the servos, P control on the stage.

use crate::kinematics::cc;
use crate::kinematics::cc::CcIk;
use crate::learn::Regressor;
use crate::learn::model::{History, IkModel, MAX_IO, MAX_LAG};
use crate::robot::{RobotModel, RobotState, ServoCommand, SimError, step};

use super::columns::{ColumnMap, Mapped};
use super::feedback::{FeedbackConfig, PiFeedback};
use super::trajectory::Reference;
use crate::dataset::Table;
use crate::matrix::RowMatrix;

/// Chooses the point the IK is asked for, given the reference and the last
/// measurement (`None` before the first step). Closed-loop schemes implement this.
pub trait Controller {
    fn ik_target(
        &mut self,
        t_s: f64,
        reference_mm: [f64; 3],
        measured_mm: Option<[f64; 3]>,
    ) -> [f64; 3];
}

/// Feeds the reference itself: the paper's feedforward controller (equation 15).
#[derive(Debug, Clone, Copy, Default)]
pub struct OpenLoop;

impl Controller for OpenLoop {
    fn ik_target(
        &mut self,
        _t_s: f64,
        reference_mm: [f64; 3],
        _measured_mm: Option<[f64; 3]>,
    ) -> [f64; 3] {
        reference_mm
    }
}

/// The most physics steps one tracking run may take, warm-up included (the
/// scored ones record four 3-vectors each: about 1 GB at the limit).
pub const MAX_TRACKED_STEPS: usize = 10_000_000;

/// The time of control step `k`, `k dt_s`, as the nearest `f64` to the
/// exact product when `dt_s` is a decimal of at most nine places: `k` times
/// the whole number of its last places is exact, and one division by a power
/// of ten rounds once, so step 308 of 0.032515 s is 10.01462 s rather than the
/// 10.014619999999999 the floating-point product gives.
pub fn step_time_s(k: usize, dt_s: f64) -> f64 {
    for places in 0..=9 {
        let scale = 10f64.powi(places);
        let units = (dt_s * scale).round();
        if units / scale == dt_s && units * (k as f64) < 9.0e15 {
            return units * k as f64 / scale;
        }
    }
    k as f64 * dt_s
}

/// How to run a tracking experiment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrackingConfig {
    /// Laps scored (after the warm-up).
    pub laps: usize,
    /// Laps run first and not scored, so the friction and lag history is the
    /// steady one rather than the start from rest.
    pub warmup_laps: usize,
    /// Control period, s (default: the collection's sample period, 32.5 ms).
    pub dt_s: f64,
    /// Stage speed per mm of measured x error, 1/s: `d insertion/dt = k (x_ref - x_meas)`.
    pub insertion_gain_per_s: f64,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            laps: 3,
            warmup_laps: 1,
            // 650.3 s of protocol over 20,000 samples, written as the decimal
            // it is: the quotient in floating point prints as 0.032514999999999995.
            dt_s: 0.032515,
            insertion_gain_per_s: 2.0,
        }
    }
}

/// The scored part of a tracking run, one entry per control step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrackingResult {
    pub t_s: Vec<f64>,
    pub reference_mm: Vec<[f64; 3]>,
    pub measured_mm: Vec<[f64; 3]>,
    pub true_mm: Vec<[f64; 3]>,
    /// Commands as applied (after clamping).
    pub commands: Vec<ServoCommand>,
    /// RMS of |measured - reference| (paper equation 16).
    pub rmse_mm: f64,
    /// RMS of |true tip - reference|.
    pub rmse_true_mm: f64,
    /// Scored steps whose command was clamped to the actuator travel.
    pub clamped_steps: usize,
    /// Scored steps whose reference lies beyond the constant-curvature
    /// model's reach (the servo travel, the bend it allows, the stage
    /// travel): the reach a command can be planned for, so those steps
    /// keep an error no IK removes, and a run's RMSE says little about the
    /// IK without this count beside it.
    pub unreachable_steps: usize,
}

/// The columns of [`TrackingResult::to_table`]: time, the reference, the
/// applied commands (named as `collect` names them), the measured and the true tip.
pub const TRACKING_COLUMNS: [&str; 13] = [
    "t_s",
    "x_ref_mm",
    "y_ref_mm",
    "z_ref_mm",
    "right",
    "left",
    "insertion_mm",
    "x_mm",
    "y_mm",
    "z_mm",
    "x_true_mm",
    "y_true_mm",
    "z_true_mm",
];

fn max_distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

impl TrackingResult {
    /// Largest |measured - reference| over the scored steps, mm.
    pub fn max_error_mm(&self) -> f64 {
        max_distance(&self.measured_mm, &self.reference_mm)
    }

    /// Largest |true tip - reference| over the scored steps, mm.
    pub fn max_error_true_mm(&self) -> f64 {
        max_distance(&self.true_mm, &self.reference_mm)
    }

    /// One row per scored control step, columns [`TRACKING_COLUMNS`].
    pub fn to_table(&self, source: &str) -> Table {
        let n = self.t_s.len();
        let mut data = Vec::with_capacity(n * TRACKING_COLUMNS.len());
        for k in 0..n {
            let c = self.commands[k];
            data.push(self.t_s[k]);
            data.extend_from_slice(&self.reference_mm[k]);
            data.extend_from_slice(&[c.right_deg, c.left_deg, c.insertion_mm]);
            data.extend_from_slice(&self.measured_mm[k]);
            data.extend_from_slice(&self.true_mm[k]);
        }
        let data = RowMatrix::from_vec(n, TRACKING_COLUMNS.len(), data)
            .expect("rows of TRACKING_COLUMNS.len() values");
        Table::new(
            TRACKING_COLUMNS.iter().map(|c| c.to_string()).collect(),
            data,
            source,
        )
    }
}

fn rms_distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>())
        .sum();
    (s / a.len().max(1) as f64).sqrt()
}

/// Open-loop tracking of `reference` (any [`Reference`]: the paper's circle,
/// a named trajectory, a file) with `ik` (3 inputs -> `(right, left)`).
pub fn track(
    model: &RobotModel,
    ik: &dyn Regressor,
    reference: &dyn Reference,
    cfg: &TrackingConfig,
    seed: u64,
) -> Result<TrackingResult, SimError> {
    track_with(model, ik, reference, cfg, seed, &mut OpenLoop)
}

/// Tracking with any [`Controller`] choosing the IK's target.
pub fn track_with(
    model: &RobotModel,
    ik: &dyn Regressor,
    reference: &dyn Reference,
    cfg: &TrackingConfig,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<TrackingResult, SimError> {
    track_with_history(model, ik, History::none(), reference, cfg, seed, controller)
}

/// Tracking with an IK that takes `history` inputs after its target
/// ([`History::fill_query`]): each control step it is fed the command the
/// robot applied `history.lag` steps before (right, left, after clamping)
/// and, as the previous tip, the target it was asked for then (its own
/// input history: the direction is the motion of its targets). Before `lag`
/// steps have passed, the previous command is the rest command (0, 0) the
/// robot starts from and the previous tip the first target. `ik` takes
/// `3 + history.width(3, 2)` inputs.
pub fn track_with_history(
    model: &RobotModel,
    ik: &dyn Regressor,
    history: History,
    reference: &dyn Reference,
    cfg: &TrackingConfig,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<TrackingResult, SimError> {
    let mut state = RobotState::new(model, seed);
    track_on_with_history(model, ik, history, reference, cfg, &mut state, controller)
}

/// Tracking on the robot as `state` has it (a used robot resumed from a
/// saved state); `state` is left as the run leaves the robot.
pub fn track_on(
    model: &RobotModel,
    ik: &dyn Regressor,
    reference: &dyn Reference,
    cfg: &TrackingConfig,
    state: &mut RobotState,
    controller: &mut dyn Controller,
) -> Result<TrackingResult, SimError> {
    track_on_with_history(
        model,
        ik,
        History::none(),
        reference,
        cfg,
        state,
        controller,
    )
}

/// Tracking with a learned model as the IK, as `track --model` runs it: the
/// model's own history inputs fed to it ([`track_on_with_history`]), and
/// with `feedback` (checked by [`FeedbackConfig::check`]) the PI loop,
/// whose shifted target stays inside the box of the model's training tips
/// ([`PiFeedback::within`]), where a learned IK is defined. `map` says which
/// of the model's columns are the robot's tip and servos (`--tip-columns`,
/// `--command-columns`; history inputs follow them); `None`: the model's
/// first three inputs are the tip in the robot's axes and its outputs the
/// servos (see [`check_robot_columns`](super::check_robot_columns)).
/// `state` is left as the run leaves the robot.
pub fn track_learned(
    robot: &RobotModel,
    model: &IkModel,
    map: Option<ColumnMap>,
    reference: &dyn Reference,
    cfg: &TrackingConfig,
    state: &mut RobotState,
    feedback: Option<FeedbackConfig>,
) -> Result<TrackingResult, SimError> {
    let history = model.history();
    let mapped;
    let (ik, target_box): (&dyn Regressor, _) = match map {
        Some(map) => {
            mapped = Mapped::with_history(model, map, history);
            (&mapped, model.input_box(map.tip_at))
        }
        None => (model, model.input_box([0, 1, 2])),
    };
    match feedback {
        Some(fb) => {
            let mut pi = PiFeedback::new(fb, cfg.dt_s);
            if let Some((lo, hi)) = target_box {
                pi = pi.within(lo, hi);
            }
            track_on_with_history(robot, ik, history, reference, cfg, state, &mut pi)
        }
        None => track_on_with_history(robot, ik, history, reference, cfg, state, &mut OpenLoop),
    }
}

/// Tracking with the constant-curvature IK ([`CcIk`]), as `track` without a
/// model runs it: open loop, or with `feedback` the PI loop (checked by
/// [`FeedbackConfig::check`]). `state` is left as the run leaves the robot.
pub fn track_cc(
    robot: &RobotModel,
    reference: &dyn Reference,
    cfg: &TrackingConfig,
    state: &mut RobotState,
    feedback: Option<FeedbackConfig>,
) -> Result<TrackingResult, SimError> {
    let cc = CcIk::new(robot);
    match feedback {
        Some(fb) => track_on(
            robot,
            &cc,
            reference,
            cfg,
            state,
            &mut PiFeedback::new(fb, cfg.dt_s),
        ),
        None => track_on(robot, &cc, reference, cfg, state, &mut OpenLoop),
    }
}

/// [`track_with_history`] on the robot as `state` has it; `state` is left as
/// the run leaves the robot.
pub fn track_on_with_history(
    model: &RobotModel,
    ik: &dyn Regressor,
    history: History,
    reference: &dyn Reference,
    cfg: &TrackingConfig,
    state: &mut RobotState,
    controller: &mut dyn Controller,
) -> Result<TrackingResult, SimError> {
    let expected = 3 + history.width(3, 2);
    if ik.n_inputs() != expected {
        return Err(SimError::IkWidth {
            ik_inputs: ik.n_inputs(),
            history: history.to_string(),
            expected,
        });
    }
    if !(cfg.dt_s > 0.0 && cfg.dt_s <= crate::robot::MAX_DT_S) {
        return Err(SimError::BadTimeStep {
            step: 0,
            dt_s: cfg.dt_s,
        });
    }
    let steps_per_lap = (reference.period_s() / cfg.dt_s).round().max(1.0) as usize;
    let too_long = || SimError::TooManySteps {
        laps: cfg.warmup_laps.saturating_add(cfg.laps),
        steps_per_lap,
    };
    let warm = cfg
        .warmup_laps
        .checked_mul(steps_per_lap)
        .ok_or_else(too_long)?;
    let total = cfg
        .laps
        .checked_mul(steps_per_lap)
        .and_then(|n| n.checked_add(warm))
        .filter(|&n| n <= MAX_TRACKED_STEPS)
        .ok_or_else(too_long)?;
    // The stage starts where the CC model puts the first target; the P loop corrects it.
    let mut insertion = cc::inverse_projected(model, reference.target(0.0))
        .map(|s| s.command.insertion_mm)
        .unwrap_or(0.5 * (model.insertion_range_mm().0 + model.insertion_range_mm().1));
    let (ins_lo, ins_hi) = model.insertion_range_mm();
    let n = total - warm;
    let mut res = TrackingResult {
        t_s: Vec::with_capacity(n),
        reference_mm: Vec::with_capacity(n),
        measured_mm: Vec::with_capacity(n),
        true_mm: Vec::with_capacity(n),
        commands: Vec::with_capacity(n),
        rmse_mm: 0.0,
        rmse_true_mm: 0.0,
        clamped_steps: 0,
        unreachable_steps: 0,
    };
    let mut last_measured = None;
    let mut out_cmd = [0.0; 2];
    // The last `lag` steps' targets and applied commands, slot `k % lag`.
    let lag = history.lag.clamp(1, MAX_LAG);
    let mut past_goal = [[0.0; 3]; MAX_LAG];
    let mut past_command = [[0.0; 2]; MAX_LAG];
    let mut query = [0.0; MAX_IO];
    for k in 0..total {
        let t = step_time_s(k, cfg.dt_s);
        let r = reference.target(t);
        let goal = controller.ik_target(t, r, last_measured);
        if k == 0 {
            past_goal[..lag].fill(goal);
        }
        let slot = k % lag;
        let width = history.fill_query(&goal, &past_command[slot], &past_goal[slot], &mut query);
        ik.predict_into(&query[..width], &mut out_cmd);
        if !out_cmd.iter().all(|v| v.is_finite()) {
            return Err(SimError::NoCommand {
                step: k as u64,
                t_s: t,
                target_mm: goal,
            });
        }
        let cmd = ServoCommand {
            right_deg: out_cmd[0],
            left_deg: out_cmd[1],
            insertion_mm: insertion,
        };
        let out = step(model, state, cmd, cfg.dt_s)?;
        let m = out.tip_measured_mm;
        insertion =
            (insertion + cfg.insertion_gain_per_s * (r[0] - m[0]) * cfg.dt_s).clamp(ins_lo, ins_hi);
        last_measured = Some(m);
        past_goal[slot] = goal;
        past_command[slot] = [out.applied.right_deg, out.applied.left_deg];
        if k >= warm {
            res.t_s.push(t);
            res.reference_mm.push(r);
            res.measured_mm.push(m);
            res.true_mm.push(out.tip_true_mm);
            res.commands.push(out.applied);
            res.clamped_steps += usize::from(out.clamped);
            // Finite by the reference's own checks; a non-finite target
            // would have stopped the run above.
            res.unreachable_steps +=
                usize::from(cc::inverse_projected(model, r).is_ok_and(|s| s.projected));
        }
    }
    res.rmse_mm = rms_distance(&res.measured_mm, &res.reference_mm);
    res.rmse_true_mm = rms_distance(&res.true_mm, &res.reference_mm);
    Ok(res)
}

#[cfg(test)]
mod tests {
    use super::step_time_s;

    #[test]
    fn step_times_are_the_decimals_they_stand_for() {
        assert_eq!(step_time_s(308, 0.032515), 10.01462);
        assert_eq!(step_time_s(3, 0.1), 0.3);
        assert_eq!(step_time_s(0, 0.032515), 0.0);
        // Not a short decimal: the plain product.
        let dt = 1.0 / 3.0;
        assert_eq!(step_time_s(7, dt), 7.0 * dt);
    }
}
