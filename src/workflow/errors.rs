//! Why a workflow stopped. Messages name the configuration field the way the
//! command line spells it (the field, its setter and its flag share one name).

use crate::dataset::DatasetError;
use crate::dataset::filter::FilterError;
use crate::fsutil::{OutputIsInput, WriteError};
use crate::learn::model::ModelError;
use crate::report::svg::PlotError;

/// Errors of the train, select, evaluate and predict workflows.
#[derive(Debug, thiserror::Error)]
pub enum WorkflowError {
    /// A refusal of what the model file holds, told with the file's name.
    #[error("model file {file}")]
    OfModel {
        file: String,
        #[source]
        source: ModelError,
    },
    #[error(
        "--{what} has an empty column name: give names separated by commas, e.g. {}",
        super::DEFAULT_INPUTS
    )]
    EmptyColumnName { what: &'static str },
    #[error("--{what} names column '{column}' twice")]
    RepeatedColumn { what: &'static str, column: String },
    #[error("column '{column}' is both an input and an output")]
    InputIsOutput { column: String },
    #[error("--test-fraction {0} is outside [0, 0.9)")]
    TestFraction(f64),
    #[error(
        "--novelty-threshold {0}: expected a number in [0, 1], the calibrated novelty's scale (0.99: farther out than 99 % of the training points are from their neighbours)"
    )]
    NoveltyThreshold(f64),
    #[error("--repeats must be at least 1")]
    NoRepeats,
    #[error(
        "--seeding both scores each seeding in the search, and --components fixes the mixture: give --seeding plain or greedy with --components, or leave --components out"
    )]
    SeedingsWithoutSearch,
    #[error(
        "--folds {0}: give 2 to {max} folds for k-fold cross-validation, or 1 for one 10 % validation split",
        max = crate::learn::select::MAX_FOLDS
    )]
    Folds(usize),
    #[error("--folds {folds} is more than the {rows} rows searched on: each fold needs a row")]
    FoldsPastRows { folds: usize, rows: usize },
    /// Fewer rows than [`super::MIN_FIT_ROWS`] are left once the test rows
    /// are held out.
    #[error(
        "{file}: {}{}: a fit needs at least {}; give more rows{}",
        count(*rows, "row"),
        held_out(*test_rows, *test_fraction, *left),
        super::MIN_FIT_ROWS,
        if *test_rows > 0 { " or a smaller --test-fraction" } else { "" }
    )]
    TooFewToFit {
        file: String,
        rows: usize,
        test_rows: usize,
        test_fraction: f64,
        left: usize,
    },
    /// A fold of the hyperparameter search would fit on fewer than
    /// [`super::MIN_FIT_ROWS`] rows.
    #[error(
        "{file}: the search's validation split of the {} left to fit leaves {} to fit in its smallest fold, and a fit needs at least {}; give more rows, or fix --k, --components or --hidden to train without a search",
        count(*rows, "row"),
        count(*smallest, "row"),
        super::MIN_FIT_ROWS
    )]
    TooFewToSearch {
        file: String,
        rows: usize,
        smallest: usize,
    },
    #[error("--time-budget-s {0}: give a finite number of seconds above 0")]
    TimeBudget(f64),
    #[error(
        "--denoise needs the columns `collect` writes (x_mm, y_mm, z_mm, right, left, insertion_mm)"
    )]
    /// `file` is named by the source, which says what is missing in it.
    Denoise {
        file: String,
        #[source]
        source: FilterError,
    },
    #[error("cannot de-noise {file}")]
    DenoiseColumns {
        file: String,
        #[source]
        source: FilterError,
    },
    /// `row` and `first` are spreadsheet rows (the header is row 1).
    #[error(
        "{file}: row {row} repeats row {first} exactly in columns {columns}: a sample logged twice biases the fit; remove it or pass --dedup"
    )]
    DuplicateRow {
        file: String,
        row: usize,
        first: usize,
        columns: String,
    },
    /// A fit of the hyperparameter search failed: the rows it counts are
    /// a validation fold's, which this layer says.
    #[error(
        "{file}: the search over {rows} rows ({smallest} to fit in its smallest validation fold)"
    )]
    Search {
        file: String,
        rows: usize,
        smallest: usize,
        #[source]
        source: ModelError,
    },
    /// The model's error says what failed ("cannot fit knn", a constant
    /// column, ...); this layer adds the file.
    #[error("{file}")]
    Fit {
        kind: &'static str,
        file: String,
        #[source]
        source: ModelError,
    },
    /// `row` is the spreadsheet row (the header is row 1).
    #[error(
        "{file}: row {row}, column '{column}' is {value:e}: beyond +-{:e}, where scaling to [-1, 1] overflows",
        crate::dataset::scaling::MAX_SCALABLE
    )]
    BeyondScaling {
        file: String,
        row: usize,
        column: String,
        value: f64,
    },
    /// `row` is the spreadsheet row (the header is row 1).
    #[error(
        "{file}: row {row}, column '{column}' is {value:e}: {scaled:.1e} half-ranges of the model's training outputs from their centre, beyond {:.0e}, where the error metrics overflow",
        crate::learn::model::FAR_LIMIT
    )]
    FarTruth {
        file: String,
        row: usize,
        column: String,
        value: f64,
        scaled: f64,
    },
    #[error(
        "the {metric} of '{column}' is {value}: the prediction errors overflow; the data lies too far from the model's training range"
    )]
    NonFiniteMetric {
        column: String,
        metric: &'static str,
        value: f64,
    },
    /// `row` is the spreadsheet row (the header is row 1).
    #[error("{file}: row {row}")]
    Predict {
        file: String,
        row: usize,
        #[source]
        source: ModelError,
    },
    /// `row` is the spreadsheet row (the header is row 1).
    #[error(
        "{file}: row {row}, column 't_s' is {t_s}, not after the previous row's {previous_t_s}: history inputs need the rows in time order"
    )]
    HistoryOrder {
        file: String,
        row: usize,
        t_s: f64,
        previous_t_s: f64,
    },
    #[error("{file}: cannot derive the history inputs")]
    History {
        file: String,
        #[source]
        source: crate::learn::model::HistoryError,
    },
    #[error(
        "{file}: history inputs are derived from row order in time, which needs a 't_s' column"
    )]
    HistoryNeedsTime {
        file: String,
        #[source]
        source: DatasetError,
    },
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error(transparent)]
    OutputIsInput(#[from] OutputIsInput),
}

/// `n` and `noun`, plural unless `n` is 1.
fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// What the test split took and left, when it took any.
fn held_out(test_rows: usize, test_fraction: f64, left: usize) -> String {
    if test_rows == 0 {
        String::new()
    } else {
        format!(
            ", {test_rows} held out as test rows (--test-fraction {test_fraction}): {left} left to fit"
        )
    }
}
