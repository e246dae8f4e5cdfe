//! The model file: pretty JSON, written atomically, read with its format and
//! version checked before its contents and its parts checked against each
//! other after.
//!
//! Reading deserialises straight into the typed structs (no `serde_json::Value`
//! of the whole file, which costs many times the file's size in memory): a
//! first pass reads only `format` and `format_version` and skips the rest
//! without storing it, the second reads the model.

use std::collections::HashSet;
use std::path::Path;

use serde::Deserialize;

use super::{FORMAT, FORMAT_VERSION, IkModel, MAX_IO, MAX_MODEL_BYTES, ModelError};
use crate::dataset::scaling::MinMaxScaler;

/// The two fields checked before the contents; serde skips every other field
/// without storing it.
#[derive(Deserialize)]
struct Header {
    #[serde(default)]
    format: Option<serde_json::Value>,
    #[serde(default)]
    format_version: Option<serde_json::Value>,
}

impl IkModel {
    /// Serialises to pretty JSON, numbers as every file tendon-ik writes
    /// them ([`crate::dataset::json`]), and writes it atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let bytes =
            crate::dataset::json::to_vec_pretty(self).map_err(|source| ModelError::Serialize {
                file: path.display().to_string(),
                source,
            })?;
        crate::fsutil::write_atomic(path, &bytes)?;
        Ok(())
    }

    /// Reads a model file, checking its size, then its format and version,
    /// before its contents.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let file = path.display().to_string();
        let read = |source| ModelError::Read {
            file: file.clone(),
            source,
        };
        // A regular file that claims more than the cap is refused before a
        // byte of it is read; a pipe is read and measured.
        let meta = std::fs::metadata(path).map_err(read)?;
        if meta.is_file() && meta.len() > MAX_MODEL_BYTES {
            return Err(ModelError::TooLarge {
                file,
                bytes: meta.len(),
            });
        }
        // A pipe or device has no length: read at most one byte past the cap.
        let mut bytes = Vec::with_capacity(meta.len().min(MAX_MODEL_BYTES) as usize);
        std::io::Read::read_to_end(
            &mut std::io::Read::take(
                std::fs::File::open(path).map_err(read)?,
                MAX_MODEL_BYTES + 1,
            ),
            &mut bytes,
        )
        .map_err(read)?;
        Self::from_json_bytes(&bytes, &file)
    }

    /// Parses a model from JSON bytes; `file` names the source in errors.
    pub fn from_json_bytes(bytes: &[u8], file: &str) -> Result<Self, ModelError> {
        let file = || file.to_string();
        // A byte-order mark, as editors on Windows write it: CSV and TOML
        // files with one are read, so a model file is too.
        let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
        if bytes.len() as u64 > MAX_MODEL_BYTES {
            return Err(ModelError::TooLarge {
                file: file(),
                bytes: bytes.len() as u64,
            });
        }
        // A file cut inside a number ends in `1.` or `-`: the parser calls
        // that an invalid number, at the very end of the input.
        let end_line = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
        let end_column = bytes.iter().rev().take_while(|&&b| b != b'\n').count();
        let syntax = |source: serde_json::Error| {
            let at_end = source.line() == end_line && source.column() >= end_column;
            if source.is_eof() || (source.is_syntax() && at_end) {
                ModelError::Truncated {
                    file: file(),
                    source,
                }
            } else {
                ModelError::NotJson {
                    file: file(),
                    source,
                }
            }
        };
        let header: Header = serde_json::from_slice(bytes).map_err(syntax)?;
        match header.format.as_ref() {
            Some(serde_json::Value::String(f)) if f == FORMAT => {}
            other => {
                return Err(ModelError::NotAModel {
                    file: file(),
                    found: other.map_or_else(|| "missing".to_string(), |v| v.to_string()),
                });
            }
        }
        let version = match header.format_version {
            None => return Err(ModelError::NoVersion { file: file() }),
            Some(v) => v.as_u64().ok_or_else(|| ModelError::BadVersion {
                file: file(),
                found: v.to_string(),
            })?,
        };
        if version > u64::from(FORMAT_VERSION) {
            return Err(ModelError::Newer {
                file: file(),
                version,
            });
        }
        if version < u64::from(FORMAT_VERSION) {
            return Err(ModelError::Older {
                file: file(),
                version,
            });
        }
        // The path names the field at fault (`fitted.knn.outputs`, say),
        // which serde_json's own message does not.
        let mut de = serde_json::Deserializer::from_slice(bytes);
        let mut model: Self = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let field = e.path().to_string();
            ModelError::Contents {
                file: file(),
                field,
                source: e.into_inner(),
            }
        })?;
        de.end().map_err(syntax)?;
        model
            .validate()
            .map_err(|(field, reason)| ModelError::Inconsistent {
                file: file(),
                field,
                reason,
            })?;
        model.attach_calibration(&file())?;
        Ok(model)
    }

    /// The checks across the parts of a file: `Err((field, what is wrong))`.
    fn validate(&self) -> Result<(), (&'static str, String)> {
        let fitted = self.fitted.kind();
        if self.hyperparameters.kind() != fitted {
            return Err((
                "hyperparameters.kind",
                format!(
                    "hyperparameters.kind is '{}' but the fitted learner is '{fitted}'",
                    self.hyperparameters.kind()
                ),
            ));
        }
        let stored = match &self.fitted {
            super::Fitted::Knn(m) => Some(m.train_inputs().n_rows()),
            super::Fitted::Elm(m) => Some(m.train_inputs().n_rows()),
            super::Fitted::Lwr(m) => Some(m.train_inputs().n_rows()),
            super::Fitted::Gmr(_) => None,
        };
        if let Some(n) = stored.filter(|&n| n != self.training_rows) {
            return Err((
                "training_rows",
                format!(
                    "training_rows is {} but the learner stores {n} training rows",
                    self.training_rows
                ),
            ));
        }
        check_scaler("input_scaler", &self.input_scaler)?;
        check_scaler("output_scaler", &self.output_scaler)?;
        // The stored training inputs are the scaled rows: the tip in [-1, 1],
        // the history in [-weight, weight]. A value outside was never a
        // training row, and far outside (1e300) it overflowed the distances,
        // so every prediction was NaN and the error blamed the query file.
        let stored_inputs = match &self.fitted {
            super::Fitted::Knn(m) => Some(m.train_inputs()),
            super::Fitted::Elm(m) => Some(m.train_inputs()),
            super::Fitted::Lwr(m) => Some(m.train_inputs()),
            super::Fitted::Gmr(_) => None,
        };
        let bound = self.history.weight.max(1.0) * (1.0 + 1e-9);
        if let Some(x) = stored_inputs {
            let outside = x.rows().enumerate().find_map(|(i, r)| {
                r.iter()
                    .position(|v| v.is_nan() || v.abs() > bound)
                    .map(|j| (i, j, r[j]))
            });
            if let Some((i, j, v)) = outside {
                return Err((
                    "fitted",
                    format!(
                        "the learner's stored training input at row {}, column {} is {v:e}: a scaled training value lies within +-{}",
                        i + 1,
                        j + 1,
                        self.history.weight.max(1.0)
                    ),
                ));
            }
        }
        let reg = self.fitted.regressor();
        if reg.n_inputs() != self.query_width() || self.input_scaler.dim() != reg.n_inputs() {
            return Err((
                "input_columns",
                format!(
                    "inconsistent input width: {} columns (history: {}), scaler {}, learner {}",
                    self.query_width(),
                    self.history,
                    self.input_scaler.dim(),
                    reg.n_inputs()
                ),
            ));
        }
        if reg.n_outputs() != self.output_columns.len()
            || self.output_scaler.dim() != reg.n_outputs()
        {
            return Err((
                "output_columns",
                format!(
                    "inconsistent output width: {} columns, scaler {}, learner {}",
                    self.output_columns.len(),
                    self.output_scaler.dim(),
                    reg.n_outputs()
                ),
            ));
        }
        if reg.n_inputs() > MAX_IO || reg.n_outputs() > MAX_IO {
            return Err(("fitted", format!("more than {MAX_IO} inputs or outputs")));
        }
        check_names("input_columns", &self.input_columns)?;
        if !(1..=super::MAX_LAG).contains(&self.history.lag) {
            return Err((
                "history.lag",
                format!(
                    "history.lag is {}: expected 1 to {} steps",
                    self.history.lag,
                    super::MAX_LAG
                ),
            ));
        }
        if let Some(c) = self
            .history_columns()
            .iter()
            .find(|c| self.input_columns.contains(c) || self.output_columns.contains(c))
        {
            return Err((
                "history",
                format!("history column '{c}' is also a column of the model"),
            ));
        }
        check_names("output_columns", &self.output_columns)?;
        if let Some(c) = self
            .input_columns
            .iter()
            .find(|c| self.output_columns.contains(c))
        {
            return Err((
                "output_columns",
                format!("column '{c}' is both an input and an output"),
            ));
        }
        Ok(())
    }
}

/// Blank or repeated names would make a query's columns ambiguous.
fn check_names(field: &'static str, names: &[String]) -> Result<(), (&'static str, String)> {
    let mut seen = HashSet::with_capacity(names.len());
    for c in names {
        if c.trim().is_empty() {
            return Err((field, "a column name is blank".into()));
        }
        if !seen.insert(c.as_str()) {
            return Err((field, format!("names column '{c}' twice")));
        }
    }
    Ok(())
}

/// `min` and `max` pair up, each pair is a finite interval, and its span
/// (`max - min`, which scaling divides and multiplies by) is finite too.
fn check_scaler(field: &'static str, s: &MinMaxScaler) -> Result<(), (&'static str, String)> {
    if s.min.len() != s.max.len() {
        return Err((
            field,
            format!(
                "{field}.min has {} values but {field}.max has {}",
                s.min.len(),
                s.max.len()
            ),
        ));
    }
    for (j, (lo, hi)) in s.min.iter().zip(&s.max).enumerate() {
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err((
                field,
                format!("{field} column {j}: range [{lo}, {hi}] is not a finite interval"),
            ));
        }
        // Scaling computes `2 (x - min)` for x up to `max`.
        if !(2.0 * (hi - lo)).is_finite() {
            return Err((
                field,
                format!(
                    "{field} column {j}: range [{lo:e}, {hi:e}] overflows when scaled (twice its span is beyond f64)"
                ),
            ));
        }
    }
    Ok(())
}
