//! train, predict, evaluate and select end to end, and how they refuse bad input.

use predicates::prelude::*;
use std::path::Path;

mod common;
use common::{
    KNN1_ALL_ROWS, bin, dataset, evaluate_cmd, predict_cmd, read_numbers, select_cmd, std_bin,
    success_json, train_cmd, write,
};

#[test]
fn train_predict_evaluate_round_trip_for_every_learner() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    for (model, flag, value) in [
        ("gmr", "--components", "4"),
        ("knn", "--k", "2"),
        ("elm", "--hidden", "30"),
    ] {
        let model_file = dir.path().join(format!("{model}.json"));
        let j = success_json(&mut train_cmd(
            &data,
            &model_file,
            &["--model", model, flag, value, "--seed", "2", "--json"],
        ));
        assert!(j["train_time_s"].as_f64().unwrap() > 0.0);
        assert_eq!(j["model"], model);
        // Scored on the 150 held-out rows, then refitted on all 1500.
        assert_eq!(j["train_rows"], 1500);
        assert_eq!(j["refit"], true);
        assert_eq!(j["test_rows"], 150);
        let acc = j["test"]["metrics"]["right"]["accuracy_pct"]
            .as_f64()
            .unwrap();
        assert!(acc > 80.0, "{model}: test accuracy {acc}");

        let pred = dir.path().join(format!("{model}_pred.csv"));
        predict_cmd(&model_file, &data, &pred, &[])
            .assert()
            .success();
        let text = std::fs::read_to_string(&pred).unwrap();
        let header = text.lines().next().unwrap();
        assert!(header.starts_with("right,left"), "{header}");
        // The standard deviation is written with --std only, for every learner alike.
        assert!(!header.contains("right_std"), "{header}");
        assert!(
            header.contains("clamped") && header.contains("novelty"),
            "{header}"
        );
        assert_eq!(text.lines().count(), 1501);

        let e = success_json(&mut evaluate_cmd(&model_file, &data, &["--json"]));
        assert_eq!(e["rows"], 1500);
        assert!(e["metrics"]["left"]["r2"].as_f64().unwrap() > 0.9);
    }
}

#[test]
fn train_without_a_hyperparameter_selects_one() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let j = success_json(&mut train_cmd(
        &data,
        &dir.path().join("m.json"),
        &["--model", "knn", "--json"],
    ));
    assert_eq!(j["selected"]["parameter"], "k");
    let k = j["selected"]["value"].as_u64().unwrap();
    assert!((1..=10).contains(&k));
    assert_eq!(j["hyperparameters"]["k"].as_u64().unwrap(), k);
}

#[test]
fn select_draws_the_curve_and_reports_the_choice() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let svg = dir.path().join("sel.svg");
    let j = success_json(&mut select_cmd(
        &data,
        &svg,
        &["--model", "gmr", "--range", "1-4", "--json"],
    ));
    let points = j["sweep"]["points"].as_array().unwrap();
    assert_eq!(points.len(), 4);
    let best = j["sweep"]["best"].as_u64().unwrap();
    let min_bic = points
        .iter()
        .min_by(|a, b| {
            a["bic"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["bic"].as_f64().unwrap())
        })
        .unwrap();
    assert_eq!(min_bic["value"].as_u64().unwrap(), best);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}

/// `train --model knn` (k = 2 unless `extra` sets `--k`) on `data` fails
/// with `needle` in its message and writes no model file.
fn train_fails(data: &Path, extra: &[&str], needle: &str) {
    let out_model = data.with_extension("model.json");
    let k: &[&str] = if extra.contains(&"--k") {
        &[]
    } else {
        &["--k", "2"]
    };
    train_cmd(data, &out_model, &[&["--model", "knn"], k, extra].concat())
        .assert()
        .failure()
        .stderr(predicate::str::contains(needle));
    assert!(!out_model.exists(), "no model file after a failure");
}

#[test]
fn bad_training_data_is_refused_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let head = "x_mm,y_mm,z_mm,right,left\n";
    let nan = write(d, "nan.csv", &format!("{head}1,2,3,4,5\n1,2,NaN,4,5\n"));
    train_fails(&nan, &[], "row 3, column 'z_mm'");
    let missing = write(d, "missing.csv", "x_mm,y_mm,right,left\n1,2,3,4\n");
    train_fails(&missing, &[], "no column named 'z_mm'");
    let constant = write(
        d,
        "const.csv",
        &format!("{head}1,2,3,4,5\n2,2,4,5,6\n3,2,5,6,7\n4,2,1,2,3\n"),
    );
    train_fails(&constant, &["--test-fraction", "0"], "'y_mm' is constant");
    let dup = write(
        d,
        "dup.csv",
        &format!("{head}1,2,3,4,5\n2,3,4,5,6\n1,2,3,4,5\n3,1,2,3,4\n"),
    );
    train_fails(&dup, &[], "row 4 repeats row 2");
    let few = write(d, "few.csv", &format!("{head}1,2,3,4,5\n2,3,4,5,6\n"));
    train_fails(
        &few,
        &["--test-fraction", "0", "--k", "5"],
        "k = 5 but only 2 training rows",
    );
    let text = write(d, "text.csv", &format!("{head}1,2,3,4,five\n"));
    train_fails(&text, &[], "expected a finite number, found 'five'");
}

/// Too few rows to fit, or to search on, were told as "no training rows:
/// give at least one" (two rows, one held out, with a search) or as a
/// constant column the file did not have (three varying rows: the search's
/// fold kept one row to fit). The message now names the file, counts the
/// rows each step leaves and says what to change.
#[test]
fn too_few_rows_to_fit_or_search_are_counted_in_the_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let head = "x_mm,y_mm,z_mm,right,left\n";
    let two = write(d, "two.csv", &format!("{head}1,2,3,4,5\n2,3,4,5,6\n"));
    let three = write(
        d,
        "three.csv",
        &format!("{head}1,2,3,4,5\n2,3,4,5,6\n3,5,7,9,11\n"),
    );
    let cases = [
        (
            &two,
            "two.csv: 2 rows, 1 held out as test rows (--test-fraction 0.1): 1 left to fit: a fit needs at least 2; give more rows or a smaller --test-fraction",
        ),
        (
            &three,
            "three.csv: the search's validation split of the 2 rows left to fit leaves 1 row to fit in its smallest fold, and a fit needs at least 2; give more rows, or fix --k, --components or --hidden to train without a search",
        ),
    ];
    for (data, needle) in cases {
        for model in ["knn", "gmr", "elm", "lwr"] {
            let out = d.join(format!("{model}.json"));
            train_cmd(data, &out, &["--model", model])
                .assert()
                .failure()
                .stderr(predicate::str::contains(needle))
                .stderr(predicate::str::contains("is constant").not());
            assert!(!out.exists());
        }
    }
    // select holds out the same test rows and searches as train does.
    select_cmd(&two, &d.join("s.svg"), &["--model", "knn"])
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "two.csv: 2 rows, 1 held out as test rows (--test-fraction 0.1): 1 left to fit: a fit needs at least 2",
        ));
    assert!(!d.join("s.svg").exists());
    let one = write(d, "one.csv", &format!("{head}1,2,3,4,5\n"));
    train_cmd(
        &one,
        &d.join("one.json"),
        &["--model", "knn", "--k", "1", "--test-fraction", "0"],
    )
    .assert()
    .failure()
    .stderr(predicate::str::contains(
        "one.csv: 1 row: a fit needs at least 2; give more rows\n",
    ));
    // Without the search the same rows train.
    train_cmd(&three, &d.join("k1.json"), &["--model", "knn", "--k", "1"])
        .assert()
        .success();
}

/// A fit that failed inside the search was told without the file and with
/// the fold's row count as if it were the file's ("432 training rows
/// cannot fit 500 components" for a file of 600 rows).
#[test]
fn a_fit_that_fails_in_the_search_names_the_file_and_the_fold() {
    let dir = tempfile::tempdir().unwrap();
    let data = write(dir.path(), "s.csv", &synthetic(600));
    let out = dir.path().join("m.json");
    train_cmd(&data, &out, &["--model", "gmr", "--range", "500"])
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "s.csv: the search over 540 rows (432 to fit in its smallest validation fold): cannot fit gmr: 432 training rows cannot fit 500 components",
        ));
    assert!(!out.exists());
}

/// The error chain is printed once: each layer says what it was doing, the
/// operating system's reason comes last and only once.
#[test]
fn file_errors_name_the_file_and_give_the_cause_once() {
    let dir = tempfile::tempdir().unwrap();
    let absent = dir.path().join("absent.csv");
    let blocker = write(dir.path(), "plain", "not a folder");
    let cases = [
        (
            vec!["train", "--model", "knn", "--out", "m.json", "--data"],
            absent.clone(),
            format!("cannot read {}", absent.display()),
        ),
        (
            vec!["collect", "--samples", "1500", "--out"],
            blocker.join("d.csv"),
            format!("cannot write {}", blocker.join("d.csv").display()),
        ),
        (
            vec!["reproduce", "--quick", "--quiet", "--out"],
            blocker.join("results"),
            "plain".to_string(),
        ),
    ];
    for (args, path, needle) in cases {
        let out = bin()
            .current_dir(dir.path())
            .args(&args)
            .arg(&path)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&needle), "{args:?}: {err}");
        assert_eq!(err.matches("(os error").count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn dedup_drops_repeated_rows_instead() {
    let dir = tempfile::tempdir().unwrap();
    let rows: String = (0..30)
        .map(|i| {
            let t = i as f64;
            format!("{},{},{},{},{}\n", t, t.sin(), t.cos(), 2.0 * t, t * t)
        })
        .collect();
    let dup = write(
        dir.path(),
        "dup.csv",
        &format!("x_mm,y_mm,z_mm,right,left\n{rows}0,0,1,0,0\n"),
    );
    train_cmd(
        &dup,
        &dir.path().join("m.json"),
        &["--model", "knn", "--k", "2", "--dedup"],
    )
    .assert()
    .success()
    .stderr(predicate::str::contains("dropped 1 exact duplicate"));
}

#[test]
fn broken_model_files_and_queries_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let model = dir.path().join("m.json");
    train_cmd(&data, &model, &["--model", "knn", "--k", "2"])
        .assert()
        .success();
    let text = std::fs::read_to_string(&model).unwrap();
    let eval = |m: &Path, needle: &str| {
        evaluate_cmd(m, &data, &[])
            .assert()
            .failure()
            .stderr(predicate::str::contains(needle));
    };
    let truncated = write(dir.path(), "trunc.json", &text[..text.len() / 2]);
    eval(&truncated, "truncated");
    let newer = write(
        dir.path(),
        "newer.json",
        &text.replacen("\"format_version\": 1", "\"format_version\": 99", 1),
    );
    eval(&newer, "newer than this tendon-ik");
    let alien = write(dir.path(), "alien.json", "{\"format\": \"something-else\"}");
    eval(&alien, "not a tendon-ik model");
    let garbage = write(dir.path(), "garbage.json", "\u{1}\u{2}binary");
    eval(&garbage, "not a valid model file");
    // Fewer stored values than the stated shape: refused on loading, naming
    // the field, rather than indexing past the values at the first query.
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let outputs = &mut json["fitted"]["knn"]["outputs"];
    let rows = outputs["n_rows"]
        .as_u64()
        .expect("a KNN model stores its outputs");
    outputs["data"].as_array_mut().unwrap().truncate(30);
    let short = write(dir.path(), "short.json", &json.to_string());
    eval(
        &short,
        &format!(
            "invalid contents at `fitted.knn.outputs`: matrix of {rows} x 2 needs {} values, got 30",
            2 * rows
        ),
    );
    // A query file without the model's input columns.
    let q = write(dir.path(), "q.csv", "x_mm,y_mm\n1,2\n");
    predict_cmd(&model, &q, &dir.path().join("p.csv"), &[])
        .assert()
        .failure()
        .stderr(predicate::str::contains("no column named 'z_mm'"));
    assert!(!dir.path().join("p.csv").exists());
    // A first row beyond the model's limit for queries was refused without
    // its file and row (the probe of the first row ran before the row loop
    // that names them); a later row always had them.
    for (text, row) in [
        ("x_mm,y_mm,z_mm\n1e300,1,1\n", 2),
        ("x_mm,y_mm,z_mm\n45,1,1\n1e300,1,1\n", 3),
    ] {
        let far = write(dir.path(), "far.csv", text);
        for extra in [&[][..], &["--std"][..]] {
            predict_cmd(&model, &far, &dir.path().join("p.csv"), extra)
                .assert()
                .failure()
                .stderr(predicate::str::contains(format!(
                    "far.csv: row {row}: query value 0 ('x_mm') is 1e300"
                )));
            assert!(!dir.path().join("p.csv").exists());
        }
    }
}

#[test]
fn denoise_filters_the_measured_tip_before_fitting() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let hash = |extra: &[&str]| {
        success_json(&mut train_cmd(
            &data,
            &dir.path().join("m.json"),
            &[&["--model", "knn", "--k", "2", "--json"], extra].concat(),
        ))["training_data_sha256"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert_ne!(
        hash(&[]),
        hash(&["--denoise"]),
        "the filter changes the training rows"
    );
    assert_eq!(hash(&["--denoise"]), hash(&["--denoise"]));
    let plain = write(
        dir.path(),
        "plain.csv",
        "x_mm,y_mm,z_mm,right,left\n1,2,3,4,5\n2,3,4,5,6\n",
    );
    train_fails(&plain, &["--denoise"], "--denoise needs the columns");
}

#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    // `tendon-ik ... | head` closes the pipe early: the tool must not panic.
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let mut child = std_bin()
        .args(["train", "--model", "knn", "--k", "2", "--json", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(0), "{stderr}");
}

/// A reader that takes one byte and closes the pipe (`... --json | head -c1`):
/// the output is far longer than a pipe holds, so the tool's write meets the
/// closed pipe; it must end with success and say nothing on stderr.
#[test]
fn a_reader_that_stops_early_ends_the_command_with_success() {
    use std::io::Read;
    let dir = tempfile::tempdir().unwrap();
    let rows: String = (0..60)
        .map(|i| {
            let t = i as f64 * 0.1;
            format!("{t},{},{},{},{}\n", t.sin(), t.cos(), 2.0 * t, t * t)
        })
        .collect();
    let data = write(
        dir.path(),
        "d.csv",
        &format!("x_mm,y_mm,z_mm,right,left\n{rows}"),
    );
    // 1000 sweep points of KNN on 54 rows: quick to fit, several hundred
    // kilobytes of JSON.
    let range = vec!["1,2,3,4"; 250].join(",");
    let mut child = std_bin()
        .args(["select", "--model", "knn", "--json", "--range", &range])
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(dir.path().join("s.svg"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut first = [0u8; 1];
    stdout.read_exact(&mut first).unwrap();
    assert_eq!(&first, b"{");
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        !stderr.contains("error") && !stderr.contains("panicked"),
        "{stderr}"
    );
    // The same run read to the end is that long: the test exercises the pipe.
    let full = select_cmd(
        &data,
        &dir.path().join("s.svg"),
        &["--model", "knn", "--json", "--range", &range],
    )
    .output()
    .unwrap();
    assert!(full.stdout.len() > 256 * 1024, "{}", full.stdout.len());
}

/// `train` checks its output folder before it reads or fits anything: with
/// an output under a plain file, the error is about that folder even though
/// the fit would fail too.
#[test]
fn train_refuses_an_unwritable_output_folder_before_fitting() {
    let dir = tempfile::tempdir().unwrap();
    let blocker = write(dir.path(), "plain", "not a folder");
    let few = write(
        dir.path(),
        "few.csv",
        "x_mm,y_mm,z_mm,right,left\n1,2,3,4,5\n2,3,4,5,6\n",
    );
    let out = train_cmd(
        &few,
        &blocker.join("sub").join("m.json"),
        &["--model", "knn", "--k", "5", "--test-fraction", "0"],
    )
    .output()
    .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&format!("cannot write {}", blocker.join("sub").display())),
        "{err}"
    );
    assert!(
        !err.contains("training rows"),
        "checked before fitting: {err}"
    );
    // A folder that does not exist yet is made, as `reproduce` makes its own.
    let fresh = dir.path().join("new").join("m.json");
    let data_rows: String = (0..20)
        .map(|i| format!("{i},{},{},{},{}\n", i * 2, i * i, i + 7, 3 * i))
        .collect();
    let ok = write(
        dir.path(),
        "ok.csv",
        &format!("x_mm,y_mm,z_mm,right,left\n{data_rows}"),
    );
    train_cmd(&ok, &fresh, &["--model", "knn", "--k", "2"])
        .assert()
        .success();
    assert!(fresh.exists());
}

/// Synthetic rows `x_mm,y_mm,z_mm,right,left` that vary in every column.
fn synthetic(n: usize) -> String {
    let mut s = String::from("x_mm,y_mm,z_mm,right,left\n");
    for i in 0..n {
        let t = i as f64 * 0.37;
        s.push_str(&format!(
            "{},{},{},{},{}\n",
            t.sin() * 30.0,
            (1.3 * t).cos() * 30.0,
            40.0 + t.sin(),
            10.0 * (0.5 * t).sin(),
            10.0 * (0.7 * t).cos()
        ));
    }
    s
}

/// Replaces the value of `column` on CSV row `row` (header = row 1).
fn set_cell(text: &str, row: usize, column: usize, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<&str> = lines[row - 1].split(',').collect();
    cells[column] = value;
    lines[row - 1] = cells.join(",");
    lines.join("\n") + "\n"
}

/// 1e308 is finite but scaling it overflowed: the message named the
/// learner's matrix position ("inputs row 48, column 0 is inf").
#[test]
fn a_value_that_overflows_scaling_is_refused_with_its_csv_row_and_column_name() {
    let dir = tempfile::tempdir().unwrap();
    let text = set_cell(&synthetic(80), 49, 0, "1e308");
    let data = write(dir.path(), "big.csv", &text);
    train_fails(&data, &[], "row 49, column 'x_mm'");
    train_fails(&data, &[], "overflow");
    let text = set_cell(&synthetic(80), 12, 4, "-1.797e308");
    let data = write(dir.path(), "big_out.csv", &text);
    train_fails(&data, &["--test-fraction", "0"], "row 12, column 'left'");
}

/// A KNN (k = 2) trained on 200 synthetic rows: its folder, the rows' CSV
/// text and the model file.
fn knn_on_synthetic() -> (tempfile::TempDir, String, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let text = synthetic(200);
    let data = write(dir.path(), "d.csv", &text);
    let model = dir.path().join("m.json");
    train_cmd(&data, &model, &["--model", "knn", "--k", "2"])
        .assert()
        .success();
    (dir, text, model)
}

/// Truth values near 1e154 or at 1.797e308 made the metrics overflow:
/// "accuracy -inf %, RMSE inf, R2 NaN" with exit 0.
#[test]
fn evaluate_never_prints_a_non_finite_metric_with_success() {
    let (dir, text, model) = knn_on_synthetic();
    for (value, row) in [("1.797e308", 30), ("1e154", 31), ("-3e160", 7)] {
        let bad = write(dir.path(), "e.csv", &set_cell(&text, row, 3, value));
        for json in [false, true] {
            let json: &[&str] = if json { &["--json"] } else { &[] };
            let out = evaluate_cmd(&model, &bad, json).output().unwrap();
            let (stdout, stderr) = (
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr),
            );
            assert!(!out.status.success(), "{value}: {stdout}");
            assert!(
                stderr.contains(&format!("row {row}")) && stderr.contains("'right'"),
                "{value}: {stderr}"
            );
            assert!(
                !stdout.contains("inf") && !stdout.contains("NaN"),
                "{stdout}"
            );
        }
    }
}

/// A tip far outside the training inputs fails the parallel batch, whose
/// error names a query value, not a row; evaluate then finds the first
/// refused row and names it as the CSV counts it.
#[test]
fn evaluate_names_the_csv_row_of_a_refused_query() {
    let (dir, text, model) = knn_on_synthetic();
    let bad = write(dir.path(), "far.csv", &set_cell(&text, 57, 0, "1e200"));
    evaluate_cmd(&model, &bad, &[])
        .assert()
        .failure()
        .stderr(predicate::str::contains("far.csv"))
        .stderr(predicate::str::contains("row 57"))
        .stderr(predicate::str::contains("'x_mm'"));
}

/// `--hidden 100000` aborted on an 80 GB allocation, `--hidden` of
/// u64::MAX panicked on a capacity overflow, `--repeats 1000000000`
/// allocated 16 GB: each is refused up front with the limit.
#[test]
fn sizes_that_cannot_fit_are_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let data = write(dir.path(), "d.csv", &synthetic(300));
    for (hidden, needle) in [
        ("100000", "from 1 to 10000"),
        ("18446744073709551615", "from 1 to 10000"),
    ] {
        train_cmd(
            &data,
            &dir.path().join("m.json"),
            &["--model", "elm", "--hidden", hidden],
        )
        .assert()
        .failure()
        .code(2)
        .stderr(predicate::str::contains(needle));
    }
    select_cmd(
        &data,
        &dir.path().join("s.svg"),
        &["--model", "elm", "--repeats", "1000000000"],
    )
    .timeout(std::time::Duration::from_secs(20))
    .assert()
    .failure()
    .code(2)
    .stderr(predicate::str::contains("from 1 to 100"));
    select_cmd(
        &data,
        &dir.path().join("s.svg"),
        &["--model", "elm", "--repeats", "100", "--range", "1-1000"],
    )
    .timeout(std::time::Duration::from_secs(20))
    .assert()
    .failure()
    .stderr(predicate::str::contains("more than 10000 fits"))
    // The seeds and the folds apart: it read "x 500 repeats" for 100 given.
    .stderr(predicate::str::contains("(100 seeds x "))
    .stderr(predicate::str::contains("repeats").not());
    assert!(!dir.path().join("m.json").exists() && !dir.path().join("s.svg").exists());
}

/// `--k -1` and `--seed -1` gave clap's "unexpected argument '-1'".
#[test]
fn negative_numbers_for_sizes_and_seeds_state_the_accepted_range() {
    let dir = tempfile::tempdir().unwrap();
    let data = write(dir.path(), "d.csv", &synthetic(100));
    for (flag, value, needle) in [
        ("--k", "-1", "from 1 to 256"),
        ("--seed", "-1", "from 0 to 18446744073709551615"),
        ("--k", "0", "from 1 to 256"),
    ] {
        train_cmd(
            &data,
            &dir.path().join("m.json"),
            &["--model", "knn", flag, value],
        )
        .assert()
        .failure()
        .stderr(predicate::str::contains(needle))
        .stderr(predicate::str::contains("unexpected argument").not());
    }
    // Every other command's numbers too: clap alone read "-3" as an unknown
    // flag ("unexpected argument '-3' found"), or a negative count as
    // "invalid digit found in string".
    let csv = dir.path().join("c.csv");
    let out = csv.to_str().unwrap();
    for (args, needle) in [
        (vec!["collect", "--seed", "-3", "--out", out], "from 0 to"),
        (
            vec!["collect", "--samples", "-3", "--out", out],
            "from 1 to 10000000",
        ),
        (
            vec![
                "collect",
                "--protocol",
                "bidirectional",
                "--speeds",
                "-1",
                "--out",
                out,
            ],
            "each speed must be in",
        ),
        (
            vec!["collect", "--tube-mm", "-4", "--out", out],
            "allowed range is 0",
        ),
        (
            vec!["track", "--radius-mm", "-5"],
            "expected a finite number > 0",
        ),
        (
            vec!["track", "--period-s", "-2"],
            "expected a finite number > 0",
        ),
        (vec!["track", "--laps", "-1"], "from 1 to"),
        (vec!["track", "--warmup-laps", "-1"], "from 0 to"),
        (vec!["track", "--closed-loop", "--kp", "-1"], ">= 0"),
        (vec!["track", "--seed", "-1"], "from 0 to"),
        (vec!["reproduce", "--seed", "-1"], "from 0 to"),
        (vec!["hysteresis-study", "--seed", "-1"], "from 0 to"),
        (
            vec![
                "train",
                "--model",
                "knn",
                "--data",
                data.to_str().unwrap(),
                "--test-fraction",
                "-0.1",
                "--out",
                out,
            ],
            "outside [0, 0.9)",
        ),
        (
            vec![
                "train",
                "--model",
                "knn",
                "--data",
                data.to_str().unwrap(),
                "--time-budget-s",
                "-1",
                "--out",
                out,
            ],
            "above 0",
        ),
    ] {
        bin()
            .args(&args)
            .assert()
            .failure()
            .stderr(predicate::str::contains(needle))
            .stderr(predicate::str::contains("unexpected argument").not())
            .stderr(predicate::str::contains("invalid digit").not());
        assert!(!csv.exists(), "{args:?} wrote its output");
    }
}

/// Two rows with the same inputs and different outputs were accepted
/// silently, and KNN with k = 1 answered with one or the other depending on
/// the seed's shuffle: now the lower CSV row wins whatever the seed, and
/// `train` counts the conflicts.
#[test]
fn conflicting_duplicates_are_counted_and_k1_picks_the_lowest_row() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = synthetic(120);
    // Row 122 repeats row 2's inputs with other outputs.
    let first: Vec<String> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(String::from)
        .collect();
    text.push_str(&format!("{},{},{},99,-99\n", first[0], first[1], first[2]));
    let data = write(dir.path(), "dup.csv", &text);
    let query = write(
        dir.path(),
        "q.csv",
        &format!("x_mm,y_mm,z_mm\n{},{},{}\n", first[0], first[1], first[2]),
    );
    for seed in ["1", "2", "3", "4", "5", "6"] {
        let model = dir.path().join(format!("m{seed}.json"));
        let j = success_json(&mut train_cmd(
            &data,
            &model,
            &[&KNN1_ALL_ROWS[..], &["--seed", seed, "--json"]].concat(),
        ));
        assert_eq!(j["conflicting_duplicates"], 1, "{j}");
        let out = dir.path().join("p.csv");
        predict_cmd(&model, &query, &out, &[]).assert().success();
        let right = read_numbers(&out).1[0][0];
        let expected: f64 = first[3].parse().unwrap();
        assert!(
            (right - expected).abs() < 1e-9,
            "seed {seed}: {right} vs {expected}"
        );
    }
    train_cmd(
        &data,
        &dir.path().join("m.json"),
        &["--model", "knn", "--k", "1"],
    )
    .assert()
    .success()
    .stdout(predicate::str::contains("1 conflicting duplicate"));
}

/// An output scaler of +-1e308 passed the finite check and `predict` wrote
/// `NaN,inf` with exit 0.
#[test]
fn predict_refuses_a_model_whose_output_scaler_overflows() {
    let dir = tempfile::tempdir().unwrap();
    let data = write(dir.path(), "d.csv", &synthetic(100));
    let model = dir.path().join("m.json");
    train_cmd(&data, &model, &["--model", "knn", "--k", "2"])
        .assert()
        .success();
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    json["output_scaler"]["min"][0] = serde_json::json!(-1e308);
    json["output_scaler"]["max"][0] = serde_json::json!(1e308);
    let bad = write(dir.path(), "bad.json", &json.to_string());
    let out = dir.path().join("p.csv");
    predict_cmd(&bad, &data, &out, &[])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("invalid `output_scaler`"));
    assert!(!out.exists(), "nothing written");
}

/// `select` reports what `train` would choose: the same rows (the test rows
/// held out), the same validation split, the same seeds (issue 19: select
/// said k = 9 where train picked 10).
#[test]
fn train_and_select_choose_the_same_value() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    for (model, range) in [("knn", "1-12"), ("gmr", "2-6")] {
        let args = ["--model", model, "--seed", "4", "--json", "--range", range];
        let t = success_json(&mut train_cmd(&data, &dir.path().join("m.json"), &args));
        let s = success_json(&mut select_cmd(&data, &dir.path().join("s.svg"), &args));
        assert_eq!(
            t["selected"]["value"], s["sweep"]["best"],
            "{model}: train chose {}, select {}",
            t["selected"]["value"], s["sweep"]["best"]
        );
        // The same curve, point for point.
        assert_eq!(
            t["selected"]["sweep"]["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p["validation_accuracy_pct"].clone())
                .collect::<Vec<_>>(),
            s["sweep"]["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p["validation_accuracy_pct"].clone())
                .collect::<Vec<_>>()
        );
    }
}

/// `train` scores on its held-out rows, then saves a model refitted on every
/// row (`training_rows` in the file is n); `--no-refit` saves the scored
/// model, fitted without them. The test scores are the same either way.
#[test]
fn train_refits_on_every_row_unless_told_not_to() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    for (model, flag, value) in [("knn", "--k", "3"), ("elm", "--hidden", "20")] {
        let run = |name: &str, extra: &[&str]| {
            let out = dir.path().join(name);
            let j = success_json(&mut train_cmd(
                &data,
                &out,
                &[&["--model", model, flag, value, "--json"], extra].concat(),
            ));
            let file: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
            (j, file)
        };
        let extra: &[&str] = if model == "elm" { &["--linear"] } else { &[] };
        let (refit, refit_file) = run("refit.json", extra);
        let (kept, kept_file) = run("kept.json", &[extra, &["--no-refit"]].concat());
        assert_eq!(
            (refit["refit"].clone(), kept["refit"].clone()),
            (true.into(), false.into())
        );
        assert_eq!(refit_file["training_rows"], 1500, "{model}");
        assert_eq!(kept_file["training_rows"], 1350, "{model}");
        assert_eq!(refit["train_rows"], 1500);
        assert_ne!(
            refit_file["training_data_sha256"], kept_file["training_data_sha256"],
            "{model}"
        );
        assert_ne!(refit_file["fitted"], kept_file["fitted"], "{model}");
        assert_eq!(
            refit["test"], kept["test"],
            "{model}: the scores are the held-out model's"
        );
        if model == "elm" {
            assert_eq!(refit_file["hyperparameters"]["linear"], true);
            // The refitted linear model loads and predicts.
            evaluate_cmd(&dir.path().join("refit.json"), &data, &[])
                .assert()
                .success();
        }
    }
}

/// A choice at the top of a given range is a warning in the summary and in
/// the JSON; the summary gives the selection and fit times apart.
#[test]
fn an_edge_choice_is_a_warning_in_the_summary_and_the_json() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let args = |json: bool| {
        let json: &[&str] = if json { &["--json"] } else { &[] };
        train_cmd(
            &data,
            &dir.path().join("g.json"),
            &[&["--model", "gmr", "--range", "1-3"], json].concat(),
        )
    };
    let j = success_json(&mut args(true));
    assert_eq!(j["selected"]["value"], 3);
    assert_eq!(j["selected"]["at_edge"], true);
    assert!(
        j["selected"]["sweep"]["warning"]
            .as_str()
            .unwrap()
            .contains("components = 3 is at the top")
    );
    assert!(j["selection_time_s"].as_f64().unwrap() > 0.0);
    assert!(j["total_time_s"].as_f64().unwrap() >= j["selection_time_s"].as_f64().unwrap());
    args(false).assert().success().stdout(
        predicate::str::contains("warning: components = 3 is at the top")
            .and(predicate::str::contains("time: selection")),
    );
}

/// `--seeding` picks the GMR's k-means++ start: greedy is saved in the
/// model file and named in the summary (plain, the default, in neither),
/// the two starts give different mixtures, `both` has the search score
/// each (its JSON names the seeding of every point), and the flag is
/// refused where it cannot act: with another learner, and `both` with a
/// fixed component count, which leaves nothing to search.
#[test]
fn seeding_chooses_the_gmr_start_and_is_refused_where_it_cannot_act() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset();
    let file = |name: &str| dir.path().join(name);
    let gmr = ["--model", "gmr", "--components", "6", "--json"];
    let plain = success_json(&mut train_cmd(&data, &file("p.json"), &gmr));
    let greedy_args = [&gmr[..], &["--seeding", "greedy"]].concat();
    let greedy = success_json(&mut train_cmd(&data, &file("g.json"), &greedy_args));
    let saved = |name: &str| std::fs::read_to_string(file(name)).unwrap();
    assert!(
        saved("g.json").contains("\"greedy\""),
        "{}",
        saved("g.json")
    );
    assert!(!saved("p.json").contains("greedy"));
    assert_eq!(
        greedy["hyperparameters"]["gmm"]["seeding"], "greedy",
        "{greedy}"
    );
    assert_ne!(
        plain["test"]["metrics"]["right"]["rmse"], greedy["test"]["metrics"]["right"]["rmse"],
        "the two starts fitted the same mixture"
    );
    train_cmd(
        &data,
        &file("g2.json"),
        &["--model", "gmr", "--components", "6", "--seeding", "greedy"],
    )
    .assert()
    .success()
    .stdout(predicate::str::contains("greedy seeding"));

    let both = success_json(&mut train_cmd(
        &data,
        &file("b.json"),
        &[
            "--model",
            "gmr",
            "--range",
            "2,4",
            "--seeding",
            "both",
            "--json",
        ],
    ));
    let seedings = both["selected"]["sweep"]["point_seeding"]
        .as_array()
        .unwrap();
    assert_eq!(seedings.len(), 2, "{both}");

    for (args, message) in [
        (
            &["--model", "knn", "--k", "2", "--seeding", "greedy"][..],
            "--seeding is for --model gmr only",
        ),
        (
            &["--model", "gmr", "--components", "3", "--seeding", "both"][..],
            "--seeding both scores each seeding in the search",
        ),
    ] {
        train_cmd(&data, &file("no.json"), args)
            .assert()
            .failure()
            .stderr(predicate::str::contains(message));
        assert!(!file("no.json").exists());
    }
}
