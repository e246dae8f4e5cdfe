//! Conditioning a joint Gaussian on its leading coordinates: the affine map
//! and the covariance that Gaussian mixture regression applies per component.

use nalgebra::{DMatrix, DVector};

/// The Gaussian of the last `d - n_inputs` coordinates given the first
/// `n_inputs`, as an affine map: `mean(x_e) = a * x_e + b`, constant covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditional {
    /// `Sigma_me Sigma_ee^-1`, `d_out x d_in` (the paper's `A_k` of eq. 12).
    pub a: DMatrix<f64>,
    /// `mu_m - a mu_e`, length `d_out` (the paper's `B_k`).
    pub b: DVector<f64>,
    /// `Sigma_mm - Sigma_me Sigma_ee^-1 Sigma_em`, `d_out x d_out`.
    pub covariance: DMatrix<f64>,
}

/// Regression coefficients `Sigma_me Sigma_ee^-1` of a joint covariance
/// (`d x d`) split after `n_inputs`; `None` when `Sigma_ee` is not positive definite.
pub fn regression_coefficients(covariance: &DMatrix<f64>, n_inputs: usize) -> Option<DMatrix<f64>> {
    let d = covariance.nrows();
    let see = covariance.view((0, 0), (n_inputs, n_inputs)).into_owned();
    let sem = covariance
        .view((0, n_inputs), (n_inputs, d - n_inputs))
        .into_owned();
    // Sigma_ee^-1 Sigma_em = (Sigma_me Sigma_ee^-1)^T, Sigma_ee symmetric.
    let chol = see.cholesky()?;
    Some(chol.solve(&sem).transpose())
}

/// Conditions `N(mean, covariance)` (`d`, `d x d`) on its first `n_inputs`
/// coordinates (`0 < n_inputs < d`).
pub fn condition(
    mean: &DVector<f64>,
    covariance: &DMatrix<f64>,
    n_inputs: usize,
) -> Option<Conditional> {
    let d = mean.len();
    let n_out = d - n_inputs;
    let a = regression_coefficients(covariance, n_inputs)?;
    let mu_e = mean.rows(0, n_inputs);
    let mu_m = mean.rows(n_inputs, n_out);
    let b = mu_m - &a * mu_e;
    let smm = covariance.view((n_inputs, n_inputs), (n_out, n_out));
    let sem = covariance.view((0, n_inputs), (n_inputs, n_out));
    let mut cov = smm - &a * sem;
    // Symmetrise: the product above is symmetric only up to rounding.
    cov = (&cov + cov.transpose()) * 0.5;
    Some(Conditional {
        a,
        b,
        covariance: cov,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conditioning_a_bivariate_gaussian_gives_the_textbook_line() {
        // x ~ N(1, 4), y = 0.5 x + noise(var 1): cov(x, y) = 2, var(y) = 2.
        let mean = DVector::from_vec(vec![1.0, 0.5]);
        let cov = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 2.0, 2.0]);
        let c = condition(&mean, &cov, 1).unwrap();
        assert!((c.a[(0, 0)] - 0.5).abs() < 1e-15);
        assert!((c.b[0] - 0.0).abs() < 1e-15);
        assert!((c.covariance[(0, 0)] - 1.0).abs() < 1e-15);
    }
}
