//! The fitted Gaussian mixture: its parameters, their validation and file
//! form, and its log density and information criteria.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::columns::Columns;
use super::em::e_step;
use super::errors::GmrError;
use super::mvn::{GaussianFactor, OnlineLogSumExp};
use crate::learn::data::{check_matrix, check_row, check_width};
use crate::matrix::RowMatrix;

/// Tolerance on `sum(weights) = 1` for parameters given from outside.
const WEIGHT_SUM_TOL: f64 = 1e-6;

/// A fitted Gaussian mixture on `d`-dimensional rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GmmFile", into = "GmmFile")]
pub struct Gmm {
    pub(super) weights: Vec<f64>,
    pub(super) means: Vec<DVector<f64>>,
    pub(super) covariances: Vec<DMatrix<f64>>,
    pub(super) n_iter: usize,
    pub(super) converged: bool,
    // Derived from the above, rebuilt on load.
    pub(super) log_weights: Vec<f64>,
    pub(super) factors: Vec<GaussianFactor>,
}

/// What a model file stores for a [`Gmm`]: only the parameters.
#[derive(Serialize, Deserialize)]
struct GmmFile {
    weights: Vec<f64>,
    /// `K` rows of length `d`.
    means: Vec<Vec<f64>>,
    /// `K` matrices of `d` rows of length `d`.
    covariances: Vec<Vec<Vec<f64>>>,
    n_iter: usize,
    converged: bool,
}

impl From<Gmm> for GmmFile {
    fn from(g: Gmm) -> Self {
        Self {
            weights: g.weights,
            means: g
                .means
                .iter()
                .map(|m| m.iter().copied().collect())
                .collect(),
            covariances: g
                .covariances
                .iter()
                .map(|c| c.row_iter().map(|r| r.iter().copied().collect()).collect())
                .collect(),
            n_iter: g.n_iter,
            converged: g.converged,
        }
    }
}

impl TryFrom<GmmFile> for Gmm {
    type Error = GmrError;

    fn try_from(f: GmmFile) -> Result<Self, GmrError> {
        let d = f.means.first().map_or(0, Vec::len);
        let mut means = Vec::with_capacity(f.means.len());
        for (k, m) in f.means.into_iter().enumerate() {
            if m.len() != d {
                return Err(GmrError::InvalidParts(format!(
                    "mean {k} has length {}, expected {d}",
                    m.len()
                )));
            }
            means.push(DVector::from_vec(m));
        }
        let mut covariances = Vec::with_capacity(f.covariances.len());
        for (k, c) in f.covariances.into_iter().enumerate() {
            if c.len() != d || c.iter().any(|r| r.len() != d) {
                return Err(GmrError::InvalidParts(format!(
                    "covariance {k} is not {d} x {d}"
                )));
            }
            covariances.push(DMatrix::from_row_iterator(d, d, c.into_iter().flatten()));
        }
        Gmm::build(f.weights, means, covariances, f.n_iter, f.converged)
    }
}

impl Gmm {
    /// A mixture from given parameters: `weights` (K, non-negative, summing to
    /// 1), `means` (K vectors of length d), `covariances` (K symmetric positive
    /// definite `d x d` matrices).
    ///
    /// ```
    /// use nalgebra::{DMatrix, DVector};
    /// use tendon_ik::learn::gmr::Gmm;
    /// let g = Gmm::from_parts(
    ///     vec![1.0],
    ///     vec![DVector::from_vec(vec![0.0, 0.0])],
    ///     vec![DMatrix::identity(2, 2)],
    /// ).unwrap();
    /// let ll = g.log_density(&[0.0, 0.0]).unwrap();
    /// assert!((ll + (2.0 * std::f64::consts::PI).ln()).abs() < 1e-12);
    /// assert!(Gmm::from_parts(vec![1.0], vec![DVector::zeros(2)], vec![-DMatrix::identity(2, 2)]).is_err());
    /// ```
    pub fn from_parts(
        weights: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
    ) -> Result<Self, GmrError> {
        Self::build(weights, means, covariances, 0, false)
    }

    fn build(
        weights: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
        n_iter: usize,
        converged: bool,
    ) -> Result<Self, GmrError> {
        let k = weights.len();
        let invalid = |msg: String| Err(GmrError::InvalidParts(msg));
        if k == 0 {
            return invalid("no components".into());
        }
        if means.len() != k || covariances.len() != k {
            return invalid(format!(
                "{k} weights but {} means and {} covariances",
                means.len(),
                covariances.len()
            ));
        }
        let d = means[0].len();
        if d == 0 {
            return invalid("means have length 0".into());
        }
        if let Some(i) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return invalid(format!("weight {i} is {}, expected >= 0", weights[i]));
        }
        let total: f64 = weights.iter().sum();
        if (total - 1.0).abs() > WEIGHT_SUM_TOL {
            return invalid(format!("weights sum to {total}, expected 1"));
        }
        let mut factors = Vec::with_capacity(k);
        for (i, (m, c)) in means.iter().zip(&covariances).enumerate() {
            if m.len() != d || c.nrows() != d || c.ncols() != d {
                return invalid(format!("component {i} is not of dimension {d}"));
            }
            if m.iter().chain(c.iter()).any(|v| !v.is_finite()) {
                return invalid(format!("component {i} has a non-finite value"));
            }
            let scale = c.amax().max(f64::MIN_POSITIVE);
            if (c - c.transpose()).amax() > 1e-9 * scale {
                return invalid(format!("covariance {i} is not symmetric"));
            }
            match GaussianFactor::new(m, c) {
                Some(f) => factors.push(f),
                None => return invalid(format!("covariance {i} is not positive definite")),
            }
        }
        Ok(Self {
            log_weights: weights.iter().map(|w| w.ln()).collect(),
            weights,
            means,
            covariances,
            n_iter,
            converged,
            factors,
        })
    }

    pub fn n_components(&self) -> usize {
        self.weights.len()
    }

    /// Dimension `d` of the rows the mixture models.
    pub fn n_features(&self) -> usize {
        self.means[0].len()
    }

    /// Mixing weights, length K, summing to 1.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// K means of length d.
    pub fn means(&self) -> &[DVector<f64>] {
        &self.means
    }

    /// K full `d x d` covariances (regularisation included).
    pub fn covariances(&self) -> &[DMatrix<f64>] {
        &self.covariances
    }

    /// EM iterations run by the kept restart (0 for [`Gmm::from_parts`]).
    pub fn n_iter(&self) -> usize {
        self.n_iter
    }

    /// Whether the kept restart met `tol` before `max_iter`.
    pub fn converged(&self) -> bool {
        self.converged
    }

    /// Free parameters with full covariances: `K d (d + 1) / 2 + K d + K - 1`,
    /// as scikit-learn's `_n_parameters`.
    pub fn n_parameters(&self) -> usize {
        let (k, d) = (self.n_components(), self.n_features());
        k * d * (d + 1) / 2 + k * d + k - 1
    }

    #[inline]
    fn log_density_unchecked(&self, x: &[f64]) -> f64 {
        let mut lse = OnlineLogSumExp::new();
        for (lw, f) in self.log_weights.iter().zip(&self.factors) {
            lse.push(lw + f.log_density(x));
        }
        lse.value()
    }

    /// `ln p(x)` of one row of length `d`.
    pub fn log_density(&self, x: &[f64]) -> Result<f64, GmrError> {
        check_row("row", x, self.n_features())?;
        Ok(self.log_density_unchecked(x))
    }

    /// Mean over the rows of `x` (`n x d`) of `ln p(row)`: scikit-learn's `score`.
    pub fn mean_log_likelihood(&self, x: &RowMatrix) -> Result<f64, GmrError> {
        check_width("data", x, self.n_features())?;
        check_matrix("data", x)?;
        if x.is_empty() {
            return Err(GmrError::TooFewRows {
                rows: 0,
                n_components: self.n_components(),
            });
        }
        Ok(e_step(&Columns::new(x), self, false).ll / x.n_rows() as f64)
    }

    /// Bayesian information criterion on `x` (`n x d`), lower is better:
    /// `-2 n score + n_parameters ln n`.
    pub fn bic(&self, x: &RowMatrix) -> Result<f64, GmrError> {
        Ok(self.bic_of(self.mean_log_likelihood(x)?, x.n_rows()))
    }

    pub(super) fn bic_of(&self, mean_log_likelihood: f64, n_rows: usize) -> f64 {
        let n = n_rows as f64;
        -2.0 * mean_log_likelihood * n + self.n_parameters() as f64 * n.ln()
    }

    pub(super) fn aic_of(&self, mean_log_likelihood: f64, n_rows: usize) -> f64 {
        let n = n_rows as f64;
        -2.0 * mean_log_likelihood * n + 2.0 * self.n_parameters() as f64
    }

    /// Akaike information criterion on `x` (`n x d`): `-2 n score + 2 n_parameters`.
    pub fn aic(&self, x: &RowMatrix) -> Result<f64, GmrError> {
        Ok(self.aic_of(self.mean_log_likelihood(x)?, x.n_rows()))
    }
}
