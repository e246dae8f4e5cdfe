//! `evaluate`: score a saved model on a CSV holding its input and output columns.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::WorkflowError;
use crate::dataset::io::read_csv;
use crate::learn::metrics::{OutputMetrics, score};
use crate::learn::model::{Hyperparameters, IkModel};

/// Scores of a model on a file; serialised, the object `evaluate --json`
/// prints.
#[derive(Debug, Clone, Serialize)]
pub struct EvaluateReport {
    /// Rows whose prediction was clamped to the training range.
    pub clamped_rows: usize,
    pub hyperparameters: Hyperparameters,
    /// Per output column, by name.
    pub metrics: BTreeMap<String, OutputMetrics>,
    /// `"gmr"`, `"knn"` or `"elm"`.
    pub model: &'static str,
    pub rows: usize,
    /// The output columns in the model's order, for reading `metrics` in order.
    #[serde(skip)]
    pub output_columns: Vec<String>,
}

/// Loads the model file `model`, predicts every row of the CSV `data` and
/// scores the predictions against its output columns.
pub fn evaluate(model: &Path, data: &Path) -> Result<EvaluateReport, WorkflowError> {
    let model = IkModel::load(model)?;
    let table = read_csv(data)?;
    let x = table.select(model.input_columns())?;
    let y = table.select(model.output_columns())?;
    let (pred, clamped_rows) = model.predict_batch(&x)?;
    let metrics = score(&y, &pred, model.output_scaler());
    Ok(EvaluateReport {
        clamped_rows,
        hyperparameters: model.hyperparameters().clone(),
        metrics: model
            .output_columns()
            .iter()
            .cloned()
            .zip(metrics)
            .collect(),
        model: model.kind(),
        rows: x.n_rows(),
        output_columns: model.output_columns().to_vec(),
    })
}
