//! The robot's commands end to end: collect, plot-dataset, track, and refusals.

use predicates::prelude::*;

mod common;
use common::{bin, collect, read_numbers, success_json, train_cmd};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/robot.toml");

#[test]
fn collect_is_deterministic_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    for p in [&a, &b] {
        bin()
            .args(["collect", "--samples", "1300", "--seed", "4", "--out"])
            .arg(p)
            .assert()
            .success()
            .stdout(predicate::str::contains("1300 rows").and(predicate::str::contains("clamped")));
    }
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(bytes, std::fs::read(&b).unwrap());
    let header = String::from_utf8_lossy(&bytes)
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert_eq!(
        header,
        "t_s,x_mm,y_mm,z_mm,right,left,insertion_mm,x_true_mm,y_true_mm,z_true_mm,right_enc,left_enc,tube_mm"
    );
    let c = dir.path().join("c.csv");
    bin()
        .args([
            "collect",
            "--samples",
            "1300",
            "--seed",
            "5",
            "--robot",
            EXAMPLE,
            "--out",
        ])
        .arg(&c)
        .assert()
        .success();
    assert_ne!(bytes, std::fs::read(&c).unwrap());
    let svg = dir.path().join("fig3.svg");
    bin()
        .args(["plot-dataset", "--data"])
        .arg(&a)
        .arg("--out")
        .arg(&svg)
        .assert()
        .success();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("Servo commands"));
}

#[test]
fn track_prints_json_with_the_rmse_fields() {
    let v = success_json(bin().args(["track", "--json", "--laps", "1"]));
    let rmse = v["tracking_rmse_mm"].as_f64().unwrap();
    let rmse_true = v["tracking_rmse_true_mm"].as_f64().unwrap();
    assert!(
        rmse > 1.0 && rmse_true > 1.0 && v["clamped_steps"].is_u64(),
        "{v}"
    );
    // With only lag on, CC-IK is exact up to the lag and the stage loop.
    let v = success_json(bin().args(["track", "--json", "--laps", "1", "--only", "lag"]));
    assert!(v["tracking_rmse_true_mm"].as_f64().unwrap() < rmse_true);
    bin()
        .args(["track", "--disable", "magnetism"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("unknown effect 'magnetism'"));
}

/// A learned model drives the tracking when its columns are the tip and the
/// servos in the robot's order, and is refused when they are swapped (it
/// would drive the robot mirrored).
#[test]
fn track_with_a_learned_model_checks_its_columns() {
    let dir = tempfile::tempdir().unwrap();
    let data = collect(dir.path(), "data.csv", &["--seed", "2"]);
    let train = |name: &str, outputs: &str| {
        let model = dir.path().join(name);
        train_cmd(
            &data,
            &model,
            &["--model", "knn", "--k", "2", "--outputs", outputs],
        )
        .assert()
        .success();
        model
    };
    let rmse = |args: &[&std::ffi::OsStr]| {
        let v = success_json(bin().args(["track", "--json", "--laps", "1"]).args(args));
        v["tracking_rmse_true_mm"].as_f64().unwrap()
    };
    let knn = train("knn.json", "right,left");
    let (learned, cc) = (rmse(&["--model".as_ref(), knn.as_os_str()]), rmse(&[]));
    assert!(learned < 0.5 * cc, "KNN {learned} mm against CC {cc} mm");
    // The summary line names the model as the command line gave it.
    bin()
        .args(["track", "--laps", "1", "--model"])
        .arg(&knn)
        .assert()
        .success()
        .stdout(predicate::str::starts_with(format!(
            "track --model {} (knn): RMSE",
            knn.display()
        )));
    let swapped = train("swapped.json", "left,right");
    bin()
        .args(["track", "--model"])
        .arg(&swapped)
        .assert()
        .failure()
        .stderr(predicate::str::contains(
            "to the servos (right,left); this one maps x_mm,y_mm,z_mm -> left,right",
        ));
}

/// Counts too large to hold in memory are refused with the limit, not
/// attempted (a capacity overflow used to panic).
#[test]
fn counts_beyond_what_fits_in_memory_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.csv");
    bin()
        .args(["collect", "--samples", "1000000000000000000", "--out"])
        .arg(&out)
        .assert()
        .failure()
        // Refused by the flag, which states the range.
        .stderr(predicate::str::contains(
            "1000000000000000000 is out of range: expected a whole number from 1 to 10000000",
        ));
    assert!(!out.exists());
    bin()
        .args(["track", "--laps", "10000000000000000"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("track fewer laps"));
}

fn robot_file_with(dir: &std::path::Path, from: &str, to: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(EXAMPLE).unwrap();
    assert!(text.contains(from), "{from}");
    let p = dir.join("robot.toml");
    std::fs::write(&p, text.replace(from, to)).unwrap();
    p
}

#[test]
fn bad_robot_files_are_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "joint_pitch_mm = 3.5",
            "joint_pitch_mm = -1.0",
            "joint_pitch_mm",
        ),
        ("n_joints = 21", "n_joints = 0", "n_joints"),
        (
            "friction_coefficient = 0.2",
            "friction_coefficient = -0.1",
            "friction_coefficient",
        ),
        (
            "joint_inner_diameter_mm = 5.0",
            "joint_inner_diameter_mm = 7.5",
            "joint_inner_diameter_mm",
        ),
        (
            "tendon_free_length_mm = 300.0\n",
            "",
            "tendon_free_length_mm",
        ),
        ("lag = true", "lag = true\nmagnetism = true", "magnetism"),
        (
            "direction = [0.0, 0.0, -1.0]",
            "direction = [0.0, 0.0, 0.0]",
            "gravity.direction",
        ),
        // Issue 16: these gave RMSE inf with exit 0.
        (
            "tracker_jitter_rms_mm = 1.072",
            "tracker_jitter_rms_mm = 1e300",
            "tracker_jitter_rms_mm",
        ),
        (
            "tracker_bias_rms_mm = 0.9",
            "tracker_bias_rms_mm = 1e300",
            "tracker_bias_rms_mm",
        ),
        (
            "base_x_at_zero_insertion_mm = -40.0",
            "base_x_at_zero_insertion_mm = 1e300",
            "base_x_at_zero_insertion_mm",
        ),
        (
            "joint_pitch_mm = 3.5",
            "joint_pitch_mm = 1e300",
            "joint_pitch_mm",
        ),
    ];
    for (from, to, field) in cases {
        let p = robot_file_with(dir.path(), from, to);
        bin()
            .args(["track", "--laps", "1", "--robot"])
            .arg(&p)
            .assert()
            .failure()
            .stderr(predicate::str::contains(field));
    }
    let p = robot_file_with(dir.path(), "joint_pitch_mm = 3.5", "joint_pitch_mm = 0.0");
    let out = dir.path().join("never.csv");
    bin()
        .args(["collect", "--robot"])
        .arg(&p)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure()
        .stderr(predicate::str::contains(format!(
            "robot file {}: robot parameter `joint_pitch_mm` = 0: allowed range is > 0 mm",
            p.display()
        )));
    assert!(!out.exists());
}

/// Issue 16: a soft, long, high-friction robot inside the allowed ranges wrote
/// NaN tip columns and exited 0. `collect` must either succeed with every
/// value finite or fail, naming the step or the refused field, and write
/// nothing. Past the friction feedback limit it is refused; the same robot
/// with friction just inside the limit is collected.
#[test]
fn collect_with_a_soft_long_robot_writes_finite_columns_or_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(EXAMPLE).unwrap();
    let cases = [
        ("2.0", "100", "20.0", "1.0"),
        ("10.0", "60", "50.0", "1.0"),
        // Just inside the limit with the peak friction (static 1.3 times
        // kinetic, the wander up to 1.3 times): 0.95 / 1.69 of the kinetic limit.
        ("2.0", "100", "20.0", "0.00018"),
        ("10.0", "60", "50.0", "0.0006"),
    ];
    let mut collected = 0;
    for (stiffness, joints, pretension, friction) in cases {
        let robot = text
            .replace(
                "joint_stiffness_nmm_per_rad = 50.0",
                &format!("joint_stiffness_nmm_per_rad = {stiffness}"),
            )
            .replace("n_joints = 21", &format!("n_joints = {joints}"))
            .replace(
                "friction_coefficient = 0.2",
                &format!("friction_coefficient = {friction}"),
            )
            .replace(
                "tendon_pretension_n = 1.0",
                &format!("tendon_pretension_n = {pretension}"),
            )
            // No chain this soft carries its own weight (robot_convergence).
            .replace("gravity = true", "gravity = false");
        let p = dir.path().join("soft.toml");
        std::fs::write(&p, robot).unwrap();
        let out = dir
            .path()
            .join(format!("soft-{stiffness}-{joints}-{friction}.csv"));
        let run = bin()
            .args(["collect", "--samples", "2600", "--robot"])
            .arg(&p)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        if run.status.success() {
            collected += 1;
            // Every value a finite number, as read_numbers checks.
            read_numbers(&out);
        } else {
            let err = String::from_utf8_lossy(&run.stderr);
            assert!(
                err.contains("did not converge") || err.contains("friction feedback gain"),
                "{err}"
            );
            assert!(!out.exists(), "a failed collect left {}", out.display());
        }
    }
    assert_eq!(
        collected, 2,
        "the robots inside the friction limit are collected"
    );
}

/// `--state FILE`: a run resumes the robot a previous run left (its creep and
/// clock of use), in JSON or TOML, and a bad state file is refused naming it
/// and is not overwritten.
#[test]
fn collect_and_track_resume_and_save_the_robot_state() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["robot.json", "robot.toml"] {
        let state = dir.path().join(name);
        let out = dir.path().join("c.csv");
        for _ in 0..2 {
            bin()
                .args(["collect", "--samples", "1300", "--out"])
                .arg(&out)
                .arg("--state")
                .arg(&state)
                .assert()
                .success();
        }
        let header = std::fs::read_to_string(&out).unwrap();
        assert!(
            header
                .lines()
                .next()
                .unwrap()
                .ends_with("z_true_mm,right_enc,left_enc,tube_mm"),
            "{header:.200}"
        );
        let saved = tendon_ik::robot::SavedState::load(&state).unwrap();
        // Two protocols of 650 s each, plus the waits for settling (at 0.5 s a step).
        assert!(
            saved.elapsed_s > 1300.0 && saved.elapsed_s < 1500.0,
            "{saved:?}"
        );
        let creep_after_collect = saved.creep_mm;
        let v = success_json(
            bin()
                .args(["track", "--json", "--laps", "1", "--state"])
                .arg(&state),
        );
        assert!(v["tracking_rmse_mm"].as_f64().unwrap() > 1.0);
        let saved = tendon_ik::robot::SavedState::load(&state).unwrap();
        assert!(saved.creep_mm[0] > creep_after_collect[0], "{saved:?}");
    }
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"format\": 1, \"steps\": \"many\"}").unwrap();
    bin()
        .args(["track", "--laps", "1", "--state"])
        .arg(&bad)
        .assert()
        .failure()
        .stderr(predicate::str::contains("bad.json"));
    assert_eq!(
        std::fs::read_to_string(&bad).unwrap(),
        "{\"format\": 1, \"steps\": \"many\"}"
    );
}
