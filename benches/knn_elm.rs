//! KNN, LWR and ELM speed on paper-sized data (18,000 training rows, 3 -> 2, inputs
//! and outputs in [-1, 1]) and ELM/KNN scaling up to 1,000,000 rows.
//!
//! `cargo bench --bench knn_elm` (add `-- scaling` for the 1k..1M rows part).
//! The counting allocator reports bytes allocated per call on the calling
//! thread: zero for the single-query benches. The ELM fit runs on rayon's
//! workers, which it does not see; measure the 1M-row fit's peak with
//! `/usr/bin/time -v target/release/deps/knn_elm-* scaling::elm_fit_45`;
//! `examples/scaling.rs` measures it in-process for BENCHMARKS.md.

use divan::{AllocProfiler, Bencher, black_box};
use tendon_ik::learn::elm::{ElmParams, RidgeCriterion};
use tendon_ik::learn::knn::KnnParams;
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

mod common;
use common::data;

#[global_allocator]
static ALLOC: AllocProfiler = AllocProfiler::system();

fn main() {
    // The pool the `tendon-ik` binary builds (pinned workers, see
    // `learn::threads`), so the parallel fits run as they do there.
    tendon_ik::learn::threads::start_worker_threads();
    divan::main();
}

/// One `predict_into` per iteration, cycling through the rows of `q` (the
/// control loop's call pattern).
fn single_queries(bencher: Bencher, model: &impl Regressor, q: &RowMatrix) {
    let mut out = [0.0; 2];
    let mut i = 0;
    bencher.bench_local(|| {
        i = (i + 1) % q.n_rows();
        model.predict_into(black_box(q.row(i)), &mut out);
        black_box(out);
    });
}

const N_TRAIN: usize = 18_000;
const N_BATCH: usize = 2_000;

mod knn {
    use super::*;

    #[divan::bench]
    fn build_18k(bencher: Bencher) {
        let (x, y) = data(N_TRAIN, 1);
        bencher.bench(|| {
            KnnParams::new(2)
                .check()
                .unwrap()
                .fit(black_box(&x), black_box(&y))
                .unwrap()
        });
    }

    #[divan::bench(args = [1, 2, 5])]
    fn query_one(bencher: Bencher, k: usize) {
        let (x, y) = data(N_TRAIN, 1);
        let (q, _) = data(N_BATCH, 2);
        single_queries(
            bencher,
            &KnnParams::new(k).check().unwrap().fit(&x, &y).unwrap(),
            &q,
        );
    }

    /// The neighbour search alone (`NeighbourIndex::k_nearest_into`), the
    /// layer under KNN's and LWR's queries, at the tree's leaf sizes: k = 4
    /// (the hysteresis study's KNN) and k = 24 (LWR).
    #[divan::bench(args = [8, 16, 32, 64])]
    fn search_k4_leaf(bencher: Bencher, leaf: usize) {
        search(bencher, leaf, 4);
    }

    #[divan::bench(args = [8, 16, 32, 64])]
    fn search_k24_leaf(bencher: Bencher, leaf: usize) {
        search(bencher, leaf, 24);
    }

    fn search(bencher: Bencher, leaf: usize, k: usize) {
        use tendon_ik::learn::index::{Neighbour, NeighbourIndex};
        let (x, _) = data(N_TRAIN, 1);
        let (q, _) = data(N_BATCH, 2);
        let index = NeighbourIndex::with_leaf_size(x, leaf).unwrap();
        let mut nb = [Neighbour::EMPTY; 24];
        let mut i = 0;
        bencher.bench_local(|| {
            i = (i + 1) % q.n_rows();
            index.k_nearest_into(black_box(q.row(i)), &mut nb[..k]);
            black_box(&nb);
        });
    }

    #[divan::bench]
    fn batch_2000_k2(bencher: Bencher) {
        let (x, y) = data(N_TRAIN, 1);
        let (q, _) = data(N_BATCH, 2);
        let model = KnnParams::new(2).check().unwrap().fit(&x, &y).unwrap();
        bencher.bench(|| model.predict_batch(black_box(&q)));
    }
}

/// Locally weighted regression, single queries at the sizes of issue 19:
/// k = 24 neighbours, 3 inputs to 3 outputs (the two commands and their sum
/// as a third), tricube weights, local linear.
mod lwr {
    use super::*;
    use tendon_ik::learn::lwr::LwrParams;

    #[divan::bench]
    fn query_one_k24_3to3(bencher: Bencher) {
        let (x, y2) = data(N_TRAIN, 1);
        let mut y = RowMatrix::zeros(N_TRAIN, 3);
        for (r, s) in y.rows_mut().zip(y2.rows()) {
            r.copy_from_slice(&[s[0], s[1], s[0] + s[1]]);
        }
        let model = LwrParams::new(24).check().unwrap().fit(&x, &y).unwrap();
        let (q, _) = data(N_BATCH, 2);
        let mut out = [0.0; 3];
        let mut i = 0;
        bencher.bench_local(|| {
            i = (i + 1) % q.n_rows();
            model.predict_into(black_box(q.row(i)), &mut out);
            black_box(out);
        });
    }
}

mod elm {
    use super::*;

    #[divan::bench]
    fn fit_18k_45_hidden(bencher: Bencher) {
        let (x, y) = data(N_TRAIN, 1);
        let params = ElmParams::new(45).check().unwrap();
        bencher.bench(|| params.fit(black_box(&x), black_box(&y)).unwrap());
    }

    #[divan::bench]
    fn fit_18k_45_hidden_ridge(bencher: Bencher) {
        let (x, y) = data(N_TRAIN, 1);
        let params = ElmParams::new(45).ridge(1e-3).check().unwrap();
        bencher.bench(|| params.fit(black_box(&x), black_box(&y)).unwrap());
    }

    /// Issue 19's target: 1600 hidden on 27,000 rows, the top of the
    /// default search, with the ridge the search gives it (normal
    /// equations and Cholesky) ...
    #[divan::bench(sample_count = 3, sample_size = 1)]
    fn fit_27k_1600_hidden_ridge(bencher: Bencher) {
        let (x, y) = data(27_000, 1);
        let params = ElmParams::new(1600).ridge(1e-6).check().unwrap();
        bencher.bench(|| params.fit(black_box(&x), black_box(&y)).unwrap());
    }

    /// ... and without a ridge, where 1600 sigmoids of 3 inputs make H too
    /// ill-conditioned for the normal equations and the fit solves by QR.
    #[divan::bench(sample_count = 3, sample_size = 1)]
    fn fit_27k_1600_hidden_least_squares(bencher: Bencher) {
        let (x, y) = data(27_000, 1);
        let params = ElmParams::new(1600).check().unwrap();
        bencher.bench(|| params.fit(black_box(&x), black_box(&y)).unwrap());
    }

    /// The ridge chosen by GCV for the same layer: one Gram pass and one
    /// eigendecomposition serve every penalty of the grid.
    #[divan::bench(sample_count = 3, sample_size = 1)]
    fn ridge_path_27k_1600_hidden_gcv(bencher: Bencher) {
        let (x, y) = data(27_000, 1);
        let params = ElmParams::new(1600).check().unwrap();
        bencher.bench(|| {
            params
                .ridge_path(black_box(&x), black_box(&y), RidgeCriterion::Gcv)
                .unwrap()
        });
    }

    #[divan::bench]
    fn query_one(bencher: Bencher) {
        let (x, y) = data(N_TRAIN, 1);
        let (q, _) = data(N_BATCH, 2);
        let model = ElmParams::new(45).check().unwrap().fit(&x, &y).unwrap();
        single_queries(bencher, &model, &q);
    }

    #[divan::bench]
    fn batch_2000(bencher: Bencher) {
        let (x, y) = data(N_TRAIN, 1);
        let (q, _) = data(N_BATCH, 2);
        let model = ElmParams::new(45).check().unwrap().fit(&x, &y).unwrap();
        bencher.bench(|| model.predict_batch(black_box(&q)));
    }
}

mod scaling {
    use super::*;

    const ROWS: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];

    #[divan::bench(args = ROWS, sample_count = 5, sample_size = 1)]
    fn elm_fit_45(bencher: Bencher, n: usize) {
        let (x, y) = data(n, 3);
        let params = ElmParams::new(45).check().unwrap();
        bencher.bench(|| params.fit(black_box(&x), black_box(&y)).unwrap());
    }

    #[divan::bench(args = ROWS, sample_count = 5, sample_size = 1)]
    fn knn_build(bencher: Bencher, n: usize) {
        let (x, y) = data(n, 3);
        bencher.bench(|| {
            KnnParams::new(2)
                .check()
                .unwrap()
                .fit(black_box(&x), black_box(&y))
                .unwrap()
        });
    }

    #[divan::bench(args = ROWS)]
    fn knn_query_one_k2(bencher: Bencher, n: usize) {
        let (x, y) = data(n, 3);
        let (q, _) = data(N_BATCH, 4);
        let model = KnnParams::new(2).check().unwrap().fit(&x, &y).unwrap();
        let mut out = [0.0; 2];
        let mut i = 0;
        bencher.bench_local(|| {
            i = (i + 1) % N_BATCH;
            model.predict_into(black_box(q.row(i)), &mut out);
            black_box(out);
        });
    }
}

/// Single queries of models with history inputs (issue 18) through
/// `IkModel`, the control loop's path (scaling, the learner, clamping),
/// beside the static model of the same learner on the same rows: fitted on
/// the virtual robot's bidirectional collection, de-noised, with the
/// hysteresis study's history (the tip's motion over ten steps, 6 inputs)
/// and the previous command (5 inputs). Each query is built as the tracking
/// loop builds it (`History::fill_query` on the stack).
/// `cargo bench --bench knn_elm -- history`.
mod history {
    use super::*;
    use std::sync::OnceLock;
    use tendon_ik::dataset::collect::{CollectParams, collect};
    use tendon_ik::dataset::filter::{SavitzkyGolay, denoise};
    use tendon_ik::dataset::protocol::Protocol;
    use tendon_ik::learn::gmr::GmrParams;
    use tendon_ik::learn::lwr::LwrParams;
    use tendon_ik::learn::model::{History, Hyperparameters, IkModel};
    use tendon_ik::robot::{RobotModel, RobotParams};

    const SPECS: [&str; 3] = ["none", "prev-command", "direction,lag=10"];

    /// The tip and command rows, in time order, and their times.
    fn table() -> &'static (Vec<f64>, RowMatrix, RowMatrix) {
        static ROWS: OnceLock<(Vec<f64>, RowMatrix, RowMatrix)> = OnceLock::new();
        ROWS.get_or_init(|| {
            let robot = RobotModel::new(RobotParams::default()).unwrap();
            let mut p = CollectParams {
                protocol: Protocol::Bidirectional {
                    speeds: vec![1.0, 2.0],
                },
                ..CollectParams::default()
            };
            p.samples = p.protocol.default_samples(&p);
            let t = denoise(
                &collect(&robot, &p).unwrap().table,
                &SavitzkyGolay::default(),
            )
            .unwrap();
            (
                t.column("t_s").unwrap(),
                t.select(&["x_mm", "y_mm", "z_mm"]).unwrap(),
                t.select(&["right", "left"]).unwrap(),
            )
        })
    }

    fn model(hyper: Hyperparameters, spec: &str) -> IkModel {
        let (t, x, y) = table();
        let s = |v: &[&str]| v.iter().map(|c| c.to_string()).collect::<Vec<_>>();
        let h = History::parse(spec).unwrap();
        let (xh, yh) = if h.is_none() {
            (x.clone(), y.clone())
        } else {
            let d = h.derive(t, x, y).unwrap();
            (d.widen(x), y.select_rows(&d.rows))
        };
        IkModel::fit_with_history(
            &hyper,
            h,
            &xh,
            &yh,
            &s(&["x_mm", "y_mm", "z_mm"]),
            &s(&["right", "left"]),
        )
        .unwrap()
    }

    /// Rows between one query and the next: a prime stride that lands each
    /// query far from the last, so the tree's nodes and rows it reads are
    /// rarely in cache (the pessimistic case).
    const STRIDE_FAR: usize = 7919;

    /// One query per iteration: a recorded tip with the recorded tip and
    /// command `lag` rows before, `stride` rows after the previous query.
    /// A stride of 1 walks the recorded sweeps in time order, as a control
    /// loop's consecutive targets do.
    fn queries_strided(bencher: Bencher, m: &IkModel, stride: usize) {
        let (_, x, y) = table();
        let h = m.history();
        let mut out = [0.0; 2];
        let mut query = [0.0; 16];
        let mut i = 0;
        bencher.bench_local(|| {
            i = (i + stride) % (x.n_rows() - h.lag);
            let j = i + h.lag;
            let w = h.fill_query(x.row(j), y.row(i), x.row(i), &mut query);
            black_box(m.predict_clamped(black_box(&query[..w]), &mut out)).ok();
            black_box(out);
        });
    }

    fn queries(bencher: Bencher, m: &IkModel) {
        queries_strided(bencher, m, STRIDE_FAR);
    }

    /// Queries built before the clock starts: what a control loop hands
    /// its IK (the target and its own last steps, in its registers and
    /// first-level cache), where [`queries_strided`] also reads each
    /// query's three rows from the 60,000-row table, a few cache misses
    /// of the harness's own before the model is called. The same strided
    /// queries in the same order (a ring of [`BUILT`], more than divan
    /// runs), so the model's caches are as cold as there.
    fn queries_built(bencher: Bencher, m: &IkModel, stride: usize) {
        let (_, x, y) = table();
        let h = m.history();
        let mut query = [0.0; 16];
        let mut ring = Vec::new();
        let mut width = 0;
        let mut i = 0;
        for _ in 0..BUILT {
            i = (i + stride) % (x.n_rows() - h.lag);
            let j = i + h.lag;
            width = h.fill_query(x.row(j), y.row(i), x.row(i), &mut query);
            ring.extend_from_slice(&query[..width]);
        }
        let calls = std::cell::Cell::new(0usize);
        let mut out = [0.0; 2];
        bencher.bench_local(|| {
            let n = calls.get();
            calls.set(n + 1);
            let q = &ring[(n % BUILT) * width..][..width];
            black_box(m.predict_clamped(black_box(q), &mut out)).ok();
            black_box(out);
        });
        // Every timed query is one the model has not just answered.
        assert!(
            calls.get() <= BUILT,
            "{} calls wrapped the ring",
            calls.get()
        );
    }

    /// Queries in [`queries_built`]'s ring: more than divan calls (200
    /// samples of one call each; the assertion checks), few enough that the
    /// ring stays in the first-level cache as a control loop's state does.
    const BUILT: usize = 256;

    /// `knn_k4_query_one` with its queries built before the clock starts
    /// ([`queries_built`]): the model's share of that figure.
    #[divan::bench(args = SPECS, sample_count = 200)]
    fn knn_k4_query_one_built(bencher: Bencher, spec: &str) {
        let m = model(Hyperparameters::Knn(KnnParams::new(4)), spec);
        queries_built(bencher, &m, STRIDE_FAR);
    }

    #[divan::bench(args = SPECS, sample_count = 200)]
    fn knn_k4_query_one(bencher: Bencher, spec: &str) {
        let m = model(Hyperparameters::Knn(KnnParams::new(4)), spec);
        queries(bencher, &m);
    }

    /// The same KNN queries in time order (stride 1): consecutive targets
    /// share most of their tree path, as in a tracking loop.
    #[divan::bench(args = SPECS, sample_count = 200)]
    fn knn_k4_query_in_time_order(bencher: Bencher, spec: &str) {
        let m = model(Hyperparameters::Knn(KnnParams::new(4)), spec);
        queries_strided(bencher, &m, 1);
    }

    /// The neighbour search alone on the same rows (the static model's
    /// inputs, unscaled), k = 4 and k = 24: what the KNN and LWR queries
    /// above spend in the tree.
    #[divan::bench(args = [4, 24], sample_count = 200)]
    fn search_only(bencher: Bencher, k: usize) {
        use tendon_ik::learn::index::{Neighbour, NeighbourIndex};
        let (_, x, _) = table();
        let index = NeighbourIndex::new(x.clone()).unwrap();
        let mut nb = [Neighbour::EMPTY; 24];
        let mut i = 0;
        bencher.bench_local(|| {
            i = (i + 7919) % x.n_rows();
            index.k_nearest_into(black_box(x.row(i)), &mut nb[..k]);
            black_box(&nb);
        });
    }

    /// The neighbour search alone under `knn_k4_query_one`: the same
    /// strided queries, scaled as the model scales them, k = 4, in the
    /// model's own index (so in the same state of the caches: the fit's
    /// novelty calibration searches that same index, every training row,
    /// last). The rest of that query's time is the model's layers around
    /// the search (the checks, the weighted mean of the neighbours'
    /// outputs, clamping).
    #[divan::bench(args = SPECS, sample_count = 200)]
    fn knn_k4_search_only(bencher: Bencher, spec: &str) {
        use tendon_ik::learn::index::Neighbour;
        use tendon_ik::learn::model::Fitted;
        let m = model(Hyperparameters::Knn(KnnParams::new(4)), spec);
        let Fitted::Knn(knn) = m.fitted() else {
            unreachable!("a KNN model")
        };
        let index = knn.index();
        let (_, x, y) = table();
        let h = m.history();
        let mut nb = [Neighbour::EMPTY; 4];
        let (mut query, mut scaled) = ([0.0; 16], [0.0; 16]);
        let mut i = 0;
        bencher.bench_local(|| {
            i = (i + STRIDE_FAR) % (x.n_rows() - h.lag);
            let j = i + h.lag;
            let w = h.fill_query(x.row(j), y.row(i), x.row(i), &mut query);
            m.input_scaler()
                .transform_into(black_box(&query[..w]), &mut scaled[..w]);
            index.k_nearest_into(&scaled[..w], &mut nb);
            black_box(&nb);
        });
    }

    #[divan::bench(args = SPECS, sample_count = 200)]
    fn lwr_k24_query_one(bencher: Bencher, spec: &str) {
        let m = model(Hyperparameters::Lwr(LwrParams::new(24)), spec);
        queries(bencher, &m);
    }

    #[divan::bench(args = SPECS, sample_count = 200)]
    fn elm_100_query_one(bencher: Bencher, spec: &str) {
        let m = model(Hyperparameters::Elm(ElmParams::new(100).seed(1)), spec);
        queries(bencher, &m);
    }

    #[divan::bench(args = SPECS, sample_count = 200)]
    fn gmr_12_query_one(bencher: Bencher, spec: &str) {
        let m = model(Hyperparameters::Gmr(GmrParams::new(12).seed(1)), spec);
        queries(bencher, &m);
    }
}
