//! `collect`, `track` and `reproduce`: the CLI's subcommands as functions.

use std::path::PathBuf;

use numpy::{PyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tendon_ik::control::{
    FeedbackConfig, PiFeedback, Reference, Sampled, ShapeParams, TrackingConfig, Trajectory,
    track as run_track, track_with,
};
use tendon_ik::dataset::Table;
use tendon_ik::dataset::collect::{
    CollectParams, SERVO_COLUMNS, TIP_MEASURED_COLUMNS, TIP_TRUE_COLUMNS, collect as run_collect,
};
use tendon_ik::experiment::reproduce::{ReproduceConfig, reproduce as run_reproduce};
use tendon_ik::kinematics::cc::CcIk;
use tendon_ik::learn::Regressor;
use tendon_ik::report::results::{prepare_output_dir, write_reproduction};
use tendon_ik::report::table::table1_markdown;
use tendon_ik::workflow::Silent;

use crate::errors::py_err;
use crate::model::Model;
use crate::robot::{VirtualRobot, robot_or_paper};

/// A table as a dict of numpy arrays, one per column, in column order.
fn columns<'py>(py: Python<'py>, table: &Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (j, name) in table.columns.iter().enumerate() {
        d.set_item(name, PyArray1::from_vec(py, table.data.column(j)))?;
    }
    Ok(d)
}

/// The paper's data-collection protocol on the robot (the paper's when
/// None): a dict of numpy arrays, one per column `collect` writes.
#[pyfunction]
#[pyo3(signature = (samples=20_000, seed=0, robot=None, settle=true))]
pub fn collect<'py>(
    py: Python<'py>,
    samples: usize,
    seed: u64,
    robot: Option<PyRef<'py, VirtualRobot>>,
    settle: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let model = robot_or_paper(robot.as_deref())?;
    let params = CollectParams {
        samples,
        seed,
        settle,
        ..CollectParams::default()
    };
    params.check().map_err(py_err)?;
    let out = py.detach(|| run_collect(&model, &params)).map_err(py_err)?;
    columns(py, &out.table)
}

/// Tracks a trajectory on the robot with the model as feedforward (the
/// constant-curvature IK when None), as `tendon-ik track` does.
#[pyfunction]
#[pyo3(signature = (model=None, trajectory=None, trajectory_rows=None, period_s=None, radius_mm=30.0, turns=2.0, laps=3, warmup_laps=1, seed=0, robot=None, closed_loop=false, kp=None, ki=None))]
#[allow(clippy::too_many_arguments)]
pub fn track<'py>(
    py: Python<'py>,
    model: Option<PyRef<'py, Model>>,
    trajectory: Option<&str>,
    trajectory_rows: Option<PyReadonlyArray2<'py, f64>>,
    period_s: Option<f64>,
    radius_mm: f64,
    turns: f64,
    laps: usize,
    warmup_laps: usize,
    seed: u64,
    robot: Option<PyRef<'py, VirtualRobot>>,
    closed_loop: bool,
    kp: Option<f64>,
    ki: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let robot = robot_or_paper(robot.as_deref())?;
    if laps == 0 {
        return Err(PyValueError::new_err("laps must be at least 1"));
    }
    let reference = match (trajectory, trajectory_rows) {
        (_, Some(rows)) => {
            let v = rows.as_array();
            if v.ncols() != 4 {
                return Err(PyValueError::new_err(format!(
                    "trajectory: expected rows of t_s, x_mm, y_mm, z_mm (4 columns), got {}",
                    v.ncols()
                )));
            }
            let rows: Vec<[f64; 4]> = v
                .rows()
                .into_iter()
                .map(|r| [r[0], r[1], r[2], r[3]])
                .collect();
            Trajectory::File(Sampled::from_rows("trajectory".into(), &rows).map_err(py_err)?)
        }
        (name, None) => {
            let name = name.unwrap_or("circle");
            let shape = ShapeParams {
                period_s,
                radius_mm,
                turns,
            };
            match Trajectory::named(name, &shape) {
                Some(t) => t.map_err(py_err)?,
                None => Trajectory::from_csv(&PathBuf::from(name)).map_err(py_err)?,
            }
        }
    };
    let cc;
    let ik: &dyn Regressor = match &model {
        Some(m) => {
            let m = &m.inner;
            let (inputs, outputs) = (m.input_columns(), m.output_columns());
            // As the CLI: a model whose columns are merely three and two would
            // drive the robot mirrored.
            let tip_ok = [TIP_MEASURED_COLUMNS, TIP_TRUE_COLUMNS]
                .iter()
                .any(|t| inputs == t);
            if !tip_ok || *outputs != SERVO_COLUMNS {
                return Err(PyValueError::new_err(format!(
                    "tracking needs a model from the tip ({} or {}) to the servos ({}); this one maps {} -> {}",
                    TIP_MEASURED_COLUMNS.join(","),
                    TIP_TRUE_COLUMNS.join(","),
                    SERVO_COLUMNS.join(","),
                    inputs.join(","),
                    outputs.join(",")
                )));
            }
            m
        }
        None => {
            cc = CcIk::new(&robot);
            &cc
        }
    };
    let cfg = TrackingConfig {
        laps,
        warmup_laps,
        ..TrackingConfig::default()
    };
    let feedback = closed_loop.then(|| {
        let d = FeedbackConfig::default();
        FeedbackConfig {
            kp: kp.unwrap_or(d.kp),
            ki_per_s: ki.unwrap_or(d.ki_per_s),
            ..d
        }
    });
    let res = py.detach(|| match feedback {
        Some(fb) => {
            fb.check().map_err(PyValueError::new_err)?;
            track_with(
                &robot,
                ik,
                &reference,
                &cfg,
                seed,
                &mut PiFeedback::new(fb, cfg.dt_s),
            )
            .map_err(py_err)
        }
        None => run_track(&robot, ik, &reference, &cfg, seed).map_err(py_err),
    })?;
    if !(res.rmse_mm.is_finite() && res.max_error_mm().is_finite()) {
        return Err(PyValueError::new_err(
            "tracking gave a non-finite tip error: the model's commands are not finite",
        ));
    }
    let d = PyDict::new(py);
    d.set_item("ik", model.as_ref().map_or("cc", |m| m.inner.kind()))?;
    d.set_item("tracking_rmse_mm", res.rmse_mm)?;
    d.set_item("tracking_rmse_true_mm", res.rmse_true_mm)?;
    d.set_item("max_error_mm", res.max_error_mm())?;
    d.set_item("max_error_true_mm", res.max_error_true_mm())?;
    d.set_item("clamped_steps", res.clamped_steps)?;
    d.set_item("unreachable_steps", res.unreachable_steps)?;
    d.set_item("period_s", reference.period_s())?;
    d.set_item("dt_s", cfg.dt_s)?;
    d.set_item("steps", columns(py, &res.to_table("track"))?)?;
    Ok(d)
}

/// The paper's whole pipeline (`tendon-ik reproduce`), writing `out_dir`;
/// returns Table 1 as JSON and as Markdown.
#[pyfunction]
#[pyo3(signature = (out_dir, quick=false, seed=1, robot=None))]
pub fn reproduce<'py>(
    py: Python<'py>,
    out_dir: PathBuf,
    quick: bool,
    seed: u64,
    robot: Option<PyRef<'py, VirtualRobot>>,
) -> PyResult<(String, String)> {
    let robot = robot_or_paper(robot.as_deref())?;
    prepare_output_dir(&out_dir).map_err(py_err)?;
    let config = if quick {
        ReproduceConfig::quick(seed)
    } else {
        ReproduceConfig::paper(seed)
    };
    py.detach(|| {
        let r = run_reproduce(&robot, &config, &Silent).map_err(py_err)?;
        write_reproduction(&out_dir, &r, &robot).map_err(py_err)?;
        let json = serde_json::to_string(&r.table).map_err(py_err)?;
        Ok((json, table1_markdown(&r.table)))
    })
}
