//! A robot's state saved between runs (`collect --state FILE`, `track --state
//! FILE`): what a long use leaves behind (the tendons' creep, the clock of
//! use) and the actuator and friction history, so a resumed run continues
//! the same robot. The tracker session is new on every run (its bias is per
//! session), drawn from the run's seed.
//!
//! JSON, or TOML when the file name ends in `.toml`.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::model::RobotModel;
use super::state::RobotState;
use crate::fsutil::{WriteError, write_atomic};

/// Format version of [`SavedState`].
pub const STATE_FORMAT: u32 = 1;

/// The most steps a state file may count: 2^53, the largest whole number
/// every JSON reader holds exactly (hundreds of thousands of years of a
/// 1 kHz loop); a count past it would wrap in the step counter.
pub const MAX_STATE_STEPS: u64 = 1 << 53;

/// The persistent part of a [`RobotState`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedState {
    pub format: u32,
    pub steps: u64,
    pub elapsed_s: f64,
    pub creep_mm: [f64; 4],
    pub servo_out_deg: [f64; 2],
    pub pull_mm: [f64; 4],
    pub friction_dir: [f64; 4],
    pub stick: [f64; 4],
    pub friction_var: [f64; 4],
    pub tension_n: [f64; 4],
    pub tube_mm: f64,
    /// Per joint `[toward +y, toward +z]`, rad.
    pub bend_rad: Vec<[f64; 2]>,
}

/// A state file that cannot be read, written or used with this robot.
#[derive(Debug, thiserror::Error)]
pub enum StateFileError {
    #[error("cannot read robot state file {}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("robot state file {}: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("robot state file {}: field `{field}` is {value}: expected {expected}", path.display())]
    Invalid {
        path: PathBuf,
        field: String,
        value: String,
        expected: String,
    },
    #[error("cannot write robot state file {} as TOML", path.display())]
    Toml {
        path: PathBuf,
        #[source]
        source: crate::dataset::toml_text::TomlTextError,
    },
    #[error("cannot write robot state file {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: WriteError,
    },
}

/// A value in a message as it would be typed: the exponent form where
/// plain digits would run long.
fn number(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn is_toml(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
}

/// The per-tendon and per-servo arrays of a state and their lengths.
const COUNTED_FIELDS: [(&str, usize, &str); 7] = [
    ("creep_mm", 4, TENDONS),
    ("pull_mm", 4, TENDONS),
    ("friction_dir", 4, TENDONS),
    ("stick", 4, TENDONS),
    ("friction_var", 4, TENDONS),
    ("tension_n", 4, TENDONS),
    ("servo_out_deg", 2, "2 entries, one per servo (right, left)"),
];
const TENDONS: &str =
    "4 entries, one per tendon at 0, 90, 180, 270 degrees (the robot's two antagonistic pairs)";

/// Refuses an array whose length is not the robot's count; `len` gives a
/// field's array length when the field is an array.
fn check_counts(path: &Path, len: impl Fn(&str) -> Option<usize>) -> Result<(), StateFileError> {
    for (field, n, expected) in COUNTED_FIELDS {
        match len(field) {
            Some(l) if l != n => {
                return Err(StateFileError::Invalid {
                    path: path.to_path_buf(),
                    field: field.to_string(),
                    value: format!("{l} entries"),
                    expected: expected.to_string(),
                });
            }
            _ => {}
        }
    }
    Ok(())
}

/// Refuses a joint of `bend_rad` (given as its array length, if an array)
/// with other than its two bends: serde's "trailing characters" named no
/// field.
fn check_joints(
    path: &Path,
    joints: impl Iterator<Item = Option<usize>>,
) -> Result<(), StateFileError> {
    for (i, len) in joints.enumerate() {
        if let Some(l) = len.filter(|&l| l != 2) {
            return Err(StateFileError::Invalid {
                path: path.to_path_buf(),
                field: format!("bend_rad[{i}]"),
                value: format!("{l} entries"),
                expected: "2 entries, the joint's bend toward +y and toward +z (rad)".into(),
            });
        }
    }
    Ok(())
}

impl SavedState {
    /// Reads a state file (JSON, or TOML by its `.toml` name).
    pub fn load(path: &Path) -> Result<Self, StateFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| StateFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let parse = |message: String| StateFileError::Parse {
            path: path.to_path_buf(),
            message,
        };
        // Array lengths first: a state of a robot with another number of
        // tendons or servos is named by its field, not by serde's position.
        if is_toml(path) {
            if let Ok(toml::Value::Table(t)) = toml::from_str::<toml::Value>(&text) {
                check_counts(path, |f| t.get(f).and_then(|v| v.as_array()).map(Vec::len))?;
                if let Some(joints) = t.get("bend_rad").and_then(|v| v.as_array()) {
                    check_joints(path, joints.iter().map(|j| j.as_array().map(Vec::len)))?;
                }
            }
            toml::from_str(&text).map_err(|e| parse(e.to_string()))
        } else {
            if let Ok(serde_json::Value::Object(o)) = serde_json::from_str(&text) {
                check_counts(path, |f| o.get(f).and_then(|v| v.as_array()).map(Vec::len))?;
                if let Some(joints) = o.get("bend_rad").and_then(|v| v.as_array()) {
                    check_joints(path, joints.iter().map(|j| j.as_array().map(Vec::len)))?;
                }
            }
            serde_json::from_str(&text).map_err(|e| parse(e.to_string()))
        }
    }

    /// Writes the state whole or not at all.
    pub fn save(&self, path: &Path) -> Result<(), StateFileError> {
        let text = self.to_text(path)?;
        write_atomic(path, text.as_bytes()).map_err(|source| StateFileError::Write {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The file's text for `path`: TOML by a `.toml` name, else JSON. For a
    /// caller that writes it together with other outputs
    /// ([`crate::fsutil::write_together`]).
    pub fn to_text(&self, path: &Path) -> Result<String, StateFileError> {
        if is_toml(path) {
            crate::dataset::toml_text::to_string(self).map_err(|source| StateFileError::Toml {
                path: path.to_path_buf(),
                source,
            })
        } else {
            let mut t =
                crate::dataset::json::to_string_pretty(self).expect("plain numbers serialise");
            t.push('\n');
            Ok(t)
        }
    }

    /// Checks the state against `model`; `path` names the file in the error.
    fn check(&self, model: &RobotModel, path: &Path) -> Result<(), StateFileError> {
        let bad = |field: &str, value: String, expected: String| StateFileError::Invalid {
            path: path.to_path_buf(),
            field: field.to_string(),
            value,
            expected,
        };
        if self.format != STATE_FORMAT {
            return Err(bad(
                "format",
                self.format.to_string(),
                format!("{STATE_FORMAT}"),
            ));
        }
        if self.bend_rad.len() != model.n_joints() {
            return Err(bad(
                "bend_rad",
                format!("{} joints", self.bend_rad.len()),
                format!("{} joints (the robot's n_joints)", model.n_joints()),
            ));
        }
        // Each entry within what the robot can reach: the servo output
        // within its travel and half its backlash, the pull the pulley
        // makes of that, no pushing tendon, no creep past the section.
        let out_deg = model.servo_travel_deg() + model.params().backlash_deg / 2.0;
        let pull_mm = model.pulley_mm_per_rad() * out_deg.to_radians();
        let length_mm = model.bending_length_mm();
        if self.steps > MAX_STATE_STEPS {
            return Err(bad(
                "steps",
                self.steps.to_string(),
                format!(
                    "0 ..= {MAX_STATE_STEPS} (2^53: a whole number every JSON reader holds exactly)"
                ),
            ));
        }
        if !(self.elapsed_s.is_finite() && self.elapsed_s >= 0.0) {
            return Err(bad(
                "elapsed_s",
                number(self.elapsed_s),
                "0 s or more".into(),
            ));
        }
        let ranges: [(&'static str, &[f64], f64, f64, String); 7] = [
            (
                "creep_mm",
                &self.creep_mm,
                0.0,
                length_mm,
                format!("0 ..= {length_mm} mm (the bending section's length)"),
            ),
            (
                "servo_out_deg",
                &self.servo_out_deg,
                -out_deg,
                out_deg,
                format!("-{out_deg} ..= {out_deg} deg (the servo travel and half its backlash)"),
            ),
            (
                "pull_mm",
                &self.pull_mm,
                -pull_mm,
                pull_mm,
                format!("-{pull_mm} ..= {pull_mm} mm (the pulley's pull at that servo output)"),
            ),
            (
                "friction_dir",
                &self.friction_dir,
                -1.0,
                1.0,
                "-1 ..= 1".into(),
            ),
            ("stick", &self.stick, 0.0, 1.0, "0 ..= 1".into()),
            (
                "friction_var",
                &self.friction_var,
                f64::MIN,
                f64::MAX,
                "a finite number".into(),
            ),
            // Without the slack effect a tendon carries compression too.
            if model.effects().slack {
                (
                    "tension_n",
                    &self.tension_n,
                    0.0,
                    f64::MAX,
                    "a tension >= 0 N (a tendon cannot push)".into(),
                )
            } else {
                (
                    "tension_n",
                    &self.tension_n,
                    f64::MIN,
                    f64::MAX,
                    "a finite tension in N".into(),
                )
            },
        ];
        for (field, values, lo, hi, expected) in ranges {
            if let Some((i, v)) = values
                .iter()
                .enumerate()
                .find(|(_, v)| !(lo..=hi).contains(*v))
            {
                return Err(bad(&format!("{field}[{i}]"), number(*v), expected));
            }
        }
        if let Some((i, b)) = self
            .bend_rad
            .iter()
            .enumerate()
            .find(|(_, b)| !(b[0].is_finite() && b[1].is_finite() && b[0].hypot(b[1]) < PI))
        {
            return Err(bad(
                &format!("bend_rad[{i}]"),
                format!("[{}, {}]", number(b[0]), number(b[1])),
                "a bend below pi rad".into(),
            ));
        }
        if self.tube_mm.is_nan() || !(0.0..model.bending_length_mm()).contains(&self.tube_mm) {
            return Err(bad(
                "tube_mm",
                self.tube_mm.to_string(),
                format!("0 ..< {} mm", model.bending_length_mm()),
            ));
        }
        Ok(())
    }
}

impl RobotState {
    /// The persistent part of this state, to save.
    pub fn saved(&self) -> SavedState {
        SavedState {
            format: STATE_FORMAT,
            steps: self.step,
            elapsed_s: self.elapsed_s,
            creep_mm: self.creep_mm,
            servo_out_deg: self.servo_out_deg,
            pull_mm: self.pull_mm,
            friction_dir: self.friction_dir,
            stick: self.stick,
            friction_var: self.friction_var,
            tension_n: self.tension_n,
            tube_mm: self.tube_mm,
            bend_rad: self.bend_rad.clone(),
        }
    }

    /// The robot `path` holds when the file exists (as [`Self::resume`]
    /// reads it), else a new one; a new one too without a path. What
    /// `collect --state`, `track --state` and the bindings start from.
    pub fn resume_or_new(
        model: &RobotModel,
        seed: u64,
        path: Option<&Path>,
    ) -> Result<Self, StateFileError> {
        match path {
            Some(path) if path.exists() => {
                Self::resume(model, seed, &SavedState::load(path)?, path)
            }
            _ => Ok(RobotState::new(model, seed)),
        }
    }

    /// The robot of `saved` in a new tracker session drawn from `seed`;
    /// `path` names the file in errors.
    pub fn resume(
        model: &RobotModel,
        seed: u64,
        saved: &SavedState,
        path: &Path,
    ) -> Result<Self, StateFileError> {
        saved.check(model, path)?;
        let mut s = RobotState::new(model, seed ^ saved.steps.rotate_left(17));
        s.step = saved.steps;
        s.elapsed_s = saved.elapsed_s;
        s.creep_mm = saved.creep_mm;
        s.servo_out_deg = saved.servo_out_deg;
        s.pull_mm = saved.pull_mm;
        s.friction_dir = saved.friction_dir;
        s.stick = saved.stick;
        s.friction_var = saved.friction_var;
        s.tension_n = saved.tension_n;
        s.tube_mm = saved.tube_mm;
        s.bend_rad.copy_from_slice(&saved.bend_rad);
        s.bend_prev.copy_from_slice(&saved.bend_rad);
        s.update_free(model);
        Ok(s)
    }
}
