//! The checks every learner runs on the rows it is given, in one place, with
//! one set of messages naming what, where and what was expected.

use crate::matrix::RowMatrix;

/// Training or query rows that no learner can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DataError {
    #[error("inputs have {inputs} rows but outputs have {outputs}: they must pair row by row")]
    RowMismatch { inputs: usize, outputs: usize },
    #[error("{what} have zero columns: give at least one column")]
    NoColumns { what: &'static str },
    #[error("{what} row {row}, column {column} is {value}: every value must be finite")]
    NonFinite {
        what: &'static str,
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

/// `m` has at least one column and only finite values (0-based row and column).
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
    }
}
