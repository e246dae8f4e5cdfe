//! EM fit, BIC sweep and GMR query speed on paper-sized data, K = 9: 18,000
//! rows of the simulated robot's collected data (20,000 samples, seed 1,
//! Savitzky-Golay denoised, columns x_mm, y_mm, z_mm, right, left scaled to
//! [-1, 1]), and for the EM fit also 18,000 rows of a smooth toy map.
//!
//! `cargo bench --bench gmr`

use std::hint::black_box;
use std::sync::LazyLock;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_ik::dataset::collect::{CollectParams, collect};
use tendon_ik::dataset::filter::{SavitzkyGolay, denoise};
use tendon_ik::dataset::scaling::MinMaxScaler;
use tendon_ik::dataset::split::train_test_split;
use tendon_ik::learn::gmr::{GmmParams, GmmValidParams, Gmr, sweep_components};
use tendon_ik::learn::{ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;
use tendon_ik::robot::{RobotModel, RobotParams};

const N_ROWS: usize = 18_000;
const K: usize = 9;
const N_QUERIES: usize = 2_000;

/// Two commands in [-1, 1] bend a unit tip; rows are `[tip (3), commands (2)]`.
fn toy_tendon(n: usize, seed: u64) -> RowMatrix {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = Vec::with_capacity(n * 5);
    for _ in 0..n {
        let (r, l): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let (a, b) = (0.9 * r, 0.9 * l);
        let noise = |rng: &mut ChaCha8Rng| 0.01 * (rng.random::<f64>() - 0.5);
        data.extend([
            a.cos() * b.cos() + noise(&mut rng),
            a.sin() + 0.1 * b * b + noise(&mut rng),
            b.sin() + 0.1 * a * b + noise(&mut rng),
            r,
            l,
        ]);
    }
    RowMatrix::from_vec(n, 5, data).expect("5 columns")
}

/// The paper's data set: 20,000 denoised robot samples, the 5 joint columns
/// scaled to [-1, 1], split at random into `N_ROWS` rows and the rest.
fn robot_rows() -> (RowMatrix, RowMatrix) {
    let model = RobotModel::new(RobotParams::default()).expect("default robot");
    let params = CollectParams {
        samples: 20_000,
        seed: 1,
        ..Default::default()
    };
    let table = collect(&model, &params).expect("collect").table;
    let table = denoise(&table, &SavitzkyGolay::default()).expect("denoise");
    let joint = table
        .select(&["x_mm", "y_mm", "z_mm", "right", "left"])
        .expect("joint columns");
    let scaled = MinMaxScaler::fit(&joint).expect("scaler").transform(&joint);
    let split = train_test_split(scaled.n_rows(), 0.1, 1);
    (
        scaled.select_rows(&split.train),
        scaled.select_rows(&split.test),
    )
}

static ROBOT: LazyLock<(RowMatrix, RowMatrix)> = LazyLock::new(robot_rows);
static JOINT: LazyLock<RowMatrix> = LazyLock::new(|| ROBOT.0.clone());
static TOY: LazyLock<RowMatrix> = LazyLock::new(|| toy_tendon(N_ROWS, 1));
static QUERIES: LazyLock<RowMatrix> = LazyLock::new(|| {
    let rest = &ROBOT.1;
    let n = N_QUERIES.min(rest.n_rows());
    rest.select_rows(&(0..n).collect::<Vec<_>>())
        .select_cols(&[0, 1, 2])
});
static PARAMS: LazyLock<GmmParams> = LazyLock::new(|| GmmParams::new(K).seed(3).n_restarts(1));
static CHECKED: LazyLock<GmmValidParams> =
    LazyLock::new(|| PARAMS.clone().check().expect("valid EM settings"));
static MODEL: LazyLock<Gmr> = LazyLock::new(|| {
    let gmm = CHECKED.fit(&JOINT).expect("fit");
    Gmr::from_gmm(gmm, 3).expect("3 inputs")
});

fn main() {
    assert_eq!(JOINT.n_rows(), N_ROWS, "robot rows");
    let gmm = MODEL.gmm();
    eprintln!(
        "EM K={K} on {N_ROWS}x5 robot rows: {} iterations, converged {}, mean log-likelihood {:.4}",
        gmm.n_iter(),
        gmm.converged(),
        gmm.mean_log_likelihood(&JOINT).expect("score")
    );
    let toy = CHECKED.fit(&TOY).expect("toy fit");
    eprintln!(
        "EM K={K} on {N_ROWS}x5 toy rows: {} iterations, converged {}",
        toy.n_iter(),
        toy.converged()
    );
    divan::main();
}

/// One EM fit on the robot rows, one restart (k-means++ init included).
#[divan::bench(sample_count = 10)]
fn em_fit_k9_single_restart() -> Gmr {
    Gmr::from_gmm(CHECKED.fit(&JOINT).expect("fit"), 3).expect("3 inputs")
}

/// The same on the toy rows.
#[divan::bench(sample_count = 10)]
fn em_fit_k9_single_restart_toy() -> Gmr {
    Gmr::from_gmm(CHECKED.fit(&TOY).expect("fit"), 3).expect("3 inputs")
}

/// One EM fit forced to run all 100 iterations (`tol = 0`): the worst case of
/// the default `max_iter`, for data that converge slowly.
#[divan::bench(sample_count = 5)]
fn em_fit_k9_100_iterations() -> usize {
    let params = PARAMS
        .clone()
        .tol(0.0)
        .max_iter(100)
        .check()
        .expect("valid");
    params.fit(&JOINT).expect("fit").n_iter()
}

/// One conditional-mean query, 3 -> 2.
#[divan::bench]
fn gmr_query_k9(bencher: divan::Bencher) {
    let model = &*MODEL;
    let q = QUERIES.row(0);
    let mut out = [0.0; 2];
    bencher.bench_local(|| {
        model.predict_into(black_box(q), &mut out);
        black_box(out)
    });
}

/// Conditional mean plus the diagonal of the conditional covariance.
#[divan::bench]
fn gmr_query_with_variance_k9(bencher: divan::Bencher) {
    let model = &*MODEL;
    let q = QUERIES.row(0);
    let mut out = [0.0; 2];
    let mut var = [0.0; 2];
    bencher.bench_local(|| {
        model.predict_into(black_box(q), &mut out);
        model.predict_variance_into(black_box(q), &mut var);
        black_box((out, var))
    });
}

/// 2,000 queries through `predict_batch`.
#[divan::bench(sample_count = 20)]
fn gmr_batch_2000_k9() -> RowMatrix {
    MODEL.predict_batch(&QUERIES)
}

/// BIC sweep over 1..=15 components, one restart each.
#[divan::bench(sample_count = 3)]
fn bic_sweep_1_to_15() -> usize {
    sweep_components(&JOINT, 1..=15, &PARAMS)
        .expect("sweep")
        .len()
}
