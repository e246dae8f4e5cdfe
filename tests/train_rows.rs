//! `workflow::train_rows` (the bindings' fit) gives the model `train` gives
//! from the same rows in a CSV, and refuses bad rows naming them from 1.

use std::path::{Path, PathBuf};

use tendon_ik::dataset::Table;
use tendon_ik::dataset::collect::{CollectParams, collect};
use tendon_ik::dataset::io::write_csv;
use tendon_ik::learn::model::{History, IkModel};
use tendon_ik::learn::select::ModelKind;
use tendon_ik::matrix::RowMatrix;
use tendon_ik::robot::{RobotModel, RobotParams};
use tendon_ik::workflow::{DataConfig, RowsConfig, Silent, TrainConfig, train, train_rows};

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// `samples` of the paper's protocol (seed `seed`) written to `dir/d.csv`,
/// and the rows as the file holds them: the CSV writes -0 as 0, which the
/// training data's hash tells apart.
fn collected_csv(dir: &Path, samples: usize, seed: u64) -> (PathBuf, Table) {
    let robot = RobotModel::new(RobotParams::default()).unwrap();
    let params = CollectParams {
        samples,
        seed,
        ..CollectParams::default()
    };
    let table = collect(&robot, &params).unwrap().table;
    let csv = dir.join("d.csv");
    write_csv(&csv, &table).unwrap();
    let written = tendon_ik::dataset::io::read_csv(&csv).unwrap();
    (csv, written)
}

/// The model file's fields but the wall time of the fit.
fn without_time(m: &IkModel) -> serde_json::Value {
    let mut v = serde_json::to_value(m).unwrap();
    v.as_object_mut().unwrap().remove("train_time_s");
    v
}

#[test]
fn rows_fit_the_model_train_fits_from_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, written) = collected_csv(dir.path(), 400, 3);
    let (inputs, outputs) = (names(&["x_mm", "y_mm", "z_mm"]), names(&["right", "left"]));
    let x = written.select(&inputs).unwrap();
    let y = written.select(&outputs).unwrap();
    for (kind, value, seed) in [
        (ModelKind::Knn, Some(2), 1),
        (ModelKind::Knn, None, 4),
        (ModelKind::Gmr, Some(3), 2),
        (ModelKind::Elm, Some(20), 5),
    ] {
        let out = dir.path().join("m.json");
        let data = DataConfig::new(&csv, inputs.clone(), outputs.clone()).unwrap();
        let config = TrainConfig::new(data, kind, &out).value(value).seed(seed);
        let report = train(&config, &Silent).unwrap();
        let from_file = IkModel::load(&out).unwrap();
        let rows = RowsConfig {
            value,
            seed,
            ..RowsConfig::new(kind)
        };
        let fit = train_rows(&x, &y, None, &inputs, &outputs, &rows, &Silent).unwrap();
        assert_eq!(
            without_time(&fit.model),
            without_time(&from_file),
            "{kind:?} {value:?}"
        );
        assert_eq!(fit.report.test_rows, report.test_rows);
        assert_eq!(
            fit.report.selected.map(|s| s.value),
            report.selected.map(|s| s.value)
        );
        assert_eq!(
            serde_json::to_value(&fit.report.test).unwrap(),
            serde_json::to_value(&report.test).unwrap()
        );
    }
}

#[test]
fn bad_rows_are_named_from_one() {
    let cols = (names(&["a", "b"]), names(&["c"]));
    let fit = |x: Vec<f64>, y: Vec<f64>, dedup: bool| {
        let n = y.len();
        let x = RowMatrix::from_vec(n, 2, x).unwrap();
        let y = RowMatrix::from_vec(n, 1, y).unwrap();
        let config = RowsConfig {
            value: Some(1),
            dedup,
            ..RowsConfig::new(ModelKind::Knn)
        };
        train_rows(&x, &y, None, &cols.0, &cols.1, &config, &Silent).map(|f| f.report)
    };
    let e = fit(vec![0., 1., 2., f64::NAN, 4., 5.], vec![1., 2., 3.], false).unwrap_err();
    assert_eq!(
        e.to_string(),
        "inputs row 2, column 'b' is NaN: expected a finite number"
    );
    let e = fit(vec![0., 1., 2., 3., 0., 1.], vec![1., 2., 1.], false).unwrap_err();
    assert!(
        e.to_string().starts_with("row 3 repeats row 1 exactly"),
        "{e}"
    );
    let r = fit(
        vec![0., 1., 2., 3., 0., 1., 5., 6.],
        vec![1., 2., 1., 4.],
        true,
    )
    .unwrap();
    assert_eq!(r.dropped_duplicates, 1);
    let e = fit(vec![0., 1.], vec![1.], false).unwrap_err();
    assert!(e.to_string().contains("1 sample"), "{e}");
    let e = fit(vec![0., 1., 2., 3.], vec![1., f64::INFINITY], false).unwrap_err();
    assert_eq!(
        e.to_string(),
        "outputs row 2, column 'c' is inf: expected a finite number"
    );
}

#[test]
fn rows_with_history_fit_the_model_train_history_fits_from_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, written) = collected_csv(dir.path(), 600, 5);
    let (inputs, outputs) = (names(&["x_mm", "y_mm", "z_mm"]), names(&["right", "left"]));
    let x = written.select(&inputs).unwrap();
    let y = written.select(&outputs).unwrap();
    let t = written.column("t_s").unwrap();
    for (kind, value, spec) in [
        (ModelKind::Knn, Some(3), "direction,lag=5,weight=0.5"),
        (ModelKind::Elm, Some(20), "prev-command,lag=2"),
        (ModelKind::Gmr, Some(2), "tangent,lag=3"),
    ] {
        let history = History::parse(spec).unwrap();
        let out = dir.path().join("m.json");
        let data = DataConfig::new(&csv, inputs.clone(), outputs.clone())
            .unwrap()
            .history(history);
        let report = train(&TrainConfig::new(data, kind, &out).value(value), &Silent).unwrap();
        let from_file = IkModel::load(&out).unwrap();
        let rows = RowsConfig {
            value,
            history,
            ..RowsConfig::new(kind)
        };
        let fit = train_rows(&x, &y, Some(&t), &inputs, &outputs, &rows, &Silent).unwrap();
        assert_eq!(without_time(&fit.model), without_time(&from_file), "{spec}");
        assert_eq!(fit.model.history(), history);
        assert_eq!(fit.report.train_rows, report.train_rows);
        assert_eq!(
            serde_json::to_value(&fit.report.test).unwrap(),
            serde_json::to_value(&report.test).unwrap()
        );
    }
    // Without times the rows are one evenly spaced segment: the first `lag`
    // rows have no history and are not fitted.
    let rows = RowsConfig {
        value: Some(2),
        test_fraction: 0.0,
        history: History::parse("direction,lag=4").unwrap(),
        ..RowsConfig::new(ModelKind::Knn)
    };
    let fit = train_rows(&x, &y, None, &inputs, &outputs, &rows, &Silent).unwrap();
    assert_eq!(fit.model.training_rows(), x.n_rows() - 4);
}

#[test]
fn rows_with_history_refuse_times_out_of_order_or_miscounted() {
    let (inputs, outputs) = (names(&["a"]), names(&["c"]));
    let x = RowMatrix::from_vec(4, 1, vec![0., 1., 3., 2.]).unwrap();
    let y = RowMatrix::from_vec(4, 1, vec![1., 3., 2., 5.]).unwrap();
    let rows = RowsConfig {
        value: Some(1),
        test_fraction: 0.0,
        history: History::parse("direction").unwrap(),
        ..RowsConfig::new(ModelKind::Knn)
    };
    let fit = |t: &[f64]| train_rows(&x, &y, Some(t), &inputs, &outputs, &rows, &Silent);
    let e = fit(&[0.0, 0.1, 0.1, 0.3]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "row 3: t_s = 0.1 is not after the previous row's 0.1: history inputs need rows in time order"
    );
    let e = fit(&[0.0, 0.1, 0.2]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "t_s has 3 values but the inputs have 4 rows: one time per row"
    );
    let m = fit(&[0.0, 0.1, 0.2, 0.3]).unwrap().model;
    assert_eq!(m.training_rows(), 3);
}
