//! Errors of the virtual robot: a refused robot description, and a step the
//! physics could not solve.

use std::path::PathBuf;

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
}

/// What the state looked like when a step failed, for the error message and for debugging.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSnapshot {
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
         (residual {residual_mm:.3e} mm); tensions {:?} N, pulls {:?} mm",
        snapshot.tension_n, snapshot.pull_mm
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
    #[error("step {step}: time step dt_s = {dt_s} must be finite and > 0")]
    BadTimeStep { step: u64, dt_s: f64 },
    #[error(
        "{laps} laps of {steps_per_lap} steps are more than the {} steps a tracking run may take: track fewer laps or take longer steps",
        crate::control::MAX_TRACKED_STEPS
    )]
    TooManySteps { laps: usize, steps_per_lap: usize },
}
