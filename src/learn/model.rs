//! A fitted inverse-kinematics model as one self-describing, versioned file.
//!
//! [`IkModel`] wraps a fitted learner with what a robot needs around it: the
//! input and output column names, the [-1, 1] scalers fitted on the training rows
//! (the paper's normalisation), a hash of the training data, and clamping of the
//! predicted commands to the actuator range seen in training.
//!
//! The file is JSON: human-readable, diffable, and `serde_json` reports the line
//! and column of a corrupt or truncated file.

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::elm::{Elm, ElmParams};
use super::gmr::{Gmr, GmrParams};
use super::knn::{Knn, KnnParams};
use super::{Learner, Novelty, ParamGuard, Regressor, par_row_blocks};
use crate::dataset::scaling::{MinMaxScaler, ScalingError};
use crate::matrix::RowMatrix;

/// The `format` field of every model file.
pub const FORMAT: &str = "tendon-ik-model";
/// Bumped whenever the layout of the file changes incompatibly.
pub const FORMAT_VERSION: u32 = 1;
/// Widest input or output vector a model accepts; the single-query path keeps
/// its scaled copies on the stack so a control loop allocates nothing.
pub const MAX_IO: usize = 16;

/// The farthest a query may lie from the training inputs, in half-ranges
/// from their centre (the model's scaled units): squared distances over
/// [`MAX_IO`] inputs stay finite up to here, so every learner's weights and
/// responsibilities are numbers (a query of 1e160 in any column would
/// overflow them to NaN). A kilometre from a 100 mm workspace is only 2e4.
pub const FAR_LIMIT: f64 = 1e150;

/// Errors from fitting, using, saving and loading a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{what} has {got} columns; at most {MAX_IO} are supported")]
    TooWide { what: &'static str, got: usize },
    #[error("query has {got} values, the model expects {expected} ({columns})")]
    WidthMismatch {
        expected: usize,
        got: usize,
        columns: String,
    },
    #[error("query value {index} ('{column}') is {value}: expected a finite number")]
    NonFiniteQuery {
        index: usize,
        column: String,
        value: f64,
    },
    #[error(
        "query value {index} ('{column}') is {value:e}: {scaled:.1e} half-ranges of the training inputs from their centre, beyond {FAR_LIMIT:.0e}, where distances overflow"
    )]
    FarQuery {
        index: usize,
        column: String,
        value: f64,
        scaled: f64,
    },
    #[error("the prediction of '{column}' is not a finite number ({value})")]
    NonFiniteOutput { column: String, value: f64 },
    #[error(
        "training {what} column '{column}' is constant ({value}): it carries no information; leave it out"
    )]
    ConstantColumn {
        what: &'static str,
        column: String,
        value: f64,
    },
    #[error("inputs have {inputs} rows but outputs have {outputs}")]
    RowMismatch { inputs: usize, outputs: usize },
    #[error("training data row {row}, column '{column}' is {value}: expected a finite number")]
    NonFiniteTraining {
        row: usize,
        column: String,
        value: f64,
    },
    #[error("{0}")]
    Fit(String),
    #[error("model file {file}: {message}")]
    File { file: String, message: String },
    #[error(transparent)]
    Write(#[from] crate::fsutil::WriteError),
}

/// Which learner, with its hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Hyperparameters {
    Gmr(GmrParams),
    Knn(KnnParams),
    Elm(ElmParams),
}

impl Hyperparameters {
    /// A short human-readable form, e.g. `K = 9` or `k = 2, distance-weighted`.
    ///
    /// ```
    /// use tendon_ik::learn::knn::KnnParams;
    /// use tendon_ik::learn::model::Hyperparameters;
    /// assert_eq!(Hyperparameters::Knn(KnnParams::new(2)).summary(), "k = 2, distance-weighted");
    /// ```
    pub fn summary(&self) -> String {
        match self {
            Self::Gmr(p) => match p.check_ref() {
                Ok(p) => format!(
                    "K = {} ({} restarts, reg {:e})",
                    p.n_components(),
                    p.n_restarts(),
                    p.reg_covar()
                ),
                Err(e) => e.to_string(),
            },
            Self::Knn(p) => match p.check_ref() {
                Ok(p) => format!(
                    "k = {}, {}",
                    p.k(),
                    match p.weights() {
                        super::knn::Weights::Distance => "distance-weighted",
                        super::knn::Weights::Uniform => "uniform",
                    }
                ),
                Err(e) => e.to_string(),
            },
            Self::Elm(p) => {
                let ridge = p.ridge_penalty();
                format!(
                    "H = {}, {:?}{}",
                    p.hidden_size(),
                    p.activation_fn(),
                    if ridge > 0.0 {
                        format!(", ridge {ridge:e}")
                    } else {
                        String::new()
                    }
                )
            }
        }
    }

    /// Validates the hyperparameters before any data is touched.
    pub fn check(&self) -> Result<(), ModelError> {
        let r = match self {
            Self::Gmr(p) => p.check_ref().map(|_| ()).map_err(|e| e.to_string()),
            Self::Knn(p) => p.check_ref().map(|_| ()).map_err(|e| e.to_string()),
            Self::Elm(p) => p.check().map(|_| ()).map_err(|e| e.to_string()),
        };
        r.map_err(ModelError::Fit)
    }

    /// `"gmr"`, `"knn"` or `"elm"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Gmr(_) => "gmr",
            Self::Knn(_) => "knn",
            Self::Elm(_) => "elm",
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
}

impl Fitted {
    fn regressor(&self) -> &dyn Regressor {
        match self {
            Self::Gmr(m) => m,
            Self::Knn(m) => m,
            Self::Elm(m) => m,
        }
    }
}

/// What one prediction reports beside the outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionInfo {
    /// True when at least one output left the training range and was clamped to it.
    pub clamped: bool,
    /// Distance from the training data, in the model's normalised input space.
    pub novelty: Novelty,
}

/// A fitted model with its column names, scalers and provenance.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IkModel {
    pub format: String,
    pub format_version: u32,
    pub crate_version: String,
    pub hyperparameters: Hyperparameters,
    pub input_columns: Vec<String>,
    pub output_columns: Vec<String>,
    pub input_scaler: MinMaxScaler,
    pub output_scaler: MinMaxScaler,
    /// SHA-256 of the training rows (column names, then every value's bits).
    pub training_data_sha256: String,
    pub training_rows: usize,
    /// Wall time of the fit itself, excluding scaling and hashing.
    pub train_time_s: f64,
    pub fitted: Fitted,
}

/// SHA-256 over the column names and the bits of every value, row by row.
pub fn data_hash(columns: &[String], inputs: &RowMatrix, outputs: &RowMatrix) -> String {
    let mut h = Sha256::new();
    for c in columns {
        h.update(c.as_bytes());
        h.update([0u8]);
    }
    for (a, b) in inputs.rows().zip(outputs.rows()) {
        for v in a.iter().chain(b) {
            h.update(v.to_le_bytes());
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn check_training(
    inputs: &RowMatrix,
    outputs: &RowMatrix,
    input_columns: &[String],
    output_columns: &[String],
) -> Result<(), ModelError> {
    if inputs.n_rows() != outputs.n_rows() {
        return Err(ModelError::RowMismatch {
            inputs: inputs.n_rows(),
            outputs: outputs.n_rows(),
        });
    }
    for (what, m, cols) in [
        ("inputs", inputs, input_columns),
        ("outputs", outputs, output_columns),
    ] {
        if m.n_cols() > MAX_IO {
            return Err(ModelError::TooWide {
                what,
                got: m.n_cols(),
            });
        }
        assert_eq!(
            m.n_cols(),
            cols.len(),
            "column names must match the matrix width"
        );
        if let Some((row, col)) = m.first_non_finite() {
            return Err(ModelError::NonFiniteTraining {
                row: row + 1,
                column: cols[col].clone(),
                value: m.get(row, col),
            });
        }
    }
    Ok(())
}

fn fit_scaler(
    m: &RowMatrix,
    what: &'static str,
    cols: &[String],
) -> Result<MinMaxScaler, ModelError> {
    MinMaxScaler::fit(m).map_err(|e| match e {
        ScalingError::ConstantColumn { column, value } => ModelError::ConstantColumn {
            what,
            column: cols[column].clone(),
            value,
        },
        ScalingError::NoRows => ModelError::Fit("no training rows".into()),
    })
}

impl IkModel {
    /// Normalises `inputs` (`n x d_in`) and `outputs` (`n x d_out`) to [-1, 1] with
    /// scalers fitted on these rows, fits the learner `hyper` names, and wraps it.
    pub fn fit(
        hyper: &Hyperparameters,
        inputs: &RowMatrix,
        outputs: &RowMatrix,
        input_columns: &[String],
        output_columns: &[String],
    ) -> Result<Self, ModelError> {
        hyper.check()?;
        check_training(inputs, outputs, input_columns, output_columns)?;
        let input_scaler = fit_scaler(inputs, "input", input_columns)?;
        let output_scaler = fit_scaler(outputs, "output", output_columns)?;
        let x = input_scaler.transform(inputs);
        let y = output_scaler.transform(outputs);
        let start = std::time::Instant::now();
        let fit_err = |e: &dyn std::fmt::Display| ModelError::Fit(e.to_string());
        let fitted = match hyper {
            Hyperparameters::Gmr(p) => Fitted::Gmr(
                p.check_ref()
                    .and_then(|p| p.fit(&x, &y))
                    .map_err(|e| fit_err(&e))?,
            ),
            Hyperparameters::Knn(p) => Fitted::Knn(
                p.check_ref()
                    .and_then(|p| p.fit(&x, &y))
                    .map_err(|e| fit_err(&e))?,
            ),
            Hyperparameters::Elm(p) => Fitted::Elm(p.fit(&x, &y).map_err(|e| fit_err(&e))?),
        };
        // The training time is the learner's fit, as the paper times it: the
        // ELM's novelty tree below is not part of learning the map.
        let train_time_s = start.elapsed().as_secs_f64();
        if let Fitted::Elm(elm) = &fitted {
            // Every prediction through the model reports novelty: build the
            // index now, so the control path allocates nothing.
            elm.build_novelty_index();
        }
        let mut all_cols = input_columns.to_vec();
        all_cols.extend_from_slice(output_columns);
        Ok(Self {
            format: FORMAT.into(),
            format_version: FORMAT_VERSION,
            crate_version: env!("CARGO_PKG_VERSION").into(),
            hyperparameters: hyper.clone(),
            input_columns: input_columns.to_vec(),
            output_columns: output_columns.to_vec(),
            input_scaler,
            output_scaler,
            training_data_sha256: data_hash(&all_cols, inputs, outputs),
            training_rows: inputs.n_rows(),
            train_time_s,
            fitted,
        })
    }

    pub fn kind(&self) -> &'static str {
        self.hyperparameters.kind()
    }

    fn check_query(&self, input: &[f64], output_len: usize) -> Result<(), ModelError> {
        if input.len() != self.input_columns.len() {
            return Err(ModelError::WidthMismatch {
                expected: self.input_columns.len(),
                got: input.len(),
                columns: self.input_columns.join(", "),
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
                column: self.input_columns[i].clone(),
                value: input[i],
            });
        }
        Ok(())
    }

    /// `x[..d_in]` = the query scaled as the learner saw its training inputs,
    /// after [`check_query`](Self::check_query); refused beyond [`FAR_LIMIT`].
    fn scaled_query(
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
                column: self.input_columns[i].clone(),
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
        Ok(clamped)
    }

    /// Per-output predictive standard deviation in raw units, where the learner has
    /// one (GMR); `Ok(false)` otherwise.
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
        }
        Ok(true)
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

    /// Serialises to pretty JSON and writes it atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let bytes = serde_json::to_vec_pretty(self).map_err(|e| ModelError::File {
            file: path.display().to_string(),
            message: e.to_string(),
        })?;
        crate::fsutil::write_atomic(path, &bytes)?;
        Ok(())
    }

    /// Reads a model file, checking its format and version before its contents.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| ModelError::File {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Self::from_json_bytes(&bytes, &file)
    }

    /// Parses a model from JSON bytes; `file` names the source in errors.
    pub fn from_json_bytes(bytes: &[u8], file: &str) -> Result<Self, ModelError> {
        let err = |message: String| ModelError::File {
            file: file.to_string(),
            message,
        };
        let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|e| {
            if e.is_eof() {
                err(format!("the file is truncated ({e})"))
            } else {
                err(format!("not a valid model file: {e}"))
            }
        })?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(err(format!(
                    "'format' is {other:?}, expected \"{FORMAT}\": this is not a tendon-ik model"
                )));
            }
        }
        let version = value
            .get("format_version")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| err("missing 'format_version'".into()))?;
        if version > u64::from(FORMAT_VERSION) {
            return Err(err(format!(
                "format version {version} is newer than this tendon-ik ({} reads version {FORMAT_VERSION}); upgrade tendon-ik",
                env!("CARGO_PKG_VERSION")
            )));
        }
        if version < u64::from(FORMAT_VERSION) {
            return Err(err(format!(
                "format version {version} is older than {FORMAT_VERSION} and no longer read; retrain the model"
            )));
        }
        // The path names the field at fault (`fitted.knn.outputs`, say),
        // which serde_json's own message does not.
        let model: Self = serde_path_to_error::deserialize(value)
            .map_err(|e| err(format!("invalid contents at `{}`: {}", e.path(), e.inner())))?;
        model.validate().map_err(err)?;
        Ok(model)
    }

    fn validate(&self) -> Result<(), String> {
        let reg = self.fitted.regressor();
        if reg.n_inputs() != self.input_columns.len() || self.input_scaler.dim() != reg.n_inputs() {
            return Err(format!(
                "inconsistent input width: {} columns, scaler {}, learner {}",
                self.input_columns.len(),
                self.input_scaler.dim(),
                reg.n_inputs()
            ));
        }
        if reg.n_outputs() != self.output_columns.len()
            || self.output_scaler.dim() != reg.n_outputs()
        {
            return Err(format!(
                "inconsistent output width: {} columns, scaler {}, learner {}",
                self.output_columns.len(),
                self.output_scaler.dim(),
                reg.n_outputs()
            ));
        }
        if reg.n_inputs() > MAX_IO || reg.n_outputs() > MAX_IO {
            return Err(format!("more than {MAX_IO} inputs or outputs"));
        }
        for s in [&self.input_scaler, &self.output_scaler] {
            for (lo, hi) in s.min.iter().zip(&s.max) {
                if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                    return Err(format!(
                        "scaler range [{lo}, {hi}] is not a finite interval"
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A model drives the robot directly: raw tip in, raw clamped commands out.
/// The control loop checks widths once up front; a query that fails the checks
/// (a non-finite target) yields NaN commands, which the robot refuses loudly.
impl Regressor for IkModel {
    fn n_inputs(&self) -> usize {
        self.input_columns.len()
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
