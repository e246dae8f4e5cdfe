//! History inputs end to end (issue 18): `collect --protocol`, `train
//! --history`, a model file that records it, `evaluate` on the data's own
//! previous rows, `predict` running free, `track` feeding the applied command,
//! and the `hysteresis-study` command.

use std::path::Path;

use predicates::prelude::*;

mod common;
use common::{bin, collect, evaluate_cmd, predict_cmd, success_json, train_cmd};

use tendon_ik::dataset::io::read_csv;
use tendon_ik::learn::model::IkModel;

fn train(data: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    success_json(&mut train_cmd(
        data,
        out,
        &[&["--json", "--model", "knn", "--k", "4"], extra].concat(),
    ))
}

/// Segments of a collected file as history derivation counts them: a step
/// in `t_s` longer than three median steps starts a new one.
fn segments_in(data: &Path) -> usize {
    let t = read_csv(data).unwrap().column("t_s").unwrap();
    let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    1 + steps.iter().filter(|d| **d > 3.0 * median).count()
}

#[test]
fn protocols_are_seeded_and_the_paper_one_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let read = |p: &Path| std::fs::read(p).unwrap();
    // The paper's protocol named or not: the same bytes.
    let a = collect(d, "a.csv", &["--samples", "650"]);
    let b = collect(d, "b.csv", &["--samples", "650", "--protocol", "paper"]);
    assert_eq!(read(&a), read(&b));
    for p in ["bidirectional", "babble"] {
        let args = ["--samples", "1300", "--seed", "2", "--protocol", p];
        let x = collect(d, &format!("{p}1.csv"), &args);
        let y = collect(d, &format!("{p}2.csv"), &args);
        assert_eq!(read(&x), read(&y), "{p}: same seed, same bytes");
        let z = collect(
            d,
            &format!("{p}3.csv"),
            &["--samples", "1300", "--seed", "3", "--protocol", p],
        );
        assert_ne!(read(&x), read(&z), "{p}: another seed");
        let t = read_csv(&x).unwrap();
        assert_eq!(t.n_rows(), 1300);
    }
    // The bidirectional protocol turns back: the left servo (sin phi) both
    // rises and falls at the first bend while the right one (cos phi) repeats.
    let t = read_csv(&d.join("bidirectional1.csv")).unwrap();
    let left = t.column("left").unwrap();
    let ups = left.windows(2).filter(|w| w[1] > w[0]).count();
    let downs = left.windows(2).filter(|w| w[1] < w[0]).count();
    assert!(ups > 100 && downs > 100, "{ups} {downs}");
    // Without --samples another protocol keeps the paper's sample period.
    bin()
        .args([
            "collect",
            "--protocol",
            "bidirectional",
            "--speeds",
            "4",
            "--out",
        ])
        .arg(d.join("fast.csv"))
        .assert()
        .success()
        .stdout(
            predicate::str::contains("10000 rows")
                .and(predicate::str::contains("sample period 0.0325 s")),
        );
    bin()
        .args(["collect", "--protocol", "babble", "--speeds", "0", "--out"])
        .arg(d.join("bad.csv"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("speeds"));
    bin()
        .args(["collect", "--speeds", "3", "--out"])
        .arg(d.join("bad.csv"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("--speeds"));
    assert!(!d.join("bad.csv").exists());
}

#[test]
fn a_history_model_records_it_and_is_fed_in_evaluate_predict_and_track() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = collect(
        d,
        "d.csv",
        &["--samples", "1300", "--protocol", "bidirectional"],
    );
    let (hist, stat) = (d.join("h.json"), d.join("s.json"));
    let r = train(
        &data,
        &hist,
        &["--history", "prev-command", "--test-fraction", "0"],
    );
    // The first row of each segment has no previous row; `collect` waits for
    // the tip to settle after each jump of the command, and the wait is a gap
    // in t_s that starts a new segment.
    let segments = segments_in(&data);
    assert!(
        segments >= 2,
        "the bidirectional protocol jumps: {segments}"
    );
    let history_rows = 1300 - segments;
    assert_eq!(r["train_rows"], history_rows);
    assert_eq!(r["history"]["prev_command"], true);
    let r = train(&data, &stat, &["--test-fraction", "0"]);
    assert_eq!(r["train_rows"], 1300);
    assert!(r.get("history").is_none(), "static reports keep their keys");
    // The static file has no history field, as files written before it.
    let text = std::fs::read_to_string(&stat).unwrap();
    assert!(!text.contains("\"history\""));
    let model = IkModel::load(&hist).unwrap();
    assert_eq!(model.query_width(), 5);
    assert_eq!(model.history_columns(), ["prev_right", "prev_left"]);
    assert_eq!(model.input_columns(), ["x_mm", "y_mm", "z_mm"]);

    // A file whose history is taken out no longer matches its learner.
    let text = std::fs::read_to_string(&hist).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut stripped = v.clone();
    stripped.as_object_mut().unwrap().remove("history");
    let e = IkModel::from_json_bytes(stripped.to_string().as_bytes(), "h.json").unwrap_err();
    assert!(e.to_string().contains("inconsistent input width"), "{e}");

    // evaluate: the data's own previous rows, the first row not scored.
    let v = success_json(&mut evaluate_cmd(&hist, &data, &["--json"]));
    assert_eq!(v["rows"], history_rows);
    assert!(v["metrics"]["right"]["rmse"].as_f64().unwrap().is_finite());

    // predict runs free: each row's previous command is the prediction
    // before it, the first row's the centre of the training range.
    let targets = d.join("targets.csv");
    let t = read_csv(&data).unwrap();
    let tips = t.select(&["x_mm", "y_mm", "z_mm"]).unwrap();
    let mut csv = String::from("x_mm,y_mm,z_mm\n");
    for r in tips.rows().take(40) {
        csv += &format!("{},{},{}\n", r[0], r[1], r[2]);
    }
    std::fs::write(&targets, csv).unwrap();
    let out = d.join("pred.csv");
    predict_cmd(&hist, &targets, &out, &[]).assert().success();
    let pred = read_csv(&out).unwrap();
    assert_eq!(pred.n_rows(), 40);
    let s = model.output_scaler();
    let mut prev = [0.5 * (s.min[0] + s.max[0]), 0.5 * (s.min[1] + s.max[1])];
    for i in 0..40 {
        let r = tips.row(i);
        let mut o = [0.0; 2];
        model
            .predict(&[r[0], r[1], r[2], prev[0], prev[1]], &mut o)
            .unwrap();
        assert_eq!(o[0], pred.data.get(i, 0), "row {}", i + 2);
        assert_eq!(o[1], pred.data.get(i, 1), "row {}", i + 2);
        prev = o;
    }

    // track feeds the applied command: finite, and unlike the static model.
    let run = |m: &Path| {
        success_json(
            bin()
                .args(["track", "--json", "--laps", "1", "--model"])
                .arg(m),
        )
    };
    let (h, s) = (run(&hist), run(&stat));
    let (h, s) = (
        h["tracking_rmse_true_mm"].as_f64().unwrap(),
        s["tracking_rmse_true_mm"].as_f64().unwrap(),
    );
    assert!(h.is_finite() && h < 20.0 && h != s, "{h} {s}");
    // The identity mapping tracks as no mapping does (a mapped history
    // model was refused before; cli_track has the permuted case).
    let mapped = success_json(
        bin()
            .args(["track", "--json", "--laps", "1"])
            .args(["--tip-columns", "x_mm,y_mm,z_mm", "--model"])
            .arg(&hist),
    );
    assert_eq!(mapped["tracking_rmse_true_mm"].as_f64().unwrap(), h);
}

#[test]
fn rows_out_of_time_order_and_a_missing_time_are_refused_by_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let data = collect(d, "d.csv", &["--samples", "650"]);
    let text = std::fs::read_to_string(&data).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // Data rows 10 and 11 (spreadsheet rows 11 and 12) swapped.
    lines.swap(10, 11);
    let swapped = d.join("swapped.csv");
    std::fs::write(&swapped, lines.join("\n") + "\n").unwrap();
    let out = d.join("m.json");
    train_cmd(
        &swapped,
        &out,
        &["--model", "knn", "--k", "2", "--history", "prev-command"],
    )
    .assert()
    .failure()
    .stderr(predicate::str::contains(
        "swapped.csv: row 12, column 't_s'",
    ));
    assert!(!out.exists());
    // The same file trains a static model: order matters only to history.
    train(&swapped, &out, &[]);
    // No t_s column at all.
    let no_time: String = text
        .lines()
        .map(|l| l.split_once(',').unwrap().1.to_string() + "\n")
        .collect();
    let nt = d.join("no_time.csv");
    std::fs::write(&nt, no_time).unwrap();
    train_cmd(
        &nt,
        &d.join("n.json"),
        &["--model", "knn", "--history", "prev-command"],
    )
    .assert()
    .failure()
    .stderr(predicate::str::contains("'t_s' column"));
    train_cmd(
        &data,
        &d.join("n.json"),
        &["--model", "knn", "--history", "speed"],
    )
    .assert()
    .failure()
    .stderr(predicate::str::contains("'speed'"));
}

#[test]
fn the_study_writes_its_table_targets_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let v = success_json(
        bin()
            .args(["hysteresis-study", "--quick", "--json", "--out"])
            .arg(&out),
    );
    // 3 learners x (static paper, static both-ways, two histories) x (open, closed).
    assert_eq!(v["rows"].as_array().unwrap().len(), 24);
    // The both-ways rows hold the paper's too: the bidirectional sweeps (three
    // paper durations at speeds 1 and 2), the babble (one) and the paper's.
    let (paper, both) = (
        v["paper_rows"].as_f64().unwrap(),
        v["both_ways_rows"].as_f64().unwrap(),
    );
    assert!(v["paper_in_both_ways"].as_bool().unwrap(), "{v}");
    assert!(
        (both / paper - 5.0).abs() < 0.01,
        "{both} rows, {paper} paper rows"
    );
    let n_traj = v["trajectories"].as_array().unwrap().len();
    for r in v["rows"].as_array().unwrap() {
        // Every history-aware model, GMR's included (its k-means start
        // depends on the scale of the history), chose its weight among
        // several on the held-out rows.
        if r["history"] != "none" {
            let mut weights: Vec<f64> = r["validation"]["tried"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c["weight"].as_f64().unwrap())
                .collect();
            weights.sort_by(f64::total_cmp);
            weights.dedup();
            assert!(weights.len() >= 3, "{}: {weights:?}", r["learner"]);
        }
        for metric in ["rmse_true_mm", "rmse_reading_mm"] {
            let e = r[metric].as_array().unwrap();
            assert_eq!(e.len(), n_traj, "{metric}");
            assert!(
                e.iter().all(|x| x.as_f64().unwrap().is_finite()),
                "{metric}"
            );
        }
    }
    // The default robot's tracker has a session bias and a field
    // distortion: a model exact in its frame leaves the true tip off.
    let offset = v["tracker_offset_mm"].as_array().unwrap();
    assert_eq!(offset.len(), n_traj);
    assert!(
        offset.iter().all(|x| x.as_f64().unwrap() > 0.1),
        "{offset:?}"
    );
    assert!(
        v["targets"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["what"].as_str().unwrap().ends_with("tracker's frame")),
        "{v}"
    );
    for t in v["targets"].as_array().unwrap() {
        let (ratio, limit) = (t["ratio"].as_f64().unwrap(), t["limit"].as_f64().unwrap());
        assert_eq!(t["met"].as_bool().unwrap(), ratio <= limit, "{t}");
    }
    let md = std::fs::read_to_string(out.join("hysteresis.md")).unwrap();
    assert!(
        md.contains("| target |")
            && md.contains("figure-eight")
            && md.contains("(the tracker's systematic error)"),
        "{md}"
    );
    for f in [
        "hysteresis_loops.svg",
        "reversal_figure-eight.svg",
        "reversal_lines.svg",
        "hysteresis.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn the_study_runs_the_learners_asked_for_and_refuses_others() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let v = success_json(
        bin()
            .args(["hysteresis-study", "--quick", "--json", "--learners", "knn"])
            .args(["--history", "direction,lag=5", "--out"])
            .arg(&out),
    );
    // KNN only x (static paper, static both-ways, one history) x (open, closed).
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|r| r["learner"] == "KNNR"), "{v}");
    let md = std::fs::read_to_string(out.join("hysteresis.md")).unwrap();
    assert!(md.contains("| weights | held-out RMSE, deg |"), "{md}");
    // The history model's weight was chosen: its choice says how far the
    // weight's line search went and whether it stopped at a limit, and the
    // chosen weight is one of those it tried.
    let h = rows
        .iter()
        .find(|r| r["history"] != "none")
        .expect("a history row");
    let val = &h["validation"];
    assert!(val["weight_grown"].is_u64(), "{val}");
    assert!(val["weight_at_edge"].is_boolean(), "{val}");
    let weights: Vec<f64> = val["tried"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["weight"].as_f64().unwrap())
        .collect();
    assert!(weights.len() >= 3, "{val}");
    study_refused(
        &["hysteresis-study", "--quick", "--learners", "lwr"],
        &dir.path().join("none"),
        "lwr is not in the study",
    );
}

/// The study run with `args` and `--out out` fails, saying `message`, and
/// writes nothing.
fn study_refused(args: &[&str], out: &Path, message: &str) {
    bin()
        .args(args)
        .arg("--out")
        .arg(out)
        .assert()
        .failure()
        .stderr(predicate::str::contains(message));
    assert!(!out.exists(), "{} was written", out.display());
}

/// `--disable` runs the study on the robot without the effect, and its
/// tables say so: the rows are not the default robot's, and an unknown
/// effect is refused before anything is written.
#[test]
fn the_study_runs_on_the_robot_without_the_effects_disabled() {
    let dir = tempfile::tempdir().unwrap();
    let quick_knn = [
        "hysteresis-study",
        "--quick",
        "--json",
        "--learners",
        "knn",
        "--history",
        "direction,lag=5",
    ];
    let default = success_json(
        bin()
            .args(quick_knn)
            .arg("--out")
            .arg(dir.path().join("default")),
    );
    assert_eq!(default["effects_off"], serde_json::json!([]), "{default}");
    let out = dir.path().join("no-gravity");
    let v = success_json(
        bin()
            .args(quick_knn)
            .args(["--disable", "gravity", "--disable", "lag", "--out"])
            .arg(&out),
    );
    assert_eq!(
        v["effects_off"],
        serde_json::json!(["lag", "gravity"]),
        "{v}"
    );
    assert_eq!(v["rows"].as_array().unwrap().len(), 6, "{v}");
    for (a, b) in v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .zip(default["rows"].as_array().unwrap())
    {
        assert_ne!(a["rmse_true_mm"], b["rmse_true_mm"], "{a} against {b}");
    }
    let md = std::fs::read_to_string(out.join("hysteresis.md")).unwrap();
    assert!(md.contains("; the robot without lag, gravity)."), "{md}");
    let magnetism = [&quick_knn[..], &["--disable", "magnetism"]].concat();
    study_refused(
        &magnetism,
        &dir.path().join("none"),
        "unknown effect 'magnetism'",
    );
}

#[test]
fn replicates_run_the_study_at_consecutive_seeds_and_judge_the_mean() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rep");
    let quick_knn = ["hysteresis-study", "--quick", "--json", "--learners", "knn"];
    let v = success_json(
        bin()
            .args(quick_knn)
            .args(["--seed", "4", "--replicates", "2", "--out"])
            .arg(&out),
    );
    assert_eq!(v["seeds"], serde_json::json!([4, 5]), "{v}");
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let seeds = [4, 5].map(|s| read(&out.join(format!("seed-{s}")).join("hysteresis.json")));
    // The first replicate is the study of its seed alone, to the bit.
    let alone = success_json(
        bin()
            .args(quick_knn)
            .args(["--seed", "4", "--out"])
            .arg(dir.path().join("alone")),
    );
    assert_eq!(alone["rows"], seeds[0]["rows"]);
    let f = |x: &serde_json::Value| x.as_f64().unwrap();
    let rows = v["rows"].as_array().unwrap();
    // KNN x (static paper, static both-ways, two histories) x (open, closed).
    assert_eq!(rows.len(), 8);
    for (i, r) in rows.iter().enumerate() {
        for metric in ["rmse_true_mm", "rmse_reading_mm"] {
            for (j, m) in r[metric].as_array().unwrap().iter().enumerate() {
                let each = seeds.each_ref().map(|s| f(&s["rows"][i][metric][j]));
                assert!(
                    (f(m) - (each[0] + each[1]) / 2.0).abs() < 1e-12,
                    "{metric} {i} {j}"
                );
            }
        }
        assert_eq!(r["histories"][1], seeds[1]["rows"][i]["history"]);
    }
    let targets = v["targets"].as_array().unwrap();
    assert_eq!(targets.len(), seeds[0]["targets"].as_array().unwrap().len());
    for (i, t) in targets.iter().enumerate() {
        for (s, seed) in seeds.iter().enumerate() {
            assert_eq!(t["per_seed"][s], seed["targets"][i]["ratio"], "{t}");
        }
        assert_eq!(
            t["met"].as_bool().unwrap(),
            f(&t["ratio"]) <= f(&t["limit"]),
            "{t}"
        );
    }
    // A direction target on the means: the worse mean direction over the better.
    let h = rows
        .iter()
        .position(|r| r["history"] != "none" && r["closed_loop"] == false)
        .unwrap();
    let (a, b) = (
        f(&rows[h]["rmse_true_mm"][0]),
        f(&rows[h]["rmse_true_mm"][1]),
    );
    let what = format!(
        "KNNR history {}: worse / better circle direction, paper speed",
        rows[h]["history"].as_str().unwrap()
    );
    let t = targets
        .iter()
        .find(|t| t["what"] == what.as_str())
        .expect(&what);
    assert!((f(&t["ratio"]) - a.max(b) / a.min(b)).abs() < 1e-12, "{t}");
    let md = std::fs::read_to_string(out.join("replicates.md")).unwrap();
    assert!(
        md.contains("| ratio of the means |") && md.contains("seeds (4 to 5;"),
        "{md}"
    );
    study_refused(
        &["hysteresis-study", "--quick", "--replicates", "0"],
        &dir.path().join("none"),
        "--replicates",
    );
    // Seeds past the largest are refused, naming both.
    let max = u64::MAX.to_string();
    let over = [&quick_knn[..], &["--seed", &max, "--replicates", "2"]].concat();
    study_refused(
        &over,
        &dir.path().join("over"),
        "2 replicates from seed 18446744073709551615 pass the largest seed",
    );
}

/// The study's files are written all or none: with one of them blocked by a
/// folder, the others were written one by one before the run failed.
#[test]
fn a_study_with_one_output_blocked_writes_none_of_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hs");
    std::fs::create_dir_all(out.join("hysteresis.json")).unwrap();
    bin()
        .args(["hysteresis-study", "--quick", "--learners", "knn", "--out"])
        .arg(&out)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("hysteresis.json: it is a folder"));
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["hysteresis.json"]);
}

/// `--replicates -1` was "unexpected argument '-1'", and 0 was refused in
/// Rust's range syntax: it now reads as every whole-number flag does.
#[test]
fn replicates_out_of_range_are_refused_as_other_counts_are() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hs");
    for n in ["-1", "0", "101"] {
        study_refused(
            &["hysteresis-study", "--quick", "--replicates", n],
            &out,
            &format!("{n} is out of range: expected a whole number from 1 to 100"),
        );
    }
}
