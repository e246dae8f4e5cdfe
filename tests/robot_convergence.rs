//! The tendon equilibrium either converges to a finite tip or says it did not
//! (issue 16): never NaN with success. Soft, long, high-friction and highly
//! pretensioned robots inside the documented ranges must converge through the
//! whole collection protocol; a sweep over the ranges asserts convergence or a
//! documented refusal by `RobotParams::check`.

use proptest::prelude::*;
use tendon_ik::dataset::collect::{CollectError, CollectParams, collect};
use tendon_ik::robot::{
    Effects, MAX_FRICTION_GAIN, RobotModel, RobotParams, RobotState, ServoCommand, SimError, step,
};

fn params(stiffness: f64, joints: usize, friction: f64, pretension: f64) -> RobotParams {
    RobotParams {
        joint_stiffness_nmm_per_rad: stiffness,
        n_joints: joints,
        friction_coefficient: friction,
        tendon_pretension_n: pretension,
        // The audited robots are soft and long (down to 2 N mm/rad over 100
        // joints): no such chain carries its own weight near a commanded
        // pose. These tests are about the tendon solve; gravity's is checked
        // on the paper's robot (robot_effects, robot_physics).
        effects: Effects {
            gravity: false,
            ..Effects::all()
        },
        ..RobotParams::default()
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The robots the audit found writing NaN tips with success, and the two
/// where an outside least-squares solver found the equilibria the solver missed.
fn audited_robots() -> Vec<RobotParams> {
    let mut out = Vec::new();
    for stiffness in [2.0, 10.0] {
        for joints in [60, 100] {
            for pretension in [7.0, 10.0, 20.0, 50.0] {
                out.push(params(stiffness, joints, 1.0, pretension));
            }
        }
    }
    for pretension in [7.0, 10.0] {
        out.push(params(2.0, 60, 0.5, pretension));
        out.push(params(10.0, 100, 0.5, pretension));
    }
    out
}

#[test]
fn a_step_never_reports_success_with_a_non_finite_tip() {
    for p in audited_robots() {
        // Refused robots are covered below; a refusal is not a NaN.
        let Ok(model) = RobotModel::new(p.clone()) else {
            continue;
        };
        let mut state = RobotState::new(&model, 0);
        for k in 0..400 {
            let a = k as f64 * 0.05;
            let cmd = ServoCommand {
                right_deg: 80.0 * a.cos(),
                left_deg: 80.0 * a.sin(),
                insertion_mm: 20.0,
            };
            match step(&model, &mut state, cmd, 0.0325) {
                Ok(out) => {
                    assert!(
                        all_finite(&out.tip_true_mm)
                            && all_finite(&out.tip_measured_mm)
                            && all_finite(&out.tension_n)
                            && all_finite(&out.tip_tension_n),
                        "step {k} of {p:?} succeeded with {out:?}"
                    );
                }
                Err(SimError::NonConvergence { .. }) => break,
                Err(e) => panic!("step {k}: unexpected error {e}"),
            }
        }
    }
}

/// The audited robots are far past the friction feedback limit (gain 20 to
/// 2500 against 1): `check` refuses them, naming the field, the limit and why.
#[test]
fn the_audited_robots_are_refused_naming_the_friction_gain() {
    for p in audited_robots() {
        let err = RobotModel::new(p.clone()).expect_err("past the friction feedback limit");
        let msg = err.to_string();
        assert!(
            msg.contains("`friction_coefficient`")
                && msg.contains("friction feedback gain")
                && msg.contains("docs/ROBOT.md"),
            "{msg}"
        );
    }
}

/// The audited geometries (soft, long, high pretension) with the friction
/// just inside the limit: the hardest accepted robots converge through the
/// whole collection protocol.
#[test]
fn robots_just_inside_the_friction_limit_converge_through_the_whole_collection() {
    // The friction is set from the geometry, so audited robots that differ
    // only in their friction are one robot here: each is collected once.
    let mut robots: Vec<RobotParams> = Vec::new();
    for mut p in audited_robots() {
        p.friction_coefficient = 0.95 * MAX_FRICTION_GAIN * p.joint_stiffness_nmm_per_rad
            / (p.peak_friction_factor()
                * p.tendon_guide_radius_mm
                * p.n_joints as f64
                * p.tendon_pretension_n);
        if !robots.contains(&p) {
            robots.push(p);
        }
    }
    assert_eq!(robots.len(), 16, "every audited geometry, once");
    for p in robots {
        let model = RobotModel::new(p.clone()).unwrap();
        // 1,300 samples: ten times the default's command change per step, and
        // a run short enough for the debug suite.
        let cp = CollectParams {
            samples: 1300,
            ..CollectParams::default()
        };
        let out = collect(&model, &cp).unwrap_or_else(|e| {
            panic!(
                "stiffness {}, joints {}, friction {}, pretension {}: {e}",
                p.joint_stiffness_nmm_per_rad,
                p.n_joints,
                p.friction_coefficient,
                p.tendon_pretension_n
            )
        });
        assert!(
            all_finite(out.table.data.as_slice()),
            "non-finite value in the table of {p:?}"
        );
    }
}

#[test]
fn a_step_that_cannot_converge_names_step_command_and_robot() {
    // One Newton iteration cannot reach 1e-10 mm from rest under a large pull.
    let p = RobotParams {
        solver_max_iterations: 1,
        solver_tolerance_mm: 1e-300,
        ..params(10.0, 60, 0.001, 20.0)
    };
    let model = RobotModel::new(p).unwrap();
    let mut state = RobotState::new(&model, 0);
    let cmd = ServoCommand {
        right_deg: 80.0,
        left_deg: -30.0,
        insertion_mm: 12.5,
    };
    let mut err = None;
    for _ in 0..20 {
        let before = (state.tension_n(), state.step_index());
        if let Err(e) = step(&model, &mut state, cmd, 0.0325) {
            // The failed step leaves the history as it was.
            assert_eq!((state.tension_n(), state.step_index()), before);
            err = Some(e);
            break;
        }
    }
    let err = err.expect("one iteration cannot solve every step");
    assert!(matches!(err, SimError::NonConvergence { .. }), "{err}");
    let msg = err.to_string();
    for needle in [
        "step ",
        "right_deg 80",
        "left_deg -30",
        "insertion_mm 12.5",
        "joint_stiffness_nmm_per_rad 10",
        "n_joints 60",
        "friction_coefficient 0.001",
        "tendon_pretension_n 20",
    ] {
        assert!(msg.contains(needle), "`{needle}` missing from: {msg}");
    }
    let collected = collect(&model, &CollectParams::default());
    assert!(
        matches!(
            collected,
            Err(CollectError::Sim(SimError::NonConvergence { .. }))
        ),
        "collect must fail with the step's error"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(16), failure_persistence: None, ..ProptestConfig::default() })]

    /// Stiffness 1 to 500 N mm/rad, 2 to 200 joints, friction 0 to 1,
    /// pretension 0 to 50 N: every step converges with a finite tip, or the
    /// robot is refused by `check` (docs/ROBOT.md, "Ranges").
    #[test]
    fn every_robot_in_the_ranges_converges_or_is_refused(
        log_stiffness in 0.0f64..(500f64).ln(),
        joints in 2usize..=200,
        friction in 0.0f64..=1.0,
        pretension in 0.0f64..=50.0,
        amp in 0.0f64..=90.0,
        rate in 0.01f64..0.3,
    ) {
        let p = params(log_stiffness.exp(), joints, friction, pretension);
        let model = match RobotModel::new(p.clone()) {
            Ok(m) => m,
            Err(e) => {
                // A refusal names the field and its range.
                let msg = e.to_string();
                prop_assert!(msg.contains("allowed range"), "{msg}");
                return Ok(());
            }
        };
        let mut state = RobotState::new(&model, 1);
        for k in 0..60 {
            let a = k as f64 * rate;
            let cmd = ServoCommand {
                right_deg: amp * a.cos(),
                left_deg: amp * a.sin(),
                insertion_mm: 20.0,
            };
            let out = step(&model, &mut state, cmd, 0.0325);
            prop_assert!(out.is_ok(), "step {} of {:?}: {}", k, p, out.unwrap_err());
            let out = out.unwrap();
            prop_assert!(all_finite(&out.tip_true_mm) && all_finite(&out.tension_n), "{:?}", out);
        }
    }
}

/// A pretension of 1e12 N was refused as "`friction_coefficient` ... below
/// 0.0000": a limit of 4.5e-13 printed with four decimals, and nothing said
/// that the pretension was what to change.
#[test]
fn a_tiny_friction_limit_is_shown_in_figures_with_what_to_change() {
    let p = RobotParams {
        tendon_pretension_n: 1e12,
        ..RobotParams::default()
    };
    let msg = RobotModel::new(p).unwrap_err().to_string();
    assert!(
        msg.contains("below 4.508e-13")
            && !msg.contains("0.0000")
            && msg.contains("tendon_pretension_n (1.000e12)")
            && msg.contains("lower friction_coefficient, tendon_pretension_n"),
        "{msg}"
    );
}
