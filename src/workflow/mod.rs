//! The command-line workflows as library functions: each takes a validated,
//! typed configuration and returns a typed result that serialises to the JSON
//! the CLI prints with `--json`. The binary only parses arguments, calls one of
//! these and prints; a binding for another language calls the same functions.
//!
//! Layering: this module sits above [`learn`](crate::learn) and
//! [`dataset`](crate::dataset) (it reads files, splits, selects, fits and
//! scores) and below the binary; `learn` imports nothing from here.
//!
//! Progress of long sweeps is reported through [`Progress`], which the binary
//! implements with progress bars; [`Silent`] reports nothing.

mod data;
mod errors;
mod evaluate;
mod predict;
mod rows;
mod select;
mod train;

pub use data::{DEFAULT_INPUTS, DEFAULT_OUTPUTS, DataConfig, LoadedData, check_scalable};
pub use errors::WorkflowError;
pub use evaluate::{EvaluateReport, evaluate};
pub use predict::{
    PredictOptions, PredictReport, initial_command, predict, predict_with, run_free,
};
pub use rows::{RowsConfig, RowsError, RowsFit, RowsReport, train_rows};
pub use select::{SearchOptions, SelectConfig, SelectReport, held_out_split, select, sweep_rows};
pub use train::{Selected, TestScores, TrainConfig, TrainReport, train};

/// The fewest rows a fit takes: the inputs and outputs are scaled by each
/// column's range, which takes two distinct values.
pub const MIN_FIT_ROWS: usize = 2;

/// Receives progress of the long stages (the CLI draws bars).
pub trait Progress: Sync {
    /// A new stage of `total` units starts.
    fn begin(&self, stage: &str, total: u64);
    /// One unit of the current stage is done.
    fn advance(&self);
}

/// Progress that goes nowhere.
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _stage: &str, _total: u64) {}
    fn advance(&self) {}
}
