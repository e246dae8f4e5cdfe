//! One candidate of a sweep: fitted through [`IkModel::fit`] on one fold's
//! fitting rows and scored on them and on its validation rows.

use super::tip::Judge;
use super::{ModelKind, SweepData};
use crate::dataset::scaling::MinMaxScaler;
use crate::learn::ParamGuard;
use crate::learn::elm::{ElmParams, RidgeCriterion};
use crate::learn::gmr::Seeding;
use crate::learn::lwr::LwrParams;
use crate::learn::metrics::score;
use crate::learn::model::{Fitted, Hyperparameters, IkModel, ModelError};
use crate::matrix::RowMatrix;

/// How the candidates are built beside their swept value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Template {
    /// ELM: pass the inputs through as linear columns.
    pub(super) linear: bool,
    /// ELM: `None` fits plain least squares (the paper's); else the penalty
    /// is chosen per candidate by this criterion on its fitting rows.
    pub(super) ridge_criterion: Option<RidgeCriterion>,
    /// LWR: the kernel, ridge and degree; its k is the swept value.
    pub(super) lwr: LwrParams,
    /// GMR: the covariance regularisation, `None` for the mixture's default.
    pub(super) reg_covar: Option<f64>,
    /// GMR: the k-means++ seeding, `None` for the mixture's default.
    pub(super) seeding: Option<Seeding>,
}

impl Template {
    /// The hyperparameters of value `value` before any ridge is chosen: the
    /// ELM with its linear part, LWR with the template's kernel, ridge and
    /// degree, the GMM with the template's covariance regularisation.
    pub(super) fn hyperparameters(
        self,
        kind: ModelKind,
        value: usize,
        seed: u64,
    ) -> Hyperparameters {
        match kind.hyperparameters(value, seed) {
            Hyperparameters::Elm(p) => Hyperparameters::Elm(p.linear(self.linear)),
            Hyperparameters::Lwr(_) => Hyperparameters::Lwr(self.lwr.k(value)),
            Hyperparameters::Gmr(mut p) => {
                if let Some(r) = self.reg_covar {
                    p = p.reg_covar(r);
                }
                if let Some(s) = self.seeding {
                    p = p.seeding(s);
                }
                Hyperparameters::Gmr(p)
            }
            other => other,
        }
    }
}

/// A fitted candidate: accuracies per output, (BIC, AIC) for the GMM, the
/// ELM's ridge, fit time.
pub(super) struct Candidate {
    pub(super) train_acc: Vec<f64>,
    pub(super) val_acc: Vec<f64>,
    /// Scored by the tip: accuracy per input column of the tips the
    /// validation predictions reach through the fold's judge.
    pub(super) tip_acc: Option<Vec<f64>>,
    pub(super) criteria: Option<(f64, f64)>,
    pub(super) ridge: Option<f64>,
    pub(super) fit_time_s: f64,
}

fn elm_fit_error(e: crate::learn::elm::ElmError) -> ModelError {
    ModelError::Fit {
        kind: "elm",
        source: e.into(),
    }
}

/// The hyperparameters of value `value`: for the ELM with its linear part
/// and, when a criterion is given, the penalty it picks on the fitting rows
/// in the scaled units `IkModel::fit` will use.
fn candidate_hyperparameters(
    kind: ModelKind,
    value: usize,
    seed: u64,
    template: Template,
    data: &SweepData<'_>,
) -> Result<Hyperparameters, ModelError> {
    let hyper = template.hyperparameters(kind, value, seed);
    let Hyperparameters::Elm(p) = hyper else {
        return Ok(hyper);
    };
    let Some(criterion) = template.ridge_criterion else {
        return Ok(Hyperparameters::Elm(p));
    };
    let scaled = |m: &RowMatrix| MinMaxScaler::fit(m).map(|s| s.transform(m));
    let (Ok(x), Ok(y)) = (scaled(data.train_inputs), scaled(data.train_outputs)) else {
        // A constant column: IkModel::fit names it.
        return Ok(Hyperparameters::Elm(p));
    };
    let checked = p.check_ref().map_err(elm_fit_error)?;
    let path = checked
        .ridge_path(&x, &y, criterion)
        .map_err(elm_fit_error)?;
    Ok(Hyperparameters::Elm(
        ElmParams::from(*checked).ridge(path.best),
    ))
}

pub(super) fn evaluate_candidate(
    kind: ModelKind,
    value: usize,
    seed: u64,
    template: Template,
    data: &SweepData<'_>,
    judge: Option<&Judge>,
) -> Result<Candidate, ModelError> {
    let hyper = candidate_hyperparameters(kind, value, seed, template, data)?;
    let model = IkModel::fit(
        &hyper,
        data.train_inputs,
        data.train_outputs,
        data.input_columns,
        data.output_columns,
    )?;
    let acc = |y: &RowMatrix, pred: &RowMatrix| -> Vec<f64> {
        score(y, pred, model.output_scaler())
            .into_iter()
            .map(|m| m.accuracy_pct)
            .collect()
    };
    let (train_pred, _) = model.predict_batch(data.train_inputs)?;
    let train_acc = acc(data.train_outputs, &train_pred);
    let (val_pred, _) = model.predict_batch(data.val_inputs)?;
    let val_acc = acc(data.val_outputs, &val_pred);
    let tip_acc = match judge {
        Some(j) => Some(j.accuracy(&val_pred, data.val_inputs)?),
        None => None,
    };
    let criteria = match model.fitted() {
        Fitted::Gmr(g) => {
            let joint = joint_normalized(&model, data.train_inputs, data.train_outputs);
            let fit_err = |e: crate::learn::gmr::GmrError| ModelError::Fit {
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
    let ridge = match &hyper {
        Hyperparameters::Elm(p) => p.check_ref().ok().map(|p| p.ridge()),
        _ => None,
    };
    Ok(Candidate {
        train_acc,
        val_acc,
        tip_acc,
        criteria,
        ridge,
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
