//! How fit and single-query time grow with the training rows, for every learner,
//! and the ELM's peak memory on 1,000,000 rows.
//!
//! The rows are real protocol data: one collection of `max_rows + test_rows`
//! samples on the virtual TSM (the paper's protocol, finer in time), shuffled
//! from the seed; each size trains on the first `n` rows of the shuffled pool,
//! and every size is queried with the same held-out rows. All columns are
//! normalised to [-1, 1] by the pool's min and max.
//!
//! ```text
//! cargo run --release --example scaling -- --out scaling.json --svg docs/figures/scaling.svg
//! ```

#[path = "bench_util/mod.rs"]
mod bench_util;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Parser;
use serde::Serialize;
use serde_json::json;
use tendon_ik::dataset::collect::{CollectParams, collect};
use tendon_ik::dataset::scaling::MinMaxScaler;
use tendon_ik::dataset::split::train_test_split;
use tendon_ik::learn::elm::ElmParams;
use tendon_ik::learn::gmr::GmrParams;
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;
use tendon_ik::report::svg::{Axes, Axis, Series, SeriesStyle, grid_svg};
use tendon_ik::robot::{RobotModel, RobotParams};

use bench_util::{median, rmse_per_output, single_query_s, time_runs};

#[derive(Parser)]
#[command(about = "Fit and query time against training rows, and the ELM's peak memory")]
struct Cli {
    /// Training-set sizes, ascending.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1000,3000,10000,30000,100000,300000,1000000"
    )]
    sizes: Vec<usize>,
    /// GMM (K = 9) fits only up to this many rows.
    #[arg(long, default_value_t = 1_000_000)]
    gmm_max_rows: usize,
    #[arg(long, default_value_t = 2_000)]
    test_rows: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Fits per size up to 100,000 rows; larger sizes are fitted once.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Passes over the held-out queries for the single-query latency.
    #[arg(long, default_value_t = 30)]
    query_passes: usize,
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    svg: PathBuf,
}

#[derive(Serialize)]
struct Point {
    rows: usize,
    fit_s: f64,
    fit_runs_s: Vec<f64>,
    single_query_s: f64,
    test_rmse_mean: f64,
    /// EM iterations of each fit (GMM only).
    em_iterations: Vec<usize>,
}

#[derive(Serialize)]
struct Curve {
    learner: &'static str,
    hyperparameters: &'static str,
    points: Vec<Point>,
    fit_exponent: f64,
    fit_exponent_from_10k: Option<f64>,
    query_exponent: f64,
}

/// Least-squares slope of `ln y` against `ln x`.
fn loglog_slope(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// (VmRSS, VmHWM) of this process, MiB, from /proc/self/status.
fn rss_mib() -> Result<(f64, f64)> {
    let status =
        std::fs::read_to_string("/proc/self/status").context("reading /proc/self/status")?;
    let field = |name: &str| -> Result<f64> {
        let line = status
            .lines()
            .find(|l| l.starts_with(name))
            .with_context(|| format!("no {name} in /proc/self/status"))?;
        let kib: f64 = line
            .split_whitespace()
            .nth(1)
            .context("malformed status line")?
            .parse()?;
        Ok(kib / 1024.0)
    };
    Ok((field("VmRSS:")?, field("VmHWM:")?))
}

/// Fits `learner` on the first `n` pool rows and times it.
fn measure<L: Learner>(
    learner: impl Fn(usize) -> L,
    iterations: impl Fn(&L::Model) -> usize,
    data: (&RowMatrix, &RowMatrix, &RowMatrix, &RowMatrix),
    n: usize,
    repeats: usize,
    query_passes: usize,
) -> Result<Point> {
    let (pool_in, pool_out, test_in, test_out) = data;
    let idx: Vec<usize> = (0..n).collect();
    let (tr_in, tr_out) = (pool_in.select_rows(&idx), pool_out.select_rows(&idx));
    let mut models = Vec::new();
    let (fit_runs_s, _) = time_runs(repeats, |r| {
        if let Ok(m) = learner(r).fit(&tr_in, &tr_out) {
            models.push(m);
        }
    });
    if models.len() != fit_runs_s.len() {
        bail!("a fit on {n} rows failed");
    }
    let rmse = rmse_per_output(&models[0].predict_batch(test_in), test_out);
    Ok(Point {
        rows: n,
        fit_s: median(&fit_runs_s),
        fit_runs_s,
        single_query_s: single_query_s(&models[0], test_in, query_passes),
        test_rmse_mean: rmse.iter().sum::<f64>() / rmse.len() as f64,
        em_iterations: models.iter().map(&iterations).collect(),
    })
}

fn curve(learner: &'static str, hyperparameters: &'static str, points: Vec<Point>) -> Curve {
    let fit: Vec<(f64, f64)> = points.iter().map(|p| (p.rows as f64, p.fit_s)).collect();
    let big: Vec<(f64, f64)> = fit.iter().copied().filter(|p| p.0 >= 1e4).collect();
    let query: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.rows as f64, p.single_query_s))
        .collect();
    Curve {
        learner,
        hyperparameters,
        fit_exponent: loglog_slope(&fit),
        fit_exponent_from_10k: (big.len() >= 2).then(|| loglog_slope(&big)),
        query_exponent: loglog_slope(&query),
        points,
    }
}

fn plot(curves: &[Curve], path: &Path) -> Result<()> {
    let series = |f: &dyn Fn(&Point) -> f64| -> Vec<Series> {
        curves
            .iter()
            .map(|c| {
                Series::new(
                    c.learner,
                    c.points.iter().map(|p| (p.rows as f64, f(p))).collect(),
                    SeriesStyle::Line,
                )
            })
            .collect()
    };
    let panel = |title: &str, y: &str, f: &dyn Fn(&Point) -> f64| {
        (
            Axes::new(title, Axis::log("training rows"), Axis::log(y)),
            series(f),
        )
    };
    let svg = grid_svg(
        "scaling",
        (1, 2),
        &[
            panel("Fit time", "fit time / s", &|p| p.fit_s),
            panel("Single-query latency", "latency / s", &|p| p.single_query_s),
        ],
    )?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let max_rows = *cli.sizes.iter().max().context("--sizes is empty")?;
    let start = Instant::now();
    let model = RobotModel::new(RobotParams::default())?;
    let collected = collect(
        &model,
        &CollectParams {
            samples: max_rows + cli.test_rows,
            seed: cli.seed,
            ..CollectParams::default()
        },
    )?;
    let collect_s = start.elapsed().as_secs_f64();
    let all = collected
        .table
        .select(&["x_mm", "y_mm", "z_mm", "right", "left"])?;
    drop(collected);
    let split = train_test_split(
        all.n_rows(),
        cli.test_rows as f64 / all.n_rows() as f64,
        cli.seed,
    );
    let scaler = MinMaxScaler::fit(&all)?;
    let pool = scaler.transform(&all.select_rows(&split.train));
    let test = scaler.transform(&all.select_rows(&split.test));
    drop(all);
    let (pool_in, pool_out) = (pool.select_cols(&[0, 1, 2]), pool.select_cols(&[3, 4]));
    let (test_in, test_out) = (test.select_cols(&[0, 1, 2]), test.select_cols(&[3, 4]));
    drop((pool, test));
    eprintln!(
        "collected {} rows in {collect_s:.1} s",
        max_rows + cli.test_rows
    );

    // The ELM's memory on the largest size, measured first, with the peak
    // reset so that it covers the fit alone (on top of the resident data).
    let (_, hwm_collect) = rss_mib()?;
    std::fs::write("/proc/self/clear_refs", "5").context("resetting VmHWM")?;
    let (rss_before, _) = rss_mib()?;
    let fit_start = Instant::now();
    let elm = ElmParams::new(45)
        .seed(0)
        .check()?
        .fit(&pool_in, &pool_out)?;
    let elm_fit_s = fit_start.elapsed().as_secs_f64();
    let (_, hwm_fit) = rss_mib()?;
    drop(elm);
    let memory = json!({
        "rows": pool_in.n_rows(),
        "n_hidden": 45,
        "fit_s": elm_fit_s,
        "rss_before_fit_mib": rss_before,
        "peak_rss_during_fit_mib": hwm_fit,
        "peak_above_resident_data_mib": hwm_fit - rss_before,
        "h_matrix_if_held_mib": (pool_in.n_rows() * 45 * 8) as f64 / (1024.0 * 1024.0),
        "process_peak_before_fit_mib": hwm_collect,
        "limit_mib": 1024.0,
    });
    eprintln!(
        "ELM on {} rows: peak RSS {hwm_fit:.1} MiB ({rss_before:.1} MiB before the fit)",
        pool_in.n_rows()
    );

    let data = (&pool_in, &pool_out, &test_in, &test_out);
    let reps = |n: usize| if n <= 100_000 { cli.repeats } else { 1 };
    let (mut knn, mut gmr, mut elm) = (Vec::new(), Vec::new(), Vec::new());
    for &n in &cli.sizes {
        let p = measure(
            |_| KnnParams::new(2).check().expect("k = 2 is valid"),
            |_| 0,
            data,
            n,
            reps(n),
            cli.query_passes,
        )?;
        eprintln!(
            "knn {n}: fit {:.4} s, query {:.3} us",
            p.fit_s,
            p.single_query_s * 1e6
        );
        knn.push(p);
        let p = measure(
            |r| {
                ElmParams::new(45)
                    .seed(r as u64)
                    .check()
                    .expect("45 neurons, no ridge")
            },
            |_| 0,
            data,
            n,
            reps(n),
            cli.query_passes,
        )?;
        eprintln!(
            "elm {n}: fit {:.4} s, query {:.3} us",
            p.fit_s,
            p.single_query_s * 1e6
        );
        elm.push(p);
        if n <= cli.gmm_max_rows {
            let p = measure(
                |r| {
                    GmrParams::new(9)
                        .n_restarts(1)
                        .seed(r as u64)
                        .check()
                        .expect("valid EM settings")
                },
                |m| m.gmm().n_iter(),
                data,
                n,
                reps(n),
                cli.query_passes,
            )?;
            eprintln!(
                "gmr {n}: fit {:.4} s ({:?} EM iterations), query {:.3} us",
                p.fit_s,
                p.em_iterations,
                p.single_query_s * 1e6
            );
            gmr.push(p);
        }
    }
    let curves = vec![
        curve(
            "KNN (k = 2, distance)",
            "k=2, inverse-distance weights, k-d tree",
            knn,
        ),
        curve(
            "GMR (K = 9, 1 restart)",
            "K=9 full covariances, 1 EM restart, max 100 iterations, tol 1e-3",
            gmr,
        ),
        curve(
            "ELM (45 sigmoid)",
            "45 sigmoid neurons, least squares (refined normal equations, QR fallback)",
            elm,
        ),
    ];
    plot(&curves, &cli.svg)?;
    let report = json!({
        "seed": cli.seed,
        "collected_rows": max_rows + cli.test_rows,
        "collect_s": collect_s,
        "test_rows": cli.test_rows,
        "repeats_up_to_100k": cli.repeats,
        "query_passes": cli.query_passes,
        "rayon_threads": rayon::current_num_threads(),
        "curves": curves,
        "elm_memory": memory,
        "wall_s": start.elapsed().as_secs_f64(),
    });
    std::fs::write(&cli.out, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", cli.out.display()))?;
    Ok(())
}
