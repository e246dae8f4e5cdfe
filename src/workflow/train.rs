//! `train`: split off test rows, select the hyperparameter on the training rows
//! when none is given, fit, score on the test rows, save the model file.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use super::select::sweep_rows;
use super::{DataConfig, LoadedData, Progress, WorkflowError};
use crate::dataset::split::train_test_split;
use crate::fsutil::ensure_writable_dir;
use crate::learn::lwr::LwrParams;
use crate::learn::metrics::{OutputMetrics, first_non_finite, score};
use crate::learn::model::{Hyperparameters, IkModel};
use crate::learn::select::ModelKind;

/// Seeds per hidden size when `train` sweeps the ELM itself.
const TRAIN_SWEEP_REPEATS: usize = 5;

/// What to train; built by [`TrainConfig::new`], which checks it.
#[derive(Debug, Clone)]
pub struct TrainConfig {
    data: DataConfig,
    model: ModelKind,
    value: Option<usize>,
    test_fraction: f64,
    seed: u64,
    out: PathBuf,
    lwr: LwrParams,
}

impl TrainConfig {
    /// Trains `model` on `data` into the model file `out`, holding out 10 % of
    /// the rows for the test scores, with seed 1, selecting the hyperparameter.
    pub fn new(data: DataConfig, model: ModelKind, out: impl Into<PathBuf>) -> Self {
        Self {
            data,
            model,
            value: None,
            test_fraction: 0.1,
            seed: 1,
            out: out.into(),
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

    /// Fraction of rows held out for the test scores, in [0, 0.9); 0 keeps all
    /// rows for training.
    pub fn test_fraction(mut self, test_fraction: f64) -> Result<Self, WorkflowError> {
        if !(0.0..0.9).contains(&test_fraction) {
            return Err(WorkflowError::TestFraction(test_fraction));
        }
        self.test_fraction = test_fraction;
        Ok(self)
    }

    /// Seed of the splits, the initialisation and the random ELM weights.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

/// The hyperparameter chosen by the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct Selected {
    pub criterion: &'static str,
    pub parameter: &'static str,
    pub value: usize,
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
    /// `None` when `test_fraction` is 0.
    pub test: Option<TestScores>,
    pub test_rows: usize,
    pub train_rows: usize,
    pub train_time_s: f64,
    pub training_data_sha256: String,
    /// Rows whose inputs repeat an earlier row's with other outputs.
    pub conflicting_duplicates: usize,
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
    let dir = match config.out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    ensure_writable_dir(&dir)?;
    let xy = config.data.load()?;
    let mut split = train_test_split(xy.inputs.n_rows(), config.test_fraction, config.seed);
    // The training rows keep the file's order, so ties between equal inputs
    // (KNN's nearest neighbours) go to the lowest row whatever the seed.
    split.train.sort_unstable();
    let train_rows = LoadedData {
        inputs: xy.inputs.select_rows(&split.train),
        outputs: xy.outputs.select_rows(&split.train),
        input_columns: xy.input_columns.clone(),
        output_columns: xy.output_columns.clone(),
        dropped_duplicates: xy.dropped_duplicates,
        conflicting_duplicates: xy.conflicting_duplicates,
    };
    let kind = config.model;
    let (value, selected) = match config.value {
        Some(v) => (v, None),
        None if kind == ModelKind::Lwr => {
            let s = super::select::sweep_rows_lwr(
                config.lwr,
                // The sweep fits on nine tenths of the training rows.
                &crate::learn::lwr::k_grid(train_rows.inputs.n_rows() * 9 / 10),
                &train_rows,
                config.seed.wrapping_add(1),
                progress,
            )?;
            let selected = Selected {
                criterion: s.criterion,
                parameter: s.parameter,
                value: s.best,
            };
            (s.best, Some(selected))
        }
        None => {
            // Select on a validation split carved from the training rows only, so
            // the held-out test rows stay unseen.
            let s = sweep_rows(
                kind,
                &kind.default_range(),
                TRAIN_SWEEP_REPEATS,
                config.seed,
                &train_rows,
                config.seed.wrapping_add(1),
                progress,
            )?;
            let selected = Selected {
                criterion: s.criterion,
                parameter: s.parameter,
                value: s.best,
            };
            (s.best, Some(selected))
        }
    };
    let hyper = match kind {
        ModelKind::Lwr => Hyperparameters::Lwr(config.lwr.k(value)),
        _ => kind.hyperparameters(value, config.seed),
    };
    let model = IkModel::fit(
        &hyper,
        &train_rows.inputs,
        &train_rows.outputs,
        &xy.input_columns,
        &xy.output_columns,
    )
    .map_err(|source| WorkflowError::Fit {
        kind: kind.name(),
        file: config.data.data().display().to_string(),
        source,
    })?;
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
    model.save(&config.out)?;
    Ok(TrainReport {
        hyperparameters: model.hyperparameters().clone(),
        model: model.kind(),
        out: config.out.display().to_string(),
        selected,
        test,
        test_rows: split.test.len(),
        train_rows: model.training_rows(),
        train_time_s: model.train_time_s(),
        training_data_sha256: model.training_data_sha256().to_string(),
        conflicting_duplicates: xy.conflicting_duplicates,
        parameter: kind.parameter(),
        value,
        output_columns: xy.output_columns,
        dropped_duplicates: xy.dropped_duplicates,
    })
}
