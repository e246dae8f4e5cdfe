//! Everything that can go wrong fitting, querying, saving or loading a model.

use super::{FAR_LIMIT, MAX_IO, MAX_MODEL_BYTES};
use crate::learn::data::DataError;
use crate::learn::select::{MAX_REPEATS, MAX_SWEEP_FITS};

/// A learner's own error, kept whole as the `source()` of [`ModelError::Fit`].
pub type LearnerError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Errors from fitting, using, saving and loading a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A shape check of [`crate::learn::data`] failed where no column name helps
    /// (rows that do not pair, a matrix without columns).
    #[error(transparent)]
    Data(#[from] DataError),
    #[error("{what} has {got} columns; at most {MAX_IO} are supported")]
    TooWide { what: &'static str, got: usize },
    #[error("query has {got} values, the model expects {expected} ({columns})")]
    WidthMismatch {
        expected: usize,
        got: usize,
        columns: String,
    },
    #[error("query value {index} ('{column}') is {value}: expected a finite number")]
    NonFiniteQuery {
        index: usize,
        column: String,
        value: f64,
    },
    #[error(
        "query value {index} ('{column}') is {value:e}: {scaled:.1e} half-ranges of the training inputs from their centre, beyond {FAR_LIMIT:.0e}, where distances overflow"
    )]
    FarQuery {
        index: usize,
        column: String,
        value: f64,
        scaled: f64,
    },
    #[error("the prediction of '{column}' is not a finite number ({value})")]
    NonFiniteOutput { column: String, value: f64 },
    #[error(
        "training {what} column '{column}' {}: it carries no information; leave it out",
        crate::dataset::scaling::spread(*value, *span)
    )]
    ConstantColumn {
        what: &'static str,
        column: String,
        value: f64,
        span: f64,
    },
    #[error("no training rows: give at least one")]
    NoRows,
    /// [`DataError::NonFinite`] found by [`crate::learn::data::check_paired`],
    /// told with the column's name; `row` is 1-based.
    #[error("training data row {row}, column '{column}' is {value}: expected a finite number")]
    NonFiniteTraining {
        row: usize,
        column: String,
        value: f64,
    },
    /// `row` is 1-based.
    #[error(
        "training {what} row {row}, column '{column}' is {value:e}: scaling it to [-1, 1] overflowed (values up to +-{:e} scale)",
        crate::dataset::scaling::MAX_SCALABLE
    )]
    ScalingOverflow {
        what: &'static str,
        row: usize,
        column: String,
        value: f64,
    },
    #[error(
        "{kind} with {summary} on {rows} rows needs about {} MB, more than the budget of {} MB (half the physical memory; docs/LIMITS.md): use a smaller size or fewer rows",
        need_bytes / 1_000_000,
        budget_bytes / 1_000_000
    )]
    OverBudget {
        kind: &'static str,
        summary: String,
        rows: usize,
        need_bytes: u128,
        budget_bytes: u64,
    },
    #[error("invalid {kind} hyperparameters")]
    Params {
        kind: &'static str,
        #[source]
        source: LearnerError,
    },
    #[error("cannot fit {kind}")]
    Fit {
        kind: &'static str,
        #[source]
        source: LearnerError,
    },
    #[error("the sweep range is empty: give at least one value")]
    EmptySweep,
    #[error(
        "--repeats {0}: at most {MAX_REPEATS} seeds per hidden size (each is a full fit; docs/LIMITS.md)"
    )]
    TooManyRepeats(usize),
    #[error(
        "{values} values x {per_value} fits each ({repeats} seeds x {folds} folds x {others} regularisations and seedings) is more than {MAX_SWEEP_FITS} fits in one sweep (each is a full training; docs/LIMITS.md): sweep fewer values, seeds or folds"
    )]
    TooManyFits {
        values: usize,
        per_value: usize,
        repeats: usize,
        folds: usize,
        others: usize,
    },
    #[error("cannot read model file {file}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("model file {file}: the file is truncated")]
    Truncated {
        file: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("model file {file}: not a valid model file")]
    NotJson {
        file: String,
        #[source]
        source: serde_json::Error,
    },
    #[error(
        "model file {file}: 'format' is {found}, expected \"{}\": this is not a tendon-ik model",
        super::FORMAT
    )]
    /// `found` as the file spells it (a string in quotes), or `missing`.
    NotAModel { file: String, found: String },
    #[error("model file {file}: missing 'format_version'")]
    NoVersion { file: String },
    #[error(
        "model file {file}: 'format_version' is {found}: expected a whole number (this tendon-ik reads {})",
        super::FORMAT_VERSION
    )]
    BadVersion { file: String, found: String },
    #[error(
        "model file {file} is {bytes} bytes; at most {MAX_MODEL_BYTES} are read (docs/LIMITS.md)"
    )]
    TooLarge { file: String, bytes: u64 },
    #[error(
        "model file {file}: format version {version} is newer than this tendon-ik ({} reads version {}); upgrade tendon-ik",
        env!("CARGO_PKG_VERSION"),
        super::FORMAT_VERSION
    )]
    Newer { file: String, version: u64 },
    #[error(
        "model file {file}: format version {version} is older than {} and no longer read; retrain the model",
        super::FORMAT_VERSION
    )]
    Older { file: String, version: u64 },
    /// `field` is the path of the offending field, e.g. `fitted.knn.outputs`.
    #[error("model file {file}: invalid contents at `{field}`")]
    Contents {
        file: String,
        field: String,
        #[source]
        source: serde_json::Error,
    },
    /// `field` is the part of the file at fault, `reason` what is wrong with it.
    #[error("model file {file}: invalid `{field}`: {reason}")]
    Inconsistent {
        file: String,
        field: &'static str,
        reason: String,
    },
    #[error("model file {file}: invalid `novelty_calibration`")]
    Calibration {
        file: String,
        #[source]
        source: crate::learn::novelty::CalibrationError,
    },
    #[error("this {kind} model has no predictive standard deviation: {hint}")]
    NoSpread {
        kind: &'static str,
        hint: &'static str,
    },
    #[error(
        "this {kind} model has no novelty calibration (a GMR file written before calibrated novelty, or a model of one training row): retrain it"
    )]
    NotCalibrated { kind: &'static str },
    #[error("cannot serialise the model for {file}")]
    Serialize {
        file: String,
        #[source]
        source: serde_json::Error,
    },
    #[error(transparent)]
    Write(#[from] crate::fsutil::WriteError),
}
