//! The PI loop on the learned IK must not do worse than the IK alone when
//! part of the reference is out of the robot's reach (docs/TRACKING.md,
//! "Closed loop"): on a robot whose left pair is worn, the top of the paper's
//! circle cannot be reached, the error there does not go away, and a loop
//! that keeps integrating it walks the IK's target off the training data,
//! where a learner's prediction means nothing (an ELM's sigmoids then flip
//! the left servo to the other end of its travel).

use tendon_ik::control::TrackingConfig;
use tendon_ik::experiment::reproduce::{ReproduceConfig, StartState, reproduce_from};
use tendon_ik::robot::{RobotModel, RobotParams, RobotState};

/// The left pair (tendons at 90 and 270 degrees) worn 1 mm past its
/// pre-stretch, as tests/reproduce_state.rs and docs/ROBOT.md have it.
const LEFT_WORN_MM: [f64; 4] = [0.0, 3.2, 0.0, 3.2];

/// Fixed hyperparameters: the ELM's 90 hidden neurons are the size
/// `reproduce` selected on the worn robot (docs/ROBOT.md, Table 1 of a used
/// robot), the size at which its closed loop went wrong.
fn config() -> ReproduceConfig {
    ReproduceConfig {
        samples: 2_000,
        gmr_components: vec![5],
        knn_ks: vec![2],
        elm_hidden: vec![90],
        elm_sweep_repeats: 1,
        elm_repeats: 1,
        tracking: TrackingConfig {
            laps: 1,
            ..TrackingConfig::default()
        },
        ..ReproduceConfig::quick(1)
    }
}

#[test]
fn the_closed_loop_is_no_worse_than_the_open_loop_on_a_worn_robot() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let mut saved = RobotState::new(&model, 0).saved();
    saved.creep_mm = LEFT_WORN_MM;
    let start = StartState {
        path: "left-worn.json".into(),
        saved,
    };
    let silent = tendon_ik::workflow::Silent;
    for (robot, start) in [("worn", Some(&start)), ("new", None)] {
        let r = reproduce_from(&model, start, &config(), &silent).unwrap();
        for m in &r.table.methods {
            // Half a millimetre: the loop may trade a little noise for bias,
            // never centimetres.
            assert!(
                m.closed_loop_rmse_mm <= m.tracking_rmse_mm + 0.5
                    && m.closed_loop_rmse_true_mm <= m.tracking_rmse_true_mm + 0.5,
                "{robot} robot, {}: closed loop {:.3} / {:.3} mm (measured / true) against open loop {:.3} / {:.3} mm",
                m.name,
                m.closed_loop_rmse_mm,
                m.closed_loop_rmse_true_mm,
                m.tracking_rmse_mm,
                m.tracking_rmse_true_mm
            );
        }
    }
}
