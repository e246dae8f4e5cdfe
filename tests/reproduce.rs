//! `tendon-ik reproduce --quick`: every promised file, the table's schema, and
//! the properties the paper's story rests on.

use predicates::prelude::*;

mod common;
use common::bin;

#[test]
fn quick_reproduction_writes_table_figures_and_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("results");
    bin()
        .args(["reproduce", "--quick", "--quiet", "--seed", "3", "--out"])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("| CC-IK |"));
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("table1.json")).unwrap()).unwrap();
    assert_eq!(t["seed"], 3);
    let (n, train, test) = (
        t["dataset"]["samples"].as_u64().unwrap(),
        t["dataset"]["train"].as_u64().unwrap(),
        t["dataset"]["test"].as_u64().unwrap(),
    );
    assert_eq!(train + test, n);
    assert_eq!(test, n / 10);
    assert!((t["sensor_noise_mm"].as_f64().unwrap() - 1.4).abs() < 1e-3);
    assert!(t["wall_time_s"].as_f64().unwrap() > 0.0);
    let methods = t["methods"].as_array().unwrap();
    let names: Vec<&str> = methods
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["GMR", "KNNR", "ELM", "CC-IK"]);
    let cc = &methods[3];
    for field in [
        "accuracy_right_pct",
        "accuracy_left_pct",
        "accuracy_pooled_pct",
        "train_time_s",
        "hyperparameters",
    ] {
        assert!(cc[field].is_null(), "CC-IK {field} must be null");
    }
    let cc_rmse = cc["tracking_rmse_mm"].as_f64().unwrap();
    assert!((6.0..11.0).contains(&cc_rmse), "CC-IK open loop {cc_rmse}");
    for m in &methods[..3] {
        let name = m["name"].as_str().unwrap();
        for field in [
            "accuracy_right_pct",
            "accuracy_left_pct",
            "train_time_s",
            "tracking_rmse_mm",
            "tracking_rmse_true_mm",
            "closed_loop_rmse_mm",
            "closed_loop_rmse_true_mm",
        ] {
            let v = m[field]
                .as_f64()
                .unwrap_or_else(|| panic!("{name}.{field} missing"));
            assert!(v.is_finite() && v >= 0.0, "{name}.{field} = {v}");
        }
        // One RMSE over both commands lies between the two commands' own
        // (for the ELM, means over the same seeds, so the bound holds too).
        let acc = |f: &str| m[f].as_f64().unwrap();
        let (r, l, pooled) = (
            acc("accuracy_right_pct"),
            acc("accuracy_left_pct"),
            acc("accuracy_pooled_pct"),
        );
        assert!(
            r.min(l) <= pooled && pooled <= r.max(l),
            "{name}: pooled {pooled} outside [{l}, {r}]"
        );
        // The paper's claim: a learned IK cuts CC-IK's error by far.
        let open = m["tracking_rmse_mm"].as_f64().unwrap();
        assert!(
            open < 0.5 * cc_rmse,
            "{name} open loop {open} vs CC {cc_rmse}"
        );
        // Closing the loop helps.
        assert!(
            m["closed_loop_rmse_true_mm"].as_f64().unwrap()
                < m["tracking_rmse_true_mm"].as_f64().unwrap()
        );
    }
    assert!(
        methods[2]["accuracy_right_std_pct"].as_f64().is_some(),
        "ELM spread over seeds"
    );
    for fig in [
        "fig03_dataset.svg",
        "fig04_gmm_gmr.svg",
        "fig06_gmr_test_errors.svg",
        "fig07_gmr_selection.svg",
        "fig10_knnr_test_errors.svg",
        "fig11_knnr_selection.svg",
        "fig12_elm_selection.svg",
        "fig14_elm_test_errors.svg",
        "fig15_tracking_open_loop.svg",
        "fig16_tracking_closed_loop.svg",
    ] {
        let svg = std::fs::read_to_string(out.join("figures").join(fig)).unwrap();
        assert!(
            svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
            "{fig}"
        );
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.ends_with("</html>"));
    assert_eq!(html.matches("<svg").count(), 10, "every figure inline");
    assert!(html.contains("8.336"), "the paper's column is there");
    let md = std::fs::read_to_string(out.join("table1.md")).unwrap();
    assert!(md.contains("QUICK MODE"));
}

#[test]
fn unwritable_output_folder_fails_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not-a-dir");
    std::fs::write(&file, b"x").unwrap();
    bin()
        .args(["reproduce", "--quick", "--out"])
        .arg(file.join("results"))
        .assert()
        .failure()
        .stderr(predicate::str::contains("not-a-dir"));
    assert!(file.is_file(), "the blocking file is untouched");
}

/// Strips the fields that measure time, which no seed can fix.
fn without_timing(mut t: serde_json::Value) -> serde_json::Value {
    t.as_object_mut().unwrap().remove("wall_time_s");
    for m in t["methods"].as_array_mut().unwrap() {
        m.as_object_mut().unwrap().remove("train_time_s");
    }
    t
}

#[test]
fn same_seed_gives_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, seed: &str| {
        let out = dir.path().join(name);
        bin()
            .args(["reproduce", "--quick", "--quiet", "--seed", seed, "--out"])
            .arg(&out)
            .assert()
            .success();
        let t: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("table1.json")).unwrap()).unwrap();
        (
            without_timing(t),
            std::fs::read(out.join("figures/fig15_tracking_open_loop.svg")).unwrap(),
        )
    };
    let (a, fig_a) = run("a", "7");
    let (b, fig_b) = run("b", "7");
    assert_eq!(a, b);
    assert_eq!(fig_a, fig_b, "figures are byte-identical too");
    let (c, _) = run("c", "8");
    assert_ne!(a, c, "another seed, another dataset");
}
