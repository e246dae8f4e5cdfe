//! Errors of building a trajectory and of mapping a model's columns.

use crate::dataset::DatasetError;

/// A trajectory could not be built from its name, parameters or file.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    #[error("trajectory {field} = {value}: expected {expected}")]
    BadParameter {
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("could not read the trajectory file (columns t_s,x_mm,y_mm,z_mm)")]
    Read {
        file: String,
        #[source]
        source: DatasetError,
    },
    #[error(
        "trajectory file {file}, row 1 (the header): no column '{column}'; expected t_s,x_mm,y_mm,z_mm (found {found})"
    )]
    MissingColumn {
        file: String,
        column: String,
        found: String,
    },
    #[error(
        "trajectory file {file}, row {row}, column t_s: {t_s} s is not after the previous row's {previous_t_s} s (rows must be in increasing time)"
    )]
    OutOfOrder {
        file: String,
        row: usize,
        t_s: f64,
        previous_t_s: f64,
    },
    /// Rows given in memory, which no CSV reader has checked.
    #[error("trajectory file {file}, row {row}, column {column}: {value} is not a finite number")]
    NonFinite {
        file: String,
        row: usize,
        column: &'static str,
        value: f64,
    },
    #[error(
        "trajectory file {file}: {rows} data rows; expected at least 2 (a start and an end time)"
    )]
    TooShort { file: String, rows: usize },
}

/// A model's columns do not map onto the robot's tip and servos.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ColumnMapError {
    #[error("--{flag}: {given} names given; expected {expected} (the robot's {robot})")]
    WrongCount {
        flag: &'static str,
        given: usize,
        expected: usize,
        robot: String,
    },
    #[error("--{flag}: column '{name}' is not among the model's {side} ({columns})")]
    NotInModel {
        flag: &'static str,
        name: String,
        side: &'static str,
        columns: String,
    },
    #[error("--{flag}: column '{name}' is named twice")]
    Repeated { flag: &'static str, name: String },
    #[error(
        "the model's {side} ({columns}) are {n_model}; --{flag} maps {n_mapped} of them onto the robot"
    )]
    Unmapped {
        flag: &'static str,
        side: &'static str,
        columns: String,
        n_model: usize,
        n_mapped: usize,
    },
    /// An unmapped model whose columns are not the robot's: a model whose
    /// columns are merely three and two (`--outputs left,right`, say) would
    /// drive the robot mirrored.
    #[error(
        "tracking needs a model from the tip ({measured} or {true_tip}) to the servos ({servos}); this one maps {inputs} -> {outputs}"
    )]
    NotTheRobots {
        measured: String,
        true_tip: String,
        servos: String,
        inputs: String,
        outputs: String,
    },
}
