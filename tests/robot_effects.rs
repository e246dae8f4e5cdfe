//! The effects of issue 17 one by one: gravity against the closed-form
//! cantilever, the constraint tube against constant curvature of the free
//! joints, creep, stick-slip, friction variation, servo quantisation and
//! encoders, joint friction and coupling, the tracker's distortion field,
//! and the saved state.

use tendon_ik::kinematics::cc;
use tendon_ik::robot::{
    ConstraintTubeParams, Effects, GravityParams, RobotModel, RobotParams, RobotState, SavedState,
    ServoCommand, StepOutput, TrackerDistortionParams, step,
};

fn cmd(right_deg: f64, left_deg: f64, insertion_mm: f64) -> ServoCommand {
    ServoCommand {
        right_deg,
        left_deg,
        insertion_mm,
    }
}

fn only(names: &[&str]) -> Effects {
    let mut fx = Effects::none();
    for n in names {
        fx.set(n, true).unwrap();
    }
    fx
}

fn settle(m: &RobotModel, s: &mut RobotState, c: ServoCommand, steps: usize) -> StepOutput {
    let mut out = step(m, s, c, 0.05).unwrap();
    for _ in 0..steps {
        out = step(m, s, c, 0.05).unwrap();
    }
    out
}

#[test]
fn gravity_alone_sags_like_the_closed_form_uniform_cantilever() {
    // 200 joints over 100 mm, slack tendons (no pretension, 5 mm loose): the
    // tube alone carries the weight, a cantilever of EI = k_j * pitch.
    let (n, pitch, k) = (200usize, 0.5, 50.0);
    let (joint_g, tip_g) = (1e-4, 0.01);
    let m = RobotModel::new(RobotParams {
        n_joints: n,
        joint_pitch_mm: pitch,
        joint_stiffness_nmm_per_rad: k,
        tendon_pretension_n: 0.0,
        tendon_initial_slack_mm: 5.0,
        gravity: GravityParams {
            direction: [0.0, 0.0, -1.0],
            joint_mass_g: joint_g,
            tip_mass_g: tip_g,
        },
        effects: only(&["gravity", "slack"]),
        ..RobotParams::default()
    })
    .unwrap();
    let mut s = RobotState::new(&m, 0);
    let out = settle(&m, &mut s, cmd(0.0, 0.0, 20.0), 20);
    let g = tendon_ik::robot::STANDARD_GRAVITY_N_PER_G;
    let (len, ei) = (n as f64 * pitch, k * pitch);
    let w = n as f64 * joint_g * g; // the distributed weight
    let p = tip_g * g;
    let want = w * len.powi(3) / (8.0 * ei) + p * len.powi(3) / (3.0 * ei);
    let sag = -out.tip_true_mm[2];
    assert!(want > 0.5 && want < 3.0, "a small deflection: {want} mm");
    assert!(
        (sag - want).abs() < 0.02 * want,
        "sag {sag} mm, cantilever {want} mm"
    );
    assert!(out.tip_true_mm[1].abs() < 1e-12, "no sideways sag");
    // The weight along y instead sags along y by the same amount.
    let m_y = RobotModel::new(RobotParams {
        gravity: GravityParams {
            direction: [0.0, 3.0, 0.0],
            ..m.params().gravity.clone()
        },
        ..m.params().clone()
    })
    .unwrap();
    let out_y = settle(&m_y, &mut RobotState::new(&m_y, 0), cmd(0.0, 0.0, 20.0), 20);
    assert!((out_y.tip_true_mm[1] - sag).abs() < 1e-9 && out_y.tip_true_mm[2].abs() < 1e-12);
}

#[test]
fn the_constraint_tube_leaves_constant_curvature_of_the_free_joints() {
    let locked = 7;
    let base = RobotParams {
        effects: only(&["constraint_tube"]),
        constraint_tube: ConstraintTubeParams {
            position_mm: locked as f64 * 3.5,
        },
        ..RobotParams::default()
    };
    let m = RobotModel::new(base.clone()).unwrap();
    // The free part is a robot of 14 joints whose base sits 7 pitches further out.
    let short = RobotModel::new(RobotParams {
        n_joints: 21 - locked,
        base_x_at_zero_insertion_mm: base.base_x_at_zero_insertion_mm + locked as f64 * 3.5,
        effects: Effects::none(),
        constraint_tube: ConstraintTubeParams::default(),
        ..base.clone()
    })
    .unwrap();
    let mut s = RobotState::new(&m, 0);
    let mut worst: f64 = 0.0;
    for (r, l) in [(10.0, 0.0), (30.0, -20.0), (-45.0, 35.0)] {
        let c = cmd(r, l, 15.0);
        let got = step(&m, &mut s, c, 0.03).unwrap().tip_true_mm;
        let want = cc::forward(&short, c);
        for a in 0..3 {
            worst = worst.max((got[a] - want[a]).abs());
        }
    }
    assert!(worst < 1e-6, "tube vs CC of the free joints: {worst} mm");
    // Moving the tube changes the lateral reach; the tube position is reported.
    let c = cmd(30.0, 0.0, 15.0);
    let full = RobotModel::new(RobotParams {
        constraint_tube: ConstraintTubeParams::default(),
        ..base
    })
    .unwrap();
    let mut a = RobotState::new(&full, 0);
    let y_full = step(&full, &mut a, c, 0.03).unwrap().tip_true_mm[1];
    a.set_constraint_tube_mm(&full, 35.0).unwrap();
    let moved = step(&full, &mut a, c, 0.03).unwrap();
    assert!(moved.tip_true_mm[1] < y_full - 1.0, "{y_full} -> {moved:?}");
    assert_eq!(moved.tube_mm, 35.0);
    let err = a
        .set_constraint_tube_mm(&full, 80.0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("constraint_tube.position_mm"), "{err}");
}

fn sweep(m: &RobotModel, s: &mut RobotState, laps: usize) -> Vec<[f64; 3]> {
    let mut tips = Vec::new();
    for k in 0..laps * 300 {
        let a = k as f64 * std::f64::consts::TAU / 300.0;
        let c = cmd(45.0 * a.cos(), 45.0 * a.sin(), 20.0);
        tips.push(step(m, s, c, 0.0325).unwrap().tip_true_mm);
    }
    tips
}

fn rms_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>())
        .sum();
    (s / a.len() as f64).sqrt()
}

#[test]
fn creep_lengthens_the_tendons_with_use_and_the_robot_drifts() {
    let fx = Effects {
        tracker_noise: false,
        friction_variation: false,
        ..Effects::all()
    };
    let p = RobotParams {
        effects: fx,
        ..RobotParams::default()
    };
    let m = RobotModel::new(p.clone()).unwrap();
    let mut s = RobotState::new(&m, 0);
    let first = sweep(&m, &mut s, 1);
    let after_one = s.creep_mm();
    assert!(after_one.iter().all(|c| *c > 0.0), "{after_one:?}");
    // Time under tension: more use, more creep, and the same lap drifts.
    sweep(&m, &mut s, 8);
    let later = sweep(&m, &mut s, 1);
    let after = s.creep_mm();
    for i in 0..4 {
        assert!(after[i] > 5.0 * after_one[i], "{after:?} vs {after_one:?}");
    }
    let drift = rms_diff(&first[150..], &later[150..]);
    // Without creep the tenth lap repeats the second.
    let m0 = RobotModel::new(RobotParams {
        effects: Effects {
            tendon_creep: false,
            ..fx
        },
        ..p
    })
    .unwrap();
    let mut s0 = RobotState::new(&m0, 0);
    let a = sweep(&m0, &mut s0, 2);
    sweep(&m0, &mut s0, 7);
    let b = sweep(&m0, &mut s0, 1);
    let still = rms_diff(&a[450..], &b[150..]);
    assert!(s0.creep_mm() == [0.0; 4]);
    assert!(
        drift > 10.0 * still && drift > 1e-3,
        "drift {drift} mm, without creep {still} mm"
    );
}

#[test]
fn the_friction_wander_makes_the_same_lap_differ_and_without_it_repeats() {
    let run = |fx: Effects| {
        let m = RobotModel::new(RobotParams {
            effects: Effects {
                tracker_noise: false,
                tendon_creep: false,
                ..fx
            },
            ..RobotParams::default()
        })
        .unwrap();
        let mut s = RobotState::new(&m, 4);
        let laps = sweep(&m, &mut s, 4);
        rms_diff(&laps[300..600], &laps[900..1200])
    };
    let with = run(Effects::all());
    let without = run(Effects {
        friction_variation: false,
        ..Effects::all()
    });
    assert!(with > 0.02, "lap-to-lap difference {with} mm");
    assert!(without < 1e-3, "without the wander {without} mm");
}

/// Area of the (command, bend) loop of one slow up-and-down sweep.
fn loop_area(fx: Effects, params: RobotParams) -> f64 {
    loop_area_at(fx, params, 0.02)
}

/// The same loop with a step of `dt_s` (a slower sweep for a longer step).
fn loop_area_at(fx: Effects, params: RobotParams, dt_s: f64) -> f64 {
    let m = RobotModel::new(RobotParams {
        effects: fx,
        ..params
    })
    .unwrap();
    let mut s = RobotState::new(&m, 0);
    let n = 200;
    let mut pts = Vec::new();
    for k in 0..=2 * n {
        let c = 60.0 * (if k <= n { k } else { 2 * n - k }) as f64 / n as f64;
        let out = step(&m, &mut s, cmd(c, 0.0, 20.0), dt_s).unwrap();
        pts.push((c, out.total_bend_rad[0]));
    }
    let mut a = 0.0;
    for w in 0..pts.len() {
        let (x0, y0) = pts[w];
        let (x1, y1) = pts[(w + 1) % pts.len()];
        a += x0 * y1 - x1 * y0;
    }
    (a / 2.0).abs()
}

#[test]
fn joint_friction_alone_makes_a_loop_and_stick_slip_widens_the_slow_one() {
    let elastic = ["tendon_elasticity", "slack"];
    let joint = loop_area(
        only(&[elastic[0], elastic[1], "joint_friction"]),
        RobotParams::default(),
    );
    let none = loop_area(only(&elastic), RobotParams::default());
    assert!(
        joint > 0.5 && none < 1e-9,
        "joint friction {joint}, none {none}"
    );
    // Static friction re-forms while a tendon slides slowly (velocity
    // weakening): the same sweep ten times slower leaves a wider loop; the
    // kinetic friction alone is rate-independent.
    let guides = only(&[elastic[0], elastic[1], "friction"]);
    let sticky = Effects {
        stick_slip: true,
        ..guides
    };
    let (fast, slow) = (
        loop_area_at(sticky, RobotParams::default(), 0.02),
        loop_area_at(sticky, RobotParams::default(), 0.2),
    );
    assert!(slow > 1.02 * fast, "stick-slip: slow {slow}, fast {fast}");
    let (fast, slow) = (
        loop_area_at(guides, RobotParams::default(), 0.02),
        loop_area_at(guides, RobotParams::default(), 0.2),
    );
    assert!(
        (slow - fast).abs() < 1e-9,
        "kinetic only: slow {slow}, fast {fast}"
    );
}

#[test]
fn coupling_takes_bend_from_the_base_joints_and_keeps_the_tip_side_uniform() {
    let m = RobotModel::new(RobotParams {
        effects: only(&["joint_coupling"]),
        ..RobotParams::default()
    })
    .unwrap();
    let mut s = RobotState::new(&m, 0);
    step(&m, &mut s, cmd(40.0, 0.0, 20.0), 0.03).unwrap();
    let b: Vec<f64> = s.bend_rad().iter().map(|b| b[0]).collect();
    let c = m.params().joints.coupling;
    assert!((b[0] / b[20] - (1.0 - c)).abs() < 1e-6, "{b:?}");
    for w in b.windows(2) {
        assert!(w[1] >= w[0] - 1e-12, "bend grows toward the tip: {b:?}");
    }
    assert!((b[20] - b[19]).abs() < 1e-6 * b[20]);
}

#[test]
fn encoders_read_the_quantised_shaft_with_noise() {
    let p = RobotParams {
        effects: only(&["servo_quantisation", "encoder_noise"]),
        ..RobotParams::default()
    };
    let q = p.servo.resolution_deg;
    let m = RobotModel::new(p.clone()).unwrap();
    let mut s = RobotState::new(&m, 2);
    let mut sq = 0.0;
    let n = 2000;
    for k in 0..n {
        let a = 30.0 + 0.0137 * k as f64;
        let out = step(&m, &mut s, cmd(a, -a, 20.0), 0.03).unwrap();
        for (e, c) in out.encoder_deg.iter().zip([a, -a]) {
            let steps = e / q;
            assert!((steps - steps.round()).abs() < 1e-9, "{e} off the grid");
            sq += (e - c).powi(2);
        }
    }
    let rms = (sq / (2 * n) as f64).sqrt();
    // Noise plus the shaft's and the reading's rounding (each q^2/12).
    let want = (p.servo.encoder_noise_deg.powi(2) + q * q / 6.0).sqrt();
    assert!(
        (rms - want).abs() < 0.15 * want,
        "rms {rms} deg, want {want}"
    );
    // Without the effects the encoder reads the command.
    let m0 = RobotModel::new(RobotParams {
        effects: Effects::none(),
        ..p
    })
    .unwrap();
    let out = step(
        &m0,
        &mut RobotState::new(&m0, 2),
        cmd(31.3, 2.0, 20.0),
        0.03,
    )
    .unwrap();
    assert_eq!(out.encoder_deg, [31.3, 2.0]);
}

#[test]
fn the_distortion_field_is_smooth_seeded_and_grows_with_distance() {
    let model = |seed: u64, transmitter_z: f64| {
        RobotModel::new(RobotParams {
            effects: only(&["tracker_distortion"]),
            tracker_distortion: TrackerDistortionParams {
                field_seed: seed,
                transmitter_mm: [45.0, 0.0, transmitter_z],
                ..TrackerDistortionParams::default()
            },
            ..RobotParams::default()
        })
        .unwrap()
    };
    let error_at = |m: &RobotModel, c: ServoCommand| {
        let out = step(m, &mut RobotState::new(m, 0), c, 0.03).unwrap();
        let d: Vec<f64> = (0..3)
            .map(|a| out.tip_measured_mm[a] - out.tip_true_mm[a])
            .collect();
        (d, out.tip_true_mm)
    };
    let mut near_sq = 0.0;
    let mut far_sq = 0.0;
    let (m, far) = (model(0, -300.0), model(0, -600.0));
    for k in 0..40 {
        let a = k as f64 * 0.4;
        let c = cmd(50.0 * a.cos(), 50.0 * a.sin(), k as f64);
        let (d, tip) = error_at(&m, c);
        near_sq += d.iter().map(|v| v * v).sum::<f64>();
        far_sq += error_at(&far, c).0.iter().map(|v| v * v).sum::<f64>();
        // Smooth: a 0.1 mm move changes the error by far less than 0.1 mm.
        let c2 = ServoCommand {
            insertion_mm: c.insertion_mm + 0.1,
            ..c
        };
        let (d2, tip2) = error_at(&m, c2);
        assert!((tip2[0] - tip[0] - 0.1).abs() < 1e-9);
        let jump: f64 = (0..3).map(|i| (d2[i] - d[i]).powi(2)).sum::<f64>().sqrt();
        assert!(jump < 0.01, "error jumps by {jump} mm over 0.1 mm");
    }
    let (near, far) = ((near_sq / 40.0).sqrt(), (far_sq / 40.0).sqrt());
    assert!(near > 0.1 && near < 1.5, "near RMS {near} mm");
    assert!(far > 4.0 * near, "twice the distance: {far} vs {near} mm");
    // The field is the setup's: the same seed, the same field in any session.
    let c = cmd(20.0, 10.0, 5.0);
    assert_eq!(error_at(&m, c).0, error_at(&model(0, -300.0), c).0);
    assert_ne!(error_at(&m, c).0, error_at(&model(1, -300.0), c).0);
}

#[test]
fn a_saved_state_resumes_the_same_robot_in_json_and_toml() {
    let m = RobotModel::new(RobotParams {
        effects: Effects {
            friction_variation: false,
            tracker_noise: false,
            encoder_noise: false,
            ..Effects::all()
        },
        ..RobotParams::default()
    })
    .unwrap();
    let mut s = RobotState::new(&m, 0);
    sweep(&m, &mut s, 2);
    let dir = tempfile::tempdir().unwrap();
    let mut live = s.clone();
    let cont = sweep(&m, &mut live, 1);
    for name in ["state.json", "state.toml"] {
        let path = dir.path().join(name);
        s.saved().save(&path).unwrap();
        let loaded = SavedState::load(&path).unwrap();
        assert_eq!(loaded, s.saved());
        let mut resumed = RobotState::resume(&m, 0, &loaded, &path).unwrap();
        assert_eq!(resumed.creep_mm(), s.creep_mm());
        assert_eq!(resumed.elapsed_s(), s.elapsed_s());
        let again = sweep(&m, &mut resumed, 1);
        let d = rms_diff(&cont, &again);
        assert!(d < 1e-4, "{name}: resumed lap differs by {d} mm");
    }
    // A state of another robot is refused, naming the file and the field.
    let other = RobotModel::new(RobotParams {
        n_joints: 20,
        ..RobotParams::default()
    })
    .unwrap();
    let path = dir.path().join("state.json");
    let err = RobotState::resume(&other, 0, &SavedState::load(&path).unwrap(), &path)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("state.json") && err.contains("bend_rad"),
        "{err}"
    );
    std::fs::write(&path, "{\"format\": 1}").unwrap();
    let err = SavedState::load(&path).unwrap_err().to_string();
    assert!(
        err.contains("state.json") && err.contains("missing field"),
        "{err}"
    );
}

/// A step of 1e200 s was taken: its creep left the tendons 2e196 mm longer,
/// every later step failed to converge, and the state saved then was one no
/// robot would load. A steps counter of 2^64 - 1 was loaded and wrapped.
#[test]
fn a_step_too_long_and_a_step_count_past_the_range_are_refused() {
    use tendon_ik::robot::{MAX_DT_S, MAX_STATE_STEPS};
    let m = RobotModel::new(RobotParams::default()).unwrap();
    let mut s = RobotState::new(&m, 0);
    let before = s.saved();
    let cmd = ServoCommand {
        right_deg: 10.0,
        left_deg: 0.0,
        insertion_mm: 45.0,
    };
    for dt_s in [1e200, 2.0 * MAX_DT_S, f64::INFINITY, 0.0] {
        let e = step(&m, &mut s, cmd, dt_s).unwrap_err().to_string();
        assert!(e.contains(&format!("at most {MAX_DT_S} s")), "{e}");
    }
    assert_eq!(s.saved(), before);
    assert!(step(&m, &mut s, cmd, MAX_DT_S).is_ok());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.json");
    let mut saved = s.saved();
    saved.steps = u64::MAX;
    saved.save(&path).unwrap();
    let e = RobotState::resume(&m, 0, &SavedState::load(&path).unwrap(), &path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("state.json") && e.contains("steps") && e.contains(&MAX_STATE_STEPS.to_string()),
        "{e}"
    );
}

/// A joint with three bends read "trailing characters at line 50 column 4".
#[test]
fn a_joint_with_other_than_two_bends_is_refused_by_its_field() {
    let m = RobotModel::new(RobotParams::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("state.json");
    RobotState::new(&m, 0).saved().save(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    v["bend_rad"][3] = serde_json::json!([0.0, 0.0, 0.0]);
    std::fs::write(&path, v.to_string()).unwrap();
    let e = SavedState::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("state.json: field `bend_rad[3]` is 3 entries: expected 2 entries"),
        "{e}"
    );
}
