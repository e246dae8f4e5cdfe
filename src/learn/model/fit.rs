//! Fitting a model: the training checks, the scalers, the learner, the hash.

use sha2::{Digest, Sha256};

use super::{
    FORMAT, FORMAT_VERSION, Fitted, History, Hyperparameters, IkModel, MAX_IO, ModelError,
};
use crate::dataset::scaling::{MinMaxScaler, ScalingError};
use crate::learn::data::{DataError, check_paired};
use crate::learn::{Learner, ParamGuard};
use crate::matrix::RowMatrix;

/// SHA-256 over the column names and the bits of every value, row by row.
pub fn data_hash(columns: &[String], inputs: &RowMatrix, outputs: &RowMatrix) -> String {
    let mut h = Sha256::new();
    for c in columns {
        h.update(c.as_bytes());
        h.update([0u8]);
    }
    for (a, b) in inputs.rows().zip(outputs.rows()) {
        for v in a.iter().chain(b) {
            h.update(v.to_le_bytes());
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The shape and finiteness checks of [`check_paired`], told with the column
/// names this level knows.
fn check_training(
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    input_columns: &[String],
    output_columns: &[String],
) -> Result<(), ModelError> {
    for (what, m, cols) in [
        ("inputs", inputs, input_columns),
        ("outputs", outputs, output_columns),
    ] {
        if m.n_cols() > MAX_IO {
            return Err(ModelError::TooWide {
                what,
                got: m.n_cols(),
            });
        }
        assert_eq!(
            m.n_cols(),
            cols.len(),
            "column names must match the matrix width"
        );
    }
    check_paired(inputs, outputs).map_err(|e| match e {
        DataError::NonFinite {
            what,
            row,
            column,
            value,
        } => ModelError::NonFiniteTraining {
            // DataError's `row` is the 0-based index into the matrix.
            row: row + 1,
            column: if what == "inputs" {
                input_columns[column].clone()
            } else {
                output_columns[column].clone()
            },
            value,
        },
        other => ModelError::Data(other),
    })
}

fn fit_scaler(
    m: &RowMatrix,
    what: &'static str,
    cols: &[String],
) -> Result<MinMaxScaler, ModelError> {
    MinMaxScaler::fit(m).map_err(|e| match e {
        ScalingError::ConstantColumn {
            column,
            value,
            span,
        } => ModelError::ConstantColumn {
            what,
            column: cols[column].clone(),
            value,
            span,
        },
        ScalingError::NoRows => ModelError::NoRows,
    })
}

impl IkModel {
    /// Normalises `inputs` (`n x d_in`) and `outputs` (`n x d_out`) to [-1, 1] with
    /// scalers fitted on these rows, fits the learner `hyper` names, and wraps it.
    pub fn fit(
        hyper: &Hyperparameters,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        input_columns: &[String],
        output_columns: &[String],
    ) -> Result<Self, ModelError> {
        Self::fit_with_history(
            hyper,
            History::none(),
            inputs,
            outputs,
            input_columns,
            output_columns,
        )
    }

    /// Like [`fit`](Self::fit) for a model with `history` inputs: `inputs`
    /// holds the `input_columns` (the tip) followed by the history columns
    /// ([`History::columns`], `prev_<name>`; see [`History::derive`]), and
    /// the learner conditions on all of them.
    pub fn fit_with_history(
        hyper: &Hyperparameters,
        history: History,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        input_columns: &[String],
        output_columns: &[String],
    ) -> Result<Self, ModelError> {
        let base_columns = input_columns;
        let mut query_columns = input_columns.to_vec();
        query_columns.extend(history.columns(input_columns, output_columns));
        let input_columns = &query_columns[..];
        hyper.check()?;
        check_training(inputs, outputs, input_columns, output_columns)?;
        super::budget::check_fit(hyper, inputs.n_rows(), inputs.n_cols(), outputs.n_cols())?;
        let mut input_scaler = fit_scaler(inputs, "input", input_columns)?;
        history.weigh_scaler(&mut input_scaler, base_columns.len());
        let output_scaler = fit_scaler(outputs, "output", output_columns)?;
        let x = input_scaler.transform(inputs);
        let y = output_scaler.transform(outputs);
        for (what, m, raw, cols) in [
            ("inputs", &x, inputs, input_columns),
            ("outputs", &y, outputs, output_columns),
        ] {
            if let Some(i) = m.rows().position(|r| r.iter().any(|v| !v.is_finite())) {
                let j = m.row(i).iter().position(|v| !v.is_finite()).unwrap_or(0);
                return Err(ModelError::ScalingOverflow {
                    what,
                    row: i + 1,
                    column: cols[j].clone(),
                    value: raw.get(i, j),
                });
            }
        }
        let start = std::time::Instant::now();
        let fit_err = |source: super::LearnerError| ModelError::Fit {
            kind: hyper.kind(),
            source,
        };
        let fitted = match hyper {
            Hyperparameters::Gmr(p) => Fitted::Gmr(
                p.check_ref()
                    .and_then(|p| p.fit(&x, &y))
                    .map_err(|e| fit_err(e.into()))?,
            ),
            Hyperparameters::Knn(p) => Fitted::Knn(
                p.check_ref()
                    .and_then(|p| p.fit(&x, &y))
                    .map_err(|e| fit_err(e.into()))?,
            ),
            Hyperparameters::Elm(p) => Fitted::Elm(
                p.check_ref()
                    .and_then(|p| p.fit(&x, &y))
                    .map_err(|e| fit_err(e.into()))?,
            ),
            Hyperparameters::Lwr(p) => Fitted::Lwr(
                p.check_ref()
                    .and_then(|p| p.fit(&x, &y))
                    .map_err(|e| fit_err(e.into()))?,
            ),
        };
        // The training time is the learner's fit, as the paper times it: the
        // ELM's novelty tree below is not part of learning the map.
        let train_time_s = start.elapsed().as_secs_f64();
        if let Fitted::Elm(elm) = &fitted {
            // Every prediction through the model reports novelty: build the
            // index now, so the control path allocates nothing.
            elm.build_novelty_index();
        }
        let calibration = super::calibration::Calibration::fit(&x, &fitted);
        let mut all_cols = input_columns.to_vec();
        all_cols.extend_from_slice(output_columns);
        Ok(Self {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            crate_version: env!("CARGO_PKG_VERSION").into(),
            hyperparameters: hyper.clone(),
            input_columns: base_columns.to_vec(),
            output_columns: output_columns.to_vec(),
            input_scaler,
            output_scaler,
            training_data_sha256: data_hash(&all_cols, inputs, outputs),
            training_rows: inputs.n_rows(),
            train_time_s,
            fitted,
            calibration,
            history,
        })
    }
}
