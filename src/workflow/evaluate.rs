//! `evaluate`: score a saved model on a CSV holding its input and output columns.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::WorkflowError;
use super::data::{TIME_COLUMN, history_error};
use crate::dataset::DatasetError;
use crate::dataset::io::read_csv_columns;
use crate::learn::metrics::{OutputMetrics, first_non_finite, score};
use crate::learn::model::{FAR_LIMIT, Hyperparameters, IkModel};
use crate::learn::uncertainty::{StdCoverage, std_coverage};
use crate::matrix::RowMatrix;

/// Scores of a model on a file; serialised, the object `evaluate --json`
/// prints.
#[derive(Debug, Clone, Serialize)]
pub struct EvaluateReport {
    /// Rows whose prediction was clamped to the training range.
    pub clamped_rows: usize,
    pub hyperparameters: Hyperparameters,
    /// Per output column, by name.
    pub metrics: BTreeMap<String, EvaluatedOutput>,
    /// `"gmr"`, `"knn"` or `"elm"`.
    pub model: &'static str,
    pub rows: usize,
    /// Per output column, how many errors fall within one and two predicted
    /// standard deviations (0.683 and 0.954 if the spread is calibrated);
    /// `None` for a model without a spread (a single ELM).
    pub std_coverage: Option<BTreeMap<String, StdCoverage>>,
    /// The output columns in the model's order, for reading `metrics` in order.
    #[serde(skip)]
    pub output_columns: Vec<String>,
    /// The measured outputs, `rows x outputs`, for `evaluate --plot`.
    #[serde(skip)]
    pub measured: RowMatrix,
    /// The predictions of the same rows.
    #[serde(skip)]
    pub predicted: RowMatrix,
}

/// One output's scores as `evaluate` reports them. R2 compares the errors
/// with the spread of the measured values; where they do not spread (one
/// row, or a constant column) it is undefined, and `r2` is `None` (`null`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvaluatedOutput {
    pub rmse: f64,
    pub mae: f64,
    pub r2: Option<f64>,
    pub rmse_normalized: f64,
    pub accuracy_pct: f64,
}

impl EvaluatedOutput {
    /// `m`, with R2 only where `measured` (the output's column) varies.
    pub fn new(m: OutputMetrics, measured: &[f64]) -> Self {
        let varies = measured.iter().any(|v| *v != measured[0]);
        Self {
            rmse: m.rmse,
            mae: m.mae,
            r2: varies.then_some(m.r2),
            rmse_normalized: m.rmse_normalized,
            accuracy_pct: m.accuracy_pct,
        }
    }
}

/// Predicts every row of `x` (read from `file`); a failure names the CSV
/// row. The batch runs in parallel; only after a failure are the rows
/// walked in order to find the first failing one.
/// `file_row(i)` is the spreadsheet row of row `i` (`i + 2` when the rows
/// are the file's in order).
fn predict_rows(
    model: &IkModel,
    x: &RowMatrix,
    file: &Path,
    file_row: &dyn Fn(usize) -> usize,
) -> Result<(RowMatrix, usize), WorkflowError> {
    match model.predict_batch(x) {
        Ok(r) => Ok(r),
        Err(batch) => match model.first_refused_row(x) {
            Some((i, source)) => Err(WorkflowError::Predict {
                file: file.display().to_string(),
                row: file_row(i),
                source,
            }),
            None => Err(batch.into()),
        },
    }
}

/// Scores `pred` against `truth` (the CSV rows of `file`), refusing truth
/// values whose errors would overflow and any figure that is not finite.
/// `file_row(i)` is the spreadsheet row of row `i`.
fn checked_score(
    model: &IkModel,
    truth: &RowMatrix,
    pred: &RowMatrix,
    file: &Path,
    file_row: &dyn Fn(usize) -> usize,
) -> Result<Vec<OutputMetrics>, WorkflowError> {
    let scaler = model.output_scaler();
    let mut z = vec![0.0; truth.n_cols()];
    for (i, r) in truth.rows().enumerate() {
        scaler.transform_into(r, &mut z);
        if let Some(j) = z.iter().position(|v| v.is_nan() || v.abs() > FAR_LIMIT) {
            return Err(WorkflowError::FarTruth {
                file: file.display().to_string(),
                row: file_row(i),
                column: model.output_columns()[j].clone(),
                value: r[j],
                scaled: z[j],
            });
        }
    }
    let metrics = score(truth, pred, scaler);
    if let Some((j, metric, value)) = first_non_finite(&metrics) {
        return Err(WorkflowError::NonFiniteMetric {
            column: model.output_columns()[j].clone(),
            metric,
            value,
        });
    }
    Ok(metrics)
}

/// Loads the model file `model`, predicts every row of the CSV `data` and
/// scores the predictions against its output columns.
///
/// A model with history is fed the data's own previous rows
/// ([`History::derive`](crate::learn::model::History::derive)): the file
/// needs `t_s` in time order, and the first row of each segment, which has
/// no previous row, is not scored.
pub fn evaluate(model: &Path, data: &Path) -> Result<EvaluateReport, WorkflowError> {
    let model = IkModel::load(model)?;
    let history = model.history();
    let mut wanted = [model.input_columns(), model.output_columns()].concat();
    if !history.is_none() && !wanted.iter().any(|c| c == TIME_COLUMN) {
        wanted.push(TIME_COLUMN.to_string());
    }
    let table = read_csv_columns(data, &wanted).map_err(|e| match e {
        DatasetError::MissingColumn { ref column, .. } if column == TIME_COLUMN => {
            WorkflowError::HistoryNeedsTime {
                file: data.display().to_string(),
                source: e,
            }
        }
        e => e.into(),
    })?;
    let mut x = table.select(model.input_columns())?;
    let mut y = table.select(model.output_columns())?;
    let mut kept: Option<Vec<usize>> = None;
    if !history.is_none() {
        let t = table.column(TIME_COLUMN)?;
        let d = history
            .derive(&t, &x, &y)
            .map_err(|e| history_error(data, e))?;
        x = d.widen(&x);
        y = y.select_rows(&d.rows);
        kept = Some(d.rows);
    }
    let file_row = |i: usize| kept.as_ref().map_or(i, |k| k[i]) + 2;
    let (pred, clamped_rows) = predict_rows(&model, &x, data, &file_row)?;
    let metrics = checked_score(&model, &y, &pred, data, &file_row)?;
    let coverage = model.predict_std_batch(&x)?.map(|std| {
        model
            .output_columns()
            .iter()
            .cloned()
            .zip(std_coverage(&y, &pred, &std))
            .collect()
    });
    Ok(EvaluateReport {
        clamped_rows,
        hyperparameters: model.hyperparameters().clone(),
        metrics: model
            .output_columns()
            .iter()
            .cloned()
            .zip(metrics)
            .enumerate()
            .map(|(j, (name, m))| (name, EvaluatedOutput::new(m, &y.column(j))))
            .collect(),
        model: model.kind(),
        rows: x.n_rows(),
        std_coverage: coverage,
        output_columns: model.output_columns().to_vec(),
        measured: y,
        predicted: pred,
    })
}
