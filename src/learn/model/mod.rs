//! A fitted inverse-kinematics model as one self-describing, versioned file.
//!
//! [`IkModel`] wraps a fitted learner with what a robot needs around it: the
//! input and output column names, the [-1, 1] scalers fitted on the training rows
//! (the paper's normalisation), a hash of the training data, and clamping of the
//! predicted commands to the actuator range seen in training.
//!
//! The file is JSON: human-readable, diffable, and `serde_json` reports the line
//! and column of a corrupt or truncated file.
//!
//! One concern per file: [`fit`](IkModel::fit) and the training checks in
//! `fit.rs`, the query checks, scaling and prediction in `predict.rs`, the
//! file format in `file.rs`, the learner choice in `hyperparameters.rs`.

pub mod budget;
mod calibration;
mod errors;
mod file;
mod fit;
mod history;
mod hyperparameters;
mod predict;

use serde::{Deserialize, Serialize};

pub use errors::{LearnerError, ModelError};
pub use fit::data_hash;
pub use history::{
    DIR_PREFIX, Derived, HISTORY_TERMS, History, HistoryError, MAX_LAG, PREV_PREFIX,
    SEGMENT_GAP_FACTOR, TAN_PREFIX, TANGENT_FLOOR_MM, tangent_into,
};
pub use hyperparameters::{Fitted, Hyperparameters};
pub use predict::PredictionInfo;

use crate::dataset::scaling::MinMaxScaler;

/// The `format` field of every model file.
pub const FORMAT: &str = "tendon-ik-model";
/// Bumped whenever the layout of the file changes incompatibly.
pub const FORMAT_VERSION: u32 = 1;
/// Widest input or output vector a model accepts; the single-query path keeps
/// its scaled copies on the stack so a control loop allocates nothing.
pub const MAX_IO: usize = 16;

/// The largest model file read, in bytes (4 GiB): more than twice the pretty
/// JSON of a KNN model of `collect`'s most samples
/// ([`MAX_SAMPLES`](crate::dataset::collect::MAX_SAMPLES) rows of three
/// inputs and two outputs, about 30 bytes a number), so every model `train`
/// can write loads, while a larger file is refused before it is read.
pub const MAX_MODEL_BYTES: u64 = 4 << 30;

/// The farthest a query may lie from the training inputs, in half-ranges
/// from their centre (the model's scaled units): squared distances over
/// [`MAX_IO`] inputs stay finite up to here, so every learner's weights and
/// responsibilities are numbers (a query of 1e160 in any column would
/// overflow them to NaN). A kilometre from a 100 mm workspace is only 2e4.
pub const FAR_LIMIT: f64 = 1e150;

/// A fitted model with its column names, scalers and provenance.
///
/// Immutable once built: made only by [`fit`](Self::fit) or read by
/// [`load`](Self::load), so its parts always agree; read through the getters,
/// named like the fields of the file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IkModel {
    format: String,
    format_version: u32,
    crate_version: String,
    hyperparameters: Hyperparameters,
    input_columns: Vec<String>,
    output_columns: Vec<String>,
    input_scaler: MinMaxScaler,
    output_scaler: MinMaxScaler,
    training_data_sha256: String,
    training_rows: usize,
    train_time_s: f64,
    fitted: Fitted,
    /// The calibrated novelty (`calibration.rs`); absent in older files.
    #[serde(
        default,
        rename = "novelty_calibration",
        skip_serializing_if = "calibration::Calibration::is_absent"
    )]
    calibration: calibration::Calibration,
    /// The history inputs after the tip columns; none in a file written
    /// before history existed, which loads as the static model it is.
    #[serde(default, skip_serializing_if = "History::is_none")]
    history: History,
}

impl IkModel {
    /// `"gmr"`, `"knn"`, `"elm"` or `"lwr"`.
    pub fn kind(&self) -> &'static str {
        self.hyperparameters.kind()
    }

    /// Always [`FORMAT`].
    pub fn format(&self) -> &str {
        &self.format
    }

    /// The layout version of the file, [`FORMAT_VERSION`].
    pub fn format_version(&self) -> u32 {
        self.format_version
    }

    /// The tendon-ik version that fitted the model.
    pub fn crate_version(&self) -> &str {
        &self.crate_version
    }

    /// The learner and the hyperparameters it was fitted with.
    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyperparameters
    }

    /// The names of the input columns, in the order a query gives them.
    pub fn input_columns(&self) -> &[String] {
        &self.input_columns
    }

    /// The names of the output columns, in the order predictions come.
    pub fn output_columns(&self) -> &[String] {
        &self.output_columns
    }

    /// The [-1, 1] scaler fitted on the training inputs.
    pub fn input_scaler(&self) -> &MinMaxScaler {
        &self.input_scaler
    }

    /// The training range (min, max per axis) of the inputs at `at`, e.g.
    /// `[0, 1, 2]` for the tip of a tip-to-command model (history inputs come
    /// after it): the box a closed loop keeps the model's targets in
    /// (`control::PiFeedback::within`). `None` when an index is past the inputs.
    pub fn input_box(&self, at: [usize; 3]) -> Option<([f64; 3], [f64; 3])> {
        let s = &self.input_scaler;
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for (k, &j) in at.iter().enumerate() {
            lo[k] = *s.min.get(j)?;
            hi[k] = *s.max.get(j)?;
        }
        Some((lo, hi))
    }

    /// The [-1, 1] scaler fitted on the training outputs; predictions are
    /// clamped to its range.
    pub fn output_scaler(&self) -> &MinMaxScaler {
        &self.output_scaler
    }

    /// SHA-256 of the training rows (column names, then every value's bits).
    pub fn training_data_sha256(&self) -> &str {
        &self.training_data_sha256
    }

    /// How many rows the learner was fitted on.
    pub fn training_rows(&self) -> usize {
        self.training_rows
    }

    /// Wall time of the fit itself, excluding scaling and hashing.
    pub fn train_time_s(&self) -> f64 {
        self.train_time_s
    }

    /// The fitted learner, working in the scaled units.
    pub fn fitted(&self) -> &Fitted {
        &self.fitted
    }

    /// The history inputs a query gives after the tip columns.
    pub fn history(&self) -> History {
        self.history
    }

    /// The names of the history inputs (`prev_right`, ...), in query order.
    pub fn history_columns(&self) -> Vec<String> {
        self.history
            .columns(&self.input_columns, &self.output_columns)
    }

    /// Values in one query: the input columns, then the history inputs.
    pub fn query_width(&self) -> usize {
        self.input_columns.len()
            + self
                .history
                .width(self.input_columns.len(), self.output_columns.len())
    }

    /// The name of query value `i`, a history input's (`prev_right`) past the
    /// input columns. Allocates only for a history input.
    pub(crate) fn query_column(&self, i: usize) -> String {
        match self.input_columns.get(i) {
            Some(c) => c.clone(),
            None => self
                .history_columns()
                .get(i - self.input_columns.len())
                .cloned()
                .unwrap_or_else(|| format!("value {i}")),
        }
    }
}
