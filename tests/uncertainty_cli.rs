//! `predict --std`, `--novelty-threshold`, `evaluate`'s coverage of the
//! standard deviation and `train --ensemble`, end to end.

use std::path::{Path, PathBuf};

use predicates::prelude::*;

mod common;
use common::{collect, evaluate_cmd, predict_cmd, read_numbers, success_json, train_cmd, write};

fn dataset(dir: &Path) -> PathBuf {
    collected(dir, "data.csv", "3")
}

fn collected(dir: &Path, name: &str, seed: &str) -> PathBuf {
    collect(dir, name, &["--samples", "600", "--seed", seed])
}

fn train(dir: &Path, data: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(format!("{name}.json"));
    // Every row a training row: those rows are then at novelty 0.
    train_cmd(
        data,
        &out,
        &[&["--seed", "2", "--test-fraction", "0"], args].concat(),
    )
    .assert()
    .success();
    out
}

/// The data's rows with a few queries far from the workspace appended.
fn queries(dir: &Path, data: &Path) -> PathBuf {
    let text = std::fs::read_to_string(data).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (cx, cy, cz) = (col("x_mm"), col("y_mm"), col("z_mm"));
    let mut out = String::from("x_mm,y_mm,z_mm\n");
    for l in lines.take(100) {
        let f: Vec<&str> = l.split(',').collect();
        out.push_str(&format!("{},{},{}\n", f[cx], f[cy], f[cz]));
    }
    for far in ["300,300,300", "-250,0,90", "0,0,500"] {
        out.push_str(far);
        out.push('\n');
    }
    write(dir, "queries.csv", &out)
}

#[test]
fn predict_writes_std_columns_novelty_and_threshold_marks_for_every_learner() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let q = queries(dir.path(), &data);
    for (name, args) in [
        ("gmr", &["--model", "gmr", "--components", "4"][..]),
        ("knn", &["--model", "knn", "--k", "4"][..]),
        (
            "elm",
            &["--model", "elm", "--hidden", "30", "--ensemble", "4"][..],
        ),
    ] {
        let model = train(dir.path(), &data, name, args);
        let out = dir.path().join(format!("{name}_pred.csv"));
        let j = success_json(&mut predict_cmd(
            &model,
            &q,
            &out,
            &["--std", "--novelty-threshold", "0.99", "--json"],
        ));
        let (header, rows) = read_numbers(&out);
        let at = |c: &str| {
            header
                .iter()
                .position(|h| h == c)
                .unwrap_or_else(|| panic!("{name}: no {c} in {header:?}"))
        };
        let (rs, ls, nov, mark) = (at("right_std"), at("left_std"), at("novelty"), at("novel"));
        assert_eq!(rows.len(), 103);
        let mut marked = 0;
        for (i, r) in rows.iter().enumerate() {
            assert!(r[rs] >= 0.0 && r[ls] >= 0.0, "{name} row {i}");
            assert!((0.0..=1.0).contains(&r[nov]));
            assert_eq!(
                r[mark],
                f64::from(u8::from(r[nov] > 0.99)),
                "{name} row {i}"
            );
            marked += r[mark] as usize;
            if i < 100 {
                assert_eq!(r[nov], 0.0, "{name} row {i}: a training row");
            } else {
                assert_eq!(r[nov], 1.0, "{name}: far query");
            }
        }
        assert!(rows.iter().any(|r| r[rs] > 0.0), "{name}: all std 0");
        assert_eq!(marked, 3);
        assert_eq!(j["novel_rows"], 3);
        assert_eq!(j["novelty_threshold"], 0.99);
        assert_eq!(j["max_novelty"], 1.0);
        assert_eq!(j["rows"], 103);

        // Without the flags: no std and no marks, the novelty still there.
        predict_cmd(&model, &q, &out, &[])
            .assert()
            .success()
            .stderr(predicate::str::contains("beyond novelty").not());
        let (header, _) = read_numbers(&out);
        assert!(
            !header.iter().any(|h| h.ends_with("_std") || h == "novel"),
            "{header:?}"
        );
        assert!(header.iter().any(|h| h == "novelty"), "{header:?}");
        // The summary counts what the threshold marks.
        predict_cmd(&model, &q, &out, &["--novelty-threshold", "0.5"])
            .assert()
            .success()
            .stderr(predicate::str::contains("of 103 rows beyond novelty 0.5"));
    }
}

#[test]
fn a_single_elm_refuses_std_and_bad_thresholds_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let model = train(
        dir.path(),
        &data,
        "elm",
        &["--model", "elm", "--hidden", "20"],
    );
    let out = dir.path().join("pred.csv");
    let run = |extra: &[&str]| predict_cmd(&model, &data, &out, extra).assert();
    run(&["--std"])
        .failure()
        .stderr(predicate::str::contains(format!(
            "model file {}: this elm model has no predictive standard deviation",
            model.display()
        )))
        .stderr(predicate::str::contains("--ensemble"));
    for bad in ["1.5", "-0.1", "NaN"] {
        run(&["--novelty-threshold", bad])
            .failure()
            .stderr(predicate::str::contains("--novelty-threshold"));
    }
    assert!(!out.exists(), "a refused run wrote its output");
    train_cmd(
        &data,
        &dir.path().join("k.json"),
        &["--model", "knn", "--k", "3", "--ensemble", "3"],
    )
    .assert()
    .failure()
    .stderr(predicate::str::contains(
        "--ensemble belongs to --model elm",
    ));
    train_cmd(
        &data,
        &dir.path().join("e.json"),
        &["--model", "elm", "--hidden", "5", "--ensemble", "101"],
    )
    .assert()
    .failure()
    .stderr(predicate::str::contains("from 1 to 100"));
}

#[test]
fn an_old_gmr_file_has_no_calibration_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/models");
    let out = dir.path().join("pred.csv");
    let queries = fixtures.join("queries.csv");
    predict_cmd(
        &fixtures.join("gmr_v1.json"),
        &queries,
        &out,
        &["--novelty-threshold", "0.9"],
    )
    .assert()
    .failure()
    .stderr(predicate::str::contains("no novelty calibration"));
    // An old KNN file is calibrated on load.
    let j = success_json(&mut predict_cmd(
        &fixtures.join("knn_v1.json"),
        &queries,
        &out,
        &["--std", "--novelty-threshold", "0.9", "--json"],
    ));
    assert!(j["novel_rows"].as_u64().is_some(), "{j}");
}

#[test]
fn evaluate_reports_how_many_errors_fall_within_one_and_two_std() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    // Other rows of the same robot: on its own training rows KNN's spread is 0.
    let other = collected(dir.path(), "other.csv", "4");
    for (name, args, has) in [
        ("gmr", &["--model", "gmr", "--components", "4"][..], true),
        ("knn", &["--model", "knn", "--k", "5"][..], true),
        (
            "elm3",
            &["--model", "elm", "--hidden", "30", "--ensemble", "3"][..],
            true,
        ),
        ("elm", &["--model", "elm", "--hidden", "30"][..], false),
    ] {
        let model = train(dir.path(), &data, name, args);
        let j = success_json(&mut evaluate_cmd(&model, &other, &["--json"]));
        let cov = &j["std_coverage"];
        assert_eq!(!cov.is_null(), has, "{name}: {cov}");
        if has {
            for c in ["right", "left"] {
                let w1 = cov[c]["within_1_std"].as_f64().unwrap();
                let w2 = cov[c]["within_2_std"].as_f64().unwrap();
                assert!(
                    (0.0..=1.0).contains(&w1) && w1 <= w2 && w2 <= 1.0,
                    "{name} {c}"
                );
                assert!(w2 > 0.0, "{name} {c}: no error within 2 std");
                assert!(cov[c]["mean_std"].as_f64().unwrap() > 0.0);
            }
        }
        evaluate_cmd(&model, &other, &[])
            .assert()
            .success()
            .stdout(predicate::str::contains("within 1 %").count(usize::from(has)));
    }
}
