//! Hyperparameters of the mixture fit, validated by `check()` before any work.

use serde::{Deserialize, Serialize};

use super::errors::GmrError;

/// How to fit a [`Gmm`](super::Gmm) by EM. Defaults follow scikit-learn's
/// `GaussianMixture` (`tol = 1e-3`, `reg_covar = 1e-6`, `max_iter = 100`) except
/// that several restarts are the default, as the issue asks.
///
/// ```
/// use tendon_ik::learn::gmr::GmmParams;
/// let p = GmmParams::new(9).seed(7).n_restarts(2);
/// assert!(p.check().is_ok());
/// assert!(GmmParams::new(0).check().is_err());
/// assert!(GmmParams::new(3).tol(-1.0).check().is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GmmParams {
    pub n_components: usize,
    pub seed: u64,
    pub n_restarts: usize,
    pub max_iter: usize,
    pub tol: f64,
    pub reg_covar: f64,
}

impl GmmParams {
    pub fn new(n_components: usize) -> Self {
        Self {
            n_components,
            seed: 0,
            n_restarts: 3,
            max_iter: 100,
            tol: 1e-3,
            reg_covar: 1e-6,
        }
    }

    pub fn n_components(mut self, n_components: usize) -> Self {
        self.n_components = n_components;
        self
    }

    /// Seed of the k-means++ initialisation; restart `r` uses ChaCha stream `r`.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Independent EM runs from different initialisations; the one with the
    /// highest training log-likelihood is kept.
    pub fn n_restarts(mut self, n_restarts: usize) -> Self {
        self.n_restarts = n_restarts;
        self
    }

    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.max_iter = max_iter;
        self
    }

    /// EM stops when the mean log-likelihood per sample changes by less than this.
    pub fn tol(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }

    /// Added to every covariance diagonal after each M-step so that a
    /// component collapsing onto few (or duplicated) points stays invertible.
    pub fn reg_covar(mut self, reg_covar: f64) -> Self {
        self.reg_covar = reg_covar;
        self
    }

    /// Validates every field, naming the first bad one and what to change.
    pub fn check(&self) -> Result<(), GmrError> {
        let bad = |field, value: String, expected| {
            Err(GmrError::InvalidParam {
                field,
                value,
                expected,
            })
        };
        if self.n_components == 0 {
            return bad("n_components", "0".into(), "set n_components to 1 or more");
        }
        if self.n_restarts == 0 {
            return bad("n_restarts", "0".into(), "set n_restarts to 1 or more");
        }
        if self.max_iter == 0 {
            return bad("max_iter", "0".into(), "set max_iter to 1 or more");
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return bad(
                "tol",
                self.tol.to_string(),
                "set tol to a finite value >= 0 (e.g. 1e-3)",
            );
        }
        if !(self.reg_covar.is_finite() && self.reg_covar >= 0.0) {
            return bad(
                "reg_covar",
                self.reg_covar.to_string(),
                "set reg_covar to a finite value >= 0 (e.g. 1e-6)",
            );
        }
        Ok(())
    }
}

impl Default for GmmParams {
    /// The paper's nine components.
    fn default() -> Self {
        Self::new(9)
    }
}

/// Hyperparameters of Gaussian mixture regression: the mixture fit on the joint
/// `[input, output]` rows. Fit with [`Learner::fit`](crate::learn::Learner::fit).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GmrParams {
    pub gmm: GmmParams,
}

impl GmrParams {
    pub fn new(n_components: usize) -> Self {
        Self {
            gmm: GmmParams::new(n_components),
        }
    }

    pub fn seed(mut self, seed: u64) -> Self {
        self.gmm.seed = seed;
        self
    }

    pub fn n_restarts(mut self, n_restarts: usize) -> Self {
        self.gmm.n_restarts = n_restarts;
        self
    }

    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.gmm.max_iter = max_iter;
        self
    }

    pub fn tol(mut self, tol: f64) -> Self {
        self.gmm.tol = tol;
        self
    }

    pub fn reg_covar(mut self, reg_covar: f64) -> Self {
        self.gmm.reg_covar = reg_covar;
        self
    }

    pub fn check(&self) -> Result<(), GmrError> {
        self.gmm.check()
    }
}

impl From<GmmParams> for GmrParams {
    fn from(gmm: GmmParams) -> Self {
        Self { gmm }
    }
}
