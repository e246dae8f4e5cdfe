//! Per-output regression metrics, and the paper's "prediction accuracy".
//!
//! The paper reports accuracy in percent without defining it. We read it as the
//! ELM reference code reports regression accuracy: `100 * (1 - RMSE)` where the
//! RMSE is taken on outputs normalised to [-1, 1] with the training scaler
//! (docs/METRICS.md explains why this reading fits the paper's Table 1).

use serde::Serialize;

use crate::dataset::scaling::MinMaxScaler;
use crate::matrix::RowMatrix;

/// Scores of one output column.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutputMetrics {
    /// Root mean square error in the output's own units.
    pub rmse: f64,
    /// Mean absolute error in the output's own units.
    pub mae: f64,
    /// Coefficient of determination (1 is perfect, 0 is the mean predictor).
    pub r2: f64,
    /// RMSE of the output normalised to [-1, 1] by the training scaler.
    pub rmse_normalized: f64,
    /// The paper's prediction accuracy: `100 * (1 - rmse_normalized)`.
    pub accuracy_pct: f64,
}

/// Scores every column of `predicted` against `truth` (both `n x d`, n >= 1).
/// `scaler` is the training scaler of the outputs, used for the normalised RMSE.
///
/// ```
/// use tendon_ik::dataset::scaling::MinMaxScaler;
/// use tendon_ik::learn::metrics::score;
/// use tendon_ik::matrix::RowMatrix;
/// let truth = RowMatrix::from_vec(2, 1, vec![0.0, 10.0]).unwrap();
/// let pred = RowMatrix::from_vec(2, 1, vec![1.0, 9.0]).unwrap();
/// let scaler = MinMaxScaler::fit(&truth).unwrap(); // half range 5
/// let m = &score(&truth, &pred, &scaler)[0];
/// assert_eq!(m.rmse, 1.0);
/// assert!((m.accuracy_pct - 80.0).abs() < 1e-12);
/// ```
pub fn score(
    truth: &RowMatrix,
    predicted: &RowMatrix,
    scaler: &MinMaxScaler,
) -> Vec<OutputMetrics> {
    assert_eq!(
        truth.n_rows(),
        predicted.n_rows(),
        "score: row counts differ"
    );
    assert_eq!(
        truth.n_cols(),
        predicted.n_cols(),
        "score: column counts differ"
    );
    let n = truth.n_rows() as f64;
    (0..truth.n_cols())
        .map(|j| {
            let half = scaler.half_range(j);
            // The sums in the output's units, or, where a square of them
            // overflows (errors past about 1e154, which the data may hold),
            // the same sums in half-ranges, scaled back after the root.
            let (mut sums, mut unit) = (column_sums(truth, predicted, j, 1.0), 1.0);
            if !(sums.se.is_finite() && sums.ss_tot.is_finite() && sums.ae.is_finite()) {
                (sums, unit) = (column_sums(truth, predicted, j, half), half);
            }
            let rmse = (sums.se / n).sqrt() * unit;
            let rmse_normalized = rmse / half;
            OutputMetrics {
                rmse,
                mae: sums.ae / n * unit,
                // A constant truth column has no variance to explain: score 1 if hit, else 0.
                r2: if sums.ss_tot > 0.0 {
                    1.0 - sums.se / sums.ss_tot
                } else if sums.se == 0.0 {
                    1.0
                } else {
                    0.0
                },
                rmse_normalized,
                accuracy_pct: 100.0 * (1.0 - rmse_normalized),
            }
        })
        .collect()
}

/// The squared and absolute errors and the truth's squared deviations of
/// column `j`, each value divided by `unit` first.
struct Sums {
    se: f64,
    ae: f64,
    ss_tot: f64,
}

fn column_sums(truth: &RowMatrix, predicted: &RowMatrix, j: usize, unit: f64) -> Sums {
    let n = truth.n_rows() as f64;
    let (mut se, mut ae, mut mean) = (0.0, 0.0, 0.0);
    for i in 0..truth.n_rows() {
        let e = predicted.get(i, j) / unit - truth.get(i, j) / unit;
        se += e * e;
        ae += e.abs();
        mean += truth.get(i, j) / unit;
    }
    mean /= n;
    let ss_tot: f64 = (0..truth.n_rows())
        .map(|i| (truth.get(i, j) / unit - mean).powi(2))
        .sum();
    Sums { se, ae, ss_tot }
}

/// The first figure of `metrics` that is not a finite number, as
/// `(output index, metric name, value)`: errors that overflow `f64` make
/// them infinite or NaN, and such a figure must never be reported.
pub fn first_non_finite(metrics: &[OutputMetrics]) -> Option<(usize, &'static str, f64)> {
    metrics.iter().enumerate().find_map(|(j, m)| {
        [
            ("RMSE", m.rmse),
            ("MAE", m.mae),
            ("R2", m.r2),
            ("normalised RMSE", m.rmse_normalized),
            ("accuracy", m.accuracy_pct),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        .map(|(name, v)| (j, name, v))
    })
}

/// The accuracy of one RMSE over every normalised output at once,
/// `100 * (1 - sqrt(mean_j rmse_normalized_j^2))`: what the ELM reference
/// code reports, and so the reading of the paper's single ELM figure
/// (docs/METRICS.md). The outputs were scored on the same rows.
///
/// ```
/// use tendon_ik::dataset::scaling::MinMaxScaler;
/// use tendon_ik::learn::metrics::{pooled_accuracy_pct, score};
/// use tendon_ik::matrix::RowMatrix;
/// let truth = RowMatrix::from_vec(2, 2, vec![0.0, 0.0, 10.0, 10.0]).unwrap();
/// let pred = RowMatrix::from_vec(2, 2, vec![1.0, 0.0, 9.0, 10.0]).unwrap();
/// let m = score(&truth, &pred, &MinMaxScaler::fit(&truth).unwrap());
/// // Normalised RMSEs 0.2 and 0: pooled sqrt(0.02) = 0.1414.
/// assert!((pooled_accuracy_pct(&m) - 100.0 * (1.0 - 0.02f64.sqrt())).abs() < 1e-12);
/// ```
pub fn pooled_accuracy_pct(metrics: &[OutputMetrics]) -> f64 {
    let mean_sq = metrics
        .iter()
        .map(|m| m.rmse_normalized.powi(2))
        .sum::<f64>()
        / metrics.len() as f64;
    100.0 * (1.0 - mean_sq.sqrt())
}

/// Root mean square of the Euclidean distances between paired 3-D points
/// (the paper's tracking error, equation 16).
pub fn rmse_3d(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len(), "rmse_3d: lengths differ");
    if a.is_empty() {
        return 0.0;
    }
    let se: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>())
        .sum();
    (se / a.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn perfect_prediction_scores_full_marks() {
        let t = RowMatrix::from_vec(3, 2, vec![0., 1., 2., 5., 4., 3.]).unwrap();
        let s = MinMaxScaler::fit(&t).unwrap();
        for m in score(&t, &t, &s) {
            assert_eq!(m.rmse, 0.0);
            assert_eq!(m.r2, 1.0);
            assert_eq!(m.accuracy_pct, 100.0);
        }
    }

    #[test]
    fn mean_predictor_has_zero_r2() {
        let t = RowMatrix::from_vec(4, 1, vec![1., 2., 3., 6.]).unwrap();
        let p = RowMatrix::from_vec(4, 1, vec![3.; 4]).unwrap();
        let s = MinMaxScaler::fit(&t).unwrap();
        let m = &score(&t, &p, &s)[0];
        assert_relative_eq!(m.r2, 0.0, epsilon = 1e-12);
        assert_relative_eq!(m.mae, 1.5);
        assert_relative_eq!(m.rmse, (14.0f64 / 4.0).sqrt());
    }

    #[test]
    fn overflowing_errors_are_found_by_name() {
        let t = RowMatrix::from_vec(2, 2, vec![0., 0., 1., 1e300]).unwrap();
        let p = RowMatrix::from_vec(2, 2, vec![0., 0., 1., -1e300]).unwrap();
        let s =
            MinMaxScaler::fit(&RowMatrix::from_vec(2, 2, vec![0., 0., 1., 1.]).unwrap()).unwrap();
        let m = score(&t, &p, &s);
        assert_eq!(first_non_finite(&m[..1]), None);
        assert_eq!(first_non_finite(&m), Some((1, "RMSE", f64::INFINITY)));
    }

    /// Outputs past about 1e154 made the squared errors overflow: a fit on
    /// valid data failed with "the RMSE of 'right' is inf".
    #[test]
    fn errors_whose_squares_overflow_still_score() {
        let truth = RowMatrix::from_vec(2, 1, vec![-1e200, 1e200]).unwrap();
        let pred = RowMatrix::from_vec(2, 1, vec![-0.9e200, 0.9e200]).unwrap();
        let scaler = MinMaxScaler::fit(&truth).unwrap();
        let m = &score(&truth, &pred, &scaler)[0];
        assert!(first_non_finite(std::slice::from_ref(m)).is_none(), "{m:?}");
        assert_relative_eq!(m.rmse, 1e199, max_relative = 1e-12);
        assert_relative_eq!(m.mae, 1e199, max_relative = 1e-12);
        assert_relative_eq!(m.accuracy_pct, 90.0, max_relative = 1e-12);
        assert_relative_eq!(m.r2, 0.99, max_relative = 1e-12);
    }

    #[test]
    fn rmse_3d_is_root_mean_square_distance() {
        let a = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
        let b = [[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]];
        assert_relative_eq!(rmse_3d(&a, &b), (25.0f64 / 2.0).sqrt());
    }
}
