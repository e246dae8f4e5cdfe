//! `--model lwr` end to end on the virtual robot's data: train with its
//! flags, select k, predict with a spread and novelty, evaluate, and the
//! refusals of flags that belong to another model or lie out of range.

use std::path::{Path, PathBuf};

mod common;
use common::{bin, success_json};

fn dataset(dir: &Path) -> PathBuf {
    let p = dir.join("data.csv");
    bin()
        .args(["collect", "--samples", "1500", "--seed", "3", "--out"])
        .arg(&p)
        .assert()
        .success();
    p
}

#[test]
fn train_select_predict_and_evaluate_lwr() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let model = dir.path().join("lwr.json");
    let j = success_json(
        bin()
            .args([
                "train", "--model", "lwr", "--k", "24", "--kernel", "gaussian",
            ])
            .args(["--ridge", "0.001", "--degree", "1", "--json", "--data"])
            .arg(&data)
            .arg("--out")
            .arg(&model),
    );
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
    let queries = dir.path().join("q.csv");
    std::fs::write(&queries, "x_mm,y_mm,z_mm\n0,0,60\n5,-3,58\n").unwrap();
    let out = dir.path().join("p.csv");
    bin()
        .args(["predict", "--std", "--model"])
        .arg(&model)
        .arg("--input")
        .arg(&queries)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out).unwrap();
    let header = text.lines().next().unwrap();
    assert_eq!(
        header,
        "right,left,right_std,left_std,clamped,novelty_distance,novelty"
    );
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        assert!(
            v.iter().all(|x| x.is_finite()) && v[2] > 0.0 && v[3] > 0.0,
            "{line}"
        );
    }
    let e = success_json(
        bin()
            .args(["evaluate", "--json", "--model"])
            .arg(&model)
            .arg("--data")
            .arg(&data),
    );
    assert_eq!(e["model"], "lwr");
    // select sweeps k with the same flags and reports the choice.
    let s = success_json(
        bin()
            .args([
                "select", "--model", "lwr", "--range", "4,12,48", "--degree", "0",
            ])
            .args(["--json", "--data"])
            .arg(&data)
            .arg("--out")
            .arg(dir.path().join("k.svg")),
    );
    let points = s["sweep"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 3);
    assert_eq!(s["sweep"]["parameter"], "k");
    assert!([4, 12, 48].contains(&s["sweep"]["best"].as_u64().unwrap()));
}

#[test]
fn lwr_flags_are_refused_for_other_models_and_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let fails = |args: &[&str], needle: &str| {
        let out = bin()
            .args(args)
            .arg("--data")
            .arg(&data)
            .arg("--out")
            .arg(dir.path().join("m.json"))
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    };
    fails(
        &["train", "--model", "knn", "--kernel", "gaussian"],
        "--kernel belongs to --model lwr",
    );
    fails(
        &["train", "--model", "gmr", "--degree", "0"],
        "--degree belongs to --model lwr",
    );
    fails(&["train", "--model", "lwr", "--kernel", "box"], "tricube");
    fails(
        &["train", "--model", "lwr", "--ridge", "-1"],
        "finite number >= 0",
    );
    fails(&["train", "--model", "lwr", "--degree", "2"], "from 0 to 1");
    fails(&["train", "--model", "lwr", "--k", "257"], "from 1 to 256");
    // k above KNN's own maximum is KNN's to refuse, by its own limit.
    fails(&["train", "--model", "knn", "--k", "100"], "maximum of 64");
}
