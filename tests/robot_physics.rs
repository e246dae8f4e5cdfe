//! Properties of the simulator: the constant-curvature oracle, symmetry,
//! monotonicity, hysteresis, tension sign, determinism.

use tendon_ik::kinematics::cc;
use tendon_ik::robot::{Effects, RobotModel, RobotParams, RobotState, ServoCommand, step};

fn model(effects: Effects) -> RobotModel {
    RobotModel::new(RobotParams {
        effects,
        ..RobotParams::default()
    })
    .unwrap()
}

fn cmd(right_deg: f64, left_deg: f64, insertion_mm: f64) -> ServoCommand {
    ServoCommand {
        right_deg,
        left_deg,
        insertion_mm,
    }
}

/// Holds `c` until the lag has settled and returns the last output.
fn settle(m: &RobotModel, s: &mut RobotState, c: ServoCommand) -> tendon_ik::robot::StepOutput {
    let mut out = step(m, s, c, 0.05).unwrap();
    for _ in 0..60 {
        out = step(m, s, c, 0.05).unwrap();
    }
    out
}

#[test]
fn all_effects_off_equals_closed_form_cc_across_the_workspace() {
    let m = model(Effects::none());
    let mut s = RobotState::new(&m, 1);
    let mut worst: f64 = 0.0;
    for i in 0..12 {
        let phi = i as f64 * 0.55;
        for amp in [0.0, 0.5, 10.0, 35.0, 60.0, 85.0] {
            let c = cmd(amp * phi.cos(), amp * phi.sin(), 7.0 + i as f64);
            let out = step(&m, &mut s, c, 0.03).unwrap();
            let want = cc::forward(&m, c);
            for (got, w) in out.tip_true_mm.iter().zip(want) {
                worst = worst.max((got - w).abs());
            }
            assert_eq!(
                out.tip_true_mm, out.tip_measured_mm,
                "no tracker noise when off"
            );
        }
    }
    assert!(worst < 1e-6, "worst deviation {worst} mm");
}

#[test]
fn straight_at_zero_command() {
    // Every effect but gravity (which sags the tip) keeps the robot straight.
    for fx in [Effects::none(), Effects::legacy(), Effects::all()] {
        let m = model(Effects {
            tracker_noise: false,
            gravity: false,
            ..fx
        });
        let mut s = RobotState::new(&m, 3);
        let out = settle(&m, &mut s, cmd(0.0, 0.0, 10.0));
        let p = m.params();
        let want_x = p.base_x_at_zero_insertion_mm + 10.0 + m.bending_length_mm();
        assert!(
            (out.tip_true_mm[0] - want_x).abs() < 1e-9,
            "{:?}",
            out.tip_true_mm
        );
        assert!(out.tip_true_mm[1].abs() < 1e-9 && out.tip_true_mm[2].abs() < 1e-9);
    }
}

#[test]
fn right_command_mirrors_y_and_left_mirrors_z() {
    // The friction wander is drawn per tendon and breaks every symmetry; the
    // default gravity (-z) breaks the z mirror only: that is the next test.
    let m = model(Effects {
        tracker_noise: false,
        friction_variation: false,
        gravity: false,
        ..Effects::all()
    });
    for (r, l) in [(40.0, 15.0), (-25.0, 60.0)] {
        let mut a = RobotState::new(&m, 0);
        let mut b = RobotState::new(&m, 0);
        let oa = settle(&m, &mut a, cmd(r, l, 12.0));
        let ob = settle(&m, &mut b, cmd(-r, l, 12.0));
        assert!((oa.tip_true_mm[0] - ob.tip_true_mm[0]).abs() < 1e-8);
        assert!((oa.tip_true_mm[1] + ob.tip_true_mm[1]).abs() < 1e-8);
        assert!((oa.tip_true_mm[2] - ob.tip_true_mm[2]).abs() < 1e-8);
        let mut c = RobotState::new(&m, 0);
        let oc = settle(&m, &mut c, cmd(r, -l, 12.0));
        assert!((oa.tip_true_mm[2] + oc.tip_true_mm[2]).abs() < 1e-8);
    }
}

#[test]
fn gravity_along_z_breaks_the_z_mirror_only() {
    let m = model(Effects {
        tracker_noise: false,
        friction_variation: false,
        ..Effects::all()
    });
    for (r, l) in [(40.0, 15.0), (-25.0, 60.0)] {
        let oa = settle(&m, &mut RobotState::new(&m, 0), cmd(r, l, 12.0));
        let ob = settle(&m, &mut RobotState::new(&m, 0), cmd(-r, l, 12.0));
        for a in [0, 2] {
            assert!((oa.tip_true_mm[a] - ob.tip_true_mm[a]).abs() < 1e-8);
        }
        assert!((oa.tip_true_mm[1] + ob.tip_true_mm[1]).abs() < 1e-8);
        let oc = settle(&m, &mut RobotState::new(&m, 0), cmd(r, -l, 12.0));
        let broken = (oa.tip_true_mm[2] + oc.tip_true_mm[2]).abs();
        // Both bends sag toward -z: the z mirror is off by about twice the sag.
        assert!(
            broken > 0.5 && oa.tip_true_mm[2] + oc.tip_true_mm[2] < 0.0,
            "z mirror broken by {broken} mm"
        );
    }
}

#[test]
fn bending_grows_monotonically_with_command() {
    let m = model(Effects {
        tracker_noise: false,
        ..Effects::all()
    });
    let mut s = RobotState::new(&m, 0);
    let mut prev = -1.0;
    // A slow monotone ramp: every step pulls further.
    for k in 0..=400 {
        let out = step(&m, &mut s, cmd(0.2 * k as f64, 0.0, 20.0), 0.02).unwrap();
        assert!(out.total_bend_rad[0] >= prev - 1e-12, "step {k}");
        prev = out.total_bend_rad[0];
    }
    assert!(prev > 1.0, "80 deg bends by {prev} rad");
}

/// Area of the (command, bend) loop traced by one slow up-and-down sweep.
fn loop_area(fx: Effects) -> f64 {
    let m = model(Effects {
        tracker_noise: false,
        lag: false,
        ..fx
    });
    let mut s = RobotState::new(&m, 0);
    let n = 300;
    let mut pts = Vec::new();
    for k in 0..=2 * n {
        let c = 60.0 * (if k <= n { k } else { 2 * n - k }) as f64 / n as f64;
        let out = step(&m, &mut s, cmd(c, 0.0, 20.0), 0.02).unwrap();
        pts.push((c, out.total_bend_rad[0]));
    }
    // Shoelace over the closed polygon.
    let mut a = 0.0;
    for w in 0..pts.len() {
        let (x0, y0) = pts[w];
        let (x1, y1) = pts[(w + 1) % pts.len()];
        a += x0 * y1 - x1 * y0;
    }
    (a / 2.0).abs()
}

#[test]
fn reversal_shows_hysteresis_with_friction_and_none_without() {
    let with = loop_area(Effects {
        backlash: false,
        ..Effects::all()
    });
    let without = loop_area(Effects {
        backlash: false,
        friction: false,
        joint_friction: false,
        // Creep lengthens the tendons between the up and the down sweep.
        tendon_creep: false,
        ..Effects::all()
    });
    assert!(with > 1.0, "loop area with friction {with} deg rad");
    // Gravity's fixed point stops within GRAVITY_BEND_TOLERANCE_RAD per joint:
    // what is left of a loop without friction is that, far below the loop with.
    assert!(
        without < 1e-4,
        "loop area without friction {without} deg rad"
    );
}

#[test]
fn tension_is_never_negative_with_slack() {
    let m = model(Effects::all());
    let mut s = RobotState::new(&m, 9);
    for k in 0..600 {
        let t = k as f64 * 0.03;
        let c = cmd(80.0 * (0.9 * t).sin(), 80.0 * (1.3 * t).cos(), 20.0);
        let out = step(&m, &mut s, c, 0.03).unwrap();
        assert!(
            out.tension_n
                .iter()
                .chain(&out.tip_tension_n)
                .all(|&x| x >= 0.0),
            "{out:?}"
        );
    }
}

#[test]
fn beyond_travel_is_clamped_and_flagged() {
    let m = model(Effects::all());
    let mut s = RobotState::new(&m, 0);
    let out = step(&m, &mut s, cmd(500.0, -500.0, 99.0), 0.03).unwrap();
    assert!(out.clamped);
    assert_eq!(out.applied.right_deg, m.servo_travel_deg());
    assert_eq!(out.applied.left_deg, -m.servo_travel_deg());
    assert_eq!(out.applied.insertion_mm, m.insertion_range_mm().1);
    let inside = step(&m, &mut s, cmd(10.0, 10.0, 10.0), 0.03).unwrap();
    assert!(!inside.clamped);
    let e = step(&m, &mut s, cmd(f64::NAN, 0.0, 0.0), 0.03).unwrap_err();
    assert!(
        e.to_string().contains("command field `right_deg` is NaN"),
        "{e}"
    );
}

#[test]
fn same_seed_same_trajectory_and_tracker_rms_is_the_papers() {
    let m = model(Effects::all());
    let run = |seed| {
        let mut s = RobotState::new(&m, seed);
        (0..2000)
            .map(|_| {
                let o = step(&m, &mut s, cmd(20.0, 10.0, 5.0), 0.03).unwrap();
                let e: f64 = (0..3)
                    .map(|a| (o.tip_measured_mm[a] - o.tip_true_mm[a]).powi(2))
                    .sum();
                (o.tip_measured_mm, e)
            })
            .collect::<Vec<_>>()
    };
    let a = run(5);
    assert_eq!(a, run(5));
    assert_ne!(a, run(6));
    // Over many sessions the 3-D error RMS is the trakSTAR's 1.4 mm.
    let mut sum = 0.0;
    let mut n = 0.0;
    for seed in 0..200 {
        let mut s = RobotState::new(&m, seed);
        for _ in 0..20 {
            let o = step(&m, &mut s, cmd(0.0, 0.0, 5.0), 0.03).unwrap();
            sum += (0..3)
                .map(|a| (o.tip_measured_mm[a] - o.tip_true_mm[a]).powi(2))
                .sum::<f64>();
            n += 1.0;
        }
    }
    let rms = (sum / n).sqrt();
    assert!((rms - 1.4).abs() < 0.1, "tracker RMS {rms}");
}
