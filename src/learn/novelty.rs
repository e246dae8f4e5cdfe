//! One novelty score for every model, calibrated on its training data.
//!
//! The learners' own [`Novelty`](super::Novelty) figures differ in kind (a
//! log density for GMR, a distance for KNN and the ELM) and in scale (they
//! depend on the data's density), so neither 0.5 nor 12 says how unfamiliar a
//! query is. The calibrated score does: it is the fraction of training points
//! whose leave-one-out nearest-neighbour distance (the distance to the nearest
//! *other* training point) is smaller than the query's distance to its nearest
//! training point. A training point scores 0; a query farther from the data
//! than any training point is from its neighbour scores 1; 0.99 means the
//! query is farther out than 99 % of the training points are from each other,
//! for whatever learner and robot. Distances are measured in the space the
//! learner was fitted in (for [`IkModel`](super::model::IkModel), the inputs
//! scaled to [-1, 1]).
//!
//! The calibration keeps the sorted leave-one-out distances, all of them up to
//! [`MAX_QUANTILES`] training rows and evenly spaced order statistics of them
//! beyond, so the stored form stays small whatever the data's size; with the
//! quantiles the score is exact to `1 / MAX_QUANTILES`.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::index::{IndexError, Neighbour, NeighbourIndex};
use crate::matrix::RowMatrix;

/// The most leave-one-out distances kept: the score's resolution beyond this
/// many training rows is one in this many.
pub const MAX_QUANTILES: usize = 1001;

/// The sorted leave-one-out nearest-neighbour distances of the training
/// inputs and an index over those inputs, to score queries against them.
#[derive(Debug, Clone)]
pub struct NoveltyCalibration {
    /// Non-decreasing, finite, non-negative; at least one value.
    loo_distances: Vec<f64>,
    index: NeighbourIndex,
}

/// Why a calibration could not be built or read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("novelty calibration needs at least 2 training rows, got {0}")]
    TooFewRows(usize),
    #[error("cannot index the training inputs")]
    Index(#[from] IndexError),
    #[error(
        "loo_distances value {position} (counting from 1) is {value}: expected a finite distance >= 0, not below the one before"
    )]
    BadDistance { position: usize, value: f64 },
    #[error(
        "loo_distances holds {got} values for {rows} training rows: expected {expected} (every row's up to {MAX_QUANTILES}, that many quantiles beyond)"
    )]
    BadLength {
        got: usize,
        rows: usize,
        expected: usize,
    },
    #[error("no training inputs to measure against: the learner keeps none and `inputs` is absent")]
    NoInputs,
    #[error("the training inputs have {got} columns but the model takes {expected} inputs")]
    Width { expected: usize, got: usize },
}

impl NoveltyCalibration {
    /// Calibrates on `inputs` (`n x d`, finite, n >= 2): every row's distance
    /// to its nearest other row (0 for a repeated row), sorted. The rows are
    /// searched in parallel; each is independent, so the result does not
    /// depend on the thread count.
    pub fn fit(inputs: &RowMatrix) -> Result<Self, CalibrationError> {
        if inputs.n_rows() < 2 {
            return Err(CalibrationError::TooFewRows(inputs.n_rows()));
        }
        // A shared clone: the index keeps the caller's values without a copy.
        Self::fit_on(NeighbourIndex::new(inputs.clone())?)
    }

    /// [`fit`](Self::fit) on the points of an index already built over the
    /// training inputs, searching it and keeping it (a clone of an index
    /// shares its arrays): a KNN or LWR model's own index serves, so the
    /// model holds one index, not two, and its queries find the one its
    /// calibration last searched. The distances are the same bit for bit as
    /// [`fit`](Self::fit)'s on `index.points()`, since the tree returns what
    /// the linear scan returns whatever its shape.
    pub fn fit_on(index: NeighbourIndex) -> Result<Self, CalibrationError> {
        let inputs = index.points();
        let n = inputs.n_rows();
        if n < 2 {
            return Err(CalibrationError::TooFewRows(n));
        }
        let mut loo: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| {
                // The row itself is at distance 0, so it is one of the two
                // nearest; the other (a duplicate at 0 or the true nearest
                // other row) is the leave-one-out distance either way.
                let mut two = [Neighbour::EMPTY; 2];
                index.k_nearest_into(inputs.row(i), &mut two);
                let other = if two[0].index == i { two[1] } else { two[0] };
                other.dist_sq.sqrt()
            })
            .collect();
        loo.sort_by(f64::total_cmp);
        Ok(Self {
            loo_distances: order_statistics(&loo),
            index,
        })
    }

    /// Rebuilds a calibration from its stored distances and the training
    /// inputs they were measured on, checking both.
    pub fn from_parts(
        loo_distances: Vec<f64>,
        inputs: RowMatrix,
        n_inputs: usize,
    ) -> Result<Self, CalibrationError> {
        Self::check_parts(&loo_distances, &inputs, n_inputs)?;
        Ok(Self {
            loo_distances,
            index: NeighbourIndex::new(inputs)?,
        })
    }

    /// [`from_parts`](Self::from_parts) on an index already built over the
    /// training inputs (a KNN or LWR model's own, as for
    /// [`fit_on`](Self::fit_on)).
    pub fn from_parts_on(
        loo_distances: Vec<f64>,
        index: NeighbourIndex,
        n_inputs: usize,
    ) -> Result<Self, CalibrationError> {
        Self::check_parts(&loo_distances, index.points(), n_inputs)?;
        Ok(Self {
            loo_distances,
            index,
        })
    }

    fn check_parts(
        loo_distances: &[f64],
        inputs: &RowMatrix,
        n_inputs: usize,
    ) -> Result<(), CalibrationError> {
        let rows = inputs.n_rows();
        let expected = rows.min(MAX_QUANTILES);
        // One row has no other to be near: the same refusal as fitting.
        if rows < 2 {
            return Err(CalibrationError::TooFewRows(rows));
        }
        if loo_distances.len() != expected {
            return Err(CalibrationError::BadLength {
                got: loo_distances.len(),
                rows,
                expected,
            });
        }
        let mut before = 0.0;
        for (i, &v) in loo_distances.iter().enumerate() {
            if !(v.is_finite() && v >= before) {
                return Err(CalibrationError::BadDistance {
                    position: i + 1,
                    value: v,
                });
            }
            before = v;
        }
        if inputs.n_cols() != n_inputs {
            return Err(CalibrationError::Width {
                expected: n_inputs,
                got: inputs.n_cols(),
            });
        }
        Ok(())
    }

    /// The stored leave-one-out distances, non-decreasing.
    pub fn loo_distances(&self) -> &[f64] {
        &self.loo_distances
    }

    /// The training inputs scored against, `n x d`.
    pub fn inputs(&self) -> &RowMatrix {
        self.index.points()
    }

    /// The index the scores search.
    pub fn index(&self) -> &NeighbourIndex {
        &self.index
    }

    /// The calibrated score of a query at `distance` from its nearest
    /// training input: the fraction of stored leave-one-out distances below
    /// it, in [0, 1], non-decreasing in `distance`.
    pub fn score_distance(&self, distance: f64) -> f64 {
        let below = self.loo_distances.partition_point(|&v| v < distance);
        below as f64 / self.loo_distances.len() as f64
    }

    /// The Euclidean distance from `query` (`len == d`, finite) to its nearest
    /// training input. Allocates nothing.
    pub fn nearest_distance(&self, query: &[f64]) -> f64 {
        self.index.nearest(query).dist_sq.sqrt()
    }

    /// [`score_distance`](Self::score_distance) of
    /// [`nearest_distance`](Self::nearest_distance). Allocates nothing.
    pub fn score(&self, query: &[f64]) -> f64 {
        self.score_distance(self.nearest_distance(query))
    }
}

/// All of `sorted` up to [`MAX_QUANTILES`] values; beyond, that many order
/// statistics evenly spaced in rank, the smallest and the largest included.
fn order_statistics(sorted: &[f64]) -> Vec<f64> {
    let n = sorted.len();
    if n <= MAX_QUANTILES {
        return sorted.to_vec();
    }
    let m = MAX_QUANTILES - 1;
    (0..=m).map(|i| sorted[i * (n - 1) / m]).collect()
}

/// The stored form: the distances, and the training inputs only when the
/// learner does not keep them itself (GMR).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct StoredCalibration {
    pub loo_distances: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inputs: Option<RowMatrix>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(xs: &[f64]) -> RowMatrix {
        RowMatrix::from_vec(xs.len(), 1, xs.to_vec()).unwrap()
    }

    /// Points at 0, 1, 3 and 7 on a line: leave-one-out distances 1, 1, 2, 4.
    #[test]
    fn the_distances_are_each_rows_nearest_other_row() {
        let c = NoveltyCalibration::fit(&line(&[3.0, 0.0, 7.0, 1.0])).unwrap();
        assert_eq!(c.loo_distances(), &[1.0, 1.0, 2.0, 4.0]);
        assert_eq!(c.score(&[0.0]), 0.0);
        // The nearest training input to 1.5 is 1, at 0.5: below none.
        assert_eq!(c.score(&[1.5]), 0.0);
        // 5 is 2 from 3 and 7: above the two 1s only (2 is not below 2).
        assert_eq!(c.score(&[5.0]), 0.5);
        assert_eq!(c.score(&[-1.5]), 0.5);
        assert_eq!(c.score(&[100.0]), 1.0);
    }

    #[test]
    fn a_repeated_row_has_distance_zero() {
        let c = NoveltyCalibration::fit(&line(&[2.0, 5.0, 2.0])).unwrap();
        assert_eq!(c.loo_distances(), &[0.0, 0.0, 3.0]);
        assert_eq!(c.score(&[2.0]), 0.0);
        assert_eq!(c.score(&[2.5]), 2.0 / 3.0);
    }

    #[test]
    fn many_rows_keep_evenly_spaced_order_statistics_with_both_ends() {
        let n = 5000;
        let sorted: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let q = order_statistics(&sorted);
        assert_eq!(q.len(), MAX_QUANTILES);
        assert_eq!((q[0], q[MAX_QUANTILES - 1]), (0.0, (n - 1) as f64));
        assert!(q.windows(2).all(|w| w[0] < w[1]));
        // The score of a distance is its rank to within one stored step.
        let c = NoveltyCalibration::from_parts(q, line(&sorted), 1).unwrap();
        for d in [10.5, 1234.5, 4321.5] {
            let exact = sorted.iter().filter(|&&v| v < d).count() as f64 / n as f64;
            assert!((c.score_distance(d) - exact).abs() <= 1.0 / 1000.0, "{d}");
        }
    }

    /// The calibration on a learner's index (a deep tree, leaves of two
    /// points) and the one that builds its own give the same distances
    /// and scores, bit for bit, on rows with duplicates and ties; and the
    /// shared one searches the learner's arrays, not a copy.
    #[test]
    fn a_calibration_on_a_shared_index_is_the_separate_one_bit_for_bit() {
        let rows: Vec<[f64; 3]> = (0..400)
            .map(|i| {
                let t = (i / 2) as f64 * 0.037;
                [t.sin(), (1.3 * t).cos(), ((i % 7) as f64 * 0.25).min(1.0)]
            })
            .collect();
        let x = RowMatrix::from_rows(3, &rows).unwrap();
        let learner = NeighbourIndex::with_leaf_size(x.clone(), 2).unwrap();
        let shared = NoveltyCalibration::fit_on(learner.clone()).unwrap();
        let separate = NoveltyCalibration::fit(&x).unwrap();
        let bits = |v: &[f64]| v.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(shared.loo_distances()), bits(separate.loo_distances()));
        assert!(shared.index().shares_arrays_with(&learner));
        assert!(!separate.index().shares_arrays_with(&learner));
        for q in [
            [0.1, 0.9, 0.25],
            [0.0, 1.0, 0.0],
            [-2.0, 3.0, 1.0],
            rows[17],
        ] {
            assert_eq!(
                shared.score(&q).to_bits(),
                separate.score(&q).to_bits(),
                "{q:?}"
            );
            assert_eq!(
                shared.nearest_distance(&q).to_bits(),
                separate.nearest_distance(&q).to_bits()
            );
        }
        let stored = separate.loo_distances().to_vec();
        let back = NoveltyCalibration::from_parts_on(stored.clone(), learner.clone(), 3).unwrap();
        assert_eq!(bits(back.loo_distances()), bits(&stored));
        assert!(back.index().shares_arrays_with(&learner));
        assert_eq!(
            NoveltyCalibration::from_parts_on(stored, learner, 2).unwrap_err(),
            CalibrationError::Width {
                expected: 2,
                got: 3
            }
        );
        let one = NeighbourIndex::new(RowMatrix::from_rows(3, &rows[..1]).unwrap()).unwrap();
        assert_eq!(
            NoveltyCalibration::fit_on(one).unwrap_err(),
            CalibrationError::TooFewRows(1)
        );
    }

    #[test]
    fn stored_parts_are_checked() {
        // One row read "holds 1 values for 1 training rows: expected 1".
        assert_eq!(
            NoveltyCalibration::from_parts(vec![0.0], line(&[0.0]), 1).unwrap_err(),
            CalibrationError::TooFewRows(1)
        );
        let x = line(&[0.0, 1.0]);
        for (bad, want) in [
            (
                vec![],
                CalibrationError::BadLength {
                    got: 0,
                    rows: 2,
                    expected: 2,
                },
            ),
            (
                vec![1.0, 0.5],
                CalibrationError::BadDistance {
                    position: 2,
                    value: 0.5,
                },
            ),
            (
                vec![-1.0, 0.0],
                CalibrationError::BadDistance {
                    position: 1,
                    value: -1.0,
                },
            ),
        ] {
            assert_eq!(
                NoveltyCalibration::from_parts(bad, x.clone(), 1).unwrap_err(),
                want
            );
        }
        assert_eq!(
            NoveltyCalibration::from_parts(vec![1.0, 1.0], x, 2).unwrap_err(),
            CalibrationError::Width {
                expected: 2,
                got: 1
            }
        );
        assert_eq!(
            NoveltyCalibration::fit(&line(&[1.0])).unwrap_err(),
            CalibrationError::TooFewRows(1)
        );
    }
}
