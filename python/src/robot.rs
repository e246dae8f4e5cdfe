//! `VirtualRobot`: the validated robot and its state, stepped as `collect` steps it.

use std::path::PathBuf;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use tendon_ik::robot::{RobotModel, RobotParams, RobotState, SavedState, ServoCommand, step};

use crate::errors::py_err;

type Tip = (f64, f64, f64);

/// The paper's robot with the fields of `overrides` (a JSON object of
/// `RobotParams` fields; `effects` may be given in part) replaced.
pub fn robot_from_json(overrides: &str) -> PyResult<RobotModel> {
    let mut base = serde_json::to_value(RobotParams::default()).map_err(py_err)?;
    let given: serde_json::Value = serde_json::from_str(overrides).map_err(py_err)?;
    let Some(given) = given.as_object() else {
        return Err(PyValueError::new_err(
            "robot params: expected a dict of RobotParams fields",
        ));
    };
    let fields = base.as_object_mut().expect("RobotParams is a struct");
    for (k, v) in given {
        match (fields.get_mut(k), v) {
            (Some(serde_json::Value::Object(inner)), serde_json::Value::Object(part)) => {
                for (ik, iv) in part {
                    inner.insert(ik.clone(), iv.clone());
                }
            }
            _ => {
                fields.insert(k.clone(), v.clone());
            }
        }
    }
    let params: RobotParams = serde_json::from_value(base)
        .map_err(|e| PyValueError::new_err(format!("robot params: {e}")))?;
    RobotModel::new(params).map_err(py_err)
}

/// The robot a workflow runs on: given, or the paper's.
pub fn robot_or_paper(robot: Option<&VirtualRobot>) -> PyResult<RobotModel> {
    match robot {
        Some(r) => Ok(r.model.clone()),
        None => RobotModel::new(RobotParams::default()).map_err(py_err),
    }
}

/// The virtual tendon-driven manipulator and its state (friction, lag,
/// backlash history, tracker session).
#[pyclass(name = "VirtualRobot", module = "tendon_ik._native")]
pub struct VirtualRobot {
    pub(crate) model: RobotModel,
    state: RobotState,
}

#[pymethods]
impl VirtualRobot {
    /// From a JSON object of parameter overrides, TOML text or a TOML file
    /// (at most one of them; none is the paper's robot); `seed` seeds the
    /// tracker session.
    #[new]
    #[pyo3(signature = (params_json=None, toml=None, toml_path=None, seed=0, state=None))]
    fn new(
        params_json: Option<&str>,
        toml: Option<&str>,
        toml_path: Option<PathBuf>,
        seed: u64,
        state: Option<PathBuf>,
    ) -> PyResult<Self> {
        let model = match (params_json, toml, toml_path) {
            (None, None, None) => RobotModel::new(RobotParams::default()).map_err(py_err)?,
            (Some(j), None, None) => robot_from_json(j)?,
            (None, Some(t), None) => RobotModel::from_toml_str(t).map_err(py_err)?,
            (None, None, Some(p)) => RobotModel::from_toml_file(&p).map_err(py_err)?,
            _ => {
                return Err(PyValueError::new_err(
                    "give the robot as params, TOML text or a TOML file, not several",
                ));
            }
        };
        // A state file is resumed as `--state` resumes it; it must exist
        // here, since a robot built from it has no run to write one after.
        let state = match state {
            Some(path) => {
                let saved = SavedState::load(&path).map_err(py_err)?;
                RobotState::resume(&model, seed, &saved, &path).map_err(py_err)?
            }
            None => RobotState::new(&model, seed),
        };
        Ok(Self { model, state })
    }

    /// Writes the robot's state (wear, actuator history), whole or not at
    /// all, as `collect --state` writes it.
    fn save_state(&self, path: PathBuf) -> PyResult<()> {
        self.state.saved().save(&path).map_err(py_err)
    }

    /// Advances `dt_s` seconds under the command; returns the measured and
    /// the true tip, mm.
    fn step(
        &mut self,
        right_deg: f64,
        left_deg: f64,
        insertion_mm: f64,
        dt_s: f64,
    ) -> PyResult<(Tip, Tip)> {
        let cmd = ServoCommand {
            right_deg,
            left_deg,
            insertion_mm,
        };
        let out = step(&self.model, &mut self.state, cmd, dt_s).map_err(py_err)?;
        let t = |p: [f64; 3]| (p[0], p[1], p[2]);
        Ok((t(out.tip_measured_mm), t(out.tip_true_mm)))
    }

    /// Starts again from rest, with a new tracker session.
    #[pyo3(signature = (seed=0))]
    fn reset(&mut self, seed: u64) {
        self.state = RobotState::new(&self.model, seed);
    }

    /// Steps taken since the start or the last reset.
    #[getter]
    fn step_index(&self) -> u64 {
        self.state.step_index()
    }

    /// The robot's parameters, as JSON.
    #[getter]
    fn params_json(&self) -> PyResult<String> {
        serde_json::to_string(self.model.params()).map_err(py_err)
    }
}
