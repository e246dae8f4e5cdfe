//! `predict`: the outputs of a saved model for every row of a CSV, with their
//! spread where the model has one, a clamped flag and the novelty of each row.

use std::path::Path;

use serde::Serialize;

use super::WorkflowError;
use crate::dataset::io::{read_csv, write_csv_to};
use crate::fsutil::write_atomic_with;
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
/// and the novelty. `out` is written whole or not at all.
pub fn predict(model: &Path, input: &Path, out: &Path) -> Result<PredictReport, WorkflowError> {
    let model = IkModel::load(model)?;
    let table = read_csv(input)?;
    let x = table.select(model.input_columns())?;
    let d_out = model.output_columns().len();
    let mut columns: Vec<String> = model.output_columns().to_vec();
    let mut std = vec![0.0; d_out];
    let has_std = model.predict_std(x.row(0), &mut std)?;
    if has_std {
        columns.extend(model.output_columns().iter().map(|c| format!("{c}_std")));
    }
    columns.push("clamped".into());
    let novelty_column = match model.predict(x.row(0), &mut vec![0.0; d_out])?.novelty {
        Novelty::InputLogDensity(_) => Some("novelty_log_density"),
        Novelty::NearestInputDistance(_) => Some("novelty_distance"),
        Novelty::NotApplicable => None,
    };
    columns.extend(novelty_column.map(String::from));
    let mut values = RowMatrix::zeros(x.n_rows(), columns.len());
    let mut clamped_rows = 0;
    let file = || input.display().to_string();
    for i in 0..x.n_rows() {
        let row = values.row_mut(i);
        let info = model
            .predict(x.row(i), &mut row[..d_out])
            .map_err(|source| WorkflowError::Predict {
                file: file(),
                row: i + 2,
                source,
            })?;
        let mut k = d_out;
        if has_std {
            model
                .predict_std(x.row(i), &mut row[k..k + d_out])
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
