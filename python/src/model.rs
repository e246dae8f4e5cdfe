//! `Model`: one fitted `IkModel`, as the CLI saves and loads it.

use std::path::PathBuf;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use tendon_ik::learn::Novelty;
use tendon_ik::learn::elm::RidgeCriterion;
use tendon_ik::learn::gmr::Seeding;
use tendon_ik::learn::lwr::LwrParams;
use tendon_ik::learn::model::{History, IkModel, MAX_IO};
use tendon_ik::learn::select::ModelKind;
use tendon_ik::matrix::RowMatrix;
use tendon_ik::workflow::{RowsConfig, SearchOptions, Silent, WorkflowError, run_free, train_rows};

use crate::errors::{history as history_err, py_err, query_row, training_rows};

/// A fitted model: the learner, its column names and scalers, as in the
/// model file `tendon-ik train` writes.
#[pyclass(frozen, name = "Model", module = "tendon_ik._native")]
pub struct Model {
    pub(crate) inner: IkModel,
    /// `train`'s report (JSON), for a model fitted here.
    report: Option<String>,
}

/// The rows of a 2-D float64 array as a `RowMatrix` (a copy: the fit keeps
/// its rows, and the batch prediction takes a `RowMatrix`).
fn matrix(a: &PyReadonlyArray2<'_, f64>) -> RowMatrix {
    let v = a.as_array();
    let (n, d) = v.dim();
    let data = match v.as_slice() {
        Some(s) => s.to_vec(),
        None => v.iter().copied().collect(),
    };
    RowMatrix::from_vec(n, d, data).expect("an array's rows times columns is its length")
}

/// A row-major `n x m` result as a numpy array, without a copy.
fn array2(py: Python<'_>, n: usize, m: usize, data: Vec<f64>) -> Bound<'_, PyArray2<f64>> {
    Array2::from_shape_vec((n, m), data)
        .expect("n x m values")
        .into_pyarray(py)
}

/// The names of a whole query: the input columns, then the history inputs.
fn query_columns(model: &IkModel) -> Vec<String> {
    [model.input_columns().to_vec(), model.history_columns()].concat()
}

fn check_width(model: &IkModel, d: usize) -> PyResult<()> {
    let want = model.query_width();
    if d != want {
        return Err(PyValueError::new_err(format!(
            "query has {d} values, the model expects {want} ({})",
            query_columns(model).join(", ")
        )));
    }
    Ok(())
}

/// `train`'s flags beside the hyperparameter, by their Python names (the
/// CLI's without the dashes); `None` leaves `train`'s default.
#[derive(Debug, Default)]
pub struct TrainOptions {
    refit: Option<bool>,
    range: Option<Vec<usize>>,
    folds: Option<usize>,
    repeats: Option<usize>,
    time_budget_s: Option<f64>,
    validation: Option<String>,
    score: Option<String>,
    linear: Option<bool>,
    ridge_criterion: Option<String>,
    ensemble: Option<usize>,
    seeding: Option<String>,
    kernel: Option<String>,
    ridge: Option<f64>,
    degree: Option<usize>,
}

fn refused(what: &str, kind: &str, owner: &str) -> PyErr {
    PyValueError::new_err(format!("{what} belongs to {owner}, not {kind}"))
}

impl TrainOptions {
    /// From the dict the estimators pass; a `None` value is left unset, an
    /// unknown key refused.
    fn from_dict(d: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut o = Self::default();
        let Some(d) = d else { return Ok(o) };
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            if v.is_none() {
                continue;
            }
            let bad = |e: PyErr| PyValueError::new_err(format!("{key}: {e}"));
            match key.as_str() {
                "refit" => o.refit = Some(v.extract().map_err(bad)?),
                "range" => o.range = Some(v.extract().map_err(bad)?),
                "folds" => o.folds = Some(v.extract().map_err(bad)?),
                "repeats" => o.repeats = Some(v.extract().map_err(bad)?),
                "time_budget_s" => o.time_budget_s = Some(v.extract().map_err(bad)?),
                "validation" => o.validation = Some(v.extract().map_err(bad)?),
                "score" => o.score = Some(v.extract().map_err(bad)?),
                "linear" => o.linear = Some(v.extract().map_err(bad)?),
                "ridge_criterion" => o.ridge_criterion = Some(v.extract().map_err(bad)?),
                "ensemble" => o.ensemble = Some(v.extract().map_err(bad)?),
                "seeding" => o.seeding = Some(v.extract().map_err(bad)?),
                "kernel" => o.kernel = Some(v.extract().map_err(bad)?),
                "ridge" => o.ridge = Some(v.extract().map_err(bad)?),
                "degree" => o.degree = Some(v.extract().map_err(bad)?),
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "unknown train option {key:?}"
                    )));
                }
            }
        }
        Ok(o)
    }

    /// The search as `train --range --folds ...` sets it.
    fn search(&self, kind: ModelKind) -> PyResult<SearchOptions> {
        let err = |e: WorkflowError| PyValueError::new_err(e.to_string());
        let name = kind.name();
        if self.linear.is_some_and(|l| l) && kind != ModelKind::Elm {
            return Err(refused("linear", name, "elm"));
        }
        if self.ridge_criterion.is_some() && kind != ModelKind::Elm {
            return Err(refused("ridge_criterion", name, "elm"));
        }
        if self.ensemble.is_some_and(|n| n != 1) && kind != ModelKind::Elm {
            return Err(refused("ensemble", name, "elm"));
        }
        if self.seeding.is_some() && kind != ModelKind::Gmr {
            return Err(refused("seeding", name, "gmr"));
        }
        let mut o = SearchOptions::default().linear(self.linear.unwrap_or(false));
        if let Some(v) = &self.validation {
            o = o.validation(
                v.parse()
                    .map_err(|e| PyValueError::new_err(format!("validation: {e}")))?,
            );
        }
        if let Some(v) = &self.score {
            o = o.score(
                v.parse()
                    .map_err(|e| PyValueError::new_err(format!("score: {e}")))?,
            );
        }
        if let Some(c) = &self.ridge_criterion {
            o = o.ridge_criterion(match c.as_str() {
                "gcv" => RidgeCriterion::Gcv,
                "press" => RidgeCriterion::Press,
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "ridge_criterion = {c:?}: expected gcv or press"
                    )));
                }
            });
        }
        if let Some(v) = &self.seeding {
            o = o.seedings(match v.as_str() {
                "plain" => vec![Seeding::Plain],
                "greedy" => vec![Seeding::Greedy],
                "both" => vec![Seeding::Plain, Seeding::Greedy],
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "seeding = {v:?}: expected plain, greedy or both"
                    )));
                }
            });
        }
        if let Some(r) = self.repeats {
            o = o.repeats(r).map_err(err)?;
        }
        if let Some(t) = self.time_budget_s {
            o = o.time_budget_s(t).map_err(err)?;
        }
        if let Some(r) = &self.range {
            o = o.range(r.clone()).map_err(err)?;
        }
        if let Some(f) = self.folds {
            o = o.folds(f).map_err(err)?;
        }
        Ok(o)
    }

    /// LWR's kernel, ridge and degree, as `--kernel --ridge --degree`.
    fn lwr(&self, kind: ModelKind) -> PyResult<LwrParams> {
        let given = [
            ("kernel", self.kernel.is_some()),
            ("ridge", self.ridge.is_some()),
            ("degree", self.degree.is_some()),
        ];
        if kind != ModelKind::Lwr
            && let Some((what, _)) = given.iter().find(|(_, g)| *g)
        {
            return Err(refused(what, kind.name(), "lwr"));
        }
        let mut p = LwrParams::default();
        if let Some(k) = &self.kernel {
            p = p.kernel(
                k.parse()
                    .map_err(|e| PyValueError::new_err(format!("kernel: {e}")))?,
            );
        }
        if let Some(r) = self.ridge {
            p = p.ridge(r);
        }
        if let Some(d) = self.degree {
            p = p.degree(d);
        }
        Ok(p)
    }
}

/// `history_queries`'s result: the rows kept and their whole queries.
type RowsAndQueries<'py> = (Bound<'py, PyArray1<usize>>, Bound<'py, PyArray2<f64>>);

/// A `train --history` spec, `None` for none.
fn parse_history(spec: Option<&str>) -> PyResult<History> {
    spec.map_or(Ok(History::none()), |s| {
        History::parse(s).map_err(|e| PyValueError::new_err(e.to_string()))
    })
}

#[pymethods]
impl Model {
    /// Fits as `tendon-ik train` does on these rows: the seeded test split,
    /// the sweep when `value` is None, the fit, the test scores. With a
    /// `history` spec the rows are in time order, `t_s` their times (None:
    /// one evenly spaced segment), and the history is derived as `train
    /// --history` derives it.
    ///
    /// `options` holds `train`'s other flags by their Python names (see
    /// [`search_options`]); a learner's own ones are refused for another.
    #[staticmethod]
    #[pyo3(signature = (kind, value, x, y, input_columns, output_columns, seed=1, test_fraction=0.1, dedup=false, history=None, t_s=None, options=None))]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        py: Python<'_>,
        kind: &str,
        value: Option<usize>,
        x: PyReadonlyArray2<'_, f64>,
        y: PyReadonlyArray2<'_, f64>,
        input_columns: Vec<String>,
        output_columns: Vec<String>,
        seed: u64,
        test_fraction: f64,
        dedup: bool,
        history: Option<&str>,
        t_s: Option<PyReadonlyArray1<'_, f64>>,
        options: Option<Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let model: ModelKind = kind.parse().map_err(PyValueError::new_err)?;
        let o = TrainOptions::from_dict(options.as_ref())?;
        let config = RowsConfig {
            value,
            test_fraction,
            seed,
            dedup,
            history: parse_history(history)?,
            options: o.search(model)?,
            refit: o.refit.unwrap_or(true),
            ensemble: o.ensemble,
            lwr: o.lwr(model)?,
            ..RowsConfig::new(model)
        };
        let (x, y) = (matrix(&x), matrix(&y));
        let t: Option<Vec<f64>> = t_s.map(|t| t.as_array().iter().copied().collect());
        let fit = py
            .detach(|| {
                train_rows(
                    &x,
                    &y,
                    t.as_deref(),
                    &input_columns,
                    &output_columns,
                    &config,
                    &Silent,
                )
            })
            .map_err(|e| training_rows(e, &input_columns, &output_columns))?;
        let report = serde_json::to_string(&fit.report).map_err(py_err)?;
        Ok(Self {
            inner: fit.model,
            report: Some(report),
        })
    }

    /// Reads a model file (as `tendon-ik predict --model` does).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py.detach(|| IkModel::load(&path)).map_err(py_err)?;
        Ok(Self {
            inner,
            report: None,
        })
    }

    /// Parses the bytes of a model file; `name` names them in errors.
    #[staticmethod]
    #[pyo3(signature = (data, name="<bytes>"))]
    fn from_json(py: Python<'_>, data: &[u8], name: &str) -> PyResult<Self> {
        let inner = py
            .detach(|| IkModel::from_json_bytes(data, name))
            .map_err(py_err)?;
        Ok(Self {
            inner,
            report: None,
        })
    }

    /// Writes the model file, atomically, in the CLI's format.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.inner.save(&path)).map_err(py_err)
    }

    /// The bytes `save` writes.
    fn to_json<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let bytes = tendon_ik::dataset::json::to_vec_pretty(&self.inner).map_err(py_err)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// Predicts every row of `x` (`n x n_inputs`), raw units, clamped to the
    /// training range: the library's batch prediction, without the GIL.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, d) = x.as_array().dim();
        check_width(&self.inner, d)?;
        let m = self.inner.output_columns().len();
        if n == 1 {
            // One row: the control-loop path on the caller's memory, into an
            // array numpy allocates (no Vec handed over behind a capsule),
            // holding the GIL, which costs less than releasing it here.
            let view = x.as_array();
            let mut q = [0.0; MAX_IO];
            for (a, b) in q.iter_mut().zip(view.iter()) {
                *a = *b;
            }
            let out = PyArray2::<f64>::zeros(py, [1, m], false);
            // SAFETY: `out` was created just above and no other reference to
            // its buffer exists yet, in Python or in Rust.
            let slice = unsafe { out.as_slice_mut() }.expect("a new array is contiguous");
            self.inner
                .predict_clamped(&q[..d], slice)
                .map_err(|e| query_row(0, &e))?;
            return Ok(out);
        }
        let xm = matrix(&x);
        let model = &self.inner;
        let (out, _) = py.detach(|| {
            model.predict_batch(&xm).map_err(|batch| {
                model
                    .first_refused_row(&xm)
                    .map_or_else(|| py_err(batch), |(i, e)| query_row(i, &e))
            })
        })?;
        Ok(array2(py, n, m, out.into_vec()))
    }

    /// The commands for a path of target tips (`n x len(input_columns)`),
    /// run free in row order as `tendon-ik predict` runs a file: a model
    /// with history is fed its own predictions `lag` rows before and those
    /// rows' tips. Raw units, clamped to the training range.
    fn predict_path<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, d) = x.as_array().dim();
        let model = &self.inner;
        let want = model.input_columns().len();
        if d != want {
            return Err(PyValueError::new_err(format!(
                "path has {d} values per row, the model's tip has {want} ({})",
                model.input_columns().join(", ")
            )));
        }
        let m = model.output_columns().len();
        let xm = matrix(&x);
        let out = py
            .detach(|| {
                run_free(model, &xm, |i, q, out| {
                    model.predict(q, out).map(|_| ()).map_err(|e| (i, e))
                })
            })
            .map_err(|(i, e)| query_row(i, &e))?;
        Ok(array2(py, n, m, out.into_vec()))
    }

    /// One query (a 1-D array of `n_inputs`), the control-loop path.
    fn predict_row<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = x.as_slice().map_err(py_err)?;
        let out = PyArray1::<f64>::zeros(py, self.inner.output_columns().len(), false);
        // SAFETY: as in `predict`, `out` is new and unshared.
        let slice = unsafe { out.as_slice_mut() }.expect("a new array is contiguous");
        self.inner.predict_clamped(q, slice).map_err(py_err)?;
        Ok(out)
    }

    /// The per-output predictive standard deviation of every row, raw units,
    /// or None when the model has none.
    fn predict_std<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let (n, d) = x.as_array().dim();
        check_width(&self.inner, d)?;
        let m = self.inner.output_columns().len();
        let xm = matrix(&x);
        let model = &self.inner;
        let std = py
            .detach(|| {
                let mut out = vec![0.0; n * m];
                for (i, (q, s)) in xm.rows().zip(out.chunks_exact_mut(m)).enumerate() {
                    if !model.predict_std(q, s).map_err(|e| (i, e))? {
                        return Ok(None);
                    }
                }
                Ok(Some(out))
            })
            .map_err(|(i, e)| query_row(i, &e))?;
        Ok(std.map(|s| array2(py, n, m, s)))
    }

    /// The novelty of every row: `(kind, values)`, kind `"log_density"`
    /// (GMR), `"distance"` (KNN, ELM) or `None`.
    fn novelty<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Option<&'static str>, Bound<'py, PyArray1<f64>>)> {
        let (n, d) = x.as_array().dim();
        check_width(&self.inner, d)?;
        let xm = matrix(&x);
        let model = &self.inner;
        let m = model.output_columns().len();
        let (kind, values) = py
            .detach(|| {
                let mut kind = None;
                let mut values = Vec::with_capacity(n);
                let mut out = [0.0; MAX_IO];
                for (i, q) in xm.rows().enumerate() {
                    let info = model.predict(q, &mut out[..m]).map_err(|e| (i, e))?;
                    let (k, v) = match info.novelty {
                        Novelty::InputLogDensity(v) => (Some("log_density"), v),
                        Novelty::NearestInputDistance(v) => (Some("distance"), v),
                        Novelty::NotApplicable => (None, f64::NAN),
                    };
                    kind = k;
                    values.push(v);
                }
                Ok((kind, values))
            })
            .map_err(|(i, e)| query_row(i, &e))?;
        Ok((kind, PyArray1::from_vec(py, values)))
    }

    /// `"gmr"`, `"knn"`, `"elm"` or `"lwr"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.kind()
    }

    /// The query's width: the input columns, then the history inputs.
    #[getter]
    fn n_inputs(&self) -> usize {
        self.inner.query_width()
    }

    /// The names of a query's values: `input_columns`, then the history's.
    #[getter]
    fn query_columns(&self) -> Vec<String> {
        query_columns(&self.inner)
    }

    /// The `train --history` spec (`"none"` for a static model).
    #[getter]
    fn history(&self) -> String {
        self.inner.history().to_string()
    }

    /// The queries of time-ordered rows as `train` and `evaluate` build
    /// them (teacher forcing: the previous command is `y`'s): `(rows,
    /// queries)`, the 0-based rows that have a history and their whole
    /// queries. `t_s` None: one evenly spaced segment.
    #[pyo3(signature = (x, y, t_s=None))]
    fn history_queries<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
        y: PyReadonlyArray2<'py, f64>,
        t_s: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<RowsAndQueries<'py>> {
        let model = &self.inner;
        let (nx, dx) = x.as_array().dim();
        let (ny, dy) = y.as_array().dim();
        let (want_x, want_y) = (model.input_columns().len(), model.output_columns().len());
        if dx != want_x || dy != want_y || nx != ny {
            return Err(PyValueError::new_err(format!(
                "history_queries: X is {nx} x {dx} and y {ny} x {dy}; the model needs one row of each per time, with {want_x} inputs ({}) and {want_y} outputs ({})",
                model.input_columns().join(", "),
                model.output_columns().join(", ")
            )));
        }
        let t: Vec<f64> = match t_s {
            Some(t) => t.as_array().iter().copied().collect(),
            None => (0..nx).map(|i| i as f64).collect(),
        };
        if t.len() != nx {
            return Err(PyValueError::new_err(format!(
                "history_queries: t_s has {} values but X has {nx} rows: one time per row",
                t.len()
            )));
        }
        let (x, y) = (matrix(&x), matrix(&y));
        let names = [model.input_columns(), model.output_columns()];
        for ((what, m), names) in [("X", &x), ("y", &y)].into_iter().zip(names) {
            for (i, row) in m.rows().enumerate() {
                if let Some(j) = row.iter().position(|v| !v.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "history_queries: {what}[{i}, {j}] ('{}') is {}: expected a finite number",
                        names[j], row[j]
                    )));
                }
            }
        }
        let history = model.history();
        if history.is_none() {
            let rows: Vec<usize> = (0..nx).collect();
            return Ok((
                PyArray1::from_vec(py, rows),
                array2(py, nx, dx, x.into_vec()),
            ));
        }
        let d = history.derive(&t, &x, &y).map_err(|e| history_err(&e))?;
        let q = d.widen(&x);
        let (n, w) = (q.n_rows(), q.n_cols());
        Ok((
            PyArray1::from_vec(py, d.rows),
            array2(py, n, w, q.into_vec()),
        ))
    }

    #[getter]
    fn input_columns(&self) -> Vec<String> {
        self.inner.input_columns().to_vec()
    }

    #[getter]
    fn output_columns(&self) -> Vec<String> {
        self.inner.output_columns().to_vec()
    }

    /// The file's `hyperparameters` object, as JSON.
    #[getter]
    fn hyperparameters_json(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.hyperparameters()).map_err(py_err)
    }

    #[getter]
    fn training_rows(&self) -> usize {
        self.inner.training_rows()
    }

    #[getter]
    fn training_data_sha256(&self) -> &str {
        self.inner.training_data_sha256()
    }

    #[getter]
    fn train_time_s(&self) -> f64 {
        self.inner.train_time_s()
    }

    #[getter]
    fn crate_version(&self) -> &str {
        self.inner.crate_version()
    }

    #[getter]
    fn format_version(&self) -> u32 {
        self.inner.format_version()
    }

    /// `train`'s report for a model fitted here (JSON); None for one loaded.
    #[getter]
    fn report_json(&self) -> Option<&str> {
        self.report.as_deref()
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(kind='{}', {}, {} -> {})",
            self.inner.kind(),
            self.inner.hyperparameters().summary(),
            self.inner.input_columns().join(","),
            self.inner.output_columns().join(",")
        )
    }
}
