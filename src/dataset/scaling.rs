//! Min-max normalisation to [-1, 1], as the paper preprocesses its data.
//! The scaler is fitted on training rows only and stored in every model file.

use serde::{Deserialize, Serialize};

use crate::matrix::RowMatrix;

/// The largest magnitude scaling represents: for values within it,
/// `x - min`, `2 (x - min)` and `max - min` are all finite, so every value of
/// a column scales to a number. A quarter of `f64::MAX`.
pub const MAX_SCALABLE: f64 = f64::MAX / 4.0;

/// A column with no spread cannot be normalised.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScalingError {
    #[error(
        "column {column} {} over the training rows: it carries no information; drop it or collect data that varies it",
        spread(*value, *span)
    )]
    ConstantColumn {
        column: usize,
        value: f64,
        span: f64,
    },
    #[error("cannot fit a scaler on zero rows")]
    NoRows,
}

/// How a column too narrow to scale is told: constant, or varying by less
/// than [`CONSTANT_TOLERANCE`] of its size (a column at an offset of 1e14
/// that varies by 40 was called constant).
pub fn spread(value: f64, span: f64) -> String {
    if span == 0.0 {
        format!("is constant ({value})")
    } else {
        format!(
            "varies by only {span:e} at {value:e}, less than {CONSTANT_TOLERANCE:e} of its size (the last bits of a constant); subtract the offset first if the variation is real"
        )
    }
}

/// The relative spread below which a column counts as constant: one that
/// varies only in its last bits carries rounding, not information.
pub const CONSTANT_TOLERANCE: f64 = 1e-12;

/// Maps each column affinely so that the training minimum goes to -1 and the
/// training maximum to +1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MinMaxScaler {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

impl MinMaxScaler {
    /// Fits on the rows of `data` (`n x d`).
    ///
    /// ```
    /// use tendon_ik::dataset::scaling::MinMaxScaler;
    /// use tendon_ik::matrix::RowMatrix;
    /// let m = RowMatrix::from_vec(3, 1, vec![2.0, 4.0, 6.0]).unwrap();
    /// let s = MinMaxScaler::fit(&m).unwrap();
    /// let mut out = [0.0];
    /// s.transform_into(&[4.0], &mut out);
    /// assert_eq!(out, [0.0]);
    /// s.inverse_into(&[1.0], &mut out);
    /// assert_eq!(out, [6.0]);
    /// ```
    pub fn fit(data: &RowMatrix) -> Result<Self, ScalingError> {
        if data.is_empty() {
            return Err(ScalingError::NoRows);
        }
        let d = data.n_cols();
        let mut min = vec![f64::INFINITY; d];
        let mut max = vec![f64::NEG_INFINITY; d];
        for r in data.rows() {
            for j in 0..d {
                min[j] = min[j].min(r[j]);
                max[j] = max[j].max(r[j]);
            }
        }
        for j in 0..d {
            let span = max[j] - min[j];
            if span <= CONSTANT_TOLERANCE * max[j].abs().max(min[j].abs()).max(1e-300) {
                return Err(ScalingError::ConstantColumn {
                    column: j,
                    value: min[j],
                    span,
                });
            }
        }
        Ok(Self { min, max })
    }

    pub fn dim(&self) -> usize {
        self.min.len()
    }

    /// Raw to [-1, 1]. Allocation-free; `x` and `out` have length `dim()`.
    #[inline]
    pub fn transform_into(&self, x: &[f64], out: &mut [f64]) {
        for j in 0..self.min.len() {
            out[j] = 2.0 * (x[j] - self.min[j]) / (self.max[j] - self.min[j]) - 1.0;
        }
    }

    /// [-1, 1] back to raw units.
    #[inline]
    pub fn inverse_into(&self, z: &[f64], out: &mut [f64]) {
        for j in 0..self.min.len() {
            out[j] = self.min[j] + (z[j] + 1.0) * 0.5 * (self.max[j] - self.min[j]);
        }
    }

    /// Half the range of column `j`: one normalised unit in raw units.
    pub fn half_range(&self, j: usize) -> f64 {
        0.5 * (self.max[j] - self.min[j])
    }

    /// Transforms every row of `data`.
    pub fn transform(&self, data: &RowMatrix) -> RowMatrix {
        let mut out = RowMatrix::zeros(data.n_rows(), data.n_cols());
        for (x, o) in data.rows().zip(out.rows_mut()) {
            self.transform_into(x, o);
        }
        out
    }

    /// Inverse-transforms every row of `data`.
    pub fn inverse(&self, data: &RowMatrix) -> RowMatrix {
        let mut out = RowMatrix::zeros(data.n_rows(), data.n_cols());
        for (x, o) in data.rows().zip(out.rows_mut()) {
            self.inverse_into(x, o);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn training_extremes_map_to_plus_minus_one() {
        let m = RowMatrix::from_vec(3, 2, vec![0., 10., 5., -10., 10., 0.]).unwrap();
        let s = MinMaxScaler::fit(&m).unwrap();
        let t = s.transform(&m);
        assert_eq!(t.column(0), vec![-1.0, 0.0, 1.0]);
        assert_eq!(t.column(1), vec![1.0, -1.0, 0.0]);
    }

    #[test]
    fn constant_column_is_refused_by_index() {
        let m = RowMatrix::from_vec(2, 2, vec![1., 3., 2., 3.]).unwrap();
        assert_eq!(
            MinMaxScaler::fit(&m),
            Err(ScalingError::ConstantColumn {
                column: 1,
                value: 3.0,
                span: 0.0
            })
        );
        // Varying by 40 at 1e14 was "constant (99999999999980)".
        let m = RowMatrix::from_vec(2, 1, vec![1e14, 1e14 + 40.0]).unwrap();
        let e = MinMaxScaler::fit(&m).unwrap_err().to_string();
        assert!(
            e.starts_with("column 0 varies by only 4e1 at 1e14, less than 1e-12 of its size"),
            "{e}"
        );
        assert!(!e.contains("is constant"), "{e}");
    }

    proptest! {
        #[test]
        fn inverse_undoes_transform(a in -1e3f64..1e3, b in 1e-3f64..1e3, x in -1e4f64..1e4) {
            let m = RowMatrix::from_vec(2, 1, vec![a, a + b]).unwrap();
            let s = MinMaxScaler::fit(&m).unwrap();
            let mut z = [0.0];
            let mut back = [0.0];
            s.transform_into(&[x], &mut z);
            s.inverse_into(&z, &mut back);
            prop_assert!((back[0] - x).abs() <= 1e-9 * (1.0 + x.abs()));
        }
    }
}
