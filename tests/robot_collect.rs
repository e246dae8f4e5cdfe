//! The collection protocol on the harder robot: no sample mid-jump, the new
//! columns, the constraint tube moved by the protocol.

use tendon_ik::dataset::collect::{COLUMNS, CollectParams, collect};
use tendon_ik::dataset::filter::protocol_segments;
use tendon_ik::robot::{RobotModel, RobotParams};

/// The largest move of the true tip from one row to the next within a sweep,
/// at a sweep's first row (from the row before it) and elsewhere.
fn jumps(settle: bool) -> (f64, f64) {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let t = collect(
        &model,
        &CollectParams {
            // 0.1 s a sample: a few lag time constants per jump.
            samples: 6500,
            settle,
            ..CollectParams::default()
        },
    )
    .unwrap()
    .table;
    let tip: Vec<Vec<f64>> = ["x_true_mm", "y_true_mm", "z_true_mm"]
        .iter()
        .map(|c| t.column(c).unwrap())
        .collect();
    let dist = |i: usize| {
        (0..3)
            .map(|a| (tip[a][i] - tip[a][i - 1]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let (mut second, mut within) = (0.0f64, 0.0f64);
    for seg in protocol_segments(&t).unwrap() {
        // The first row of a sweep follows a jump; its successor shows
        // whether the tip was still moving when the first was taken.
        second = second.max(dist(seg.start + 1));
        for i in seg.start + 2..seg.end {
            within = within.max(dist(i));
        }
    }
    (second, within)
}

#[test]
fn the_protocol_waits_for_the_tip_to_settle_after_each_jump() {
    let (second, within) = jumps(true);
    assert!(
        second < 2.0 * within,
        "settled: first step of a sweep {second} mm, within sweeps {within} mm"
    );
    let (second, within) = jumps(false);
    assert!(
        second > 2.0 * within,
        "without waiting the tip is still moving: {second} mm vs {within} mm"
    );
}

#[test]
fn the_table_holds_encoders_and_tube_and_the_protocol_can_move_the_tube() {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let out = collect(
        &model,
        &CollectParams {
            samples: 2600,
            tube_positions_mm: vec![0.0, 21.0],
            ..CollectParams::default()
        },
    )
    .unwrap();
    let t = &out.table;
    assert_eq!(t.columns, COLUMNS);
    assert_eq!(&t.columns[..10], &COLUMNS[..10]);
    let tube = t.column("tube_mm").unwrap();
    assert_eq!(tube[0], 0.0);
    assert_eq!(tube[tube.len() - 1], 21.0);
    let moved = tube.iter().filter(|v| **v == 21.0).count();
    assert!(
        (1290..=1310).contains(&moved),
        "{moved} rows with the tube moved"
    );
    // The encoders read near the commands, not exactly.
    let (r, e) = (t.column("right").unwrap(), t.column("right_enc").unwrap());
    let rms = (r.iter().zip(&e).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / r.len() as f64).sqrt();
    assert!(rms > 0.05 && rms < 2.0, "encoder vs command {rms} deg");
    assert!(out.settle_steps > 0);
    // A tube position outside the section is refused before any step.
    let err = collect(
        &model,
        &CollectParams {
            samples: 2600,
            tube_positions_mm: vec![0.0, 100.0],
            ..CollectParams::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("constraint_tube.position_mm"), "{err}");
}

/// `--samples 129` was refused without saying 130 is the least.
#[test]
fn too_few_samples_are_refused_stating_the_least() {
    use tendon_ik::dataset::collect::CollectParams;
    let p = CollectParams {
        samples: 129,
        ..CollectParams::default()
    };
    let e = p.check().unwrap_err().to_string();
    assert!(e.contains("`samples` = 129: must be at least 130"), "{e}");
    assert!(
        CollectParams {
            samples: 130,
            ..CollectParams::default()
        }
        .check()
        .is_ok()
    );
}
