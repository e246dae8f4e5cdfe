//! The library's errors as Python exceptions, with the message the CLI prints.

use pyo3::PyErr;
use pyo3::exceptions::{PyOSError, PyValueError};
use tendon_ik::learn::model::{HistoryError, ModelError};
use tendon_ik::workflow::RowsError;

/// `OSError` when the root cause is an I/O error (a missing file, a
/// read-only folder), `ValueError` for everything else (bad input).
pub fn to_py(e: &(dyn std::error::Error + 'static)) -> PyErr {
    let mut cause: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(c) = cause {
        if c.is::<std::io::Error>() {
            return PyOSError::new_err(tendon_ik::message::chain(e));
        }
        cause = c.source();
    }
    PyValueError::new_err(tendon_ik::message::chain(e))
}

/// `map_err` helper.
pub fn py_err<E: std::error::Error + 'static>(e: E) -> PyErr {
    to_py(&e)
}

/// Python names a value of an array by its numpy index, counted from 0
/// (`X[4, 1]`), where the library counts a matrix's rows from 1 as a
/// spreadsheet counts a CSV's. Each helper below rewrites the library's
/// row and column (or query value) at the head of its message, so the
/// rest of the wording stays the library's.
fn renamed(e: &dyn std::error::Error, prefix: &str, head: &str) -> PyErr {
    let message = e.to_string();
    match message.strip_prefix(prefix) {
        Some(rest) => PyValueError::new_err(format!("{head}{rest}")),
        None => PyValueError::new_err(tendon_ik::message::chain(e)),
    }
}

/// An error of row `i` (0-based) of a query array `X`: a value's refusal
/// as `X[i, j] ('column') is ...`, any other as `X[i]: ...`.
pub fn query_row(i: usize, e: &ModelError) -> PyErr {
    match e {
        ModelError::NonFiniteQuery { index, column, .. }
        | ModelError::FarQuery { index, column, .. } => renamed(
            e,
            &format!("query value {index} ('{column}') "),
            &format!("X[{i}, {index}] ('{column}') "),
        ),
        _ => PyValueError::new_err(format!("X[{i}]: {}", tendon_ik::message::chain(e))),
    }
}

/// A refusal of the times `t_s` as `t_s[i] = ...`.
pub fn history(e: &HistoryError) -> PyErr {
    match e {
        HistoryError::OutOfOrder {
            row,
            t_s,
            previous_t_s,
        } => PyValueError::new_err(format!(
            "t_s[{}] = {t_s} is not after t_s[{}] = {previous_t_s}: history inputs need rows in time order",
            row - 1,
            row - 2
        )),
        HistoryError::NonFiniteTime { row, t_s } => {
            PyValueError::new_err(format!("t_s[{}] = {t_s} is not a finite number", row - 1))
        }
        HistoryError::NonFiniteMotion { row, from } => PyValueError::new_err(format!(
            "X[{}]: the tip's motion since X[{}] is not a finite number: the two tips differ by more than a float holds",
            row - 1,
            from - 1
        )),
        _ => to_py(e),
    }
}

/// A refusal of the training rows `X` (inputs) and `y` (outputs), whose
/// columns are `inputs` and `outputs`.
pub fn training_rows(e: RowsError, inputs: &[String], outputs: &[String]) -> PyErr {
    match &e {
        RowsError::NonFinite {
            what, row, column, ..
        }
        | RowsError::BeyondScaling {
            what, row, column, ..
        } => {
            let (array, names) = if *what == "inputs" {
                ("X", inputs)
            } else {
                ("y", outputs)
            };
            let j = names.iter().position(|c| c == column).unwrap_or_default();
            renamed(
                &e,
                &format!("{what} row {row}, column '{column}' "),
                &format!("{array}[{}, {j}] ('{column}') ", row - 1),
            )
        }
        RowsError::DuplicateRow { row, first } => PyValueError::new_err(format!(
            "row {} of X and y repeats row {} exactly in every value: a sample logged twice biases the fit; remove it or set dedup=True",
            row - 1,
            first - 1
        )),
        RowsError::History(h) => history(h),
        _ => to_py(&e),
    }
}
