//! The calibrated novelty of a model ([`crate::learn::novelty`]): built at
//! fit on the scaled training inputs, stored in the file as the sorted
//! leave-one-out distances (with the inputs only when the learner does not
//! keep them itself), rebuilt on load, and computed on load for a file
//! written before it existed whose learner keeps its inputs (KNN, ELM).

use std::sync::Arc;

use super::{Fitted, IkModel, MAX_IO, ModelError};
use crate::learn::index::NeighbourIndex;
use crate::learn::novelty::{NoveltyCalibration, StoredCalibration};
use crate::matrix::RowMatrix;

/// The learner's own index over the inputs `x`, when it has one (KNN,
/// LWR, the ELM's novelty tree) built over exactly these values: the calibration searches it
/// rather than a second index of the same points, so a fitted or loaded
/// model holds one copy and its queries read memory the calibration just
/// read (the distances are the same either way, see
/// [`NoveltyCalibration::fit_on`]).
fn learner_index<'a>(fitted: &'a Fitted, x: &RowMatrix) -> Option<&'a NeighbourIndex> {
    let index = match fitted {
        Fitted::Knn(m) => m.index(),
        Fitted::Lwr(m) => m.index(),
        Fitted::Elm(m) => m.index()?,
        Fitted::Gmr(_) => return None,
    };
    let (a, b) = (index.points(), x);
    let same = a.n_rows() == b.n_rows()
        && a.n_cols() == b.n_cols()
        && (std::ptr::eq(a.as_slice(), b.as_slice())
            || a.as_slice()
                .iter()
                .zip(b.as_slice())
                .all(|(p, q)| p.to_bits() == q.to_bits()));
    same.then_some(index)
}

/// The calibration of a model, as [`IkModel`] holds it: the stored form
/// (serialised) and the built one (an index over the inputs).
#[derive(Debug, Clone, Default)]
pub(super) struct Calibration {
    pub(super) stored: Option<StoredCalibration>,
    pub(super) built: Option<Arc<NoveltyCalibration>>,
}

impl Calibration {
    /// Calibrates on the scaled training inputs `x`; `learner_keeps` says
    /// whether the learner stores these rows itself (then the file does not
    /// again). Fewer than two rows leave the model uncalibrated. Searches
    /// the learner's own index where it has one over `x`.
    pub(super) fn fit(x: &RowMatrix, fitted: &Fitted) -> Self {
        let learner_keeps = fitted.regressor().training_inputs().is_some();
        let built = match learner_index(fitted, x) {
            Some(index) => NoveltyCalibration::fit_on(index.clone()),
            None => NoveltyCalibration::fit(x),
        };
        match built {
            Ok(c) => Self {
                stored: Some(StoredCalibration {
                    loo_distances: c.loo_distances().to_vec(),
                    inputs: (!learner_keeps).then(|| c.inputs().clone()),
                }),
                built: Some(Arc::new(c)),
            },
            Err(_) => Self::default(),
        }
    }
}

/// Serialised as its stored form; loading leaves `built` to
/// [`IkModel::attach_calibration`], which knows the learner's inputs.
impl serde::Serialize for Calibration {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.stored.serialize(s)
    }
}

impl<'de> serde::Deserialize<'de> for Calibration {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Self {
            stored: Option::<StoredCalibration>::deserialize(d)?,
            built: None,
        })
    }
}

impl Calibration {
    pub(super) fn is_absent(&self) -> bool {
        self.stored.is_none()
    }
}

impl IkModel {
    /// Builds the calibration after loading: from the stored distances and
    /// the stored inputs or the learner's, or, for a file without one, fitted
    /// on the learner's inputs where it keeps them.
    pub(super) fn attach_calibration(&mut self, file: &str) -> Result<(), ModelError> {
        let err = |source| ModelError::Calibration {
            file: file.to_string(),
            source,
        };
        let learner_inputs = self.fitted.regressor().training_inputs().cloned();
        let n_inputs = self.query_width();
        self.calibration = match (self.calibration.stored.take(), learner_inputs) {
            (Some(s), learner) => {
                let inputs = match (s.inputs.clone(), learner) {
                    (Some(x), _) | (None, Some(x)) => x,
                    (None, None) => {
                        return Err(err(crate::learn::novelty::CalibrationError::NoInputs));
                    }
                };
                let loo = s.loo_distances.clone();
                let built = match learner_index(&self.fitted, &inputs) {
                    Some(index) => NoveltyCalibration::from_parts_on(loo, index.clone(), n_inputs),
                    None => NoveltyCalibration::from_parts(loo, inputs, n_inputs),
                }
                .map_err(err)?;
                Calibration {
                    stored: Some(s),
                    built: Some(Arc::new(built)),
                }
            }
            (None, Some(x)) => Calibration::fit(&x, &self.fitted),
            (None, None) => Calibration::default(),
        };
        Ok(())
    }

    /// The calibrated novelty, where the model has one.
    pub fn novelty_calibration(&self) -> Option<&NoveltyCalibration> {
        self.calibration.built.as_deref()
    }

    /// The calibrated novelty of one query in raw units, in [0, 1]: the
    /// fraction of training points whose nearest other training point is
    /// closer than the query's nearest training point, distances measured
    /// in the scaled inputs ([`crate::learn::novelty`]). `Ok(None)` for a
    /// model without calibration. Allocation-free.
    pub fn novelty_score(&self, input: &[f64]) -> Result<Option<f64>, ModelError> {
        let mut x = [0.0; MAX_IO];
        self.scaled_query(input, self.output_columns.len(), &mut x)?;
        Ok(self
            .novelty_calibration()
            .map(|c| c.score(&x[..input.len()])))
    }

    /// Like [`novelty_score`](Self::novelty_score) on the checked, scaled query `x`.
    pub(super) fn novelty_score_scaled(&self, x: &[f64]) -> Option<f64> {
        self.novelty_calibration().map(|c| c.score(x))
    }
}
