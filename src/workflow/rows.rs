//! `train` on rows already in memory: what a binding (Python, C) calls where
//! the CLI reads a CSV. The same steps as [`train`](super::train) after its
//! file is read: the checks `DataConfig::load` makes (names, scalable values,
//! exact duplicates refused or dropped), the seeded test split, the sweep when
//! no hyperparameter is given, the fit, the test scores and the refit on
//! every row, through the one function `train` calls. The model is
//! returned rather than saved.
//!
//! Rows are counted from 1 (`inputs row 1` is the first row): there is no file
//! and so no header row.

use serde::Serialize;

use super::data::{settle_duplicates, side_by_side};
use super::train::{Selected, TestScores, TrainConfig, fit_as_train};
use super::{DataConfig, LoadedData, Progress, SearchOptions, WorkflowError};
use crate::dataset::scaling::MAX_SCALABLE;
use crate::learn::lwr::LwrParams;
use crate::learn::model::{History, HistoryError, IkModel, ModelError};
use crate::learn::select::ModelKind;
use crate::matrix::RowMatrix;

/// What to fit on in-memory rows; the fields are `train`'s flags.
#[derive(Debug, Clone, PartialEq)]
pub struct RowsConfig {
    /// The learner.
    pub model: ModelKind,
    /// Its hyperparameter ([`ModelKind::parameter`]); `None` selects it on a
    /// validation split of the training rows.
    pub value: Option<usize>,
    /// Fraction of rows held out for the test scores, in [0, 0.9).
    pub test_fraction: f64,
    /// Seed of the splits, the initialisation and the random ELM weights.
    pub seed: u64,
    /// Drop exact duplicate rows instead of refusing them.
    pub dedup: bool,
    /// Inputs from the rows before (`train --history`), derived from row
    /// order as `train` derives them from a CSV's `t_s`.
    pub history: History,
    /// How the hyperparameter is searched when `value` is `None` (`--range`,
    /// `--folds`, `--validation`, `--score`, `--linear`, ...).
    pub options: SearchOptions,
    /// Refit the returned model on every row after the test scores
    /// (`--no-refit` is false).
    pub refit: bool,
    /// ELM: the ensemble's size (`--ensemble`); `None` as `train` without it.
    pub ensemble: Option<usize>,
    /// LWR: the kernel, ridge and degree (`--kernel`, `--ridge`, `--degree`).
    pub lwr: LwrParams,
}

impl RowsConfig {
    /// `train`'s defaults: 10 % test rows, seed 1, the hyperparameter selected,
    /// duplicates refused.
    pub fn new(model: ModelKind) -> Self {
        Self {
            model,
            value: None,
            test_fraction: 0.1,
            seed: 1,
            dedup: false,
            history: History::none(),
            options: SearchOptions::default(),
            refit: true,
            ensemble: None,
            lwr: LwrParams::default(),
        }
    }
}

/// The fitted model and what `train` reports beside it.
#[derive(Debug, Clone)]
pub struct RowsFit {
    pub model: IkModel,
    pub report: RowsReport,
}

/// `train`'s report for in-memory rows.
#[derive(Debug, Clone, Serialize)]
pub struct RowsReport {
    /// The sweep's choice, when no value was given.
    pub selected: Option<Selected>,
    /// `None` when `test_fraction` is 0.
    pub test: Option<TestScores>,
    pub test_rows: usize,
    pub train_rows: usize,
    /// Exact duplicate rows dropped by `dedup`.
    pub dropped_duplicates: usize,
    /// Rows whose inputs repeat an earlier row's with other outputs.
    pub conflicting_duplicates: usize,
}

/// Why in-memory rows could not be fitted.
#[derive(Debug, thiserror::Error)]
pub enum RowsError {
    #[error("{what} has {got} columns but {names} column names were given")]
    Names {
        what: &'static str,
        got: usize,
        names: usize,
    },
    #[error(
        "inputs have {inputs} rows but outputs have {outputs}: every row of one pairs with a row of the other"
    )]
    Unpaired { inputs: usize, outputs: usize },
    /// Every column of a single row is constant, so no scaler can be fitted.
    #[error(
        "got {rows} sample(s): fitting needs at least 2 rows, whose range each column's [-1, 1] scaler spans"
    )]
    TooFewRows { rows: usize },
    /// `row` is 1-based.
    #[error("{what} row {row}, column '{column}' is {value}: expected a finite number")]
    NonFinite {
        what: &'static str,
        row: usize,
        column: String,
        value: f64,
    },
    /// `row` is 1-based.
    #[error(
        "{what} row {row}, column '{column}' is {value:e}: beyond +-{MAX_SCALABLE:e}, where scaling to [-1, 1] overflows"
    )]
    BeyondScaling {
        what: &'static str,
        row: usize,
        column: String,
        value: f64,
    },
    /// `row` and `first` are 1-based.
    #[error(
        "row {row} repeats row {first} exactly in every input and output: a sample logged twice biases the fit; remove it or set dedup"
    )]
    DuplicateRow { row: usize, first: usize },
    #[error("t_s has {times} values but the inputs have {rows} rows: one time per row")]
    TimeRows { times: usize, rows: usize },
    /// The history's derivation from row order; its rows are 1-based.
    #[error(transparent)]
    History(#[from] HistoryError),
    /// Boxed: a workflow error is large, and this one is returned on every path.
    #[error(transparent)]
    Workflow(Box<WorkflowError>),
    #[error(transparent)]
    Model(Box<ModelError>),
}

impl From<WorkflowError> for RowsError {
    fn from(e: WorkflowError) -> Self {
        Self::Workflow(Box::new(e))
    }
}

impl From<ModelError> for RowsError {
    fn from(e: ModelError) -> Self {
        Self::Model(Box::new(e))
    }
}

fn check_values(m: &RowMatrix, what: &'static str, columns: &[String]) -> Result<(), RowsError> {
    for (i, r) in m.rows().enumerate() {
        if let Some(j) = r.iter().position(|v| !v.is_finite()) {
            return Err(RowsError::NonFinite {
                what,
                row: i + 1,
                column: columns[j].clone(),
                value: r[j],
            });
        }
        if let Some(j) = r.iter().position(|v| v.abs() > MAX_SCALABLE) {
            return Err(RowsError::BeyondScaling {
                what,
                row: i + 1,
                column: columns[j].clone(),
                value: r[j],
            });
        }
    }
    Ok(())
}

/// Checks the rows as `train` checks a file's, then splits, selects, fits and
/// scores as `train` does.
///
/// With a history ([`RowsConfig::history`]) the rows are in time order and
/// `t_s` gives their times (`None`: evenly spaced, one segment); each row's
/// history is the row `lag` before it in its segment, and the first `lag`
/// rows of each segment are not fitted, as `train --history` does.
pub fn train_rows(
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    t_s: Option<&[f64]>,
    input_columns: &[String],
    output_columns: &[String],
    config: &RowsConfig,
    progress: &dyn Progress,
) -> Result<RowsFit, RowsError> {
    // The column lists are checked as `--inputs` and `--outputs` are.
    DataConfig::new("", input_columns.to_vec(), output_columns.to_vec())?;
    for (what, m, names) in [
        ("inputs", inputs, input_columns),
        ("outputs", outputs, output_columns),
    ] {
        if m.n_cols() != names.len() {
            return Err(RowsError::Names {
                what,
                got: m.n_cols(),
                names: names.len(),
            });
        }
    }
    if inputs.n_rows() != outputs.n_rows() {
        return Err(RowsError::Unpaired {
            inputs: inputs.n_rows(),
            outputs: outputs.n_rows(),
        });
    }
    if inputs.n_rows() == 0 {
        return Err(ModelError::NoRows.into());
    }
    if inputs.n_rows() == 1 {
        return Err(RowsError::TooFewRows { rows: 1 });
    }
    if !(0.0..0.9).contains(&config.test_fraction) {
        return Err(WorkflowError::TestFraction(config.test_fraction).into());
    }
    check_values(inputs, "inputs", input_columns)?;
    check_values(outputs, "outputs", output_columns)?;
    if let Some(t) = t_s
        && t.len() != inputs.n_rows()
    {
        return Err(RowsError::TimeRows {
            times: t.len(),
            rows: inputs.n_rows(),
        });
    }
    let history = config.history;
    let (x, y, kept, all_inputs) = if history.is_none() {
        (
            inputs.clone(),
            outputs.clone(),
            None,
            input_columns.to_vec(),
        )
    } else {
        let even: Vec<f64>;
        let t = match t_s {
            Some(t) => t,
            None => {
                even = (0..inputs.n_rows()).map(|i| i as f64).collect();
                &even
            }
        };
        let d = history.derive(t, inputs, outputs)?;
        let names = [
            input_columns,
            &history.columns(input_columns, output_columns),
        ]
        .concat();
        let x = d.widen(inputs);
        (x, outputs.select_rows(&d.rows), Some(d.rows), names)
    };
    // 1-based rows of the caller's arrays, through the rows the history kept.
    let given_row = |i: usize| kept.as_ref().map_or(i, |k| k[i]) + 1;
    let both = side_by_side(&x, &y);
    let settled =
        settle_duplicates(&both, x, y, config.dedup).map_err(|(a, b)| RowsError::DuplicateRow {
            row: given_row(b),
            first: given_row(a),
        })?;
    let xy = LoadedData {
        inputs: settled.inputs,
        outputs: settled.outputs,
        input_columns: all_inputs,
        output_columns: output_columns.to_vec(),
        history,
        dropped_duplicates: settled.dropped_duplicates,
        conflicting_duplicates: settled.conflicting_duplicates,
    };
    let data = DataConfig::new("", input_columns.to_vec(), output_columns.to_vec())?;
    let train = TrainConfig::new(data, config.model, "")
        .value(config.value)
        .options(config.options.clone())
        .test_fraction(config.test_fraction)?
        .seed(config.seed)
        .refit(config.refit)
        .lwr(config.lwr);
    let train = match config.ensemble {
        Some(n) => train.ensemble(n),
        None => train,
    };
    let core = fit_as_train(&train, &xy, input_columns.len(), "the rows given", progress)?;
    let model = core.model;
    Ok(RowsFit {
        report: RowsReport {
            selected: core.selected,
            test: core.test,
            test_rows: core.test_rows,
            train_rows: model.training_rows(),
            dropped_duplicates: xy.dropped_duplicates,
            conflicting_duplicates: xy.conflicting_duplicates,
        },
        model,
    })
}
