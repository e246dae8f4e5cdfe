//! Errors of the virtual robot: a refused robot description, and a step the
//! physics could not solve.

use std::path::PathBuf;

use super::params::RobotParams;
use super::physics::ServoCommand;

/// A robot description that cannot be used. Every variant names the field or file.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("cannot read robot file {}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("robot file {}: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("robot parameter `{field}` = {value}: allowed range is {allowed}")]
    InvalidField {
        field: &'static str,
        value: String,
        allowed: String,
    },
    #[error("unknown effect '{name}' (known effects: {known})")]
    UnknownEffect { name: String, known: String },
    /// A robot file's value refused by the checks, which know no file.
    #[error("robot file {}", path.display())]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<RobotError>,
    },
}

/// What the state looked like when a step failed, for the error message and for debugging.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSnapshot {
    /// The command the step was given (before clamping).
    pub command: ServoCommand,
    /// The robot that was being simulated.
    pub params: RobotParams,
    /// Per joint `[toward +y, toward +z]` bend, in rad (`n_joints x 2`).
    pub bend_rad: Vec<[f64; 2]>,
    /// Servo-end tension of the tendons at 0, 90, 180 and 270 degrees, in N.
    pub tension_n: [f64; 4],
    /// Tendon pull at the servo end after backlash and lag, in mm.
    pub pull_mm: [f64; 4],
}

/// A simulation step that could not be completed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SimError {
    #[error(
        "step {step}: the tendon equilibrium did not converge after {iterations} Newton iterations \
         (best residual {residual_mm:.3e} mm) under command right_deg {}, left_deg {}, \
         insertion_mm {}; robot {}; tensions {:?} N, pulls {:?} mm",
        snapshot.command.right_deg, snapshot.command.left_deg, snapshot.command.insertion_mm,
        robot_summary(&snapshot.params), snapshot.tension_n, snapshot.pull_mm
    )]
    NonConvergence {
        step: u64,
        iterations: usize,
        residual_mm: f64,
        snapshot: Box<StateSnapshot>,
    },
    #[error("step {step}: command field `{field}` is {value}, expected a finite number")]
    NonFiniteCommand {
        step: u64,
        field: &'static str,
        value: f64,
    },
    /// A tracking loop's inverse kinematics answered a target with a
    /// non-finite command (a learned model refuses a target beyond its
    /// limit for queries that way, rather than guess).
    #[error(
        "step {step} (t = {t_s} s): the inverse kinematics gave no finite command for the target ({}, {}, {}) mm; a learned model refuses a target far outside its training range",
        mm(target_mm[0]),
        mm(target_mm[1]),
        mm(target_mm[2])
    )]
    NoCommand {
        step: u64,
        t_s: f64,
        target_mm: [f64; 3],
    },
    #[error(
        "step {step}: time step dt_s = {dt_s} s: expected above 0 and at most {} s",
        crate::robot::MAX_DT_S
    )]
    BadTimeStep { step: u64, dt_s: f64 },
    #[error(
        "{laps} laps of {steps_per_lap} steps are more than the {} steps a tracking run may take: track fewer laps or take longer steps",
        crate::control::MAX_TRACKED_STEPS
    )]
    TooManySteps { laps: usize, steps_per_lap: usize },
    /// A tracking loop was given an IK whose input width is not the
    /// target's three plus the history's: it would be fed a query of the
    /// wrong width.
    #[error(
        "the inverse kinematics takes {ik_inputs} inputs, but the target and the history \
         `{history}` are {expected}: a model with history must be tracked with that history"
    )]
    IkWidth {
        ik_inputs: usize,
        history: String,
        expected: usize,
    },
}

/// A coordinate in a message: three decimals, or the exponent form for one
/// too large for them to be read.
fn mm(v: f64) -> String {
    if v.abs() < 1e6 {
        format!("{v:.3}")
    } else {
        format!("{v:e}")
    }
}

/// The parameters that decide whether the equilibrium is hard to find.
fn robot_summary(p: &RobotParams) -> String {
    format!(
        "n_joints {}, joint_stiffness_nmm_per_rad {}, friction_coefficient {}, \
         tendon_pretension_n {}, tendon_axial_stiffness_n {}, joint_pitch_mm {}, \
         tendon_guide_radius_mm {}, solver_tolerance_mm {:e}, solver_max_iterations {}",
        p.n_joints,
        p.joint_stiffness_nmm_per_rad,
        p.friction_coefficient,
        p.tendon_pretension_n,
        p.tendon_axial_stiffness_n,
        p.joint_pitch_mm,
        p.tendon_guide_radius_mm,
        p.solver_tolerance_mm,
        p.solver_max_iterations
    )
}
