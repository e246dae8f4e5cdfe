//! `--model lwr` end to end on the virtual robot's data: train with its
//! flags, select k, predict with a spread and novelty, evaluate, and the
//! refusals of flags that belong to another model or lie out of range.

mod common;
use common::{
    dataset, evaluate_cmd, predict_cmd, read_numbers, select_cmd, success_json, train_cmd, write,
};

#[test]
fn train_select_predict_and_evaluate_lwr() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let model = dir.path().join("lwr.json");
    let j = success_json(&mut train_cmd(
        &data,
        &model,
        &[
            "--model", "lwr", "--k", "24", "--kernel", "gaussian", "--ridge", "0.001", "--degree",
            "1", "--json",
        ],
    ));
    assert_eq!(j["model"], "lwr");
    let h = &j["hyperparameters"];
    assert_eq!(
        (
            h["k"].as_u64(),
            h["kernel"].as_str(),
            h["ridge"].as_f64(),
            h["degree"].as_u64()
        ),
        (Some(24), Some("gaussian"), Some(0.001), Some(1))
    );
    // Better than chance on the paper's data: accuracy above 90 % on both
    // commands of the held-out rows.
    for c in ["right", "left"] {
        let acc = j["test"]["metrics"][c]["accuracy_pct"].as_f64().unwrap();
        assert!(acc > 90.0, "{c}: {acc}");
    }
    // predict writes the commands, their spread and the novelty.
    let queries = write(dir.path(), "q.csv", "x_mm,y_mm,z_mm\n0,0,60\n5,-3,58\n");
    let out = dir.path().join("p.csv");
    predict_cmd(&model, &queries, &out, &["--std"])
        .assert()
        .success();
    // Every value finite (read_numbers checks), both spreads positive.
    let (header, rows) = read_numbers(&out);
    assert_eq!(
        header.join(","),
        "right,left,right_std,left_std,clamped,novelty_distance,novelty"
    );
    assert_eq!(rows.len(), 2);
    for v in &rows {
        assert!(v[2] > 0.0 && v[3] > 0.0, "{v:?}");
    }
    let e = success_json(&mut evaluate_cmd(&model, &data, &["--json"]));
    assert_eq!(e["model"], "lwr");
    // select sweeps k with the same flags and reports the choice.
    let s = success_json(&mut select_cmd(
        &data,
        &dir.path().join("k.svg"),
        &[
            "--model", "lwr", "--range", "4,12,48", "--degree", "0", "--json",
        ],
    ));
    let points = s["sweep"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    assert_eq!(s["sweep"]["parameter"], "k");
    assert!([4, 12, 48].contains(&s["sweep"]["best"].as_u64().unwrap()));
}

#[test]
fn lwr_flags_are_refused_for_other_models_and_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let fails = |args: &[&str], needle: &str| {
        let out = train_cmd(&data, &dir.path().join("m.json"), args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    };
    fails(
        &["--model", "knn", "--kernel", "gaussian"],
        "--kernel belongs to --model lwr",
    );
    fails(
        &["--model", "gmr", "--degree", "0"],
        "--degree belongs to --model lwr",
    );
    fails(&["--model", "lwr", "--kernel", "box"], "tricube");
    fails(&["--model", "lwr", "--ridge", "-1"], "finite number >= 0");
    fails(&["--model", "lwr", "--degree", "2"], "from 0 to 1");
    fails(&["--model", "lwr", "--k", "257"], "from 1 to 256");
    // k above KNN's own maximum is KNN's to refuse, by its own limit.
    fails(&["--model", "knn", "--k", "100"], "maximum of 64");
}
