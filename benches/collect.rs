//! The paper's 20,000-sample collection on the default robot (issue 2: under 2 s
//! in release; issue 17: still under 2 s on 2 cores with every effect, the
//! settling waits and the gravity fixed point), and one simulator step.

use tendon_ik::dataset::collect::{CollectParams, collect};
use tendon_ik::robot::{RobotModel, RobotParams, RobotState, ServoCommand, step};

fn main() {
    divan::main();
}

/// Every effect on (the default robot), settling after each jump.
#[divan::bench(sample_count = 5)]
fn collect_20000_samples() -> usize {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let out = collect(&model, &CollectParams::default()).unwrap();
    divan::black_box(out.table.n_rows())
}

#[divan::bench]
fn one_step(bencher: divan::Bencher) {
    let model = RobotModel::new(RobotParams::default()).unwrap();
    let mut state = RobotState::new(&model, 0);
    let mut k = 0u32;
    bencher.bench_local(|| {
        k = k.wrapping_add(1);
        let a = f64::from(k) * 0.02;
        let cmd = ServoCommand {
            right_deg: 40.0 * a.cos(),
            left_deg: 40.0 * a.sin(),
            insertion_mm: 20.0,
        };
        divan::black_box(step(&model, &mut state, cmd, 0.0325).unwrap())
    });
}
