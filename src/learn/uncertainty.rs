//! How well a model's predictive standard deviation describes its errors.
//!
//! Every learner reports its uncertainty in one unit, the standard deviation
//! of each output in the output's own unit
//! ([`Regressor::predict_variance_into`](super::Regressor::predict_variance_into)
//! gives the variance in the learner's units; [`IkModel::predict_std`](super::model::IkModel::predict_std)
//! the standard deviation in raw units). Whether that figure means what it
//! says is the first question on a test set: if the errors were Gaussian with
//! that spread, 68.3 % of them would fall within one standard deviation and
//! 95.4 % within two.

use serde::Serialize;

use crate::matrix::RowMatrix;

/// The fraction of Gaussian errors within one standard deviation, `erf(1/sqrt 2)`.
pub const GAUSSIAN_WITHIN_1_STD: f64 = 0.682_689_492_137_085_9;
/// The fraction of Gaussian errors within two standard deviations, `erf(sqrt 2)`.
pub const GAUSSIAN_WITHIN_2_STD: f64 = 0.954_499_736_103_641_6;

/// The coverage of one output's standard deviation on a set of rows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StdCoverage {
    /// Fraction of rows with `|predicted - truth| <= std` (0.683 if calibrated).
    pub within_1_std: f64,
    /// Fraction of rows with `|predicted - truth| <= 2 std` (0.954 if calibrated).
    pub within_2_std: f64,
    /// The mean predicted standard deviation, in the output's unit.
    pub mean_std: f64,
    /// The root mean square error, in the output's unit, beside `mean_std`.
    pub rmse: f64,
}

/// The coverage per output column of `std` (`n x d`, the predicted standard
/// deviations) for the errors of `predicted` against `truth` (both `n x d`,
/// n >= 1).
///
/// ```
/// use tendon_ik::learn::uncertainty::std_coverage;
/// use tendon_ik::matrix::RowMatrix;
/// let truth = RowMatrix::from_vec(4, 1, vec![0.0, 0.0, 0.0, 0.0]).unwrap();
/// let pred = RowMatrix::from_vec(4, 1, vec![0.5, -1.5, 3.0, 1.0]).unwrap();
/// let std = RowMatrix::from_vec(4, 1, vec![1.0, 1.0, 1.0, 1.0]).unwrap();
/// let c = std_coverage(&truth, &pred, &std)[0];
/// assert_eq!((c.within_1_std, c.within_2_std, c.mean_std), (0.5, 0.75, 1.0));
/// ```
pub fn std_coverage(truth: &RowMatrix, predicted: &RowMatrix, std: &RowMatrix) -> Vec<StdCoverage> {
    let shape = |m: &RowMatrix| (m.n_rows(), m.n_cols());
    assert_eq!(
        shape(truth),
        shape(predicted),
        "std_coverage: shapes differ"
    );
    assert_eq!(shape(truth), shape(std), "std_coverage: shapes differ");
    let n = truth.n_rows().max(1) as f64;
    (0..truth.n_cols())
        .map(|j| {
            let (mut in1, mut in2, mut sum_std, mut se) = (0usize, 0usize, 0.0, 0.0);
            for ((t, p), s) in truth.rows().zip(predicted.rows()).zip(std.rows()) {
                let e = (p[j] - t[j]).abs();
                in1 += usize::from(e <= s[j]);
                in2 += usize::from(e <= 2.0 * s[j]);
                sum_std += s[j];
                se += e * e;
            }
            StdCoverage {
                within_1_std: in1 as f64 / n,
                within_2_std: in2 as f64 / n,
                mean_std: sum_std / n,
                rmse: (se / n).sqrt(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Errors drawn at evenly spaced Gaussian quantiles cover as a Gaussian does.
    #[test]
    fn gaussian_errors_with_their_own_std_cover_68_and_95_percent() {
        let n = 20_000;
        // A stratified Gaussian sample: the inverse CDF by bisection.
        let phi = |x: f64| 0.5 * (1.0 + erf(x / std::f64::consts::SQRT_2));
        let inv = |p: f64| {
            let (mut lo, mut hi) = (-10.0, 10.0);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if phi(mid) < p { lo = mid } else { hi = mid }
            }
            0.5 * (lo + hi)
        };
        let sigma = 2.5;
        let e: Vec<f64> = (0..n)
            .map(|i| sigma * inv((i as f64 + 0.5) / n as f64))
            .collect();
        let truth = RowMatrix::zeros(n, 1);
        let pred = RowMatrix::from_vec(n, 1, e).unwrap();
        let std = RowMatrix::from_vec(n, 1, vec![sigma; n]).unwrap();
        let c = std_coverage(&truth, &pred, &std)[0];
        assert!(
            (c.within_1_std - GAUSSIAN_WITHIN_1_STD).abs() < 1e-3,
            "{c:?}"
        );
        assert!(
            (c.within_2_std - GAUSSIAN_WITHIN_2_STD).abs() < 1e-3,
            "{c:?}"
        );
        assert!((c.rmse - sigma).abs() < 1e-2, "{c:?}");
    }

    /// Abramowitz and Stegun 7.1.26, good to 1.5e-7: enough for a test.
    fn erf(x: f64) -> f64 {
        let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
        let y = 1.0
            - t * (0.254_829_592
                + t * (-0.284_496_736
                    + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))))
                * (-x * x).exp();
        y.copysign(x)
    }
}
