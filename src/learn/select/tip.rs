//! Scoring an inverse by the tip it reaches: a candidate's predicted
//! commands are sent through a forward model (the judge) fitted on the same
//! fold's fitting rows, and the tip the judge predicts is compared with the
//! tip asked for. A redundant inverse (more commands than tip coordinates)
//! has many commands per tip; averaging them lowers the commands' error but
//! can reach a tip far from every one of them, so the commands' error
//! rewards exactly the choice that misses.

use serde::{Deserialize, Serialize};

use super::SweepData;
use crate::dataset::scaling::MinMaxScaler;
use crate::learn::lwr::LwrParams;
use crate::learn::metrics::score;
use crate::learn::model::{Hyperparameters, IkModel, ModelError};
use crate::matrix::RowMatrix;

/// What a candidate is scored by on its validation rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Score {
    /// The accuracy of the predicted outputs themselves (the paper's).
    #[default]
    Outputs,
    /// The accuracy of the inputs the predicted outputs reach through a
    /// forward judge fitted on the fold's fitting rows (outputs to inputs):
    /// for an inverse map, the tip its commands reach.
    Tip,
}

impl Score {
    /// `outputs` or `tip`, as on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Outputs => "outputs",
            Self::Tip => "tip",
        }
    }
}

impl std::str::FromStr for Score {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "outputs" => Ok(Self::Outputs),
            "tip" => Ok(Self::Tip),
            _ => Err(format!("unknown score '{s}': expected outputs or tip")),
        }
    }
}

/// Neighbours of the judge's local linear fits (fewer when the fold has
/// fewer rows). A measured robot's forward map, asked about commands off
/// its recorded motions, is best extrapolated by wide neighbourhoods (see
/// BENCHMARKS.md, the forward LWR choices on the opencr-ftdcr robots); the
/// judge is fixed rather than selected so that every candidate of every
/// learner is judged alike and the search does not nest a second search
/// in each fold.
pub const TIP_JUDGE_K: usize = 96;

/// The forward judge of one fold and the scaler its tips are scored in.
pub(super) struct Judge {
    model: IkModel,
    tip_scaler: MinMaxScaler,
}

impl Judge {
    /// LWR (tricube, ridge 1e-2, local linear) from the fold's fitting
    /// outputs to its fitting inputs.
    pub(super) fn fit(data: &SweepData<'_>) -> Result<Self, ModelError> {
        let n = data.train_inputs.n_rows();
        let hyper = Hyperparameters::Lwr(LwrParams::new(TIP_JUDGE_K.min(n.max(1))));
        let model = IkModel::fit(
            &hyper,
            data.train_outputs,
            data.train_inputs,
            data.output_columns,
            data.input_columns,
        )?;
        let tip_scaler = model.output_scaler().clone();
        Ok(Self { model, tip_scaler })
    }

    /// Accuracy (percent) per input column of the tips `commands` reach
    /// against `tips`, in the fold's input scaling.
    pub(super) fn accuracy(
        &self,
        commands: &RowMatrix,
        tips: &RowMatrix,
    ) -> Result<Vec<f64>, ModelError> {
        let (reached, _) = self.model.predict_batch(commands)?;
        Ok(score(tips, &reached, &self.tip_scaler)
            .into_iter()
            .map(|m| m.accuracy_pct)
            .collect())
    }
}
