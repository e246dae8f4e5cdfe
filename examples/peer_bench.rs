//! The Rust side of the side-by-side benchmark against scikit-learn, gmr and
//! hpelm (peers/bench.py is the other side; peers/run_benchmarks.sh runs both).
//!
//! `split` writes the one train/test split both sides read, normalised to
//! [-1, 1] by the training rows' min and max (scikit-learn's
//! `MinMaxScaler(feature_range=(-1, 1))`); `run` fits and times our learners
//! on those files with the peers' hyperparameters and prints one JSON object.
//!
//! ```text
//! cargo run --release --example peer_bench -- split --data data.csv --train train.csv --test test.csv
//! cargo run --release --example peer_bench -- run --train train.csv --test test.csv --out rust.json
//! ```

#[path = "bench_util/mod.rs"]
mod bench_util;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use serde::Serialize;
use serde_json::json;
use tendon_ik::dataset::Table;
use tendon_ik::dataset::io::{read_csv, write_csv};
use tendon_ik::dataset::scaling::MinMaxScaler;
use tendon_ik::dataset::split::train_test_split;
use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::gmr::{GmmParams, GmrParams, best_by_bic, sweep_components};
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

use bench_util::{median, rmse_per_output, single_query_s, time_runs};

/// Inputs then outputs, as collected.
const COLUMNS: [&str; 5] = ["x_mm", "y_mm", "z_mm", "right", "left"];
const N_INPUTS: usize = 3;

#[derive(Parser)]
#[command(about = "Rust side of the peer benchmark")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Split a collected CSV and normalise it with the training rows' scaler.
    Split {
        #[arg(long)]
        data: PathBuf,
        #[arg(long)]
        train: PathBuf,
        #[arg(long)]
        test: PathBuf,
        #[arg(long, default_value_t = 2_000)]
        test_rows: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Fit, time and score every learner on the split.
    Run {
        #[arg(long)]
        train: PathBuf,
        #[arg(long)]
        test: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Fits per learner (the GMM fits and the BIC sweep use fewer, see below).
        #[arg(long, default_value_t = 15)]
        repeats: usize,
        /// EM fits of K = 9 and full BIC sweeps.
        #[arg(long, default_value_t = 5)]
        em_repeats: usize,
        /// GMM fits (seeds 0..N) whose test RMSE is averaged; the first
        /// `em_repeats` of them are the timed ones. Single EM fits land in
        /// local optima whose test RMSE differs by a third, so a mean over
        /// the few timed fits says more about the seeds than the method.
        #[arg(long, default_value_t = 20)]
        accuracy_seeds: usize,
        /// Passes over the 2,000 test queries for the single-query latency.
        #[arg(long, default_value_t = 50)]
        query_passes: usize,
    },
    /// Only the two ELM fit rows of `run` (default solve and hpelm's
    /// normal equations), on both thread counts, alternating: a check of
    /// the ELM fit times in seconds instead of the whole run's minutes.
    Elm {
        #[arg(long)]
        train: PathBuf,
        #[arg(long, default_value_t = 15)]
        repeats: usize,
        /// Sleep this long before each fit (idle workers fall asleep).
        #[arg(long, default_value_t = 0)]
        gap_ms: u64,
    },
}

#[derive(Serialize)]
struct LearnerResult {
    name: String,
    hyperparameters: serde_json::Value,
    fit_s: f64,
    fit_runs_s: Vec<f64>,
    batch_s: f64,
    single_query_s: f64,
    rmse: Vec<f64>,
    rmse_mean: f64,
    /// EM iterations of each fit (empty for learners without EM).
    em_iterations: Vec<usize>,
    notes: String,
}

fn split(data: &Path, train: &Path, test: &Path, test_rows: usize, seed: u64) -> Result<()> {
    let table = read_csv(data)?;
    let m = table.select(&COLUMNS)?;
    if test_rows == 0 || test_rows >= m.n_rows() {
        bail!(
            "--test-rows {test_rows}: must be between 1 and the {} rows of {} minus one",
            m.n_rows(),
            data.display()
        );
    }
    let s = train_test_split(m.n_rows(), test_rows as f64 / m.n_rows() as f64, seed);
    let (tr, te) = (m.select_rows(&s.train), m.select_rows(&s.test));
    let scaler = MinMaxScaler::fit(&tr)?;
    let cols: Vec<String> = COLUMNS.iter().map(|c| c.to_string()).collect();
    write_csv(
        train,
        &Table::new(cols.clone(), scaler.transform(&tr), "train"),
    )?;
    write_csv(test, &Table::new(cols, scaler.transform(&te), "test"))?;
    eprintln!(
        "split {}: {} train, {} test rows (seed {seed})",
        data.display(),
        tr.n_rows(),
        te.n_rows()
    );
    Ok(())
}

fn load(path: &Path) -> Result<(RowMatrix, RowMatrix)> {
    let t = read_csv(path)?;
    let m = t.select(&COLUMNS)?;
    Ok((
        m.select_cols(&[0, 1, 2]),
        m.select_cols(&(N_INPUTS..COLUMNS.len()).collect::<Vec<_>>()),
    ))
}

/// Times the batch and single-query paths and scores `models` (one per fit).
#[allow(clippy::too_many_arguments)]
fn summarise<M: Regressor>(
    name: &str,
    hyperparameters: serde_json::Value,
    fit_runs_s: Vec<f64>,
    models: &[M],
    test_in: &RowMatrix,
    test_out: &RowMatrix,
    batch_repeats: usize,
    query_passes: usize,
    em_iterations: Vec<usize>,
    notes: &str,
) -> LearnerResult {
    let first = &models[0];
    let (batch_runs, _) = time_runs(batch_repeats, |_| first.predict_batch(test_in));
    // The mean RMSE over the fitted models: the seeds differ per fit, as on the peers' side.
    let per_model: Vec<Vec<f64>> = models
        .iter()
        .map(|m| rmse_per_output(&m.predict_batch(test_in), test_out))
        .collect();
    let rmse: Vec<f64> = (0..test_out.n_cols())
        .map(|j| per_model.iter().map(|r| r[j]).sum::<f64>() / per_model.len() as f64)
        .collect();
    let rmse_mean = rmse.iter().sum::<f64>() / rmse.len() as f64;
    let result = LearnerResult {
        name: name.to_string(),
        hyperparameters,
        fit_s: median(&fit_runs_s),
        fit_runs_s,
        batch_s: median(&batch_runs),
        single_query_s: single_query_s(first, test_in, query_passes),
        rmse,
        rmse_mean,
        em_iterations,
        notes: notes.to_string(),
    };
    eprintln!(
        "{name}: fit {:.4} s, batch {:.5} s, single {:.3} us, rmse {:.5}",
        result.fit_s,
        result.batch_s,
        result.single_query_s * 1e6,
        result.rmse_mean
    );
    result
}

fn run(
    train: &Path,
    test: &Path,
    out: &Path,
    repeats: usize,
    em_repeats: usize,
    accuracy_seeds: usize,
    query_passes: usize,
) -> Result<()> {
    let (train_in, train_out) = load(train)?;
    let (test_in, test_out) = load(test)?;
    let mut learners = Vec::new();

    // The millisecond fits (KNN, ELM) get one untimed fit first, as bench.py
    // gives its peers: the first fits of a series ran up to 2x slower.
    let knn_params = KnnParams::new(2).check()?;
    knn_params.fit(&train_in, &train_out)?;
    let (fit_runs, _) = time_runs(repeats, |_| knn_params.fit(&train_in, &train_out));
    let knn = knn_params.fit(&train_in, &train_out)?;
    learners.push(summarise(
        "knn",
        json!({"k": 2, "weights": "distance", "index": "k-d tree"}),
        fit_runs,
        &[knn],
        &test_in,
        &test_out,
        repeats,
        query_passes,
        Vec::new(),
        "deterministic",
    ));

    for restarts in [1, 3] {
        let mut models = Vec::new();
        let mut n_iter = Vec::new();
        let (fit_runs, _) = time_runs(em_repeats, |r| {
            let m = GmrParams::new(9)
                .seed(r as u64)
                .n_restarts(restarts)
                .check()
                .and_then(|p| p.fit(&train_in, &train_out));
            if let Ok(m) = m {
                n_iter.push(m.gmm().n_iter());
                models.push(m);
            }
        });
        if models.len() != fit_runs.len() {
            bail!("a GMM fit with {restarts} restart(s) failed");
        }
        for r in fit_runs.len()..accuracy_seeds {
            let m = GmrParams::new(9)
                .seed(r as u64)
                .n_restarts(restarts)
                .check()?
                .fit(&train_in, &train_out)?;
            n_iter.push(m.gmm().n_iter());
            models.push(m);
        }
        let n_scored = models.len();
        let defaults = GmmParams::new(9).check()?;
        learners.push(summarise(
            &format!("gmr_restarts{restarts}"),
            json!({"n_components": 9, "covariance": "full", "n_restarts": restarts,
                   "max_iter": defaults.max_iter(), "tol": defaults.tol(),
                   "reg_covar": defaults.reg_covar(), "init": "k-means (k-means++ seeding)"}),
            fit_runs,
            &models,
            &test_in,
            &test_out,
            repeats,
            query_passes,
            n_iter.clone(),
            &format!(
                "EM iterations per fit: {n_iter:?}; seeds 0..{n_scored} scored, 0..{em_repeats} timed"
            ),
        ));
    }

    let mut elms = Vec::new();
    ElmParams::new(45).check()?.fit(&train_in, &train_out)?;
    let elm_seeded = |r: usize| ElmParams::new(45).seed(r as u64).check();
    let (fit_runs, _) = time_runs(repeats, |r| {
        if let Ok(m) = elm_seeded(r).and_then(|p| p.fit(&train_in, &train_out)) {
            elms.push(m);
        }
    });
    if elms.len() != fit_runs.len() {
        bail!("an ELM fit failed");
    }
    learners.push(summarise(
        "elm",
        json!({"n_hidden": 45, "activation": "sigmoid", "ridge": 0.0,
               "solve": "Cholesky of H'H, refined with residuals from H until the estimated error is below 1e-9 of beta (QR if ill-conditioned)"}),
        fit_runs,
        &elms,
        &test_in,
        &test_out,
        repeats,
        query_passes,
        Vec::new(),
        &format!(
            "RMSE is the mean over seeds 0..{repeats}; the fit does not build the novelty \
             k-d tree (built on first use; IkModel builds it when it trains, at the cost of \
             the KNN fit row)"
        ),
    ));

    // hpelm's own algorithm for comparison: one pass of normal equations with
    // its Tikhonov term 50 eps on the diagonal, no refinement.
    let hpelm_norm = 50.0 * f64::EPSILON;
    let mut ne = Vec::new();
    ElmParams::new(45)
        .ridge(hpelm_norm)
        .check()?
        .fit(&train_in, &train_out)?;
    let ne_seeded = |r: usize| ElmParams::new(45).ridge(hpelm_norm).seed(r as u64).check();
    let (fit_runs, _) = time_runs(repeats, |r| {
        if let Ok(m) = ne_seeded(r).and_then(|p| p.fit(&train_in, &train_out)) {
            ne.push(m);
        }
    });
    if ne.len() != fit_runs.len() {
        bail!("an ELM normal-equations fit failed");
    }
    learners.push(summarise(
        "elm_normal_equations",
        json!({"n_hidden": 45, "activation": "sigmoid", "ridge": hpelm_norm,
               "solve": "Cholesky of H'H + ridge I, one pass (hpelm's method)"}),
        fit_runs,
        &ne,
        &test_in,
        &test_out,
        repeats,
        query_passes,
        Vec::new(),
        &format!("seeds 0..{repeats}"),
    ));

    let joint = hstack(&train_in, &train_out);
    let base = GmmParams::new(1).n_restarts(1).seed(0);
    let (sweep_runs, scores) = time_runs(em_repeats, |_| sweep_components(&joint, 1..=15, &base));
    let scores = scores.context("BIC sweep")?;
    let best = best_by_bic(&scores).context("empty sweep")?;
    eprintln!(
        "bic sweep 1..=15: {:.3} s, best k {}",
        median(&sweep_runs),
        best.k
    );

    let report = json!({
        "side": "rust",
        "crate_version": env!("CARGO_PKG_VERSION"),
        "rayon_threads": rayon::current_num_threads(),
        "train_rows": train_in.n_rows(),
        "test_rows": test_in.n_rows(),
        "repeats": {"fit": repeats, "em_fit": em_repeats, "accuracy_seeds": accuracy_seeds,
                    "query_passes": query_passes},
        "learners": learners,
        "bic_sweep": {
            "ks": "1..=15",
            "n_restarts": 1,
            "time_s": median(&sweep_runs),
            "runs_s": sweep_runs,
            "bic": scores.iter().map(|s| s.bic).collect::<Vec<_>>(),
            "n_iter": scores.iter().map(|s| s.n_iter).collect::<Vec<_>>(),
            "best_k": best.k,
        },
    });
    std::fs::write(out, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", out.display()))?;
    Ok(())
}

/// The ELM rows of [`run`] alone, with the same hyperparameters, seeds and
/// untimed first fits, each on rayon's global pool and on a pool of one
/// thread; the four series alternate fit by fit, so a slow phase of a
/// shared machine falls on all of them. With `gap_ms` the process sleeps
/// that long before each fit, long enough for idle workers to go to sleep,
/// so the difference to a run without it is what waking them costs.
fn elm_only(train: &Path, repeats: usize, gap_ms: u64) -> Result<()> {
    let (train_in, train_out) = load(train)?;
    let hpelm_norm = 50.0 * f64::EPSILON;
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let solves = [("elm", 0.0), ("elm_normal_equations", hpelm_norm)];
    let fit = |ridge: f64, r: usize| {
        ElmParams::new(45)
            .ridge(ridge)
            .seed(r as u64)
            .check()
            .and_then(|p| p.fit(&train_in, &train_out))
    };
    for (_, ridge) in solves {
        fit(ridge, 0)?;
        one.install(|| fit(ridge, 0))?;
    }
    let mut runs = vec![Vec::new(); 2 * solves.len()];
    for r in 0..repeats.max(1) {
        for (i, (_, ridge)) in solves.iter().enumerate() {
            for (t, runs) in runs[2 * i..2 * i + 2].iter_mut().enumerate() {
                std::thread::sleep(std::time::Duration::from_millis(gap_ms));
                let (times, m) = if t == 0 {
                    time_runs(1, |_| fit(*ridge, r))
                } else {
                    one.install(|| time_runs(1, |_| fit(*ridge, r)))
                };
                m?;
                runs.extend(times);
            }
        }
    }
    for (i, (name, _)) in solves.iter().enumerate() {
        for (t, threads) in [rayon::current_num_threads(), 1].iter().enumerate() {
            let v = &runs[2 * i + t];
            let min = v.iter().copied().fold(f64::INFINITY, f64::min);
            println!(
                "{name:22} {threads} thread(s): fit median {:.3} ms, fastest {:.3} ms ({} fits, {gap_ms} ms before each)",
                median(v) * 1e3,
                min * 1e3,
                v.len()
            );
        }
    }
    Ok(())
}

/// `[a | b]` row by row.
fn hstack(a: &RowMatrix, b: &RowMatrix) -> RowMatrix {
    let d = a.n_cols() + b.n_cols();
    let mut data = Vec::with_capacity(a.n_rows() * d);
    for (x, y) in a.rows().zip(b.rows()) {
        data.extend_from_slice(x);
        data.extend_from_slice(y);
    }
    RowMatrix::from_vec(a.n_rows(), d, data).expect("row counts match")
}

fn main() -> Result<()> {
    // The pool the `tendon-ik` binary builds (pinned workers, see
    // `learn::threads`), so the fits here run as they do there.
    tendon_ik::learn::threads::start_worker_threads();
    match Cli::parse().command {
        Command::Split {
            data,
            train,
            test,
            test_rows,
            seed,
        } => split(&data, &train, &test, test_rows, seed),
        Command::Run {
            train,
            test,
            out,
            repeats,
            em_repeats,
            accuracy_seeds,
            query_passes,
        } => run(
            &train,
            &test,
            &out,
            repeats,
            em_repeats,
            accuracy_seeds,
            query_passes,
        ),
        Command::Elm {
            train,
            repeats,
            gap_ms,
        } => elm_only(&train, repeats, gap_ms),
    }
}
