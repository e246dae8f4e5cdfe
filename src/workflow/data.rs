//! Reading the rows a learner is trained or judged on: columns chosen by name,
//! an optional de-noising of the measured tip, and exact duplicates refused or
//! dropped.

use std::path::PathBuf;

use super::WorkflowError;
use crate::dataset::filter::{self, SavitzkyGolay};
use crate::dataset::io::read_csv_columns;
use crate::dataset::scaling::MAX_SCALABLE;
use crate::dataset::{
    DatasetError, count_conflicting_rows, find_duplicate_rows, unique_row_indices,
};
use crate::learn::model::{History, HistoryError};
use crate::matrix::RowMatrix;

/// Default input columns: the measured tip written by `collect`.
pub const DEFAULT_INPUTS: &str = "x_mm,y_mm,z_mm";
/// Default output columns: the two servo commands written by `collect`.
pub const DEFAULT_OUTPUTS: &str = "right,left";

/// The columns the de-noising filter reads: the measured tip it smooths and
/// the commands and insertion that split the file into sweeps.
const DENOISE_COLUMNS: [&str; 6] = ["x_mm", "y_mm", "z_mm", "right", "left", "insertion_mm"];

/// Which file and columns to read, and how to clean them; built by
/// [`DataConfig::new`], which checks the column lists.
#[derive(Debug, Clone)]
pub struct DataConfig {
    data: PathBuf,
    inputs: Vec<String>,
    outputs: Vec<String>,
    dedup: bool,
    denoise: bool,
    history: History,
    denoise_columns: Option<Vec<String>>,
    segment_column: Option<String>,
}

/// Inputs and outputs read from a CSV by column name.
#[derive(Debug, Clone)]
pub struct LoadedData {
    pub inputs: RowMatrix,
    pub outputs: RowMatrix,
    /// The input columns, then the history inputs' (`prev_right`, ...).
    pub input_columns: Vec<String>,
    pub output_columns: Vec<String>,
    /// The history inputs at the end of `inputs` (none: only the named inputs).
    pub history: History,
    /// Exact duplicate rows dropped by `dedup` (0 without it).
    pub dropped_duplicates: usize,
    /// Rows whose inputs repeat an earlier row's exactly with other outputs:
    /// the map is not a function there, and KNN with k = 1 answers with
    /// the earliest of them.
    pub conflicting_duplicates: usize,
}

/// The inputs and outputs side by side, one row per sample: the rows whose
/// exact repeats `dedup` drops or refuses.
pub(super) fn side_by_side(x: &RowMatrix, y: &RowMatrix) -> RowMatrix {
    let mut data = Vec::with_capacity(x.n_rows() * (x.n_cols() + y.n_cols()));
    for (a, b) in x.rows().zip(y.rows()) {
        data.extend_from_slice(a);
        data.extend_from_slice(b);
    }
    RowMatrix::from_vec(x.n_rows(), x.n_cols() + y.n_cols(), data)
        .expect("the joint width times the rows is the data's length")
}

/// Paired rows once exact duplicates are settled.
pub(super) struct Settled {
    pub inputs: RowMatrix,
    pub outputs: RowMatrix,
    pub dropped_duplicates: usize,
    pub conflicting_duplicates: usize,
}

/// `x` and `y` with the later exact repeats of a row of `joint` (their rows
/// side by side) dropped when `dedup` is set, and the conflicting duplicates
/// that remain counted. Without `dedup`, the first repeat is refused as its
/// `(earlier, later)` 0-based rows, which each caller names in its own terms
/// (a file's spreadsheet rows, or 1-based matrix rows).
pub(super) fn settle_duplicates(
    joint: &RowMatrix,
    mut x: RowMatrix,
    mut y: RowMatrix,
    dedup: bool,
) -> Result<Settled, (usize, usize)> {
    let mut dropped_duplicates = 0;
    if dedup {
        let keep = unique_row_indices(joint);
        if keep.len() < joint.n_rows() {
            dropped_duplicates = joint.n_rows() - keep.len();
            x = x.select_rows(&keep);
            y = y.select_rows(&keep);
        }
    } else if let Some(pair) = find_duplicate_rows(joint) {
        return Err(pair);
    }
    Ok(Settled {
        conflicting_duplicates: count_conflicting_rows(&x, &y),
        inputs: x,
        outputs: y,
        dropped_duplicates,
    })
}

/// The column whose order history inputs are derived from.
pub const TIME_COLUMN: &str = "t_s";

/// A history error on the rows of `path`, a row out of order told as the
/// spreadsheet counts it (the header is row 1); a CSV holds no non-finite
/// time, which reading refuses.
pub(super) fn history_error(path: &std::path::Path, e: HistoryError) -> WorkflowError {
    let file = path.display().to_string();
    match e {
        HistoryError::OutOfOrder {
            row,
            t_s,
            previous_t_s,
        } => WorkflowError::HistoryOrder {
            file,
            row: row + 1,
            t_s,
            previous_t_s,
        },
        // The file's rows as a spreadsheet counts them, header included.
        HistoryError::NonFiniteMotion { row, from } => WorkflowError::History {
            file,
            source: HistoryError::NonFiniteMotion {
                row: row + 1,
                from: from + 1,
            },
        },
        source => WorkflowError::History { file, source },
    }
}

fn check_names(names: &[String], what: &'static str) -> Result<(), WorkflowError> {
    if names.is_empty() || names.iter().any(|c| c.trim().is_empty()) {
        return Err(WorkflowError::EmptyColumnName { what });
    }
    for (i, c) in names.iter().enumerate() {
        if names[..i].contains(c) {
            return Err(WorkflowError::RepeatedColumn {
                what,
                column: c.clone(),
            });
        }
    }
    Ok(())
}

/// Values beyond [`MAX_SCALABLE`] would scale to infinity (the learner then
/// saw "inputs row 48, column 0 is inf"; a figure's axes broke): refused
/// here, by CSV row (`file_row` of the matrix row) and name.
pub fn check_scalable(
    m: &RowMatrix,
    columns: &[String],
    path: &std::path::Path,
    file_row: &dyn Fn(usize) -> usize,
) -> Result<(), WorkflowError> {
    for (i, r) in m.rows().enumerate() {
        if let Some(j) = r.iter().position(|v| v.abs() > MAX_SCALABLE) {
            return Err(WorkflowError::BeyondScaling {
                file: path.display().to_string(),
                row: file_row(i),
                column: columns[j].clone(),
                value: r[j],
            });
        }
    }
    Ok(())
}

impl DataConfig {
    /// Reads the columns `inputs` and `outputs` of the CSV file `data`: names
    /// that are not blank, none repeated, none both an input and an output.
    pub fn new(
        data: impl Into<PathBuf>,
        inputs: Vec<String>,
        outputs: Vec<String>,
    ) -> Result<Self, WorkflowError> {
        check_names(&inputs, "inputs")?;
        check_names(&outputs, "outputs")?;
        if let Some(c) = inputs.iter().find(|c| outputs.contains(c)) {
            return Err(WorkflowError::InputIsOutput { column: c.clone() });
        }
        Ok(Self {
            data: data.into(),
            inputs,
            outputs,
            dedup: false,
            denoise: false,
            history: History::none(),
            denoise_columns: None,
            segment_column: None,
        })
    }

    /// Drop exact duplicate rows instead of refusing the file.
    pub fn dedup(mut self, dedup: bool) -> Self {
        self.dedup = dedup;
        self
    }

    /// De-noise the measured tip first, as the paper preprocesses: a
    /// Savitzky-Golay filter (window 11, quadratic) within each sweep of a file
    /// written by `collect`.
    pub fn denoise(mut self, denoise: bool) -> Self {
        self.denoise = denoise;
        self
    }

    /// Append history inputs to the input columns, derived from row order
    /// ([`History::derive`]): the file needs a `t_s` column in time order,
    /// and the first row of each segment is dropped.
    pub fn history(mut self, history: History) -> Self {
        self.history = history;
        self
    }

    /// With [`denoise`](Self::denoise): smooth these columns of any
    /// time-ordered CSV instead of `collect`'s measured tip; without a
    /// [`segment_column`](Self::segment_column) the whole file is one run.
    pub fn denoise_columns(mut self, columns: Option<Vec<String>>) -> Self {
        self.denoise_columns = columns;
        self
    }

    /// With [`denoise`](Self::denoise): the column (any text, e.g. a sweep
    /// number or a pattern label) whose runs of equal values are smoothed
    /// apart, instead of `collect`'s sweeps.
    pub fn segment_column(mut self, column: Option<String>) -> Self {
        self.segment_column = column;
        self
    }

    /// The CSV file.
    pub fn data(&self) -> &std::path::Path {
        &self.data
    }

    /// The input column names.
    pub fn inputs(&self) -> &[String] {
        &self.inputs
    }

    /// The output column names.
    pub fn outputs(&self) -> &[String] {
        &self.outputs
    }

    /// Reads the named columns of the file (any other column may hold
    /// anything), and refuses exact duplicate rows unless `dedup` drops them.
    pub fn load(&self) -> Result<LoadedData, WorkflowError> {
        let path = &self.data;
        let mut all = self.inputs.clone();
        all.extend(self.outputs.iter().cloned());
        let with_history = !self.history.is_none();
        let mut wanted = all.clone();
        if with_history && !wanted.iter().any(|c| c == TIME_COLUMN) {
            wanted.push(TIME_COLUMN.to_string());
        }
        let read =
            if self.denoise && (self.denoise_columns.is_some() || self.segment_column.is_some()) {
                self.read_denoised(&wanted)
            } else {
                self.read_collected(&wanted)
            };
        let table = read.map_err(|e| match e {
            // A column only the history needs is missing: say why it is needed.
            WorkflowError::Dataset(e @ DatasetError::MissingColumn { .. })
                if with_history && !all.iter().any(|c| c == TIME_COLUMN)
                    && matches!(&e, DatasetError::MissingColumn { column, .. } if column == TIME_COLUMN) =>
            {
                WorkflowError::HistoryNeedsTime {
                    file: path.display().to_string(),
                    source: e,
                }
            }
            e => e,
        })?;
        let mut x = table.select(&self.inputs)?;
        let mut y = table.select(&self.outputs)?;
        // `kept[i]`: the file's data row (0-based) of matrix row i.
        let mut kept: Option<Vec<usize>> = None;
        let joint = if with_history {
            let t = table.column(TIME_COLUMN)?;
            let d = self
                .history
                .derive(&t, &x, &y)
                .map_err(|e| history_error(path, e))?;
            x = d.widen(&x);
            y = y.select_rows(&d.rows);
            let hist = self.history.columns(&self.inputs, &self.outputs);
            all = [&self.inputs[..], &hist, &self.outputs].concat();
            kept = Some(d.rows);
            side_by_side(&x, &y)
        } else {
            table.select(&all)?
        };
        let file_row = |i: usize| kept.as_ref().map_or(i, |k| k[i]) + 2;
        check_scalable(&joint, &all, path, &file_row)?;
        let settled = settle_duplicates(&joint, x, y, self.dedup).map_err(|(a, b)| {
            WorkflowError::DuplicateRow {
                file: path.display().to_string(),
                // Spreadsheet rows: the header is row 1.
                row: file_row(b),
                first: file_row(a),
                columns: all.join(","),
            }
        })?;
        Ok(LoadedData {
            inputs: settled.inputs,
            outputs: settled.outputs,
            input_columns: all[..all.len() - self.outputs.len()].to_vec(),
            output_columns: self.outputs.clone(),
            history: self.history,
            dropped_duplicates: settled.dropped_duplicates,
            conflicting_duplicates: settled.conflicting_duplicates,
        })
    }
}

impl DataConfig {
    /// The columns `all`, de-noised as `collect`'s files are when asked.
    fn read_collected(&self, all: &[String]) -> Result<crate::dataset::Table, WorkflowError> {
        let path = &self.data;
        let mut wanted = all.to_vec();
        if self.denoise {
            wanted.extend(
                DENOISE_COLUMNS
                    .iter()
                    .filter(|c| !all.iter().any(|a| a == *c))
                    .map(|c| c.to_string()),
            );
        }
        let denoise_err = |source| WorkflowError::Denoise {
            file: path.display().to_string(),
            source,
        };
        let mut table = read_csv_columns(path, &wanted).map_err(|e| match e {
            // A column only the filter needs is missing: say why it is needed.
            DatasetError::MissingColumn { ref column, .. } if !all.contains(column) => {
                denoise_err(e.into())
            }
            e => e.into(),
        })?;
        if self.denoise {
            table = filter::denoise(&table, &SavitzkyGolay::default()).map_err(denoise_err)?;
        }
        Ok(table)
    }

    /// The columns `all` of any time-ordered CSV, with the named
    /// `denoise_columns` (default `collect`'s tip) smoothed within the runs
    /// of `segment_column` (default: the whole file).
    fn read_denoised(&self, all: &[String]) -> Result<crate::dataset::Table, WorkflowError> {
        let path = &self.data;
        let columns = self.denoise_columns.clone().unwrap_or_else(|| {
            filter::MEASURED_COLUMNS
                .iter()
                .map(|c| c.to_string())
                .collect()
        });
        let mut wanted = all.to_vec();
        wanted.extend(columns.iter().filter(|c| !all.contains(c)).cloned());
        let (table, segments) = match &self.segment_column {
            Some(c) => {
                let (t, labels) = filter::read_with_labels(path, &wanted, c)?;
                (t, filter::Segments::Labels(labels))
            }
            None => (read_csv_columns(path, &wanted)?, filter::Segments::Whole),
        };
        let spec = filter::DenoiseSpec {
            columns,
            segments,
            filter: SavitzkyGolay::default(),
        };
        filter::denoise_with(&table, &spec).map_err(|source| WorkflowError::DenoiseColumns {
            file: path.display().to_string(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn column_lists_refuse_blanks_repeats_and_overlap() {
        let ok = DataConfig::new("d.csv", names(&["a", "b"]), names(&["c"]));
        assert!(ok.is_ok());
        let e = |i: &[&str], o: &[&str]| {
            DataConfig::new("d.csv", names(i), names(o))
                .unwrap_err()
                .to_string()
        };
        assert!(e(&["a", ""], &["c"]).contains("empty column name"));
        assert!(e(&["a", "a"], &["c"]).contains("names column 'a' twice"));
        assert!(e(&["a"], &["c", "a"]).contains("'a' is both an input and an output"));
    }
}
