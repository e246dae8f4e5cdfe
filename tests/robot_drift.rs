//! Drift: a model trained on a new robot tracks worse after long use, because
//! the tendons have crept (docs/ROBOT.md, "Drift", gives the measured figure
//! for two hours of the default robot). The use here is two hours' worth of
//! creep and wear at the default rates, run in ten minutes of simulated
//! time at twelve times the rates, so the suite stays fast.

use tendon_ik::control::{Circle, OpenLoop, TrackingConfig, track_on};
use tendon_ik::dataset::collect::{CollectParams, collect_with};
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::{Learner, ParamGuard};
use tendon_ik::robot::{Effects, RobotModel, RobotParams, RobotState, TendonCreepParams};

/// Open-loop RMSE (true tip) of one lap with the model trained at the start,
/// before and after the use; and the creep the use left.
fn drift(effects: Effects) -> (f64, f64, [f64; 4]) {
    let params = RobotParams {
        effects,
        ..RobotParams::default()
    };
    let model = RobotModel::new(params.clone()).unwrap();
    let speedup = 12.0;
    let fast = RobotModel::new(RobotParams {
        tendon_creep: TendonCreepParams {
            creep_mm_per_n_h: speedup * params.tendon_creep.creep_mm_per_n_h,
            wear_mm_per_m: speedup * params.tendon_creep.wear_mm_per_m,
        },
        ..params
    })
    .unwrap();
    let mut state = RobotState::new(&model, 0);
    let data = collect_with(
        &model,
        &CollectParams {
            samples: 4000,
            ..CollectParams::default()
        },
        &mut state,
    )
    .unwrap()
    .table;
    let x = data
        .select(&["x_true_mm", "y_true_mm", "z_true_mm"])
        .unwrap();
    let y = data.select(&["right", "left"]).unwrap();
    let ik = KnnParams::new(2).check().unwrap().fit(&x, &y).unwrap();
    let cfg = TrackingConfig {
        laps: 1,
        ..TrackingConfig::default()
    };
    let circle = Circle::paper();
    let mut fresh = state.clone();
    let before = track_on(&model, &ik, &circle, &cfg, &mut fresh, &mut OpenLoop)
        .unwrap()
        .rmse_true_mm;
    // Ten minutes of the collection protocol at twelve times the creep:
    // two hours of use at the default rates.
    let creep_before = state.creep_mm();
    collect_with(
        &fast,
        &CollectParams {
            samples: 1500,
            seed: 1,
            ..CollectParams::default()
        },
        &mut state,
    )
    .unwrap();
    let creep: [f64; 4] = std::array::from_fn(|i| state.creep_mm()[i] - creep_before[i]);
    let after = track_on(&model, &ik, &circle, &cfg, &mut state, &mut OpenLoop)
        .unwrap()
        .rmse_true_mm;
    (before, after, creep)
}

#[test]
fn after_two_hours_of_use_a_model_trained_at_the_start_tracks_worse() {
    let quiet = Effects {
        tracker_noise: false,
        tracker_distortion: false,
        ..Effects::all()
    };
    let (before, after, creep) = drift(quiet);
    assert!(
        creep.iter().all(|c| *c > 0.1 && *c < 2.0),
        "two hours' creep {creep:?} mm"
    );
    assert!(
        after > before + 0.3,
        "trained at the start: {before} mm, after use {after} mm (creep {creep:?} mm)"
    );
    // The same use without creep leaves the model as good as it was.
    let (b0, a0, c0) = drift(Effects {
        tendon_creep: false,
        ..quiet
    });
    assert_eq!(c0, [0.0; 4]);
    assert!(
        (a0 - b0).abs() < 0.25 * (after - before),
        "{b0} -> {a0} mm without creep"
    );
}
