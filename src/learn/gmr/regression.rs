//! Gaussian mixture regression: a joint mixture conditioned on its inputs
//! (the paper's equations 5 and 12), with the conditional variance and the
//! input marginal's density as novelty.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::errors::GmrError;
use super::hyperparams::GmrValidParams;
use super::mixture::Gmm;
use super::mvn::{GaussianFactor, OnlineLogSumExp, condition, logsumexp};
use crate::learn::data::{DataError, check_paired, check_row};
use crate::learn::{Learner, Novelty, Regressor};
use crate::matrix::RowMatrix;

/// Outputs up to this width get their variance without touching the heap.
pub const MAX_STACK_OUTPUTS: usize = 16;

/// One component prepared for regression (the paper's eq. 12 terms).
#[derive(Debug, Clone, PartialEq)]
struct RegressionComponent {
    /// `ln w_k`.
    log_weight: f64,
    /// Input marginal `N(x_e | mu_e, Sigma_ee)`.
    input: GaussianFactor,
    /// `A_k`, `d_out x d_in` row-major.
    a: Vec<f64>,
    /// `B_k`, `d_out`.
    b: Vec<f64>,
    /// Diagonal of the conditional covariance, `d_out`.
    cond_var: Vec<f64>,
}

impl RegressionComponent {
    #[inline]
    fn mean_at(&self, j: usize, x: &[f64]) -> f64 {
        let d_in = self.input.dim();
        let row = &self.a[j * d_in..(j + 1) * d_in];
        self.b[j] + row.iter().zip(x).map(|(a, x)| a * x).sum::<f64>()
    }
}

/// Gaussian mixture regression: a [`Gmm`] on joint `[input, output]` rows read
/// as the conditional distribution of the last `n_outputs` coordinates given
/// the first `n_inputs`.
///
/// The mean is the paper's eq. 5 (equivalently eq. 12,
/// `sum_k h_k(x) (A_k x + B_k)`). The covariance is the law of total
/// covariance of the conditional mixture,
/// `sum_k h_k (Sigma_k,cond + m_k m_k^T) - m m^T`, which also counts the spread
/// between component regressions; the paper's `sum_k h_k^2 Sigma_k,cond` treats
/// the components as independent estimates and underestimates the spread
/// where components disagree, so it is not used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GmrFile", into = "GmrFile")]
pub struct Gmr {
    gmm: Gmm,
    n_inputs: usize,
    components: Vec<RegressionComponent>,
}

#[derive(Serialize, Deserialize)]
struct GmrFile {
    n_inputs: usize,
    gmm: Gmm,
}

impl From<Gmr> for GmrFile {
    fn from(g: Gmr) -> Self {
        Self {
            n_inputs: g.n_inputs,
            gmm: g.gmm,
        }
    }
}

impl TryFrom<GmrFile> for Gmr {
    type Error = GmrError;

    fn try_from(f: GmrFile) -> Result<Self, GmrError> {
        Gmr::from_gmm(f.gmm, f.n_inputs)
    }
}

impl Gmr {
    /// Regression from a mixture on `d` coordinates, the first `n_inputs`
    /// (`1 <= n_inputs < d`) being the inputs.
    pub fn from_gmm(gmm: Gmm, n_inputs: usize) -> Result<Self, GmrError> {
        let d = gmm.n_features();
        if n_inputs == 0 || n_inputs >= d {
            return Err(GmrError::InvalidParts(format!(
                "n_inputs = {n_inputs} must be between 1 and {} for {d}-dimensional components",
                d.saturating_sub(1)
            )));
        }
        let n_out = d - n_inputs;
        let mut components = Vec::with_capacity(gmm.n_components());
        for (k, (m, c)) in gmm.means.iter().zip(&gmm.covariances).enumerate() {
            let not_pd = || {
                GmrError::InvalidParts(format!(
                    "input block of covariance {k} is not positive definite"
                ))
            };
            let cond = condition(m, c, n_inputs).ok_or_else(not_pd)?;
            let mu_e = m.rows(0, n_inputs).into_owned();
            let see = c.view((0, 0), (n_inputs, n_inputs)).into_owned();
            let input = GaussianFactor::new(&mu_e, &see).ok_or_else(not_pd)?;
            components.push(RegressionComponent {
                log_weight: gmm.log_weights[k],
                input,
                a: cond.a.transpose().iter().copied().collect(),
                b: cond.b.iter().copied().collect(),
                cond_var: (0..n_out).map(|j| cond.covariance[(j, j)]).collect(),
            });
        }
        Ok(Self {
            gmm,
            n_inputs,
            components,
        })
    }

    /// [`Gmm::from_parts`] then [`Gmr::from_gmm`].
    pub fn from_parts(
        weights: Vec<f64>,
        means: Vec<DVector<f64>>,
        covariances: Vec<DMatrix<f64>>,
        n_inputs: usize,
    ) -> Result<Self, GmrError> {
        Self::from_gmm(Gmm::from_parts(weights, means, covariances)?, n_inputs)
    }

    /// The joint mixture.
    pub fn gmm(&self) -> &Gmm {
        &self.gmm
    }

    /// Writes `sum_k h_k (A_k x + B_k)` into `mean` and returns `ln p(x)`.
    #[inline]
    fn mean_into(&self, x: &[f64], mean: &mut [f64]) -> f64 {
        self.mix_into(x, mean, |c, j| c.mean_at(j, x))
    }

    /// Writes `sum_k h_k(x) term(k, j)` into `out[j]` for every `j`, and
    /// returns the log-sum-exp of `ln w_k + ln N(x | mu_e, Sigma_ee)`, i.e.
    /// `ln p(x)`: the responsibilities are never formed, each sum is kept
    /// relative to the largest term seen so far (see [`OnlineLogSumExp`]).
    /// When every component's density underflows (an input absurdly far
    /// away) the responsibilities fall back to the weights, so no NaN comes
    /// out. The one place the regression guards its weighting.
    #[inline]
    fn mix_into(
        &self,
        x: &[f64],
        out: &mut [f64],
        term: impl Fn(&RegressionComponent, usize) -> f64,
    ) -> f64 {
        out.fill(0.0);
        let mut lse = OnlineLogSumExp::new();
        for c in &self.components {
            let (rescale, w) = lse.push(c.log_weight + c.input.log_density(x));
            if rescale != 1.0 {
                out.iter_mut().for_each(|o| *o *= rescale);
            }
            if w != 0.0 {
                for (j, o) in out.iter_mut().enumerate() {
                    *o += w * term(c, j);
                }
            }
        }
        let norm = lse.scaled_sum();
        if norm > 0.0 {
            out.iter_mut().for_each(|o| *o /= norm);
        } else {
            for c in &self.components {
                let w = c.log_weight.exp();
                for (j, o) in out.iter_mut().enumerate() {
                    *o += w * term(c, j);
                }
            }
        }
        lse.value()
    }

    /// Responsibilities `h_k(x)` of every component for input `x` (length `n_inputs`).
    pub fn responsibilities(&self, x: &[f64]) -> Result<Vec<f64>, GmrError> {
        check_row("query", x, self.n_inputs)?;
        let logs: Vec<f64> = self
            .components
            .iter()
            .map(|c| c.log_weight + c.input.log_density(x))
            .collect();
        let z = logsumexp(&logs);
        if z == f64::NEG_INFINITY {
            return Ok(self.gmm.weights.clone());
        }
        Ok(logs.iter().map(|l| (l - z).exp()).collect())
    }

    /// Conditional mean (length `n_outputs`) and full conditional covariance
    /// (`n_outputs x n_outputs`, law of total covariance) at input `x`.
    pub fn conditional(&self, x: &[f64]) -> Result<(DVector<f64>, DMatrix<f64>), GmrError> {
        let h = self.responsibilities(x)?;
        let (d_in, d_out) = (self.n_inputs, self.n_outputs());
        let xe = DVector::from_column_slice(x);
        let mut mean = DVector::zeros(d_out);
        let mut second = DMatrix::zeros(d_out, d_out);
        for ((hk, m), c) in h.iter().zip(&self.gmm.means).zip(&self.gmm.covariances) {
            let cond = condition(m, c, d_in).ok_or_else(|| {
                GmrError::InvalidParts(
                    "input block of a covariance is not positive definite".into(),
                )
            })?;
            let mk = &cond.a * &xe + &cond.b;
            second += (&cond.covariance + &mk * mk.transpose()) * *hk;
            mean += mk * *hk;
        }
        let cov = second - &mean * mean.transpose();
        Ok((mean, cov))
    }

    /// [`Regressor::predict_into`] with the width and finiteness of `x` and
    /// the width of `out` checked.
    pub fn predict_checked(&self, x: &[f64], out: &mut [f64]) -> Result<(), GmrError> {
        check_row("query", x, self.n_inputs)?;
        if out.len() != self.n_outputs() {
            return Err(DataError::WidthMismatch {
                what: "output buffer",
                expected: self.n_outputs(),
                found: out.len(),
            }
            .into());
        }
        self.predict_into(x, out);
        Ok(())
    }

    fn variance_with(&self, x: &[f64], mean: &mut [f64], variance: &mut [f64]) {
        self.mean_into(x, mean);
        let mean = &*mean;
        self.mix_into(x, variance, |c, j| {
            let dm = c.mean_at(j, x) - mean[j];
            c.cond_var[j] + dm * dm
        });
    }
}

impl Regressor for Gmr {
    fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    fn n_outputs(&self) -> usize {
        self.gmm.n_features() - self.n_inputs
    }

    /// Conditional mean (eq. 5). `input` must be finite and of length
    /// `n_inputs`, `output` of length `n_outputs` (other widths give
    /// meaningless numbers, never a panic in release); see [`Gmr::predict_checked`].
    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        debug_assert_eq!(input.len(), self.n_inputs);
        debug_assert_eq!(output.len(), self.n_outputs());
        self.mean_into(input, output);
    }

    /// Diagonal of the conditional covariance, written as
    /// `sum_k h_k (Sigma_k,cond,jj + (m_kj - m_j)^2)` (the law of total
    /// variance, never negative). Allocation-free up to
    /// [`MAX_STACK_OUTPUTS`] outputs; wider models use one heap buffer.
    fn predict_variance_into(&self, input: &[f64], variance: &mut [f64]) -> bool {
        let d_out = self.n_outputs();
        if d_out <= MAX_STACK_OUTPUTS {
            let mut mean = [0.0; MAX_STACK_OUTPUTS];
            self.variance_with(input, &mut mean[..d_out], variance);
        } else {
            let mut mean = vec![0.0; d_out];
            self.variance_with(input, &mut mean, variance);
        }
        true
    }

    /// `ln p(x_e)` under the input marginal `sum_k w_k N(x_e | mu_e,k, Sigma_ee,k)`.
    fn novelty(&self, input: &[f64]) -> Novelty {
        let mut lse = OnlineLogSumExp::new();
        for c in &self.components {
            lse.push(c.log_weight + c.input.log_density(input));
        }
        Novelty::InputLogDensity(lse.value())
    }
}

impl Learner for GmrValidParams {
    type Model = Gmr;
    type Error = GmrError;

    /// Fits the mixture on `[inputs | outputs]` (`n x (d_in + d_out)`).
    fn fit(&self, inputs: &RowMatrix, outputs: &RowMatrix) -> Result<Gmr, GmrError> {
        check_paired(inputs, outputs)?;
        let d = inputs.n_cols() + outputs.n_cols();
        let mut joint = Vec::with_capacity(inputs.n_rows() * d);
        for (a, b) in inputs.rows().zip(outputs.rows()) {
            joint.extend_from_slice(a);
            joint.extend_from_slice(b);
        }
        let joint = RowMatrix::from_vec(inputs.n_rows(), d, joint)
            .map_err(|e| GmrError::InvalidParts(e.to_string()))?;
        Gmr::from_gmm(self.gmm().fit(&joint)?, inputs.n_cols())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two components on one input and one output, with different slopes.
    fn two_lines() -> Gmr {
        Gmr::from_parts(
            vec![0.3, 0.7],
            vec![
                DVector::from_vec(vec![0.0, 0.0]),
                DVector::from_vec(vec![2.0, 4.0]),
            ],
            vec![
                DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.5, 1.0]),
                DMatrix::from_row_slice(2, 2, &[0.5, -0.2, -0.2, 0.3]),
            ],
            1,
        )
        .unwrap()
    }

    #[test]
    fn the_mix_weights_by_responsibility_and_falls_back_to_the_weights() {
        let g = two_lines();
        let x = [0.7];
        let h = g.responsibilities(&x).unwrap();
        let mut out = [0.0];
        let ln_p = g.mix_into(&x, &mut out, |c, j| c.mean_at(j, &x));
        let direct: f64 = h
            .iter()
            .zip(&g.components)
            .map(|(h, c)| h * c.mean_at(0, &x))
            .sum();
        assert!((out[0] - direct).abs() < 1e-12, "{} vs {direct}", out[0]);
        assert_eq!(g.novelty(&x), Novelty::InputLogDensity(ln_p));
        assert!(ln_p.is_finite());

        // So far out that every density underflows to zero: the weights take over.
        let far = [1e160];
        let ln_p = g.mix_into(&far, &mut out, |c, j| c.mean_at(j, &far));
        assert_eq!(ln_p, f64::NEG_INFINITY);
        let by_weight =
            0.3 * g.components[0].mean_at(0, &far) + 0.7 * g.components[1].mean_at(0, &far);
        assert!(out[0].is_finite());
        assert!(
            (out[0] - by_weight).abs() <= 1e-12 * by_weight.abs(),
            "{} vs {by_weight}",
            out[0]
        );
        // The spread between the two lines out there squares past f64's
        // range: the variance may be +inf, but never NaN.
        let mut var = [0.0];
        assert!(g.predict_variance_into(&far, &mut var));
        assert!(var[0] >= 0.0, "{var:?}");
    }
}
