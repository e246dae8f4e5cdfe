//! Model selection as the paper does it: the GMM component count by BIC
//! (Figure 7), k of KNN regression on a validation split (Figure 11), and the ELM
//! hidden size by a sweep of training and validation accuracy (Figure 12).
//!
//! Every candidate is fitted through [`IkModel::fit`], so selection sees exactly
//! the normalisation and clamping that training will use.

use rayon::prelude::*;
use serde::Serialize;

use super::elm::ElmParams;
use super::gmr::GmrParams;
use super::knn::KnnParams;
use super::metrics::score;
use super::model::{Fitted, Hyperparameters, IkModel, ModelError};
use crate::matrix::RowMatrix;

/// The most seeds per ELM hidden size: the spread of the mean accuracy
/// shrinks as one over the square root of the repeats, so a hundred already
/// pins it to a tenth of one run's spread, and each repeat is a full fit.
pub const MAX_REPEATS: usize = 100;

/// The most fits one sweep runs (values times repeats): every fit is a whole
/// training, so a sweep past this runs for hours; the paper's sweeps need a
/// few hundred.
pub const MAX_SWEEP_FITS: usize = 10_000;

/// Which learner a sweep is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    Gmr,
    Knn,
    Elm,
    Lwr,
}

impl ModelKind {
    /// `"gmr"`, `"knn"` or `"elm"`, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Gmr => "gmr",
            Self::Knn => "knn",
            Self::Elm => "elm",
            Self::Lwr => "lwr",
        }
    }

    /// The swept hyperparameter's name.
    pub fn parameter(self) -> &'static str {
        match self {
            Self::Gmr => "components",
            Self::Knn => "k",
            Self::Elm => "hidden",
            Self::Lwr => "k",
        }
    }

    /// The sweep range used when none is given: wide enough to hold the paper's
    /// choice (9, 2, 45) well inside it.
    pub fn default_range(self) -> Vec<usize> {
        match self {
            Self::Gmr => (1..=15).collect(),
            Self::Knn => (1..=10).collect(),
            Self::Elm => (5..=100).step_by(5).collect(),
            Self::Lwr => super::lwr::K_GRID.to_vec(),
        }
    }

    /// The hyperparameters for value `v` of the swept parameter.
    pub fn hyperparameters(self, v: usize, seed: u64) -> Hyperparameters {
        match self {
            Self::Gmr => Hyperparameters::Gmr(GmrParams::new(v).seed(seed)),
            Self::Knn => Hyperparameters::Knn(KnnParams::new(v)),
            Self::Elm => Hyperparameters::Elm(ElmParams::new(v).seed(seed)),
            Self::Lwr => Hyperparameters::Lwr(super::lwr::LwrParams::new(v)),
        }
    }
}

impl std::str::FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "gmr" => Ok(Self::Gmr),
            "knn" => Ok(Self::Knn),
            "elm" => Ok(Self::Elm),
            "lwr" => Ok(Self::Lwr),
            _ => Err(format!(
                "unknown model '{s}': expected gmr, knn, elm or lwr"
            )),
        }
    }
}

/// One candidate of a sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    pub value: usize,
    /// Prediction accuracy (percent) per output on the training rows.
    pub train_accuracy_pct: Vec<f64>,
    /// Prediction accuracy (percent) per output on the validation rows.
    pub validation_accuracy_pct: Vec<f64>,
    /// Spread (standard deviation) of the validation accuracy over repeated seeds;
    /// zero for a deterministic learner or a single repeat.
    pub validation_accuracy_std_pct: Vec<f64>,
    /// GMM only: BIC and AIC of the joint model on the training rows.
    pub bic: Option<f64>,
    pub aic: Option<f64>,
    pub fit_time_s: f64,
}

/// A finished sweep and its choice.
#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    pub kind: ModelKind,
    pub parameter: &'static str,
    pub criterion: &'static str,
    pub points: Vec<SweepPoint>,
    pub best: usize,
}

/// The data of a sweep: training and validation rows in raw units.
pub struct SweepData<'a> {
    pub train_inputs: &'a RowMatrix,
    pub train_outputs: &'a RowMatrix,
    pub val_inputs: &'a RowMatrix,
    pub val_outputs: &'a RowMatrix,
    pub input_columns: &'a [String],
    pub output_columns: &'a [String],
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// One fitted candidate: accuracies per output, (BIC, AIC) for the GMM, fit time.
struct Candidate {
    train_acc: Vec<f64>,
    val_acc: Vec<f64>,
    criteria: Option<(f64, f64)>,
    fit_time_s: f64,
}

fn evaluate_candidate(
    kind: ModelKind,
    value: usize,
    seed: u64,
    data: &SweepData<'_>,
) -> Result<Candidate, ModelError> {
    let hyper = kind.hyperparameters(value, seed);
    let model = IkModel::fit(
        &hyper,
        data.train_inputs,
        data.train_outputs,
        data.input_columns,
        data.output_columns,
    )?;
    let acc = |x: &RowMatrix, y: &RowMatrix| -> Result<Vec<f64>, ModelError> {
        let (pred, _) = model.predict_batch(x)?;
        Ok(score(y, &pred, model.output_scaler())
            .into_iter()
            .map(|m| m.accuracy_pct)
            .collect())
    };
    let train_acc = acc(data.train_inputs, data.train_outputs)?;
    let val_acc = acc(data.val_inputs, data.val_outputs)?;
    let criteria = match model.fitted() {
        Fitted::Gmr(g) => {
            let joint = joint_normalized(&model, data.train_inputs, data.train_outputs);
            let fit_err = |e: super::gmr::GmrError| ModelError::Fit {
                kind: "gmr",
                source: e.into(),
            };
            Some((
                g.gmm().bic(&joint).map_err(fit_err)?,
                g.gmm().aic(&joint).map_err(fit_err)?,
            ))
        }
        _ => None,
    };
    Ok(Candidate {
        train_acc,
        val_acc,
        criteria,
        fit_time_s: model.train_time_s(),
    })
}

/// The training rows as the GMM saw them: `[inputs, outputs]` normalised.
pub fn joint_normalized(model: &IkModel, inputs: &RowMatrix, outputs: &RowMatrix) -> RowMatrix {
    let x = model.input_scaler().transform(inputs);
    let y = model.output_scaler().transform(outputs);
    let d = x.n_cols() + y.n_cols();
    let mut joint = RowMatrix::zeros(x.n_rows(), d);
    for ((r, x), y) in joint.rows_mut().zip(x.rows()).zip(y.rows()) {
        r[..x.len()].copy_from_slice(x);
        r[x.len()..].copy_from_slice(y);
    }
    joint
}

/// Fits every value of `values` (ELM: `repeats` seeds each) in parallel and picks
/// the best: lowest BIC for GMR, highest mean validation accuracy for KNN, and
/// for the ELM the smallest hidden layer within 0.1 points of the best mean
/// validation accuracy (the paper's ELM overfits when the layer is too large).
/// `progress` is called once per finished fit.
pub fn sweep(
    kind: ModelKind,
    values: &[usize],
    repeats: usize,
    seed: u64,
    data: &SweepData<'_>,
    progress: &(dyn Fn() + Sync),
) -> Result<Sweep, ModelError> {
    if values.is_empty() {
        return Err(ModelError::EmptySweep);
    }
    if kind == ModelKind::Lwr {
        return super::lwr::sweep_lwr(super::lwr::LwrParams::default(), values, data, progress);
    }
    let repeats = if kind == ModelKind::Elm {
        repeats.max(1)
    } else {
        1
    };
    if repeats > MAX_REPEATS {
        return Err(ModelError::TooManyRepeats(repeats));
    }
    if values.len().saturating_mul(repeats) > MAX_SWEEP_FITS {
        return Err(ModelError::TooManyFits {
            values: values.len(),
            repeats,
        });
    }
    let jobs: Vec<(usize, u64)> = values
        .iter()
        .flat_map(|&v| (0..repeats as u64).map(move |r| (v, seed.wrapping_add(r))))
        .collect();
    let results = jobs
        .par_iter()
        .map(|&(v, s)| {
            let r = evaluate_candidate(kind, v, s, data);
            progress();
            r
        })
        .collect::<Result<Vec<_>, _>>()?;
    let d_out = data.output_columns.len();
    let points: Vec<SweepPoint> = values
        .iter()
        .enumerate()
        .map(|(i, &value)| {
            let runs = &results[i * repeats..(i + 1) * repeats];
            let per_output = |f: &dyn Fn(usize, usize) -> f64| -> (Vec<f64>, Vec<f64>) {
                (0..d_out)
                    .map(|j| {
                        let xs: Vec<f64> = (0..runs.len()).map(|r| f(r, j)).collect();
                        let m = mean(&xs);
                        let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>()
                            / (xs.len().max(2) - 1) as f64;
                        (m, if xs.len() > 1 { var.sqrt() } else { 0.0 })
                    })
                    .unzip()
            };
            let (train_accuracy_pct, _) = per_output(&|r, j| runs[r].train_acc[j]);
            let (validation_accuracy_pct, validation_accuracy_std_pct) =
                per_output(&|r, j| runs[r].val_acc[j]);
            SweepPoint {
                value,
                train_accuracy_pct,
                validation_accuracy_pct,
                validation_accuracy_std_pct,
                bic: runs[0].criteria.map(|c| c.0),
                aic: runs[0].criteria.map(|c| c.1),
                fit_time_s: mean(&runs.iter().map(|r| r.fit_time_s).collect::<Vec<_>>()),
            }
        })
        .collect();
    let (criterion, best) = choose(kind, &points);
    Ok(Sweep {
        kind,
        parameter: kind.parameter(),
        criterion,
        points,
        best,
    })
}

/// A validation split (10 %, shuffled from a seed) carved out of the rows a
/// sweep may see, raw units. The caller keeps its own test rows out of them.
pub struct ValidationSplit {
    pub fit_inputs: RowMatrix,
    pub fit_outputs: RowMatrix,
    pub val_inputs: RowMatrix,
    pub val_outputs: RowMatrix,
}

impl ValidationSplit {
    /// Splits `inputs` (`n x d_in`) and `outputs` (`n x d_out`) from `split_seed`.
    pub fn new(inputs: &RowMatrix, outputs: &RowMatrix, split_seed: u64) -> Self {
        let split = crate::dataset::split::train_test_split(inputs.n_rows(), 0.1, split_seed);
        Self {
            fit_inputs: inputs.select_rows(&split.train),
            fit_outputs: outputs.select_rows(&split.train),
            val_inputs: inputs.select_rows(&split.test),
            val_outputs: outputs.select_rows(&split.test),
        }
    }

    /// The split as a sweep sees it.
    pub fn data<'a>(
        &'a self,
        input_columns: &'a [String],
        output_columns: &'a [String],
    ) -> SweepData<'a> {
        SweepData {
            train_inputs: &self.fit_inputs,
            train_outputs: &self.fit_outputs,
            val_inputs: &self.val_inputs,
            val_outputs: &self.val_outputs,
            input_columns,
            output_columns,
        }
    }
}

fn choose(kind: ModelKind, points: &[SweepPoint]) -> (&'static str, usize) {
    let val = |p: &SweepPoint| mean(&p.validation_accuracy_pct);
    match kind {
        ModelKind::Gmr => {
            let p = points
                .iter()
                .min_by(|a, b| {
                    a.bic
                        .unwrap_or(f64::INFINITY)
                        .total_cmp(&b.bic.unwrap_or(f64::INFINITY))
                })
                .expect("non-empty sweep");
            ("lowest BIC on the training rows", p.value)
        }
        ModelKind::Knn | ModelKind::Lwr => {
            let p = points
                .iter()
                .max_by(|a, b| val(a).total_cmp(&val(b)).then(b.value.cmp(&a.value)))
                .expect("non-empty sweep");
            ("highest mean validation accuracy", p.value)
        }
        ModelKind::Elm => {
            let best = points.iter().map(val).fold(f64::NEG_INFINITY, f64::max);
            let p = points
                .iter()
                .filter(|p| val(p) >= best - 0.1)
                .min_by_key(|p| p.value)
                .expect("non-empty sweep");
            (
                "smallest hidden layer within 0.1 points of the best mean validation accuracy",
                p.value,
            )
        }
    }
}
