//! `collect`, `track` and `reproduce`: the CLI's subcommands as functions.

use std::path::PathBuf;

use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tendon_ik::control::{
    ColumnMap, FeedbackConfig, Reference, Sampled, ShapeParams, TRAJECTORY_COLUMNS, TrackingConfig,
    Trajectory, TrajectoryError, check_robot_columns, track_cc, track_learned,
};
use tendon_ik::dataset::Table;
use tendon_ik::dataset::collect::{CollectParams, collect_with};
use tendon_ik::dataset::filter::{DenoiseSpec, SavitzkyGolay, Segments, denoise_with};
use tendon_ik::dataset::protocol::{PROTOCOL_NAMES, Protocol};
use tendon_ik::experiment::reproduce::{ReproduceConfig, StartState, reproduce_from};
use tendon_ik::matrix::RowMatrix;
use tendon_ik::report::results::{prepare_output_dir, refuse_input_inside, write_reproduction};
use tendon_ik::report::table::table1_markdown;
use tendon_ik::robot::{RobotState, SavedState};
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

/// Savitzky-Golay smoothing of time-ordered columns, as `train --denoise`
/// smooths a CSV: `values` (`n x len(names)`) are the columns `names`,
/// `smooth` the ones to smooth, within the runs `segments` gives
/// (`"protocol"`: `collect`'s sweeps, from its right, left and
/// insertion_mm; `"whole"`; `"labels"`: runs of equal `labels`). Returns
/// the smoothed columns, `n x len(smooth)`, in `smooth`'s order.
#[pyfunction]
#[pyo3(signature = (names, values, smooth, segments, labels=None, window=11, order=2))]
#[allow(clippy::too_many_arguments)]
pub fn denoise<'py>(
    py: Python<'py>,
    names: Vec<String>,
    values: PyReadonlyArray2<'py, f64>,
    smooth: Vec<String>,
    segments: &str,
    labels: Option<Vec<String>>,
    window: usize,
    order: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v = values.as_array();
    let (n, k) = v.dim();
    if k != names.len() {
        return Err(PyValueError::new_err(format!(
            "denoise: {k} columns of values for {} names",
            names.len()
        )));
    }
    let data = RowMatrix::from_vec(n, k, v.iter().copied().collect())
        .expect("an array's rows times columns is its length");
    // A NaN would be smoothed into its window's neighbours, or kept as it is
    // in a short segment: refused, as `train` refuses it in a CSV.
    for (i, row) in data.rows().enumerate() {
        if let Some(j) = row.iter().position(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "denoise: data['{}'][{i}] is {}: expected a finite number",
                names[j], row[j]
            )));
        }
    }
    let segments = match (segments, labels) {
        ("protocol", None) => Segments::Protocol,
        ("whole", None) => Segments::Whole,
        ("labels", Some(l)) => Segments::Labels(l),
        (other, _) => {
            return Err(PyValueError::new_err(format!(
                "denoise: segments {other:?}: expected protocol, whole, or labels with one label per row"
            )));
        }
    };
    let spec = DenoiseSpec {
        columns: smooth.clone(),
        segments,
        filter: SavitzkyGolay { window, order },
    };
    let table = Table::new(names, data, "the columns given");
    let out = py
        .detach(|| {
            let t = denoise_with(&table, &spec)?;
            Ok::<_, tendon_ik::dataset::filter::FilterError>(t.select(&smooth)?)
        })
        .map_err(py_err)?;
    let (rows, cols) = (out.n_rows(), out.n_cols());
    Ok(
        numpy::ndarray::Array2::from_shape_vec((rows, cols), out.into_vec())
            .expect("rows x cols values")
            .into_pyarray(py),
    )
}

/// The robot `--state FILE` starts from: the saved one when the file
/// exists, else a new one.
fn start_state(
    model: &tendon_ik::robot::RobotModel,
    seed: u64,
    state: Option<&PathBuf>,
) -> PyResult<RobotState> {
    RobotState::resume_or_new(model, seed, state.map(PathBuf::as_path)).map_err(py_err)
}

/// A data-collection protocol on the robot (the paper's when None): a
/// dict of numpy arrays, one per column `collect` writes. `protocol`,
/// `speeds` (None: the CLI's 1,2 for the protocols that take them) and
/// `tube_mm` are `collect`'s flags; without `samples`, as many as keep the
/// paper's sample period. With `state`, as `collect --state`: the robot
/// saved there (when the file exists), and the file replaced by the state
/// the run leaves.
#[pyfunction]
#[pyo3(signature = (samples=None, seed=0, robot=None, settle=true, state=None, protocol="paper", speeds=None, tube_mm=None))]
#[allow(clippy::too_many_arguments)]
pub fn collect<'py>(
    py: Python<'py>,
    samples: Option<usize>,
    seed: u64,
    robot: Option<PyRef<'py, VirtualRobot>>,
    settle: bool,
    state: Option<PathBuf>,
    protocol: &str,
    speeds: Option<Vec<f64>>,
    tube_mm: Option<Vec<f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let model = robot_or_paper(robot.as_deref())?;
    let speeds_given = speeds.is_some();
    let protocol =
        Protocol::named(protocol, speeds.unwrap_or_else(|| vec![1.0, 2.0])).ok_or_else(|| {
            PyValueError::new_err(format!(
                "collect: protocol = '{protocol}' (str): expected one of {}",
                PROTOCOL_NAMES.join(", ")
            ))
        })?;
    if protocol == Protocol::Paper && speeds_given {
        return Err(PyValueError::new_err(
            "collect: speeds shape the bidirectional and babble protocols, not the paper's",
        ));
    }
    protocol.check().map_err(py_err)?;
    let mut params = CollectParams {
        seed,
        settle,
        protocol,
        tube_positions_mm: tube_mm.unwrap_or_default(),
        ..CollectParams::default()
    };
    params.samples = samples.unwrap_or_else(|| params.protocol.default_samples(&params));
    params.check().map_err(py_err)?;
    let mut robot_state = start_state(&model, seed, state.as_ref())?;
    let out = py
        .detach(|| collect_with(&model, &params, &mut robot_state))
        .map_err(py_err)?;
    if let Some(path) = &state {
        robot_state.saved().save(path).map_err(py_err)?;
    }
    columns(py, &out.table)
}

/// Tracks a trajectory on the robot with the model as feedforward (the
/// constant-curvature IK when None), as `tendon-ik track` does: a model
/// with history is fed it, the closed loop keeps a learned model's target
/// inside its training tips, and `state` is `--state`.
#[pyfunction]
#[pyo3(signature = (model=None, trajectory=None, trajectory_rows=None, period_s=None, radius_mm=30.0, turns=2.0, laps=3, warmup_laps=1, seed=0, robot=None, closed_loop=false, kp=None, ki=None, state=None, tip_columns=None, command_columns=None))]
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
    state: Option<PathBuf>,
    tip_columns: Option<Vec<String>>,
    command_columns: Option<Vec<String>>,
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
            Trajectory::File(
                Sampled::from_rows("trajectory".into(), &rows).map_err(trajectory_array_error)?,
            )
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
    let learned = match &model {
        Some(m) => {
            let m = &m.inner;
            let map = if tip_columns.is_some() || command_columns.is_some() {
                let map =
                    ColumnMap::for_model(m, tip_columns.as_deref(), command_columns.as_deref())
                        .map_err(|e| {
                            // The flags' Python names.
                            let e = e
                                .to_string()
                                .replace("--tip-columns", "tip_columns")
                                .replace("--command-columns", "command_columns");
                            PyValueError::new_err(format!(
                                "mapping the model's columns onto the robot: {e}"
                            ))
                        })?;
                Some(map)
            } else {
                check_robot_columns(m).map_err(|e| {
                    PyValueError::new_err(format!(
                        "{e} (map other names with tip_columns= and command_columns=)"
                    ))
                })?;
                None
            };
            Some((m, map))
        }
        None if tip_columns.is_some() || command_columns.is_some() => {
            return Err(PyValueError::new_err(
                "tip_columns and command_columns map a learned model's columns; the constant-curvature IK (model=None) has none",
            ));
        }
        None => None,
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
    if let Some(fb) = &feedback {
        fb.check().map_err(PyValueError::new_err)?;
    }
    let mut robot_state = start_state(&robot, seed, state.as_ref())?;
    let res = py
        .detach(|| match learned {
            Some((m, map)) => {
                track_learned(&robot, m, map, &reference, &cfg, &mut robot_state, feedback)
            }
            None => track_cc(&robot, &reference, &cfg, &mut robot_state, feedback),
        })
        .map_err(py_err)?;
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
    // As the CLI, once the run is whole: a failed run leaves the file.
    if let Some(path) = &state {
        robot_state.saved().save(path).map_err(py_err)?;
    }
    Ok(d)
}

/// The paper's whole pipeline (`tendon-ik reproduce`), writing `out_dir`;
/// returns Table 1 as JSON and as Markdown.
#[pyfunction]
#[pyo3(signature = (out_dir, quick=false, seed=1, robot=None, state=None, hysteresis=None))]
pub fn reproduce<'py>(
    py: Python<'py>,
    out_dir: PathBuf,
    quick: bool,
    seed: u64,
    robot: Option<PyRef<'py, VirtualRobot>>,
    state: Option<PathBuf>,
    hysteresis: Option<bool>,
) -> PyResult<(String, String)> {
    let robot = robot_or_paper(robot.as_deref())?;
    // As `reproduce --state`: a used robot to start every run from, read
    // and never written, and refused inside the folder the run replaces.
    let start = match state {
        Some(path) => {
            refuse_input_inside(&out_dir, "state", &path).map_err(py_err)?;
            Some(StartState {
                saved: SavedState::load(&path).map_err(py_err)?,
                path,
            })
        }
        None => None,
    };
    prepare_output_dir(&out_dir).map_err(py_err)?;
    let mut config = if quick {
        ReproduceConfig::quick(seed)
    } else {
        ReproduceConfig::paper(seed)
    };
    // As `reproduce --hysteresis on|off`; None is `auto`.
    if let Some(on) = hysteresis {
        config.hysteresis = on;
    }
    py.detach(|| {
        let r = reproduce_from(&robot, start.as_ref(), &config, &Silent).map_err(py_err)?;
        write_reproduction(&out_dir, &r, &robot).map_err(py_err)?;
        let json = serde_json::to_string(&r.table).map_err(py_err)?;
        Ok((json, table1_markdown(&r.table)))
    })
}

/// A refusal of the trajectory array's rows, by numpy index (the library
/// names the row a spreadsheet would give it: index 0 is row 2).
fn trajectory_array_error(e: TrajectoryError) -> PyErr {
    match &e {
        TrajectoryError::NonFinite {
            row, column, value, ..
        } => {
            let j = TRAJECTORY_COLUMNS
                .iter()
                .position(|c| c == column)
                .unwrap_or_default();
            PyValueError::new_err(format!(
                "trajectory[{}, {j}] ('{column}') is {value}: expected a finite number",
                row - 2
            ))
        }
        TrajectoryError::OutOfOrder {
            row,
            t_s,
            previous_t_s,
            ..
        } => PyValueError::new_err(format!(
            "trajectory[{}, 0] ('t_s') = {t_s} is not after trajectory[{}, 0] = {previous_t_s}: rows must be in increasing time",
            row - 2,
            row - 3
        )),
        _ => py_err(e),
    }
}
