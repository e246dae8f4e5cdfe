//! Queries: their checks, the scaling around the learner, clamping to the
//! training range, and the batch and control-loop paths.

use rayon::prelude::*;

use super::{FAR_LIMIT, IkModel, MAX_IO, ModelError};
use crate::learn::{Novelty, Regressor, par_row_blocks};
use crate::matrix::RowMatrix;

/// What one prediction reports beside the outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionInfo {
    /// True when at least one output left the training range and was clamped to it.
    pub clamped: bool,
    /// Distance from the training data, in the model's normalised input space.
    pub novelty: Novelty,
    /// The calibrated novelty in [0, 1], the same scale for every learner
    /// ([`crate::learn::novelty`]); `None` for a model without calibration.
    pub novelty_score: Option<f64>,
}

impl IkModel {
    fn check_query(&self, input: &[f64], output_len: usize) -> Result<(), ModelError> {
        if input.len() != self.query_width() {
            let mut columns = self.input_columns.clone();
            columns.extend(self.history_columns());
            return Err(ModelError::WidthMismatch {
                expected: self.query_width(),
                got: input.len(),
                columns: columns.join(", "),
            });
        }
        if output_len != self.output_columns.len() {
            return Err(ModelError::WidthMismatch {
                expected: self.output_columns.len(),
                got: output_len,
                columns: self.output_columns.join(", "),
            });
        }
        if let Some(i) = input.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::NonFiniteQuery {
                index: i,
                column: self.query_column(i),
                value: input[i],
            });
        }
        Ok(())
    }

    /// `x[..d_in]` = the query scaled as the learner saw its training inputs,
    /// after [`check_query`](Self::check_query); refused beyond [`FAR_LIMIT`].
    pub(super) fn scaled_query(
        &self,
        input: &[f64],
        output_len: usize,
        x: &mut [f64; MAX_IO],
    ) -> Result<(), ModelError> {
        self.check_query(input, output_len)?;
        let x = &mut x[..input.len()];
        self.input_scaler.transform_into(input, x);
        // NaN and infinity (an overflow of the scaling itself) fail too.
        match x.iter().position(|v| v.is_nan() || v.abs() > FAR_LIMIT) {
            Some(i) => Err(ModelError::FarQuery {
                index: i,
                column: self.query_column(i),
                value: input[i],
                scaled: x[i],
            }),
            None => Ok(()),
        }
    }

    /// Predicts the outputs for one query in raw units, clamped to the training
    /// range of each output, and reports the query's novelty. Allocation-free.
    ///
    /// `input.len()` must equal the number of input columns, `output.len()` the
    /// number of output columns.
    pub fn predict(&self, input: &[f64], output: &mut [f64]) -> Result<PredictionInfo, ModelError> {
        let mut x = [0.0; MAX_IO];
        self.scaled_query(input, output.len(), &mut x)?;
        let x = &x[..input.len()];
        Ok(PredictionInfo {
            clamped: self.predict_scaled(x, output)?,
            novelty: self.fitted.regressor().novelty(x),
            novelty_score: self.novelty_score_scaled(x),
        })
    }

    /// Like [`predict`](Self::predict) without the novelty search; returns whether
    /// an output was clamped. This is the control-loop path.
    pub fn predict_clamped(&self, input: &[f64], output: &mut [f64]) -> Result<bool, ModelError> {
        let mut x = [0.0; MAX_IO];
        self.scaled_query(input, output.len(), &mut x)?;
        self.predict_scaled(&x[..input.len()], output)
    }

    /// The outputs in raw units for the checked, scaled query `x`, clamped
    /// to the training range; returns whether one was clamped.
    fn predict_scaled(&self, x: &[f64], output: &mut [f64]) -> Result<bool, ModelError> {
        let d_out = output.len();
        let mut z = [0.0; MAX_IO];
        self.fitted.regressor().predict_into(x, &mut z[..d_out]);
        let mut clamped = false;
        for (j, v) in z[..d_out].iter_mut().enumerate() {
            // Clamping would turn an infinity into a plausible command.
            if !v.is_finite() {
                return Err(ModelError::NonFiniteOutput {
                    column: self.output_columns[j].clone(),
                    value: *v,
                });
            }
            if *v > 1.0 || *v < -1.0 {
                clamped = true;
                *v = v.clamp(-1.0, 1.0);
            }
        }
        self.output_scaler.inverse_into(&z[..d_out], output);
        // Loading checks the scaler's span, so this holds for every model
        // read or fitted; checked anyway, as a figure in raw units is what
        // reaches a file or a robot.
        if let Some(j) = output.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::NonFiniteOutput {
                column: self.output_columns[j].clone(),
                value: output[j],
            });
        }
        Ok(clamped)
    }

    /// Per-output predictive standard deviation in raw units (the output's
    /// own unit), where the learner has one ([`Regressor::predict_variance_into`]:
    /// GMR, KNN, LWR, an ELM ensemble); `Ok(false)` otherwise. Allocation-free.
    pub fn predict_std(&self, input: &[f64], std: &mut [f64]) -> Result<bool, ModelError> {
        let mut x = [0.0; MAX_IO];
        let d_in = input.len();
        self.scaled_query(input, std.len(), &mut x)?;
        if !self
            .fitted
            .regressor()
            .predict_variance_into(&x[..d_in], std)
        {
            return Ok(false);
        }
        for (j, s) in std.iter_mut().enumerate() {
            // `f64::max` would turn a NaN variance into a confident 0.
            if !s.is_finite() {
                return Err(ModelError::NonFiniteOutput {
                    column: format!("{} (its variance)", self.output_columns[j]),
                    value: *s,
                });
            }
            *s = s.max(0.0).sqrt() * self.output_scaler.half_range(j);
            if !s.is_finite() {
                return Err(ModelError::NonFiniteOutput {
                    column: format!("{}_std", self.output_columns[j]),
                    value: *s,
                });
            }
        }
        Ok(true)
    }

    /// [`predict_std`](Self::predict_std) for every row of `inputs`
    /// (`n x d_in`): `Ok(None)` for a model without a spread, else the
    /// `n x d_out` standard deviations. Blocks of rows run on the rayon
    /// pool; the error returned is that of the first failing block.
    pub fn predict_std_batch(&self, inputs: &RowMatrix) -> Result<Option<RowMatrix>, ModelError> {
        let (d, m) = (inputs.n_cols(), self.output_columns.len());
        let mut out = RowMatrix::zeros(inputs.n_rows(), m);
        if inputs.n_rows() == 0 {
            return Ok(Some(out));
        }
        if !self.predict_std(inputs.row(0), out.row_mut(0))? {
            return Ok(None);
        }
        par_row_blocks(inputs, &mut out)
            .map(|(x, o)| {
                for (x, o) in x.chunks_exact(d).zip(o.chunks_exact_mut(m)) {
                    self.predict_std(x, o)?;
                }
                Ok(())
            })
            .collect::<Vec<Result<(), ModelError>>>()
            .into_iter()
            .collect::<Result<(), ModelError>>()?;
        Ok(Some(out))
    }

    /// Predicts every row of `inputs` (`n x d_in`) into an `n x d_out` matrix and
    /// counts the rows where clamping happened.
    ///
    /// Blocks of rows run on the rayon pool; rows are independent, so the
    /// output does not depend on the number of threads, and the error
    /// returned is that of the first failing block in row order.
    pub fn predict_batch(&self, inputs: &RowMatrix) -> Result<(RowMatrix, usize), ModelError> {
        let (d, m) = (inputs.n_cols(), self.output_columns.len());
        let mut out = RowMatrix::zeros(inputs.n_rows(), m);
        if inputs.n_rows() == 0 {
            return Ok((out, 0));
        }
        // Every row has this width: refuse a wrong one before splitting rows.
        self.check_query(inputs.row(0), m)?;
        let per_block: Vec<Result<usize, ModelError>> = par_row_blocks(inputs, &mut out)
            .map(|(x, o)| {
                let mut n_clamped = 0;
                for (x, o) in x.chunks_exact(d).zip(o.chunks_exact_mut(m)) {
                    n_clamped += usize::from(self.predict_clamped(x, o)?);
                }
                Ok(n_clamped)
            })
            .collect();
        // Summed in row order, stopping at the first error.
        let n_clamped = per_block.into_iter().sum::<Result<usize, ModelError>>()?;
        Ok((out, n_clamped))
    }

    /// The first row of `inputs` (0-based) that a query refuses, and why:
    /// what a caller names after [`predict_batch`](Self::predict_batch)
    /// failed, since the batch runs in parallel and its error says which
    /// value, not which row. Walks the rows one by one.
    pub fn first_refused_row(&self, inputs: &RowMatrix) -> Option<(usize, ModelError)> {
        let mut out = [0.0; MAX_IO];
        let m = self.output_columns.len().min(MAX_IO);
        inputs
            .rows()
            .enumerate()
            .find_map(|(i, q)| self.predict_clamped(q, &mut out[..m]).err().map(|e| (i, e)))
    }
}

/// A model drives the robot directly: raw tip in, raw clamped commands out.
/// The control loop checks widths once up front; a query that fails the checks
/// (a non-finite target, or one beyond [`FAR_LIMIT`]) yields NaN commands,
/// which the tracking loop refuses naming the step and the target.
impl Regressor for IkModel {
    /// The query's width: the input columns, then the history inputs.
    fn n_inputs(&self) -> usize {
        self.query_width()
    }

    fn n_outputs(&self) -> usize {
        self.output_columns.len()
    }

    fn predict_into(&self, input: &[f64], output: &mut [f64]) {
        if self.predict_clamped(input, output).is_err() {
            output.fill(f64::NAN);
        }
    }

    fn predict_variance_into(&self, input: &[f64], variance: &mut [f64]) -> bool {
        match self.predict_std(input, variance) {
            Ok(true) => {
                variance.iter_mut().for_each(|s| *s *= *s);
                true
            }
            _ => false,
        }
    }

    fn novelty(&self, input: &[f64]) -> Novelty {
        let mut x = [0.0; MAX_IO];
        let d_in = input.len().min(MAX_IO);
        self.input_scaler
            .transform_into(&input[..d_in], &mut x[..d_in]);
        self.fitted.regressor().novelty(&x[..d_in])
    }
}
