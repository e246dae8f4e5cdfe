//! `train`: split off test rows, select the hyperparameter on the training rows
//! when none is given, fit, score on the test rows, refit on every row (unless
//! told not to), save the model file.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use super::select::{SearchOptions, check_rows_to_fit, held_out_split, sweep_rows};
use super::{DataConfig, LoadedData, Progress, WorkflowError};
use crate::fsutil::ensure_writable_dir;
use crate::learn::lwr::LwrParams;
use crate::learn::metrics::{OutputMetrics, first_non_finite, score};
use crate::learn::model::{History, Hyperparameters, IkModel};
use crate::learn::select::{ModelKind, Sweep};

/// What to train; built by [`TrainConfig::new`], which checks it.
#[derive(Debug, Clone)]
pub struct TrainConfig {
    data: DataConfig,
    model: ModelKind,
    value: Option<usize>,
    options: SearchOptions,
    test_fraction: f64,
    refit: bool,
    seed: u64,
    out: PathBuf,
    /// `None`: one ELM for a given size, the search's seeds for a chosen one.
    ensemble: Option<usize>,
    lwr: LwrParams,
}

impl TrainConfig {
    /// Trains `model` on `data` into the model file `out`, holding out 10 % of
    /// the rows for the test scores, with seed 1, selecting the hyperparameter
    /// ([`SearchOptions::default`]) and refitting on every row.
    pub fn new(data: DataConfig, model: ModelKind, out: impl Into<PathBuf>) -> Self {
        Self {
            data,
            model,
            value: None,
            options: SearchOptions::default(),
            test_fraction: 0.1,
            refit: true,
            seed: 1,
            out: out.into(),
            ensemble: None,
            lwr: LwrParams::default(),
        }
    }

    /// LWR: the kernel, ridge and degree to fit (and to sweep k with); its
    /// k is replaced by [`value`](Self::value) or the sweep's choice.
    pub fn lwr(mut self, lwr: LwrParams) -> Self {
        self.lwr = lwr;
        self
    }

    /// The learner's hyperparameter ([`ModelKind::parameter`]); `None` selects
    /// it on a validation split of the training rows.
    pub fn value(mut self, value: Option<usize>) -> Self {
        self.value = value;
        self
    }

    /// How the hyperparameter is searched when no value is given; the
    /// ELM's linear part applies to a given value too.
    pub fn options(mut self, options: SearchOptions) -> Self {
        self.options = options;
        self
    }

    /// Fraction of rows held out for the test scores, in [0, 0.9); 0 keeps all
    /// rows for training.
    pub fn test_fraction(mut self, test_fraction: f64) -> Result<Self, WorkflowError> {
        self.test_fraction = super::select::checked_test_fraction(test_fraction)?;
        Ok(self)
    }

    /// After scoring on the held-out rows, fit the saved model on every row
    /// (default true, as scikit-learn's `GridSearchCV(refit=True)`); false
    /// saves the model the test scores came from.
    pub fn refit(mut self, refit: bool) -> Self {
        self.refit = refit;
        self
    }

    /// Seed of the splits, the initialisation and the random ELM weights.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// ELM: how many ELMs to fit (seeds `seed`, `seed + 1`, ...) and average,
    /// their spread being the predictive standard deviation; 1 fits one.
    /// Checked with the hyperparameters; the other learners ignore it.
    /// Unset, a given hidden size fits one ELM and a selected one the
    /// ensemble of the seeds the search scored it with (`--repeats`): the
    /// search's criterion is their mean accuracy, while one of them alone is
    /// a draw whose error on new motions varies with its seed, and their
    /// mean is the model that criterion describes.
    pub fn ensemble(mut self, ensemble: usize) -> Self {
        self.ensemble = Some(ensemble);
        self
    }
}

/// The hyperparameter chosen by the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Selected {
    pub criterion: &'static str,
    pub parameter: &'static str,
    pub value: usize,
    /// The values swept, ascending.
    pub searched: Vec<usize>,
    /// The choice is at the edge of the searched range (see `sweep.warning`).
    pub at_edge: bool,
    /// The whole search: every value tried, its scores, why it stopped.
    pub sweep: Sweep,
}

impl From<Sweep> for Selected {
    /// The choice of a finished sweep, which it keeps whole.
    fn from(sweep: Sweep) -> Self {
        Self {
            criterion: sweep.criterion,
            parameter: sweep.parameter,
            value: sweep.best,
            searched: sweep.points.iter().map(|p| p.value).collect(),
            at_edge: sweep.at_edge,
            sweep,
        }
    }
}

/// Scores on the held-out test rows.
#[derive(Debug, Clone, Serialize)]
pub struct TestScores {
    /// Rows whose prediction was clamped to the training range.
    pub clamped_rows: usize,
    /// Per output column, by name.
    pub metrics: BTreeMap<String, OutputMetrics>,
}

/// What `train` did. Serialised, it is the object `train --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct TrainReport {
    pub hyperparameters: Hyperparameters,
    /// `"gmr"`, `"knn"` or `"elm"`.
    pub model: &'static str,
    /// The model file written.
    pub out: String,
    /// The sweep's choice, when no value was given.
    pub selected: Option<Selected>,
    /// Scores of the model fitted without the test rows; `None` when
    /// `test_fraction` is 0.
    pub test: Option<TestScores>,
    pub test_rows: usize,
    /// Rows the saved model was fitted on: every row after a refit.
    pub train_rows: usize,
    /// The saved model was refitted on every row after scoring.
    pub refit: bool,
    /// The learner's fit of the saved model (as the paper times it).
    pub train_time_s: f64,
    /// The same as `train_time_s`, under the name the summary gives it.
    pub fit_time_s: f64,
    /// Wall time of the hyperparameter search; 0 when a value was given.
    pub selection_time_s: f64,
    /// Wall time of the whole command: reading, search, fits, scores, saving.
    pub total_time_s: f64,
    pub training_data_sha256: String,
    /// Rows whose inputs repeat an earlier row's with other outputs.
    pub conflicting_duplicates: usize,
    /// The history inputs after the tip (absent: none).
    #[serde(skip_serializing_if = "History::is_none")]
    pub history: History,
    /// The name of the learner's hyperparameter and its value.
    #[serde(skip)]
    pub parameter: &'static str,
    #[serde(skip)]
    pub value: usize,
    /// The output columns in the model's order, for reading `test` in order.
    #[serde(skip)]
    pub output_columns: Vec<String>,
    /// Exact duplicate rows dropped on reading.
    #[serde(skip)]
    pub dropped_duplicates: usize,
}

/// Runs `train`: the output folder is checked first, so a missing or
/// read-only folder fails before seconds of fitting, not after.
pub fn train(config: &TrainConfig, progress: &dyn Progress) -> Result<TrainReport, WorkflowError> {
    let started = Instant::now();
    let dir = match config.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    ensure_writable_dir(&dir)?;
    let xy = config.data.load()?;
    let n_tip = config.data.inputs().len();
    let source = config.data.data().display().to_string();
    let Core {
        model,
        selected,
        test,
        test_rows,
        refit,
        value,
    } = fit_as_train(config, &xy, n_tip, &source, progress)?;
    let kind = config.model;
    model.save(&config.out)?;
    let selection_time_s = selected.as_ref().map_or(0.0, |s| s.sweep.selection_time_s);
    Ok(TrainReport {
        hyperparameters: model.hyperparameters().clone(),
        model: model.kind(),
        out: config.out.display().to_string(),
        selected,
        test,
        test_rows,
        train_rows: model.training_rows(),
        refit,
        train_time_s: model.train_time_s(),
        fit_time_s: model.train_time_s(),
        selection_time_s,
        total_time_s: started.elapsed().as_secs_f64(),
        training_data_sha256: model.training_data_sha256().to_string(),
        conflicting_duplicates: xy.conflicting_duplicates,
        history: model.history(),
        parameter: kind.parameter(),
        value,
        output_columns: xy.output_columns,
        dropped_duplicates: xy.dropped_duplicates,
    })
}

/// What [`fit_as_train`] fitted and measured.
pub(crate) struct Core {
    pub model: IkModel,
    pub selected: Option<Selected>,
    pub test: Option<TestScores>,
    pub test_rows: usize,
    pub refit: bool,
    pub value: usize,
}

/// `train`'s steps on rows already read and checked: hold out the test
/// rows, select on the rest when no value is given, fit, score, refit on
/// every row. `xy`'s first `n_tip` input columns are the named inputs, the
/// rest its history columns; `source_name` names the rows in a fit error. The
/// bindings call this with rows held in memory, so they fit exactly as the
/// CLI does.
pub(crate) fn fit_as_train(
    config: &TrainConfig,
    xy: &LoadedData,
    n_tip: usize,
    source_name: &str,
    progress: &dyn Progress,
) -> Result<Core, WorkflowError> {
    let (train_rows, split) = held_out_split(xy, config.test_fraction, config.seed);
    check_rows_to_fit(&split, config.test_fraction, source_name)?;
    let kind = config.model;
    let (hyper, selected) = match config.value {
        Some(v) => {
            let hyper = match kind.hyperparameters(v, config.seed) {
                Hyperparameters::Elm(p) => {
                    Hyperparameters::Elm(p.linear(config.options.linear_part()))
                }
                Hyperparameters::Lwr(_) => Hyperparameters::Lwr(config.lwr.k(v)),
                Hyperparameters::Gmr(p) => match config.options.seedings_given() {
                    [] => Hyperparameters::Gmr(p),
                    [one] => Hyperparameters::Gmr(p.seeding(*one)),
                    _ => return Err(WorkflowError::SeedingsWithoutSearch),
                },
                other => other,
            };
            (hyper, None)
        }
        None => {
            // Select on a validation split carved from the training rows only, so
            // the held-out test rows stay unseen.
            let selected = Selected::from(sweep_rows(
                kind,
                &config.options,
                config.lwr,
                config.seed,
                &train_rows,
                config.seed.wrapping_add(1),
                source_name,
                progress,
            )?);
            (selected.sweep.hyperparameters.clone(), Some(selected))
        }
    };
    let hyper = match hyper {
        Hyperparameters::Elm(p) => {
            let ensemble = match (config.ensemble, &selected) {
                (Some(n), _) => n,
                (None, Some(_)) => config.options.repeats_per_value(),
                (None, None) => 1,
            };
            Hyperparameters::Elm(p.ensemble(ensemble))
        }
        other => other,
    };
    let value = selected
        .as_ref()
        .map_or(config.value.unwrap_or(0), |s| s.value);
    // The history columns follow the named inputs; the model names them itself.
    let fit = |inputs, outputs| {
        IkModel::fit_with_history(
            &hyper,
            xy.history,
            inputs,
            outputs,
            &xy.input_columns[..n_tip],
            &xy.output_columns,
        )
        .map_err(|source| WorkflowError::Fit {
            kind: kind.name(),
            file: source_name.to_string(),
            source,
        })
    };
    progress.begin("fitting", 1);
    let model = fit(&train_rows.inputs, &train_rows.outputs)?;
    progress.advance();
    let test = if split.test.is_empty() {
        None
    } else {
        let (tx, ty) = (
            xy.inputs.select_rows(&split.test),
            xy.outputs.select_rows(&split.test),
        );
        let (pred, clamped_rows) = model.predict_batch(&tx)?;
        let metrics = score(&ty, &pred, model.output_scaler());
        // The rows are bounded by MAX_SCALABLE, yet a test row far outside
        // the training range can still overflow the squared errors.
        if let Some((j, metric, value)) = first_non_finite(&metrics) {
            return Err(WorkflowError::NonFiniteMetric {
                column: xy.output_columns[j].clone(),
                metric,
                value,
            });
        }
        Some(TestScores {
            clamped_rows,
            metrics: xy.output_columns.iter().cloned().zip(metrics).collect(),
        })
    };
    let refit = config.refit && !split.test.is_empty();
    let model = if refit {
        progress.begin("refitting on every row", 1);
        let all = fit(&xy.inputs, &xy.outputs)?;
        progress.advance();
        all
    } else {
        model
    };
    Ok(Core {
        model,
        selected,
        test,
        test_rows: split.test.len(),
        refit,
        value,
    })
}
