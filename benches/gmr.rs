//! EM fit, BIC sweep and GMR query speed on paper-sized data: 18,000 rows of
//! a smooth noisy 3 -> 2 tendon-like map (5-D joint rows), K = 9.
//!
//! `cargo bench --bench gmr`

use std::hint::black_box;
use std::sync::LazyLock;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tendon_ik::learn::Regressor;
use tendon_ik::learn::gmr::{GmmParams, Gmr, sweep_components};
use tendon_ik::matrix::RowMatrix;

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

static JOINT: LazyLock<RowMatrix> = LazyLock::new(|| toy_tendon(N_ROWS, 1));
static QUERIES: LazyLock<RowMatrix> =
    LazyLock::new(|| toy_tendon(N_QUERIES, 2).select_cols(&[0, 1, 2]));
static PARAMS: LazyLock<GmmParams> = LazyLock::new(|| GmmParams::new(K).seed(3).n_restarts(1));
static MODEL: LazyLock<Gmr> = LazyLock::new(|| {
    let gmm = PARAMS.fit(&JOINT).expect("fit");
    Gmr::from_gmm(gmm, 3).expect("3 inputs")
});

fn main() {
    let gmm = MODEL.gmm();
    eprintln!(
        "EM K={K} on {N_ROWS}x5: {} iterations, converged {}, mean log-likelihood {:.4}",
        gmm.n_iter(),
        gmm.converged(),
        gmm.mean_log_likelihood(&JOINT).expect("score")
    );
    divan::main();
}

/// One EM fit, one restart (k-means++ init included).
#[divan::bench(sample_count = 10)]
fn em_fit_k9_single_restart() -> Gmr {
    Gmr::from_gmm(PARAMS.fit(&JOINT).expect("fit"), 3).expect("3 inputs")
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
