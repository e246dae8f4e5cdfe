//! A dense row-major `f64` matrix: the one shape every learner consumes.
//!
//! Rows are samples and columns are features, the convention of scikit-learn's `X`.
//! Heavy linear algebra (least squares, Cholesky) converts to `nalgebra`
//! at the call site; this type only owns and slices the data.
//!
//! Clones share the values and copy them on the first write (copy on write),
//! so a fitted model that keeps its training inputs (the ELM does, for its
//! novelty index and its model file) costs no copy of them: a private copy
//! in fresh pages would cost a fit its page faults.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

/// Error raised when the data length does not match the stated shape.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("matrix of {n_rows} x {n_cols} needs {} values, got {len}", needed(*n_rows, *n_cols))]
pub struct ShapeError {
    pub n_rows: usize,
    pub n_cols: usize,
    pub len: usize,
}

/// `n_rows * n_cols` for the message: a shape read from a file may overflow it.
fn needed(n_rows: usize, n_cols: usize) -> String {
    n_rows
        .checked_mul(n_cols)
        .map_or_else(|| "more than 2^64".to_string(), |n| n.to_string())
}

/// `n_rows x n_cols` values stored row after row, shared between clones
/// until one of them is written (see the module documentation).
///
/// ```
/// use tendon_ik::matrix::RowMatrix;
/// let a = RowMatrix::from_vec(1, 2, vec![1., 2.]).unwrap();
/// let mut b = a.clone();
/// assert_eq!(a.as_slice().as_ptr(), b.as_slice().as_ptr());
/// b.set(0, 0, 5.0);
/// assert_eq!((a.get(0, 0), b.get(0, 0)), (1.0, 5.0));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "StoredMatrix")]
pub struct RowMatrix {
    n_rows: usize,
    n_cols: usize,
    data: Arc<Vec<f64>>,
}

/// A [`RowMatrix`] as a model file holds it, checked by
/// [`RowMatrix::from_vec`] on the way in: a file whose shape and values
/// disagree would otherwise index past the values at the first query.
#[derive(Deserialize)]
struct StoredMatrix {
    n_rows: usize,
    n_cols: usize,
    data: Vec<f64>,
}

impl TryFrom<StoredMatrix> for RowMatrix {
    type Error = ShapeError;

    fn try_from(m: StoredMatrix) -> Result<Self, ShapeError> {
        Self::from_vec(m.n_rows, m.n_cols, m.data)
    }
}

impl RowMatrix {
    /// Wraps `data` (length `n_rows * n_cols`, row-major).
    ///
    /// ```
    /// use tendon_ik::matrix::RowMatrix;
    /// let m = RowMatrix::from_vec(2, 3, vec![1., 2., 3., 4., 5., 6.]).unwrap();
    /// assert_eq!(m.row(1), &[4., 5., 6.]);
    /// assert_eq!(m.get(0, 2), 3.0);
    /// assert!(RowMatrix::from_vec(2, 2, vec![1.0]).is_err());
    /// ```
    pub fn from_vec(n_rows: usize, n_cols: usize, data: Vec<f64>) -> Result<Self, ShapeError> {
        if n_rows.checked_mul(n_cols) != Some(data.len()) {
            return Err(ShapeError {
                n_rows,
                n_cols,
                len: data.len(),
            });
        }
        Ok(Self {
            n_rows,
            n_cols,
            data: Arc::new(data),
        })
    }

    /// An all-zero `n_rows x n_cols` matrix.
    pub fn zeros(n_rows: usize, n_cols: usize) -> Self {
        Self {
            n_rows,
            n_cols,
            data: Arc::new(vec![0.0; n_rows * n_cols]),
        }
    }

    /// Builds a matrix from equally long rows; `n_cols` is needed for the empty case.
    pub fn from_rows<R: AsRef<[f64]>>(n_cols: usize, rows: &[R]) -> Result<Self, ShapeError> {
        let mut data = Vec::with_capacity(rows.len() * n_cols);
        for r in rows {
            let r = r.as_ref();
            if r.len() != n_cols {
                return Err(ShapeError {
                    n_rows: rows.len(),
                    n_cols,
                    len: r.len(),
                });
            }
            data.extend_from_slice(r);
        }
        Ok(Self {
            n_rows: rows.len(),
            n_cols,
            data: Arc::new(data),
        })
    }

    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    pub fn is_empty(&self) -> bool {
        self.n_rows == 0
    }

    /// Row `i` as a slice of length `n_cols`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.n_cols..(i + 1) * self.n_cols]
    }

    /// Row `i` for writing (copies the values first if a clone shares them).
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        let n = self.n_cols;
        &mut self.as_mut_slice()[i * n..(i + 1) * n]
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.n_cols + j]
    }

    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        let n = self.n_cols;
        self.as_mut_slice()[i * n + j] = v;
    }

    /// Iterates over the rows in order.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        // chunks_exact on an empty slice with n_cols = 0 would panic; guard it.
        let n = self.n_cols.max(1);
        self.data.chunks_exact(n).take(self.n_rows)
    }

    /// Iterates over the rows for writing (copies the values first if a clone
    /// shares them, once, where [`row_mut`](Self::row_mut) checks per row).
    pub fn rows_mut(&mut self) -> impl ExactSizeIterator<Item = &mut [f64]> + '_ {
        let (n, rows) = (self.n_cols.max(1), self.n_rows);
        self.as_mut_slice().chunks_exact_mut(n).take(rows)
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The values for writing (copies them first if a clone shares them).
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        Arc::make_mut(&mut self.data).as_mut_slice()
    }

    /// The values, without a copy unless a clone shares them.
    pub fn into_vec(self) -> Vec<f64> {
        Arc::unwrap_or_clone(self.data)
    }

    /// Column `j` copied out.
    pub fn column(&self, j: usize) -> Vec<f64> {
        self.rows().map(|r| r[j]).collect()
    }

    /// The rows at `indices`, in that order.
    pub fn select_rows(&self, indices: &[usize]) -> Self {
        let mut data = Vec::with_capacity(indices.len() * self.n_cols);
        for &i in indices {
            data.extend_from_slice(self.row(i));
        }
        Self {
            n_rows: indices.len(),
            n_cols: self.n_cols,
            data: Arc::new(data),
        }
    }

    /// The columns at `indices`, in that order.
    pub fn select_cols(&self, indices: &[usize]) -> Self {
        let mut data = Vec::with_capacity(indices.len() * self.n_rows);
        for r in self.rows() {
            data.extend(indices.iter().map(|&j| r[j]));
        }
        Self {
            n_rows: self.n_rows,
            n_cols: indices.len(),
            data: Arc::new(data),
        }
    }

    /// The first non-finite entry as `(row, col)`, if any.
    pub fn first_non_finite(&self) -> Option<(usize, usize)> {
        let mut block = None;
        find_non_finite_block(&self.data, &mut block);
        let start = block? * FINITE_BLOCK;
        let pos = start + self.data[start..].iter().position(|v| !v.is_finite())?;
        Some((pos / self.n_cols.max(1), pos % self.n_cols.max(1)))
    }
}

/// Values [`RowMatrix::first_non_finite`] tests at a time.
const FINITE_BLOCK: usize = 64;

/// The index of the first block of [`FINITE_BLOCK`] values of `data` that
/// holds a non-finite one. A branch-free test per block vectorises (a plain
/// `position` does not, which a fit would notice), compiled for the CPU's
/// vector width; only a failing block is searched value by value.
fn find_non_finite_block(data: &[f64], out: &mut Option<usize>) {
    crate::simd::dispatch!(first_non_finite_block, data: &[f64], out: &mut Option<usize>);
}

#[inline(always)]
fn first_non_finite_block(data: &[f64], out: &mut Option<usize>) {
    let all_finite = |c: &[f64]| c.iter().fold(true, |ok, v| ok & v.is_finite());
    *out = data.chunks(FINITE_BLOCK).position(|c| !all_finite(c));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_rows_and_cols_pick_the_named_entries() {
        let m = RowMatrix::from_vec(3, 2, vec![1., 2., 3., 4., 5., 6.]).unwrap();
        let r = m.select_rows(&[2, 0]);
        assert_eq!(r.as_slice(), &[5., 6., 1., 2.]);
        let c = m.select_cols(&[1]);
        assert_eq!(c.as_slice(), &[2., 4., 6.]);
        assert_eq!(m.column(0), vec![1., 3., 5.]);
    }

    #[test]
    fn first_non_finite_reports_row_and_column() {
        let m = RowMatrix::from_vec(2, 3, vec![0., 0., 0., 0., f64::NAN, 0.]).unwrap();
        assert_eq!(m.first_non_finite(), Some((1, 1)));
        assert_eq!(RowMatrix::zeros(2, 2).first_non_finite(), None);
        // Past the first block of 64 values, and the first of two.
        let mut big = RowMatrix::zeros(50, 3);
        big.set(43, 1, f64::NEG_INFINITY);
        big.set(47, 0, f64::NAN);
        assert_eq!(big.first_non_finite(), Some((43, 1)));
        assert_eq!(RowMatrix::zeros(50, 3).first_non_finite(), None);
    }

    #[test]
    fn a_stored_matrix_whose_shape_and_values_disagree_is_refused() {
        let m = RowMatrix::from_vec(2, 3, vec![1., 2., 3., 4., 5., 6.]).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<RowMatrix>(&json).unwrap(), m);
        let short = r#"{"n_rows":600,"n_cols":3,"data":[1.0,2.0]}"#;
        let e = serde_json::from_str::<RowMatrix>(short).unwrap_err();
        assert!(
            e.to_string().contains("600 x 3 needs 1800 values, got 2"),
            "{e}"
        );
        let huge = format!(r#"{{"n_rows":{},"n_cols":3,"data":[]}}"#, usize::MAX);
        let e = serde_json::from_str::<RowMatrix>(&huge).unwrap_err();
        assert!(e.to_string().contains("needs more than 2^64 values"), "{e}");
    }

    #[test]
    fn from_rows_rejects_ragged_input() {
        assert!(RowMatrix::from_rows(2, &[vec![1.0, 2.0], vec![3.0]]).is_err());
        let m = RowMatrix::from_rows(2, &[[1.0, 2.0], [3.0, 4.0]]).unwrap();
        assert_eq!(m.rows().count(), 2);
    }
}
