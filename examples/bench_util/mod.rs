//! Timing helpers shared by the `peer_bench` and `scaling` examples.

use std::hint::black_box;
use std::time::Instant;

use tendon_ik::learn::Regressor;
use tendon_ik::matrix::RowMatrix;

/// The median of `values` (the mean of the middle two for an even count).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `f` `repeats` times and returns each run's wall time, s, and the last result.
pub fn time_runs<T>(repeats: usize, mut f: impl FnMut(usize) -> T) -> (Vec<f64>, T) {
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    for r in 0..repeats.max(1) {
        let start = Instant::now();
        let out = black_box(f(r));
        times.push(start.elapsed().as_secs_f64());
        last = Some(out);
    }
    (times, last.expect("at least one run"))
}

/// Latency of one `predict_into` call, s: each repeat times one pass of single
/// calls over every row of `queries` and divides by the row count (a clock read
/// per call would cost as much as a KNN query); the median over repeats is kept.
/// One untimed pass warms the caches first. Passes go on past `repeats` until
/// [`MIN_QUERY_SPAN_S`] has passed, so that the median spans the slow and fast
/// phases of this shared machine rather than falling inside one of them.
pub fn single_query_s(model: &dyn Regressor, queries: &RowMatrix, repeats: usize) -> f64 {
    let mut out = vec![0.0; model.n_outputs()];
    let pass = |out: &mut [f64]| {
        for q in queries.rows() {
            model.predict_into(black_box(q), out);
            black_box(&mut *out);
        }
    };
    pass(&mut out);
    let mut per_call = Vec::with_capacity(repeats);
    let began = Instant::now();
    while per_call.len() < repeats.max(1) || began.elapsed().as_secs_f64() < MIN_QUERY_SPAN_S {
        let start = Instant::now();
        pass(&mut out);
        per_call.push(start.elapsed().as_secs_f64() / queries.n_rows() as f64);
    }
    median(&per_call)
}

/// The least wall time a single-query measurement spans, s (bench.py uses the same).
pub const MIN_QUERY_SPAN_S: f64 = 0.3;

/// Root-mean-square error of each column of `predicted` against `truth` (same shape).
pub fn rmse_per_output(predicted: &RowMatrix, truth: &RowMatrix) -> Vec<f64> {
    (0..truth.n_cols())
        .map(|j| {
            let sq: f64 = predicted
                .rows()
                .zip(truth.rows())
                .map(|(p, t)| (p[j] - t[j]).powi(2))
                .sum();
            (sq / truth.n_rows() as f64).sqrt()
        })
        .collect()
}
