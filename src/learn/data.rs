//! The checks every learner runs on the rows it is given, in one place, with
//! one set of messages naming what, where and what was expected.

use crate::matrix::RowMatrix;

/// Training or query rows that no learner can use: the one vocabulary of
/// shape and finiteness errors, which every learner's error wraps.
///
/// Row and column fields are 0-based indices into the matrix; the messages
/// count rows from 1, as a person does ("inputs row 1" is the first row).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DataError {
    #[error("inputs have {inputs} rows but outputs have {outputs}: they must pair row by row")]
    RowMismatch { inputs: usize, outputs: usize },
    #[error("{what} have zero columns: give at least one column")]
    NoColumns { what: &'static str },
    #[error(
        "{what} row {row_1}, column {column} is {value}: every value must be finite",
        row_1 = .row + 1
    )]
    NonFinite {
        what: &'static str,
        /// 0-based; printed 1-based.
        row: usize,
        column: usize,
        value: f64,
    },
    #[error("{what} have {found} columns but the model expects {expected}")]
    WidthMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
}

/// `m` has at least one column and only finite values.
pub fn check_matrix(what: &'static str, m: &RowMatrix) -> Result<(), DataError> {
    if m.n_cols() == 0 {
        return Err(DataError::NoColumns { what });
    }
    if let Some((row, column)) = m.first_non_finite() {
        return Err(DataError::NonFinite {
            what,
            row,
            column,
            value: m.get(row, column),
        });
    }
    Ok(())
}

/// `inputs` and `outputs` pair row by row and pass [`check_matrix`].
pub fn check_paired(inputs: &RowMatrix, outputs: &RowMatrix) -> Result<(), DataError> {
    if inputs.n_rows() != outputs.n_rows() {
        return Err(DataError::RowMismatch {
            inputs: inputs.n_rows(),
            outputs: outputs.n_rows(),
        });
    }
    check_matrix("inputs", inputs)?;
    check_matrix("outputs", outputs)
}

/// `m` has exactly `expected` columns.
pub fn check_width(what: &'static str, m: &RowMatrix, expected: usize) -> Result<(), DataError> {
    if m.n_cols() != expected {
        return Err(DataError::WidthMismatch {
            what,
            expected,
            found: m.n_cols(),
        });
    }
    Ok(())
}

/// `row` (one query, or one row of a matrix of width `expected`) has
/// `expected` values, all finite; a bad value is reported as row 0.
pub fn check_row(what: &'static str, row: &[f64], expected: usize) -> Result<(), DataError> {
    if row.len() != expected {
        return Err(DataError::WidthMismatch {
            what,
            expected,
            found: row.len(),
        });
    }
    if let Some(column) = row.iter().position(|v| !v.is_finite()) {
        return Err(DataError::NonFinite {
            what,
            row: 0,
            column,
            value: row[column],
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_the_place() {
        let ok = RowMatrix::zeros(2, 2);
        assert_eq!(check_paired(&ok, &ok), Ok(()));
        let mut bad = ok.clone();
        bad.set(1, 0, f64::NAN);
        assert!(matches!(
            check_paired(&ok, &bad),
            Err(DataError::NonFinite {
                what: "outputs",
                row: 1,
                column: 0,
                ..
            })
        ));
        assert!(matches!(
            check_paired(&ok, &RowMatrix::zeros(3, 2)),
            Err(DataError::RowMismatch {
                inputs: 2,
                outputs: 3
            })
        ));
        assert!(matches!(
            check_width("queries", &ok, 3),
            Err(DataError::WidthMismatch {
                expected: 3,
                found: 2,
                ..
            })
        ));
        assert!(check_matrix("inputs", &RowMatrix::zeros(2, 0)).is_err());
        assert!(matches!(
            check_row("query", &[0.0, f64::INFINITY], 2),
            Err(DataError::NonFinite {
                what: "query",
                row: 0,
                column: 1,
                ..
            })
        ));
        assert!(matches!(
            check_row("query", &[0.0], 2),
            Err(DataError::WidthMismatch {
                expected: 2,
                found: 1,
                ..
            })
        ));
    }

    #[test]
    fn messages_count_rows_from_one() {
        let mut m = RowMatrix::zeros(3, 2);
        m.set(0, 1, f64::NAN);
        let first = check_matrix("inputs", &m).unwrap_err().to_string();
        assert!(
            first.starts_with("inputs row 1, column 1 is NaN"),
            "{first}"
        );
        m.set(0, 1, 0.0);
        m.set(2, 0, f64::INFINITY);
        let last = check_matrix("inputs", &m).unwrap_err().to_string();
        assert!(last.starts_with("inputs row 3, column 0 is inf"), "{last}");
        let query = check_row("query", &[f64::NAN], 1).unwrap_err().to_string();
        assert!(query.starts_with("query row 1, column 0"), "{query}");
    }
}
