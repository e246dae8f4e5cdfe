//! `select`: search a learner's hyperparameter exactly as `train` does
//! (the same held-out test rows, validation split or folds, and seeds) and
//! draw the selection curve.

use std::path::PathBuf;

use serde::Serialize;

use super::{DataConfig, LoadedData, Progress, WorkflowError};
use crate::dataset::split::{Split, train_test_split};
use crate::fsutil::write_atomic;
use crate::learn::elm::RidgeCriterion;
use crate::learn::gmr::Seeding;
use crate::learn::lwr::LwrParams;
use crate::learn::model::ModelError;
use crate::learn::select::{
    DEFAULT_FOLDS, DEFAULT_REPEATS, DEFAULT_TIME_BUDGET_S, MAX_FOLDS, MAX_REPEATS, ModelKind,
    Score, Search, SearchProgress, Sweep, Validation, ValidationSplit, search,
};
use crate::report::selection::selection_svg;

/// How `train` and `select` search, shared so that both choose alike.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchOptions {
    range: Option<Vec<usize>>,
    repeats: usize,
    /// `None`: [`DEFAULT_FOLDS`], or one per row for fewer rows.
    folds: Option<usize>,
    time_budget_s: f64,
    linear: bool,
    validation: Validation,
    ridge_criterion: RidgeCriterion,
    score: Score,
    seedings: Vec<Seeding>,
}

impl Default for SearchOptions {
    /// The default grid, grown while the choice is near its top
    /// ([`ModelKind::default_range`]), [`DEFAULT_REPEATS`] seeds per ELM
    /// size, [`DEFAULT_FOLDS`]-fold cross-validation over contiguous blocks
    /// of rows ([`Validation::Blocked`]), [`DEFAULT_TIME_BUDGET_S`], the
    /// ELM's ridge by GCV.
    fn default() -> Self {
        Self {
            range: None,
            repeats: DEFAULT_REPEATS,
            folds: None,
            time_budget_s: DEFAULT_TIME_BUDGET_S,
            linear: false,
            validation: Validation::Blocked,
            ridge_criterion: RidgeCriterion::Gcv,
            score: Score::Outputs,
            seedings: Vec::new(),
        }
    }
}

impl SearchOptions {
    /// Exactly these values (at least one), not grown.
    pub fn range(mut self, values: Vec<usize>) -> Result<Self, WorkflowError> {
        if values.is_empty() {
            return Err(ModelError::EmptySweep.into());
        }
        self.range = Some(values);
        Ok(self)
    }

    /// ELM: seeds per hidden size, for the mean and spread of the accuracy
    /// (1 to [`MAX_REPEATS`]).
    pub fn repeats(mut self, repeats: usize) -> Result<Self, WorkflowError> {
        if repeats == 0 {
            return Err(WorkflowError::NoRepeats);
        }
        if repeats > MAX_REPEATS {
            return Err(ModelError::TooManyRepeats(repeats).into());
        }
        self.repeats = repeats;
        Ok(self)
    }

    /// k-fold cross-validation with `folds` folds (2 to [`MAX_FOLDS`]); 1
    /// validates on one split of about 10 % of the rows.
    pub fn folds(mut self, folds: usize) -> Result<Self, WorkflowError> {
        if folds == 0 || folds > MAX_FOLDS {
            return Err(WorkflowError::Folds(folds));
        }
        self.folds = Some(folds);
        Ok(self)
    }

    /// Stop growing the range after this many seconds (finite, > 0).
    pub fn time_budget_s(mut self, seconds: f64) -> Result<Self, WorkflowError> {
        if !(seconds.is_finite() && seconds > 0.0) {
            return Err(WorkflowError::TimeBudget(seconds));
        }
        self.time_budget_s = seconds;
        Ok(self)
    }

    /// ELM: give every candidate a linear part (the inputs as columns of H).
    pub fn linear(mut self, linear: bool) -> Self {
        self.linear = linear;
        self
    }

    /// Whether the ELM gets a linear part.
    pub fn linear_part(&self) -> bool {
        self.linear
    }

    /// How the validation rows (or folds) are drawn from the searched rows:
    /// contiguous blocks (the default, for time-ordered recordings) or
    /// shuffled rows.
    pub fn validation(mut self, validation: Validation) -> Self {
        self.validation = validation;
        self
    }

    /// ELM: how each candidate's ridge penalty is chosen on its fitting
    /// rows, generalised cross-validation (the default) or the exact
    /// leave-one-out error (PRESS). Read back as
    /// [`Search::ridge_criterion`] and reported as the sweep's `ridge_criterion`.
    pub fn ridge_criterion(mut self, criterion: RidgeCriterion) -> Self {
        self.ridge_criterion = criterion;
        self
    }

    /// What each candidate is scored by on its validation rows: its
    /// outputs (the default), or, for an inverse map, the tip its predicted
    /// commands reach through a forward model fitted on the same fold's
    /// fitting rows ([`Score::Tip`]; see docs/SELECTION.md).
    pub fn score(mut self, score: Score) -> Self {
        self.score = score;
        self
    }

    /// GMR: the k-means++ seedings ([`Seeding`]) to fit: one fixes it (for a
    /// given component count too), both have the search score each with
    /// every regularisation and keep the best pair; none (the default)
    /// keeps the mixture's default, the plain seeding. Each seeding is a
    /// full set of the search's fits.
    pub fn seedings(mut self, seedings: Vec<Seeding>) -> Self {
        self.seedings = seedings;
        self
    }

    /// The GMR seedings given ([`seedings`](Self::seedings)).
    pub fn seedings_given(&self) -> &[Seeding] {
        &self.seedings
    }

    /// ELM: the seeds each hidden size is scored with.
    pub fn repeats_per_value(&self) -> usize {
        self.repeats
    }

    /// The values given to search, if any (else the learner's default grid).
    pub fn range_values(&self) -> Option<&[usize]> {
        self.range.as_deref()
    }

    /// The learner-level search for `kind` from `seed`, LWR's candidates
    /// built on `lwr` (its kernel, ridge and degree).
    pub fn search(&self, kind: ModelKind, seed: u64, lwr: LwrParams) -> Search {
        let mut s = Search::wide(kind, seed);
        if let Some(values) = &self.range {
            s.values = values.clone();
            s.grow = false;
        }
        s.repeats = self.repeats;
        s.time_budget_s = self.time_budget_s;
        s.linear = self.linear;
        s.ridge_criterion = Some(self.ridge_criterion);
        s.lwr = lwr;
        s.validation = self.validation;
        s.score = self.score;
        if kind == ModelKind::Gmr {
            s.seedings = self.seedings.clone();
        }
        s
    }
}

/// `test_fraction` if it is in [0, 0.9), the held-out fraction `train`
/// and `select` accept alike.
pub(crate) fn checked_test_fraction(test_fraction: f64) -> Result<f64, WorkflowError> {
    if (0.0..0.9).contains(&test_fraction) {
        Ok(test_fraction)
    } else {
        Err(WorkflowError::TestFraction(test_fraction))
    }
}

/// What to sweep; built by [`SelectConfig::new`].
#[derive(Debug, Clone)]
pub struct SelectConfig {
    data: DataConfig,
    model: ModelKind,
    options: SearchOptions,
    test_fraction: f64,
    seed: u64,
    out: PathBuf,
    lwr: LwrParams,
}

impl SelectConfig {
    /// Searches `model` as `train` does by default ([`SearchOptions::default`],
    /// 10 % of the rows held out as test rows, seed 1), drawing the curve to
    /// `select_<parameter>.svg`.
    pub fn new(data: DataConfig, model: ModelKind) -> Self {
        Self {
            data,
            model,
            options: SearchOptions::default(),
            test_fraction: 0.1,
            seed: 1,
            out: PathBuf::from(format!("select_{}.svg", model.parameter())),
            lwr: LwrParams::default(),
        }
    }

    /// LWR: the kernel, ridge and degree to sweep k with.
    pub fn lwr(mut self, lwr: LwrParams) -> Self {
        self.lwr = lwr;
        self
    }

    /// How to search.
    pub fn options(mut self, options: SearchOptions) -> Self {
        self.options = options;
        self
    }

    /// Fraction of rows held out as `train`'s test rows and never searched
    /// on, in [0, 0.9): give `train`'s value to see its choice.
    pub fn test_fraction(mut self, test_fraction: f64) -> Result<Self, WorkflowError> {
        self.test_fraction = checked_test_fraction(test_fraction)?;
        Ok(self)
    }

    /// Seed of the splits, the initialisation and the ELM weights.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Where to draw the selection curve (SVG).
    pub fn out(mut self, out: impl Into<PathBuf>) -> Self {
        self.out = out.into();
        self
    }
}

/// A finished sweep and where its curve went; serialised, the object
/// `select --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct SelectReport {
    /// The selection curve written.
    pub figure: String,
    /// Rows searched on (the test rows held out).
    pub search_rows: usize,
    pub test_rows: usize,
    pub sweep: Sweep,
}

/// The rows `train` fits on and the rows it holds out for its test scores:
/// a seeded split, the training rows in the file's order, so ties between
/// equal inputs (KNN's nearest neighbours) go to the lowest row whatever
/// the seed.
pub fn held_out_split(xy: &LoadedData, test_fraction: f64, seed: u64) -> (LoadedData, Split) {
    let mut split = train_test_split(xy.inputs.n_rows(), test_fraction, seed);
    split.train.sort_unstable();
    let rows = LoadedData {
        inputs: xy.inputs.select_rows(&split.train),
        outputs: xy.outputs.select_rows(&split.train),
        input_columns: xy.input_columns.clone(),
        output_columns: xy.output_columns.clone(),
        history: xy.history,
        dropped_duplicates: xy.dropped_duplicates,
        conflicting_duplicates: xy.conflicting_duplicates,
    };
    (rows, split)
}

/// Refuses a split that leaves fewer than [`super::MIN_FIT_ROWS`] rows to
/// fit once the test rows are held out; `source_name` names the rows.
pub(crate) fn check_rows_to_fit(
    split: &Split,
    test_fraction: f64,
    source_name: &str,
) -> Result<(), WorkflowError> {
    let left = split.train.len();
    if left >= super::MIN_FIT_ROWS {
        return Ok(());
    }
    Err(WorkflowError::TooFewToFit {
        file: source_name.to_string(),
        rows: left + split.test.len(),
        test_rows: split.test.len(),
        test_fraction,
        left,
    })
}

/// The workflow's [`Progress`] seen by the search: each round of fits a stage.
struct Rounds<'a> {
    progress: &'a dyn Progress,
    first: std::sync::atomic::AtomicBool,
}

impl SearchProgress for Rounds<'_> {
    fn round(&self, fits: u64) {
        let first = self.first.swap(false, std::sync::atomic::Ordering::Relaxed);
        let stage = if first { "sweeping" } else { "growing" };
        self.progress.begin(stage, fits);
    }
    fn fit(&self) {
        self.progress.advance();
    }
}

/// Searches `kind`'s hyperparameter on the rows of `xy` with `options`
/// (LWR's candidates built on `lwr`), validating on a split (or folds)
/// seeded by `split_seed` and fitting with `seed`; `source_name` names the
/// rows in an error; `progress` sees a stage
/// per round of fits and a unit per fit. `train` and `select` both search
/// through here.
#[allow(clippy::too_many_arguments)]
pub fn sweep_rows(
    kind: ModelKind,
    options: &SearchOptions,
    lwr: LwrParams,
    seed: u64,
    xy: &LoadedData,
    split_seed: u64,
    source_name: &str,
    progress: &dyn Progress,
) -> Result<Sweep, WorkflowError> {
    let rows = xy.inputs.n_rows();
    let folds = match options.folds {
        Some(folds) if folds > rows => {
            return Err(WorkflowError::FoldsPastRows { folds, rows });
        }
        Some(folds) => folds,
        None => DEFAULT_FOLDS.min(rows),
    };
    let splits = ValidationSplit::folds(
        &xy.inputs,
        &xy.outputs,
        folds,
        options.validation,
        split_seed,
    );
    let data: Vec<_> = splits
        .iter()
        .map(|s| s.data(&xy.input_columns, &xy.output_columns))
        .collect();
    let smallest = data
        .iter()
        .map(|d| d.train_inputs.n_rows())
        .min()
        .unwrap_or(0);
    if smallest < super::MIN_FIT_ROWS {
        return Err(WorkflowError::TooFewToSearch {
            file: source_name.to_string(),
            rows,
            smallest,
        });
    }
    let rounds = Rounds {
        progress,
        first: true.into(),
    };
    search(kind, &options.search(kind, seed, lwr), &data, &rounds).map_err(|source| {
        WorkflowError::Search {
            file: source_name.to_string(),
            rows,
            smallest,
            source,
        }
    })
}

/// Runs `select`: reads the data, holds out `train`'s test rows, searches on
/// the rest exactly as `train` would, draws the curve.
pub fn select(
    config: &SelectConfig,
    progress: &dyn Progress,
) -> Result<SelectReport, WorkflowError> {
    let xy = config.data.load()?;
    let (rows, split) = held_out_split(&xy, config.test_fraction, config.seed);
    let source = config.data.data().display().to_string();
    check_rows_to_fit(&split, config.test_fraction, &source)?;
    let s = sweep_rows(
        config.model,
        &config.options,
        config.lwr,
        config.seed,
        &rows,
        config.seed.wrapping_add(1),
        &source,
        progress,
    )?;
    let svg = selection_svg(&s, &xy.output_columns)?;
    write_atomic(&config.out, svg.as_bytes())?;
    Ok(SelectReport {
        figure: config.out.display().to_string(),
        search_rows: split.train.len(),
        test_rows: split.test.len(),
        sweep: s,
    })
}
