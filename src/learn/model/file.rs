//! The model file: pretty JSON, written atomically, read with its format and
//! version checked before its contents and its parts checked against each
//! other after.

use std::path::Path;

use super::{FORMAT, FORMAT_VERSION, IkModel, MAX_IO, ModelError};

impl IkModel {
    /// Serialises to pretty JSON and writes it atomically.
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let bytes = serde_json::to_vec_pretty(self).map_err(|source| ModelError::Serialize {
            file: path.display().to_string(),
            source,
        })?;
        crate::fsutil::write_atomic(path, &bytes)?;
        Ok(())
    }

    /// Reads a model file, checking its format and version before its contents.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ModelError::Read {
            file: file.clone(),
            source,
        })?;
        Self::from_json_bytes(&bytes, &file)
    }

    /// Parses a model from JSON bytes; `file` names the source in errors.
    pub fn from_json_bytes(bytes: &[u8], file: &str) -> Result<Self, ModelError> {
        let file = || file.to_string();
        let value: serde_json::Value = serde_json::from_slice(bytes).map_err(|source| {
            if source.is_eof() {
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
        })?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            other => {
                return Err(ModelError::NotAModel {
                    file: file(),
                    found: other.map(String::from),
                });
            }
        }
        let version = value
            .get("format_version")
            .and_then(|v| v.as_u64())
            .ok_or_else(|| ModelError::NoVersion { file: file() })?;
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
        let model: Self = serde_path_to_error::deserialize(value).map_err(|e| {
            let field = e.path().to_string();
            ModelError::Contents {
                file: file(),
                field,
                source: e.into_inner(),
            }
        })?;
        model
            .validate()
            .map_err(|reason| ModelError::Inconsistent {
                file: file(),
                reason,
            })?;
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
