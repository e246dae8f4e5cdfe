//! `predict`: the outputs of a saved model for every row of a CSV, with their
//! spread where the model has one, a clamped flag and the novelty of each row.

use std::path::Path;

use serde::Serialize;

use super::WorkflowError;
use crate::dataset::io::{read_csv_columns, write_csv_to};
use crate::fsutil::{refuse_output_naming_input, write_atomic_with};
use crate::learn::Novelty;
use crate::learn::model::IkModel;
use crate::matrix::RowMatrix;

/// What `predict` wrote.
#[derive(Debug, Clone, Serialize)]
pub struct PredictReport {
    /// Rows predicted.
    pub rows: usize,
    /// Rows with an output clamped to the training range.
    pub clamped_rows: usize,
    /// The columns of the output file.
    pub columns: Vec<String>,
}

/// Predicts every row of the CSV `input` (its columns named as the model's
/// inputs; others are ignored) with the model file `model` and writes `out`:
/// the output columns, `<name>_std` where the model has a spread, `clamped`
/// and the novelty. `out` is written whole or not at all, and refused before
/// anything is read if it names `model` or `input`.
///
/// A model with history runs free over the rows in file order: each row's
/// previous command is the prediction for the row `lag` rows before, its
/// previous tip that row's tip; the first `lag` rows take [`initial_command`]
/// and the first row's tip.
pub fn predict(model: &Path, input: &Path, out: &Path) -> Result<PredictReport, WorkflowError> {
    refuse_output_naming_input(out, &[input, model])?;
    let model = IkModel::load(model)?;
    let x = read_csv_columns(input, model.input_columns())?.data;
    // Reading refuses a file without data rows, so row 0 exists.
    let history = model.history();
    let width = model.query_width();
    let mut query = vec![0.0; width];
    let initial = initial_command(&model);
    history.fill_query(x.row(0), &initial, x.row(0), &mut query);
    let d_out = model.output_columns().len();
    let mut columns: Vec<String> = model.output_columns().to_vec();
    let mut std = vec![0.0; d_out];
    let has_std = model.predict_std(&query, &mut std)?;
    if has_std {
        columns.extend(model.output_columns().iter().map(|c| format!("{c}_std")));
    }
    columns.push("clamped".into());
    let novelty_column = match model.predict(&query, &mut vec![0.0; d_out])?.novelty {
        Novelty::InputLogDensity(_) => Some("novelty_log_density"),
        Novelty::NearestInputDistance(_) => Some("novelty_distance"),
        Novelty::NotApplicable => None,
    };
    columns.extend(novelty_column.map(String::from));
    let mut values = RowMatrix::zeros(x.n_rows(), columns.len());
    let mut clamped_rows = 0;
    let file = || input.display().to_string();
    let mut prev_command = initial.clone();
    for i in 0..x.n_rows() {
        let (prev_tip, earlier) = match i.checked_sub(history.lag) {
            Some(j) => (x.row(j), Some(j)),
            None => (x.row(0), None),
        };
        if let Some(j) = earlier {
            prev_command.copy_from_slice(&values.row(j)[..d_out]);
        }
        history.fill_query(x.row(i), &prev_command, prev_tip, &mut query);
        let row = values.row_mut(i);
        let info =
            model
                .predict(&query, &mut row[..d_out])
                .map_err(|source| WorkflowError::Predict {
                    file: file(),
                    row: i + 2,
                    source,
                })?;
        let mut k = d_out;
        if has_std {
            model
                .predict_std(&query, &mut row[k..k + d_out])
                .map_err(|source| WorkflowError::Predict {
                    file: file(),
                    row: i + 2,
                    source,
                })?;
            k += d_out;
        }
        row[k] = f64::from(u8::from(info.clamped));
        clamped_rows += usize::from(info.clamped);
        match info.novelty {
            Novelty::InputLogDensity(v) | Novelty::NearestInputDistance(v) => row[k + 1] = v,
            Novelty::NotApplicable => {}
        }
    }
    write_atomic_with(out, |w| write_csv_to(w, &columns, &values))?;
    Ok(PredictReport {
        rows: x.n_rows(),
        clamped_rows,
        columns,
    })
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
