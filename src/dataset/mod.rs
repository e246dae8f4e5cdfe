//! Tabular data with named columns: reading and writing CSV, the train/test split,
//! min-max scaling to [-1, 1] and the de-noising filter of the paper's preprocessing.

pub mod collect;
pub mod filter;
pub mod io;
pub mod json;
pub mod protocol;
pub mod scaling;
pub mod split;
pub mod toml_text;

use crate::matrix::RowMatrix;

/// Errors about data files and columns; every variant names where the problem
/// is. Rows are counted as a spreadsheet counts them: the header is row 1, the
/// first data row is row 2.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    #[error("cannot read {file}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: cannot be read as CSV")]
    Csv {
        file: String,
        #[source]
        source: csv::Error,
    },
    #[error("{file}: header field {position} is not valid UTF-8 text")]
    HeaderNotUtf8 { file: String, position: usize },
    #[error("{file}: row {row}, column '{column}': expected a finite number, found '{value}'")]
    BadValue {
        file: String,
        row: usize,
        column: String,
        value: String,
    },
    #[error("{file}: row {row} has {found} fields, the header has {expected}")]
    RaggedRow {
        file: String,
        row: usize,
        expected: usize,
        found: usize,
    },
    #[error("{file}: no column named '{column}' (columns are: {available})")]
    MissingColumn {
        file: String,
        column: String,
        available: String,
    },
    #[error("{file}: column '{column}' appears twice in the header")]
    DuplicateColumn { file: String, column: String },
    #[error("{file}: the file is empty: expected a header row naming its columns")]
    EmptyFile { file: String },
    #[error("{file}: has a header but no data rows")]
    Empty { file: String },
    #[error(
        "{file}: row {row} is blank: a blank row inside the data would shift the numbers of the rows after it; remove it"
    )]
    BlankRow { file: String, row: usize },
    #[error(transparent)]
    Write(#[from] crate::fsutil::WriteError),
}

/// A table of finite numbers with a header: what `collect` writes and every
/// learner reads. `source` names the file it came from, for error messages.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub columns: Vec<String>,
    pub data: RowMatrix,
    pub source: String,
}

impl Table {
    /// A table from column names and row-major data; the shapes must agree.
    pub fn new(columns: Vec<String>, data: RowMatrix, source: impl Into<String>) -> Self {
        assert_eq!(
            columns.len(),
            data.n_cols(),
            "Table::new: {} names for {} columns",
            columns.len(),
            data.n_cols()
        );
        Self {
            columns,
            data,
            source: source.into(),
        }
    }

    pub fn n_rows(&self) -> usize {
        self.data.n_rows()
    }

    /// Index of the column called `name`.
    pub fn column_index(&self, name: &str) -> Result<usize, DatasetError> {
        self.columns
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| DatasetError::MissingColumn {
                file: self.source.clone(),
                column: name.to_string(),
                available: self.columns.join(", "),
            })
    }

    /// The named columns, in the order given, as an `n_rows x names.len()` matrix.
    pub fn select<S: AsRef<str>>(&self, names: &[S]) -> Result<RowMatrix, DatasetError> {
        let idx = names
            .iter()
            .map(|n| self.column_index(n.as_ref()))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(self.data.select_cols(&idx))
    }

    /// One column copied out.
    pub fn column(&self, name: &str) -> Result<Vec<f64>, DatasetError> {
        Ok(self.data.column(self.column_index(name)?))
    }
}

/// The first pair of identical rows `(earlier, later)`, 0-based, if any.
/// Bit-exact comparison: repeated rows in a recording are a logging glitch
/// (a sample written twice), not two measurements.
pub fn find_duplicate_rows(m: &RowMatrix) -> Option<(usize, usize)> {
    let mut seen = std::collections::HashMap::with_capacity(m.n_rows());
    for (i, r) in m.rows().enumerate() {
        let key: Vec<u64> = r.iter().map(|v| v.to_bits()).collect();
        if let Some(&first) = seen.get(&key) {
            return Some((first, i));
        }
        seen.insert(key, i);
    }
    None
}

/// The indices of the rows of `m` kept when later exact duplicates are dropped.
pub fn unique_row_indices(m: &RowMatrix) -> Vec<usize> {
    let mut seen = std::collections::HashSet::with_capacity(m.n_rows());
    m.rows()
        .enumerate()
        .filter(|(_, r)| seen.insert(r.iter().map(|v| v.to_bits()).collect::<Vec<u64>>()))
        .map(|(i, _)| i)
        .collect()
}

/// Rows of `x` that repeat an earlier row of `x` exactly while their row of
/// `y` differs from that earlier row's: where the inputs-to-outputs map is
/// not a function. Bit-exact, as [`find_duplicate_rows`] is.
pub fn count_conflicting_rows(x: &RowMatrix, y: &RowMatrix) -> usize {
    use std::collections::hash_map::Entry;
    let bits = |r: &[f64]| r.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    let mut first = std::collections::HashMap::with_capacity(x.n_rows());
    let mut n = 0;
    for (a, b) in x.rows().zip(y.rows()) {
        let out = bits(b);
        match first.entry(bits(a)) {
            Entry::Occupied(e) => n += usize::from(*e.get() != out),
            Entry::Vacant(e) => {
                e.insert(out);
            }
        }
    }
    n
}

/// Finite floats of every exponent and sign: a few edge values, then
/// `n` arbitrary bit patterns (seeded), for the writers' round-trip tests.
#[cfg(test)]
pub(crate) fn arbitrary_finite_floats(n: usize, seed: u64) -> Vec<f64> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut values = vec![f64::MIN_POSITIVE, 5e-324, f64::MAX, 1e-7, 1e21, 0.032515];
    values.extend(
        (0..n)
            .map(|_| f64::from_bits(rng.random::<u64>()))
            .filter(|v| v.is_finite()),
    );
    values
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conflicts_are_repeats_of_the_first_inputs_with_other_outputs() {
        // Rows 0, 2, 3 and 4 share inputs; row 2 repeats row 0's outputs, rows
        // 3 and 4 do not (4 equals 3 but not the first, 0). Row 1 is alone.
        let x = RowMatrix::from_vec(5, 2, vec![1., 2., 3., 4., 1., 2., 1., 2., 1., 2.]).unwrap();
        let y = RowMatrix::from_vec(5, 1, vec![7., 8., 7., 9., 9.]).unwrap();
        assert_eq!(count_conflicting_rows(&x, &y), 2);
        // -0.0 and 0.0 differ bit for bit, as duplicates are found.
        let z = RowMatrix::from_vec(2, 1, vec![0.0, 0.0]).unwrap();
        let w = RowMatrix::from_vec(2, 1, vec![0.0, -0.0]).unwrap();
        assert_eq!(count_conflicting_rows(&z, &w), 1);
        assert_eq!(count_conflicting_rows(&w, &z), 0);
    }

    #[test]
    fn duplicates_are_found_and_dropped() {
        let m = RowMatrix::from_vec(4, 2, vec![1., 2., 3., 4., 1., 2., 1., 2.5]).unwrap();
        assert_eq!(find_duplicate_rows(&m), Some((0, 2)));
        assert_eq!(unique_row_indices(&m), vec![0, 1, 3]);
        let u = m.select_rows(&unique_row_indices(&m));
        assert_eq!(find_duplicate_rows(&u), None);
    }
}
