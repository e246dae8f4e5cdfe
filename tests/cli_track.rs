//! `track` beyond the paper's circle: named trajectories, trajectory files,
//! `--out`, and models whose columns are named otherwise.

use std::path::Path;

use predicates::prelude::*;

mod common;
use common::{bin, collect, read_numbers, success_json, train_cmd};

/// Today's `track --json` (CC-IK, default robot, seed 0, 3 laps), as the
/// binary before `--trajectory` printed it, on the robot of issue 17 and the
/// control period as the decimal 0.032515 s. (Session 12's gravity
/// predictor moved the last digits: the fixed point ends within its
/// tolerance of where it ended before, 3e-6 mm of RMSE here.)
#[test]
fn default_json_keeps_todays_numbers_and_keys() {
    let v = success_json(bin().args(["track", "--json"]));
    assert_eq!(v["tracking_rmse_mm"].as_f64().unwrap(), 9.379124303788313);
    assert_eq!(
        v["tracking_rmse_true_mm"].as_f64().unwrap(),
        9.593365727525995
    );
    assert_eq!(v["samples"], 924);
    assert_eq!(v["clamped_steps"], 0);
    assert_eq!(v["laps"], 3);
    assert_eq!(v["warmup_laps"], 1);
    assert_eq!(v["ik"], "cc");
    assert!(v["closed_loop"].is_null());
    assert_eq!(v["dt_s"].as_f64().unwrap(), 0.032515);
    // The new keys.
    assert_eq!(v["trajectory"], "circle");
    assert_eq!(v["clamped_commands"], 0);
    let max = v["max_error_mm"].as_f64().unwrap();
    assert!(max >= 9.379124303788313 && max.is_finite(), "{v}");
    // Naming the default changes nothing.
    let named = success_json(bin().args(["track", "--json", "--trajectory", "circle"]));
    assert_eq!(named, v);
    // Closed loop, another seed and lap count: also today's numbers.
    let v = success_json(bin().args([
        "track",
        "--json",
        "--closed-loop",
        "--seed",
        "3",
        "--laps",
        "2",
    ]));
    assert_eq!(v["tracking_rmse_mm"].as_f64().unwrap(), 1.4644364763565392);
    assert_eq!(
        v["tracking_rmse_true_mm"].as_f64().unwrap(),
        1.3678963312594477
    );
}

#[test]
fn named_trajectories_follow_their_shapes_in_out() {
    let dir = tempfile::tempdir().unwrap();
    let mut refs = Vec::new();
    for name in ["circle", "circle-cw", "figure-eight", "lines", "spiral"] {
        let out = dir.path().join(format!("{name}.csv"));
        let v = success_json(
            bin()
                .args([
                    "track",
                    "--json",
                    "--laps",
                    "1",
                    "--period-s",
                    "6",
                    "--trajectory",
                    name,
                    "--out",
                ])
                .arg(&out),
        );
        let (header, rows) = read_numbers(&out);
        assert_eq!(header[..4], ["t_s", "x_ref_mm", "y_ref_mm", "z_ref_mm"]);
        assert_eq!(header.len(), 13);
        assert_eq!(rows.len() as u64, v["samples"].as_u64().unwrap(), "{name}");
        assert_eq!(v["period_s"].as_f64().unwrap(), 6.0);
        // One lap of 6 s at the 32.5 ms control period.
        assert_eq!(rows.len(), (6.0f64 / 0.032515).round() as usize);
        for r in &rows {
            assert_eq!(r[1], 45.0);
            assert!(r[2].hypot(r[3]) <= 30.0 + 1e-9, "{name}: {r:?}");
        }
        refs.push(rows);
    }
    let (ccw, cw) = (&refs[0], &refs[1]);
    for (a, b) in ccw.iter().zip(cw) {
        assert_eq!(a[0], b[0]);
        assert!((a[2] - b[2]).abs() < 1e-9 && (a[3] + b[3]).abs() < 1e-9);
        assert!((a[2].hypot(a[3]) - 30.0).abs() < 1e-9);
    }
    // The commands differ: turning the other way is another motion.
    assert!(ccw.iter().zip(cw).any(|(a, b)| a[5] != b[5]));
    bin()
        .args(["track", "--trajectory", "lines", "--period-s=-1"])
        .assert()
        .failure()
        .stderr(predicate::str::contains("period_s = -1"));
    bin()
        .args(["track", "--trajectory", "square"])
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("not a trajectory name")
                .and(predicate::str::contains("figure-eight")),
        );
}

#[test]
fn bad_trajectory_files_are_refused_naming_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "t_s,x_mm,y_mm,z_mm\n0,45,0,0\n1,45,abc,0\n",
            ["row 3", "y_mm", "abc"],
        ),
        (
            "t_s,x_mm,y_mm,z_mm\n0,45,0,0\n1,45,1,0\n0.5,45,0,0\n",
            ["row 4", "t_s", "0.5"],
        ),
        (
            "t_s,x_mm,y_mm,z_mm\n0,45,0,0\n1,45,1,0\n1,45,0,0\n",
            ["row 4", "t_s", "not after"],
        ),
        (
            "t_s,x_mm,y_mm\n0,45,0\n1,45,1\n",
            ["row 1", "z_mm", "t_s,x_mm,y_mm,z_mm"],
        ),
        (
            "t_s,x_mm,y_mm,z_mm\n0,45,0,inf\n1,45,1,0\n",
            ["row 2", "z_mm", "inf"],
        ),
        (
            "t_s,x_mm,y_mm,z_mm\n0,45,0,0\n",
            ["1 data rows", "at least 2", ""],
        ),
    ];
    for (k, (text, needles)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("bad{k}.csv"));
        std::fs::write(&p, text).unwrap();
        let out = dir.path().join(format!("out{k}.csv"));
        let a = bin()
            .args(["track", "--laps", "1", "--trajectory"])
            .arg(&p)
            .arg("--out")
            .arg(&out)
            .assert()
            .failure();
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(err.contains(&format!("bad{k}.csv")), "{err}");
        for n in needles {
            assert!(err.contains(n), "case {k}: {n:?} not in {err}");
        }
        assert!(!out.exists(), "no output after a refusal");
        assert!(!err.contains("panicked"));
    }
}

/// A target the learned IK refuses (here 1e300 mm, beyond the model's
/// limit for queries) reached the robot as a NaN command, and the run
/// failed with "command field `right_deg` is NaN", which names neither
/// the IK nor the target. It now names both, and the step.
#[test]
fn a_target_the_model_refuses_is_named_with_its_step() {
    let dir = tempfile::tempdir().unwrap();
    let data = collect(dir.path(), "d.csv", &["--samples", "600", "--seed", "3"]);
    let model = dir.path().join("m.json");
    train_cmd(&data, &model, &["--model", "knn", "--k", "2"])
        .assert()
        .success();
    let far = dir.path().join("far.csv");
    std::fs::write(&far, "t_s,x_mm,y_mm,z_mm\n0,45,0,0\n0.1,1e300,0,0\n").unwrap();
    let out = dir.path().join("out.csv");
    let a = bin()
        .args(["track", "--laps", "1", "--model"])
        .arg(&model)
        .arg("--trajectory")
        .arg(&far)
        .arg("--out")
        .arg(&out)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    // The second control step (one 32.5 ms period in) interpolates a
    // third of the way to the far row.
    assert!(err.contains("step 1 (t = 0.0325"), "{err}");
    assert!(
        err.contains("s): the inverse kinematics gave no finite command for the target ("),
        "{err}"
    );
    assert!(err.contains("e299, 0.000, 0.000) mm"), "{err}");
    assert!(!err.contains("is NaN"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_good_file_tracks_one_row_per_step_and_is_never_overwritten() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("square.csv");
    // A 20 mm square, 2 s a side, starting and ending at its corner.
    std::fs::write(
        &traj,
        "t_s,x_mm,y_mm,z_mm,note\n10,45,-10,-10,a\n12,45,10,-10,b\n14,45,10,10,c\n16,45,-10,10,d\n18,45,-10,-10,e\n",
    )
    .unwrap();
    let out = dir.path().join("run.csv");
    let v = success_json(
        bin()
            .args(["track", "--json", "--laps", "2", "--trajectory"])
            .arg(&traj)
            .arg("--out")
            .arg(&out),
    );
    assert_eq!(v["period_s"].as_f64().unwrap(), 8.0);
    let (header, rows) = read_numbers(&out);
    let steps = (8.0f64 / 0.032515).round() as usize;
    assert_eq!(rows.len(), 2 * steps);
    assert_eq!(rows.len() as u64, v["samples"].as_u64().unwrap());
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    // The first scored step is the start of lap 2 (to within the control
    // period, laps being whole steps): the file's first corner.
    let r0 = &rows[0];
    assert!(
        (r0[col("y_ref_mm")] + 10.0).abs() < 0.05 && (r0[col("z_ref_mm")] + 10.0).abs() < 0.05,
        "{r0:?}"
    );
    // A quarter lap later (2 s): the second corner.
    let q = rows
        .iter()
        .find(|r| (r[0] - r0[0] - 2.0).abs() < 0.02)
        .unwrap();
    assert!((q[col("y_ref_mm")] - 10.0).abs() < 0.5 && (q[col("z_ref_mm")] + 10.0).abs() < 0.5);
    for r in &rows {
        assert!(r[col("y_ref_mm")].abs() <= 10.0 + 1e-9 && r[col("z_ref_mm")].abs() <= 10.0 + 1e-9);
    }
    // Shape parameters do not apply to a file.
    bin()
        .args(["track", "--radius-mm", "5", "--trajectory"])
        .arg(&traj)
        .assert()
        .failure()
        .stderr(predicate::str::contains("is a file"));
    // The trajectory is an input: --out naming it is refused, the file kept.
    let before = std::fs::read(&traj).unwrap();
    bin()
        .args(["track", "--trajectory"])
        .arg(&traj)
        .arg("--out")
        .arg(&traj)
        .assert()
        .failure();
    assert_eq!(std::fs::read(&traj).unwrap(), before);
    // `--out -` streams the rows to stdout and the summary to stderr.
    let a = bin()
        .args(["track", "--laps", "1", "--trajectory", "-", "--out", "-"])
        .write_stdin(before.clone())
        .assert()
        .success();
    let o = a.get_output();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.starts_with("t_s,x_ref_mm"));
    assert_eq!(text.lines().count(), steps + 1);
    assert!(String::from_utf8_lossy(&o.stderr).contains("RMSE"));
}

/// `track --json` of `model` on `trajectory` for one lap, `extra` flags after.
fn one_lap_json(model: &Path, trajectory: &str, extra: &[&str]) -> serde_json::Value {
    success_json(
        bin()
            .args([
                "track",
                "--json",
                "--laps",
                "1",
                "--trajectory",
                trajectory,
                "--model",
            ])
            .arg(model)
            .args(extra),
    )
}

/// `data` with the tip renamed px, py, pz and the servos servo_a, servo_b
/// (the rest of the header and every row as they were), as `dir/r.csv`.
fn renamed_copy(dir: &Path, data: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(data).unwrap();
    let (header, body) = text.split_once('\n').unwrap();
    let renamed_header = header
        .replace("x_mm", "px")
        .replace("y_mm", "py")
        .replace("z_mm", "pz")
        .replace("right", "servo_a")
        .replace("left", "servo_b");
    let renamed = dir.join("r.csv");
    std::fs::write(&renamed, format!("{renamed_header}\n{body}")).unwrap();
    renamed
}

#[test]
fn renamed_model_tracks_the_same_with_a_mapping_and_is_refused_without() {
    let dir = tempfile::tempdir().unwrap();
    let data = collect(dir.path(), "d.csv", &["--samples", "1300", "--seed", "4"]);
    let renamed = renamed_copy(dir.path(), &data);
    let (orig, other) = (dir.path().join("o.json"), dir.path().join("r.json"));
    train_cmd(&data, &orig, &["--model", "knn", "--k", "4"])
        .assert()
        .success();
    // The renamed model's columns in another order too.
    train_cmd(
        &renamed,
        &other,
        &[
            "--model",
            "knn",
            "--k",
            "4",
            "--inputs",
            "px,py,pz",
            "--outputs",
            "servo_b,servo_a",
        ],
    )
    .assert()
    .success();
    let run = |model: &Path, extra: &[&str]| one_lap_json(model, "figure-eight", extra);
    let a = run(&orig, &[]);
    let b = run(
        &other,
        &[
            "--tip-columns",
            "px,py,pz",
            "--command-columns",
            "servo_a,servo_b",
        ],
    );
    for k in [
        "tracking_rmse_mm",
        "tracking_rmse_true_mm",
        "max_error_mm",
        "clamped_steps",
    ] {
        assert_eq!(a[k], b[k], "{k}: {a} vs {b}");
    }
    // Swapping the servos in the mapping drives the robot mirrored.
    let c = run(
        &other,
        &[
            "--tip-columns",
            "px,py,pz",
            "--command-columns",
            "servo_b,servo_a",
        ],
    );
    assert_ne!(a["tracking_rmse_mm"], c["tracking_rmse_mm"]);
    bin()
        .args(["track", "--laps", "1", "--model"])
        .arg(&other)
        .assert()
        .failure()
        .stderr(
            predicate::str::contains("--tip-columns").and(predicate::str::contains("px,py,pz")),
        );
    bin()
        .args([
            "track",
            "--laps",
            "1",
            "--tip-columns",
            "px,py,qq",
            "--model",
        ])
        .arg(&other)
        .assert()
        .failure()
        .stderr(predicate::str::contains("'qq'").and(predicate::str::contains("inputs")));
}

/// `track --closed-loop --model` keeps the learned IK's target inside its
/// training tips: on a robot whose left pair is worn the top of the circle
/// is out of reach, and a loop that integrated that error walked the ELM's
/// target off its data, where it answered with the other end of the left
/// servo's travel (docs/ROBOT.md, "The closed loop on the worn robot").
#[test]
fn the_closed_loop_keeps_a_learned_target_inside_its_data() {
    use tendon_ik::robot::{RobotModel, RobotParams, RobotState};
    let dir = tempfile::tempdir().unwrap();
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let mut worn = RobotState::new(&model, 0).saved();
    worn.creep_mm = [0.0, 3.2, 0.0, 3.2];
    let state = |name: &str| {
        let p = dir.path().join(name);
        worn.save(&p).unwrap();
        p
    };
    let data = dir.path().join("worn.csv");
    bin()
        .args(["collect", "--seed", "1", "--samples", "2000", "--state"])
        .arg(state("collect.json"))
        .arg("--out")
        .arg(&data)
        .assert()
        .success();
    let elm = dir.path().join("elm.json");
    bin()
        .args(["train", "--model", "elm", "--hidden", "90", "--denoise"])
        .args(["--seed", "1", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(&elm)
        .assert()
        .success();
    let run = |closed: bool| {
        let mut cmd = bin();
        cmd.args(["track", "--json", "--laps", "1", "--seed", "2", "--model"])
            .arg(&elm)
            .arg("--state")
            .arg(state(if closed { "closed.json" } else { "open.json" }));
        if closed {
            cmd.arg("--closed-loop");
        }
        let v = success_json(&mut cmd);
        (
            v["tracking_rmse_mm"].as_f64().unwrap(),
            v["tracking_rmse_true_mm"].as_f64().unwrap(),
        )
    };
    let (open, open_true) = run(false);
    let (closed, closed_true) = run(true);
    assert!(
        closed <= open + 0.5 && closed_true <= open_true + 0.5,
        "closed loop {closed} / {closed_true} mm against open loop {open} / {open_true} mm"
    );
}

/// A reference beyond the robot's reach is counted and said, not left to
/// be read off a large RMSE: a line whose far half lies past the bend the
/// CC model allows (its lateral reach is about 50 mm), and the paper's
/// circle, which lies inside it everywhere.
#[test]
fn steps_beyond_the_reach_are_counted_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("far.csv");
    // Out along +y to 200 mm and back: steps with |y| past the reach are
    // unreachable, the others not.
    std::fs::write(
        &traj,
        "t_s,x_mm,y_mm,z_mm\n0,45,0,0\n4,45,200,0\n8,45,0,0\n",
    )
    .unwrap();
    let v = success_json(
        bin()
            .args(["track", "--json", "--laps", "1", "--trajectory"])
            .arg(&traj),
    );
    let n = v["samples"].as_u64().unwrap();
    let far = v["unreachable_steps"].as_u64().unwrap();
    // The reach is a quarter of the way out (50 of 200 mm): about three
    // quarters of each half lap are beyond it.
    assert!(far > n / 2 && far < n * 7 / 8, "{far} of {n}: {v}");
    let circle = success_json(bin().args(["track", "--json"]));
    assert_eq!(circle["unreachable_steps"], 0, "{circle}");
    // The summary line says it, with the count.
    bin()
        .args(["track", "--laps", "1", "--trajectory"])
        .arg(&traj)
        .assert()
        .success()
        .stdout(predicate::str::contains(format!(
            "{far} of {n} scored steps ask for a tip beyond the constant-curvature model's reach"
        )));
}

/// An IK whose width is not the target's and its history's is refused by
/// the tracking loop, named, not fed a query of the wrong width (a debug
/// assertion panicked; a release build would have read past the query).
#[test]
fn an_ik_of_the_wrong_width_is_refused_not_fed() {
    use tendon_ik::control::{OpenLoop, TrackingConfig, Trajectory, track_on_with_history};
    use tendon_ik::kinematics::cc::CcIk;
    use tendon_ik::learn::model::History;
    use tendon_ik::robot::{RobotModel, RobotParams, RobotState};
    let robot = RobotModel::new(RobotParams::default()).unwrap();
    let cc = CcIk::new(&robot);
    let reference = Trajectory::named("circle", &Default::default())
        .unwrap()
        .unwrap();
    let history = History::parse("direction,lag=5").unwrap();
    let mut state = RobotState::new(&robot, 0);
    let err = track_on_with_history(
        &robot,
        &cc,
        history,
        &reference,
        &TrackingConfig::default(),
        &mut state,
        &mut OpenLoop,
    )
    .unwrap_err()
    .to_string();
    assert_eq!(
        err,
        "the inverse kinematics takes 3 inputs, but the target and the history \
         `direction,lag=5` are 6: a model with history must be tracked with that history"
    );
}

/// A history-aware model trained on other names, its tip and servos in
/// another order, tracks as the same model on `collect`'s names: the
/// mapping routes its history inputs (previous command, direction) as it
/// routes the tip and the servos. It was refused before ("--tip-columns and
/// --command-columns map static models only").
#[test]
fn a_renamed_history_model_tracks_the_same_with_a_mapping() {
    let dir = tempfile::tempdir().unwrap();
    let data = collect(
        dir.path(),
        "d.csv",
        &[
            "--protocol",
            "bidirectional",
            "--samples",
            "3000",
            "--seed",
            "4",
        ],
    );
    let renamed = renamed_copy(dir.path(), &data);
    let history = ["--history", "prev-command,direction,lag=5,weight=0.5"];
    let (orig, other) = (dir.path().join("o.json"), dir.path().join("r.json"));
    train_cmd(
        &data,
        &orig,
        &[&["--model", "knn", "--k", "4"][..], &history].concat(),
    )
    .assert()
    .success();
    train_cmd(
        &renamed,
        &other,
        &[
            &[
                "--model",
                "knn",
                "--k",
                "4",
                "--inputs",
                "pz,px,py",
                "--outputs",
                "servo_b,servo_a",
            ][..],
            &history,
        ]
        .concat(),
    )
    .assert()
    .success();
    let run = |model: &Path, extra: &[&str]| one_lap_json(model, "lines", extra);
    let map = [
        "--tip-columns",
        "px,py,pz",
        "--command-columns",
        "servo_a,servo_b",
    ];
    for closed in [&[][..], &["--closed-loop"]] {
        let a = run(&orig, closed);
        let b = run(&other, &[&map[..], closed].concat());
        // The distances sum the same squares in another order: equal to
        // rounding, where a block routed wrong is millimetres off.
        for k in ["tracking_rmse_mm", "tracking_rmse_true_mm", "max_error_mm"] {
            let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9 * x, "{k}: {x} vs {y} ({closed:?})");
        }
        assert_eq!(a["clamped_steps"], b["clamped_steps"]);
    }
    // The servos swapped in the mapping (and so the previous command's
    // block): the robot is driven otherwise.
    let c = run(
        &other,
        &[
            "--tip-columns",
            "px,py,pz",
            "--command-columns",
            "servo_b,servo_a",
        ],
    );
    let a = run(&orig, &[]);
    assert!(
        (a["tracking_rmse_mm"].as_f64().unwrap() - c["tracking_rmse_mm"].as_f64().unwrap()).abs()
            > 1.0,
        "{a} vs {c}"
    );
}

/// CC-IK on a reference far out of reach blamed "the model's commands",
/// with no model in use.
#[test]
fn a_reference_out_of_all_reach_is_named_for_what_it_is() {
    bin()
        .args([
            "track",
            "--laps",
            "1",
            "--warmup-laps",
            "0",
            "--radius-mm",
            "1e155",
        ])
        .assert()
        .code(2)
        .stderr(predicate::str::contains(
            "the reference reaches 1e155 mm from the origin",
        ))
        .stderr(predicate::str::contains("model").not());
}
