//! Which learner a model holds: its hyperparameters and its fitted state.

use serde::{Deserialize, Serialize};

use super::ModelError;
use crate::learn::elm::{Elm, ElmParams};
use crate::learn::gmr::{Gmr, GmrParams};
use crate::learn::knn::{Knn, KnnParams};
use crate::learn::lwr::{Lwr, LwrParams};
use crate::learn::{ParamGuard, Regressor};

/// Which learner, with its hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Hyperparameters {
    Gmr(GmrParams),
    Knn(KnnParams),
    Elm(ElmParams),
    Lwr(LwrParams),
}

impl Hyperparameters {
    /// A short human-readable form, e.g. `K = 9` or `k = 2, distance-weighted`;
    /// names are spelled as in the model file (`sigmoid`, not `Sigmoid`).
    ///
    /// ```
    /// use tendon_ik::learn::elm::{Activation, ElmParams};
    /// use tendon_ik::learn::knn::KnnParams;
    /// use tendon_ik::learn::model::Hyperparameters;
    /// assert_eq!(Hyperparameters::Knn(KnnParams::new(2)).summary(), "k = 2, distance-weighted");
    /// assert_eq!(Hyperparameters::Elm(ElmParams::new(45)).summary(), "H = 45, sigmoid");
    /// let rbf = ElmParams::new(9).activation(Activation::Rbf).ensemble(3);
    /// assert_eq!(Hyperparameters::Elm(rbf).summary(), "H = 9, rbf, ensemble of 3");
    /// ```
    pub fn summary(&self) -> String {
        match self {
            Self::Gmr(p) => match p.check_ref() {
                Ok(p) => format!(
                    "K = {} ({} restarts, reg {:e}{})",
                    p.n_components(),
                    p.n_restarts(),
                    p.reg_covar(),
                    match p.seeding() {
                        crate::learn::gmr::Seeding::Plain => "",
                        crate::learn::gmr::Seeding::Greedy => ", greedy seeding",
                    }
                ),
                Err(e) => format!("invalid: {e}"),
            },
            Self::Knn(p) => match p.check_ref() {
                Ok(p) => format!(
                    "k = {}, {}",
                    p.k(),
                    match p.weights() {
                        crate::learn::knn::Weights::Distance => "distance-weighted",
                        crate::learn::knn::Weights::Uniform => "uniform",
                    }
                ),
                Err(e) => format!("invalid: {e}"),
            },
            Self::Elm(p) => match p.check_ref() {
                Ok(p) => {
                    let ridge = p.ridge();
                    format!(
                        "H = {}, {}{}{}{}",
                        p.n_hidden(),
                        p.activation().name(),
                        if ridge > 0.0 {
                            format!(", ridge {ridge:.3e}")
                        } else {
                            String::new()
                        },
                        match p.ensemble() {
                            1 => String::new(),
                            n => format!(", ensemble of {n}"),
                        },
                        if p.linear() { ", linear" } else { "" }
                    )
                }
                Err(e) => format!("invalid: {e}"),
            },
            Self::Lwr(p) => match p.check_ref() {
                Ok(p) => format!(
                    "k = {}, {}, ridge {:e}, degree {}",
                    p.k(),
                    p.kernel().name(),
                    p.ridge(),
                    p.degree()
                ),
                Err(e) => format!("invalid: {e}"),
            },
        }
    }

    /// Validates the hyperparameters before any data is touched; the
    /// learner's own error is the `source()`.
    pub fn check(&self) -> Result<(), ModelError> {
        let params = |source: super::LearnerError| ModelError::Params {
            kind: self.kind(),
            source,
        };
        match self {
            Self::Gmr(p) => p.check_ref().map(|_| ()).map_err(|e| params(e.into())),
            Self::Knn(p) => p.check_ref().map(|_| ()).map_err(|e| params(e.into())),
            Self::Elm(p) => p.check_ref().map(|_| ()).map_err(|e| params(e.into())),
            Self::Lwr(p) => p.check_ref().map(|_| ()).map_err(|e| params(e.into())),
        }
    }

    /// `"gmr"`, `"knn"`, `"elm"` or `"lwr"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Gmr(_) => "gmr",
            Self::Knn(_) => "knn",
            Self::Elm(_) => "elm",
            Self::Lwr(_) => "lwr",
        }
    }
}

/// The fitted learner inside a model.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fitted {
    Gmr(Gmr),
    Knn(Knn),
    Elm(Elm),
    Lwr(Lwr),
}

impl Fitted {
    /// `"gmr"`, `"knn"`, `"elm"` or `"lwr"`, as [`Hyperparameters::kind`].
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Gmr(_) => "gmr",
            Self::Knn(_) => "knn",
            Self::Elm(_) => "elm",
            Self::Lwr(_) => "lwr",
        }
    }

    pub(super) fn regressor(&self) -> &dyn Regressor {
        match self {
            Self::Gmr(m) => m,
            Self::Knn(m) => m,
            Self::Elm(m) => m,
            Self::Lwr(m) => m,
        }
    }
}
