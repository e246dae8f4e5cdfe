//! `reproduce --state FILE`: Table 1 of a used robot. The collection and the
//! tracking start from the saved state, the report names it, the file is
//! only read, and a state that does not fit the robot is refused.

use std::path::Path;

use predicates::prelude::*;
use tendon_ik::control::TrackingConfig;
use tendon_ik::experiment::reproduce::{ReproduceConfig, StartState, reproduce_from};
use tendon_ik::robot::{RobotModel, RobotParams, RobotState, SavedState};

mod common;
use common::bin;

/// The left pair (tendons at 90 and 270 degrees) worn 1 mm past its
/// pre-stretch, as in docs/ROBOT.md: a dead band on the left servo.
const LEFT_WORN_MM: [f64; 4] = [0.0, 3.2, 0.0, 3.2];

fn worn_state(model: &RobotModel) -> SavedState {
    let mut s = RobotState::new(model, 0).saved();
    s.creep_mm = LEFT_WORN_MM;
    s
}

/// A pipeline small enough for a test: few samples, one value per sweep.
fn tiny(seed: u64) -> ReproduceConfig {
    ReproduceConfig {
        samples: 1_300,
        gmr_components: vec![5],
        knn_ks: vec![2],
        elm_hidden: vec![30],
        elm_sweep_repeats: 1,
        elm_repeats: 2,
        tracking: TrackingConfig {
            laps: 1,
            ..TrackingConfig::default()
        },
        ..ReproduceConfig::quick(seed)
    }
}

fn column(t: &tendon_ik::dataset::Table, name: &str) -> Vec<f64> {
    let m = t.select(&[name]).unwrap();
    (0..m.n_rows()).map(|i| m.get(i, 0)).collect()
}

fn rms_diff(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// The same commands on a robot whose left pair is worn move the tip
/// differently, and along the left pair's axis (z) far more than along the
/// right pair's (y); CC-IK, which knows nothing of the dead band, misses the
/// circle by more.
#[test]
fn a_worn_left_pair_shows_in_the_collection_and_the_tracking() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let config = tiny(1);
    let start = StartState {
        path: "worn.json".into(),
        saved: worn_state(&model),
    };
    let silent = tendon_ik::workflow::Silent;
    let fresh = reproduce_from(&model, None, &config, &silent).unwrap();
    let worn = reproduce_from(&model, Some(&start), &config, &silent).unwrap();
    // The protocol's commands do not depend on the robot.
    for c in ["right", "left"] {
        assert_eq!(column(&fresh.dataset, c), column(&worn.dataset, c), "{c}");
    }
    let dy = rms_diff(
        &column(&fresh.dataset, "y_true_mm"),
        &column(&worn.dataset, "y_true_mm"),
    );
    let dz = rms_diff(
        &column(&fresh.dataset, "z_true_mm"),
        &column(&worn.dataset, "z_true_mm"),
    );
    assert!(dz > 1.0, "the worn pair moves the tip along z: {dz} mm");
    assert!(dz > 3.0 * dy, "z {dz} mm against y {dy} mm");
    let cc = |r: &tendon_ik::experiment::reproduce::Reproduction| {
        r.table
            .methods
            .iter()
            .find(|m| m.name == "CC-IK")
            .unwrap()
            .tracking_rmse_true_mm
    };
    assert!(
        cc(&worn) > cc(&fresh) + 2.0,
        "CC-IK worn {} mm, fresh {} mm",
        cc(&worn),
        cc(&fresh)
    );
    assert!(fresh.table.robot_state.is_none());
    let fresh_json = serde_json::to_value(&fresh.table).unwrap();
    assert!(
        fresh_json.get("robot_state").is_none(),
        "a new robot's table1.json is as before: no robot_state key"
    );
    let st = worn.table.robot_state.as_ref().unwrap();
    assert_eq!((st.path.as_str(), st.creep_mm), ("worn.json", LEFT_WORN_MM));
}

fn write_state(path: &Path, s: &SavedState) {
    s.save(path).unwrap();
}

/// The CLI: the report names the state file and its creep, the file's bytes
/// are as before the run, and a run without `--state` records no state.
#[test]
fn reproduce_reads_the_state_and_never_writes_it() {
    let dir = tempfile::tempdir().unwrap();
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let state = dir.path().join("worn.json");
    write_state(&state, &worn_state(&model));
    let before = std::fs::read(&state).unwrap();
    let out = dir.path().join("results");
    bin()
        .args(["reproduce", "--quick", "--quiet", "--seed", "2", "--state"])
        .arg(&state)
        .arg("--out")
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("worn.json"));
    assert_eq!(
        std::fs::read(&state).unwrap(),
        before,
        "the state is an input"
    );
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("table1.json")).unwrap()).unwrap();
    assert!(
        t["robot_state"]["path"]
            .as_str()
            .unwrap()
            .ends_with("worn.json"),
        "{t}"
    );
    let creep: Vec<f64> = t["robot_state"]["creep_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(creep, LEFT_WORN_MM);
    let md = std::fs::read_to_string(out.join("table1.md")).unwrap();
    assert!(md.contains("worn.json") && md.contains("3.200"), "{md}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("worn.json"));
}

/// A state of a robot with another number of tendons, or another number of
/// joints, is refused before any work: non-zero exit, the message names the
/// file and the field, nothing is written.
#[test]
fn a_state_that_does_not_fit_the_robot_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let good = serde_json::to_value(worn_state(&model)).unwrap();
    let mut three = good.clone();
    three["creep_mm"] = serde_json::json!([0.0, 3.2, 0.0]);
    let mut six = good.clone();
    six["tension_n"] = serde_json::json!([1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
    let mut joints = good.clone();
    joints["bend_rad"] = serde_json::json!(vec![[0.0, 0.0]; 5]);
    for (name, v, field) in [
        ("three.json", three, "creep_mm"),
        ("six.json", six, "tension_n"),
        ("joints.json", joints, "bend_rad"),
    ] {
        let path = dir.path().join(name);
        let text = serde_json::to_string(&v).unwrap();
        std::fs::write(&path, &text).unwrap();
        let out = dir.path().join(format!("out-{name}"));
        bin()
            .args(["reproduce", "--quick", "--quiet", "--state"])
            .arg(&path)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure()
            .stderr(predicate::str::contains(name).and(predicate::str::contains(field)));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        assert!(!out.join("table1.json").exists(), "{name}: nothing written");
    }
    // The same count check holds for TOML state files.
    let path = dir.path().join("three.toml");
    worn_state(&model).save(&path).unwrap();
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("creep_mm = [", "creep_mm = [9.0, ");
    std::fs::write(&path, &text).unwrap();
    let e = SavedState::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("three.toml") && e.contains("creep_mm") && e.contains("5 entries"),
        "{e}"
    );
}

/// Values no robot reaches were accepted (a creep of 1e9 mm, a tendon
/// pushing at -5 N, a servo output a million degrees past its travel), and
/// the one message for every refused field listed every field's range
/// without the value. Each field is now checked against the robot and
/// named with its entry, its value and its own range.
#[test]
fn a_state_no_robot_reaches_is_refused_naming_entry_value_and_range() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let path = Path::new("bad.json");
    let good = RobotState::new(&model, 0).saved();
    assert!(RobotState::resume(&model, 0, &good, path).is_ok());
    let travel = model.servo_travel_deg() + model.params().backlash_deg / 2.0;
    type Edit = Box<dyn Fn(&mut SavedState)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|s| s.creep_mm[1] = 1e9),
            "field `creep_mm[1]` is 1e9: expected 0 ..= 73.5 mm (the bending section's length)",
        ),
        (
            Box::new(|s| s.creep_mm[0] = -1.0),
            "field `creep_mm[0]` is -1: expected 0 ..= 73.5 mm",
        ),
        (
            Box::new(|s| s.tension_n[2] = -5.0),
            "field `tension_n[2]` is -5: expected a tension >= 0 N (a tendon cannot push)",
        ),
        (
            Box::new(|s| s.servo_out_deg[1] = 1e9),
            "field `servo_out_deg[1]` is 1e9: expected -90.75 ..= 90.75 deg (the servo travel and half its backlash)",
        ),
        (
            Box::new(|s| s.pull_mm[3] = 1e12),
            "field `pull_mm[3]` is 1e12: expected -",
        ),
        (
            Box::new(|s| s.stick[0] = 2.0),
            "field `stick[0]` is 2: expected 0 ..= 1",
        ),
        (
            Box::new(|s| s.friction_dir[3] = -1.5),
            "field `friction_dir[3]` is -1.5: expected -1 ..= 1",
        ),
        (
            Box::new(|s| s.elapsed_s = -10.0),
            "field `elapsed_s` is -10: expected 0 s or more",
        ),
        (
            Box::new(|s| s.bend_rad[4] = [3.0, 1.0]),
            "field `bend_rad[4]` is [3, 1]: expected a bend below pi rad",
        ),
    ];
    assert_eq!(travel, 90.75, "the ranges in the messages below");
    for (edit, needle) in cases {
        let mut s = good.clone();
        edit(&mut s);
        let e = RobotState::resume(&model, 0, &s, path)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.json") && e.contains(needle),
            "{needle}\n{e}"
        );
    }
}
