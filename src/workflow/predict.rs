//! `predict`: the outputs of a saved model for every row of a CSV, with their
//! standard deviation when asked, a clamped flag, the novelty of each row and
//! the rows beyond a novelty threshold marked and counted.

use std::path::Path;

use serde::Serialize;

use super::WorkflowError;
use crate::dataset::io::{read_csv_columns, write_csv_to};
use crate::fsutil::{refuse_output_naming_input, write_atomic_with};
use crate::learn::Novelty;
use crate::learn::model::{IkModel, ModelError};
use crate::matrix::RowMatrix;

/// What `predict` writes beside the outputs, past what every run writes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PredictOptions {
    std: bool,
    novelty_threshold: Option<f64>,
}

impl PredictOptions {
    /// Write `<name>_std`, the predictive standard deviation of each output in
    /// its own unit; refused for a model without one (a single ELM).
    pub fn std(mut self, std: bool) -> Self {
        self.std = std;
        self
    }

    /// Mark (column `novel`) and count the rows whose calibrated novelty is
    /// above `threshold`, in [0, 1]; refused for a model without calibration.
    pub fn novelty_threshold(mut self, threshold: Option<f64>) -> Result<Self, WorkflowError> {
        if let Some(t) = threshold.filter(|t| !(0.0..=1.0).contains(t)) {
            return Err(WorkflowError::NoveltyThreshold(t));
        }
        self.novelty_threshold = threshold;
        Ok(self)
    }
}

/// What `predict` wrote; serialised, the object `predict --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct PredictReport {
    /// `"gmr"`, `"knn"` or `"elm"`.
    pub model: &'static str,
    /// Rows predicted.
    pub rows: usize,
    /// Rows with an output clamped to the training range.
    pub clamped_rows: usize,
    /// The columns of the output file.
    pub columns: Vec<String>,
    /// The largest calibrated novelty of any row; `None` for a model without
    /// calibration or no rows.
    pub max_novelty: Option<f64>,
    /// The threshold given, if any.
    pub novelty_threshold: Option<f64>,
    /// Rows whose calibrated novelty is above the threshold (marked in the
    /// `novel` column); `None` without a threshold.
    pub novel_rows: Option<usize>,
}

/// Predicts every row of the CSV `input` with today's columns: the outputs,
/// `clamped` and the novelty ([`predict_with`] and default options).
pub fn predict(model: &Path, input: &Path, out: &Path) -> Result<PredictReport, WorkflowError> {
    predict_with(model, input, out, &PredictOptions::default())
}

/// Predicts every row of the CSV `input` (its columns named as the model's
/// inputs; others are ignored) with the model file `model` and writes `out`:
/// the output columns, `<name>_std` with [`PredictOptions::std`], `clamped`,
/// the learner's own novelty (`novelty_log_density` or `novelty_distance`),
/// the calibrated `novelty` in [0, 1] where the model has one, and `novel`
/// (1 beyond the threshold) with [`PredictOptions::novelty_threshold`].
/// `out` is written whole or not at all, and refused before anything is
/// read if it names `model` or `input`.
///
/// A model with history runs free over the rows in file order: each row's
/// previous command is the prediction for the row `lag` rows before, its
/// previous tip that row's tip; the first `lag` rows take [`initial_command`]
/// and the first row's tip.
pub fn predict_with(
    model: &Path,
    input: &Path,
    out: &Path,
    options: &PredictOptions,
) -> Result<PredictReport, WorkflowError> {
    refuse_output_naming_input(out, &[input, model])?;
    let model_file = model.display().to_string();
    let model = IkModel::load(model)?;
    let x = read_csv_columns(input, model.input_columns())?.data;
    let d_out = model.output_columns().len();
    let kind = model.kind();
    let calibrated = model.novelty_calibration().is_some();
    if options.novelty_threshold.is_some() && !calibrated {
        return Err(ModelError::NotCalibrated { kind }.into());
    }
    let history = model.history();
    let mut query = vec![0.0; model.query_width()];
    let initial = initial_command(&model);
    if x.n_rows() > 0 {
        history.fill_query(x.row(0), &initial, x.row(0), &mut query);
    }
    // The first row's query probes what the model reports; a row it
    // refuses is told as the row loop tells it.
    let file = || input.display().to_string();
    let first_row = |source| WorkflowError::Predict {
        file: file(),
        row: 2,
        source,
    };
    let mut columns: Vec<String> = model.output_columns().to_vec();
    if options.std {
        if x.n_rows() > 0
            && !model
                .predict_std(&query, &mut vec![0.0; d_out])
                .map_err(first_row)?
        {
            return Err(WorkflowError::OfModel {
                file: model_file,
                source: ModelError::NoSpread {
                    kind,
                    hint: "a single ELM has none; fit an ensemble (train --ensemble 5)",
                },
            });
        }
        columns.extend(model.output_columns().iter().map(|c| format!("{c}_std")));
    }
    columns.push("clamped".into());
    let raw_novelty = match x.n_rows() {
        0 => None,
        _ => match model
            .predict(&query, &mut vec![0.0; d_out])
            .map_err(first_row)?
            .novelty
        {
            Novelty::InputLogDensity(_) => Some("novelty_log_density"),
            Novelty::NearestInputDistance(_) => Some("novelty_distance"),
            Novelty::NotApplicable => None,
        },
    };
    columns.extend(raw_novelty.map(String::from));
    if calibrated {
        columns.push("novelty".into());
    }
    if options.novelty_threshold.is_some() {
        columns.push("novel".into());
    }
    let mut values = RowMatrix::zeros(x.n_rows(), columns.len());
    let (mut clamped_rows, mut novel_rows) = (0, 0);
    let mut max_novelty: Option<f64> = None;
    run_free(&model, &x, |i, query, prediction| {
        let at_row = |source| WorkflowError::Predict {
            file: file(),
            row: i + 2,
            source,
        };
        let row = values.row_mut(i);
        let info = model.predict(query, &mut row[..d_out]).map_err(at_row)?;
        prediction.copy_from_slice(&row[..d_out]);
        let mut k = d_out;
        if options.std {
            model
                .predict_std(query, &mut row[k..k + d_out])
                .map_err(at_row)?;
            k += d_out;
        }
        row[k] = f64::from(u8::from(info.clamped));
        clamped_rows += usize::from(info.clamped);
        k += 1;
        match info.novelty {
            Novelty::InputLogDensity(v) | Novelty::NearestInputDistance(v) => {
                row[k] = v;
                k += 1;
            }
            Novelty::NotApplicable => {}
        }
        if let Some(score) = info.novelty_score {
            row[k] = score;
            k += 1;
            max_novelty = Some(max_novelty.map_or(score, |m| m.max(score)));
            if let Some(t) = options.novelty_threshold {
                let novel = score > t;
                row[k] = f64::from(u8::from(novel));
                novel_rows += usize::from(novel);
            }
        }
        Ok::<(), WorkflowError>(())
    })?;
    write_atomic_with(out, |w| write_csv_to(w, &columns, &values))?;
    Ok(PredictReport {
        model: kind,
        rows: x.n_rows(),
        clamped_rows,
        columns,
        max_novelty,
        novelty_threshold: options.novelty_threshold,
        novel_rows: options.novelty_threshold.map(|_| novel_rows),
    })
}

/// Runs `model` free over the target tips `tips` (`n x` its input columns)
/// in row order, as `predict` runs a file: each row's whole query is its
/// tip and its history, the previous command the prediction for the row
/// `lag` rows before and the previous tip that row's tip (the first `lag`
/// rows: [`initial_command`] and the first row's tip). `row(i, query,
/// prediction)` predicts row `i` from `query` into `prediction`; the
/// predictions are returned, one row per tip. A static model's query is
/// its tip. Allocates the predictions and one query.
pub fn run_free<E>(
    model: &IkModel,
    tips: &RowMatrix,
    mut row: impl FnMut(usize, &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<RowMatrix, E> {
    let history = model.history();
    let d_out = model.output_columns().len();
    let mut predictions = RowMatrix::zeros(tips.n_rows(), d_out);
    let mut query = vec![0.0; model.query_width()];
    let mut prev_command = initial_command(model);
    for i in 0..tips.n_rows() {
        let prev_tip = match i.checked_sub(history.lag) {
            Some(j) => {
                prev_command.copy_from_slice(predictions.row(j));
                tips.row(j)
            }
            None => tips.row(0),
        };
        history.fill_query(tips.row(i), &prev_command, prev_tip, &mut query);
        row(i, &query, predictions.row_mut(i))?;
    }
    Ok(predictions)
}

/// The previous command a free run of a model with history starts from: the
/// centre of the training range of each output (the robot's rest command
/// when the training data swept it symmetrically).
pub fn initial_command(model: &IkModel) -> Vec<f64> {
    let s = model.output_scaler();
    s.min
        .iter()
        .zip(&s.max)
        .map(|(lo, hi)| 0.5 * (lo + hi))
        .collect()
}
