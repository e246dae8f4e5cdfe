#!/usr/bin/env python3
"""The Python side of the side-by-side benchmark (examples/peer_bench.rs is the Rust side).

Reads the train/test CSVs written by `peer_bench split` (already normalised to
[-1, 1] by the training rows, as MinMaxScaler(feature_range=(-1, 1)) would),
fits scikit-learn's KNeighborsRegressor and GaussianMixture (+ gmr
conditioning), gmr's own GMM.from_samples and hpelm's ELM with the same
hyperparameters as the Rust side, and writes one JSON object:

    python peers/bench.py --train train.csv --test test.csv --out peers.json
"""

import argparse
import importlib.metadata
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

COLUMNS = ["x_mm", "y_mm", "z_mm", "right", "left"]
INPUTS = np.array([0, 1, 2])


def load(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    if header != COLUMNS:
        sys.exit(f"{path}: header {header}, expected {COLUMNS}")
    m = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return m[:, :3].copy(), m[:, 3:].copy()


def check_normalised(train):
    """The files must be min-max scaled to [-1, 1] on the training rows, exactly as sklearn does it."""
    from sklearn.preprocessing import MinMaxScaler

    again = MinMaxScaler(feature_range=(-1, 1)).fit_transform(train)
    err = float(np.max(np.abs(again - train)))
    if err > 1e-12:
        sys.exit(f"training rows are not min-max scaled to [-1, 1]: sklearn rescaling moves them by {err}")
    return err


def time_runs(repeats, f):
    times, last = [], None
    for r in range(max(1, repeats)):
        t0 = time.perf_counter()
        last = f(r)
        times.append(time.perf_counter() - t0)
    return times, last


# The least wall time a single-query measurement spans, s (as on the Rust side),
# so that the median spans the slow and fast phases of a shared machine.
MIN_QUERY_SPAN_S = 0.3


def single_query_s(predict, queries, n_calls):
    """Median latency of one single-row call, each call timed alone; at least
    n_calls calls, and more until MIN_QUERY_SPAN_S has passed."""
    predict(queries[0:1])  # warm-up
    times = []
    began = time.perf_counter()
    i = 0
    while i < n_calls or time.perf_counter() - began < MIN_QUERY_SPAN_S:
        q = queries[i % len(queries): i % len(queries) + 1]
        t0 = time.perf_counter()
        predict(q)
        times.append(time.perf_counter() - t0)
        i += 1
    return statistics.median(times)


def choose_blas_threads(choice, joint):
    """Gives the peers their faster BLAS setting: on two shared cores OpenBLAS's
    own two threads can be several times slower than one."""
    from sklearn.mixture import GaussianMixture
    from threadpoolctl import threadpool_limits

    if choice == "default":
        return {"choice": choice, "limit": None, "calibration_s": None}
    if choice != "auto":
        return {"choice": choice, "limit": int(choice), "calibration_s": None}

    def one_fit():
        t0 = time.perf_counter()
        GaussianMixture(n_components=9, covariance_type="full", random_state=0).fit(joint)
        return time.perf_counter() - t0

    default_s = one_fit()
    with threadpool_limits(1):
        single_s = one_fit()
    limit = 1 if single_s < default_s else None
    print(f"BLAS threads: default {default_s:.2f} s, one thread {single_s:.2f} s per GaussianMixture(9) fit; "
          f"keeping {'one thread' if limit else 'the default'}", file=sys.stderr)
    return {"choice": choice, "limit": limit,
            "calibration_s": {"default_threads": default_s, "one_thread": single_s}}


def rmse(pred, truth):
    return [float(v) for v in np.sqrt(np.mean((pred - truth) ** 2, axis=0))]


def summarise(name, hyper, fit_runs, predictors, test_in, test_out, batch_repeats, n_calls, notes,
              em_iterations=()):
    first = predictors[0]
    batch_runs, _ = time_runs(batch_repeats, lambda _: first(test_in))
    per_model = np.array([rmse(p(test_in), test_out) for p in predictors])
    r = [float(v) for v in per_model.mean(axis=0)]
    out = {
        "name": name,
        "hyperparameters": hyper,
        "fit_s": statistics.median(fit_runs),
        "fit_runs_s": fit_runs,
        "batch_s": statistics.median(batch_runs),
        "single_query_s": single_query_s(first, test_in, n_calls),
        "rmse": r,
        "rmse_mean": float(np.mean(r)),
        "em_iterations": [int(i) for i in em_iterations],
        "notes": notes,
    }
    print(
        f"{name}: fit {out['fit_s']:.4f} s, batch {out['batch_s']:.5f} s, "
        f"single {out['single_query_s'] * 1e6:.1f} us, rmse {out['rmse_mean']:.5f}",
        file=sys.stderr,
        flush=True,
    )
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--train", required=True)
    ap.add_argument("--test", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--repeats", type=int, default=15, help="fits of KNN and ELM")
    ap.add_argument("--em-repeats", type=int, default=5, help="fits of GaussianMixture(9)")
    ap.add_argument("--gmr-repeats", type=int, default=3, help="fits of gmr GMM.from_samples")
    # Single EM fits land in local optima whose test RMSE differs by a third,
    # so the accuracy is averaged over more seeds than are timed (untimed fits).
    ap.add_argument("--accuracy-seeds", type=int, default=20,
                    help="GaussianMixture fits (seeds 0..N) whose test RMSE is averaged")
    ap.add_argument("--gmr-accuracy-seeds", type=int, default=10,
                    help="gmr GMM.from_samples fits (seeds 0..N) whose test RMSE is averaged")
    ap.add_argument("--sweep-repeats", type=int, default=1, help="full BIC sweeps with sklearn")
    ap.add_argument("--calls", type=int, default=1000, help="single-row calls per learner")
    ap.add_argument(
        "--blas-threads",
        default="auto",
        help="BLAS/OpenMP threads for the whole Python side: a number, 'default' (the libraries' own "
        "choice), or 'auto' (time one GaussianMixture(9) fit both ways and keep the faster)",
    )
    args = ap.parse_args()

    import gmr
    import hpelm
    import scipy
    import sklearn
    from sklearn.mixture import GaussianMixture
    from sklearn.neighbors import KNeighborsRegressor
    from threadpoolctl import threadpool_info, threadpool_limits

    train_in, train_out = load(args.train)
    test_in, test_out = load(args.test)
    joint = np.hstack([train_in, train_out])
    scale_err = check_normalised(joint)
    blas = choose_blas_threads(args.blas_threads, joint)
    if blas["limit"] is not None:
        threadpool_limits(blas["limit"])
    learners = []

    def fit_knn(_):
        return KNeighborsRegressor(n_neighbors=2, weights="distance", algorithm="kd_tree").fit(
            train_in, train_out
        )

    # The millisecond fits (KNN, ELM) get one untimed fit first, on both sides.
    fit_knn(0)
    fit_runs, knn = time_runs(args.repeats, fit_knn)
    learners.append(
        summarise(
            "knn_sklearn",
            {"n_neighbors": 2, "weights": "distance", "algorithm": "kd_tree", "leaf_size": 30},
            fit_runs,
            [knn.predict],
            test_in,
            test_out,
            args.repeats,
            args.calls,
            "deterministic",
        )
    )
    # For information: the same batch with sklearn's queries spread over every
    # core (ours uses every core by default; sklearn's n_jobs=None is one).
    jobs = os.cpu_count() or 1
    knn.set_params(n_jobs=jobs)
    knn.predict(test_in)
    batch_all, _ = time_runs(args.repeats, lambda _: knn.predict(test_in))
    knn.set_params(n_jobs=None)
    learners[-1]["batch_all_cores_s"] = statistics.median(batch_all)
    learners[-1]["batch_all_cores_jobs"] = jobs
    print(f"knn_sklearn: batch with n_jobs={jobs} {learners[-1]['batch_all_cores_s']:.5f} s", file=sys.stderr, flush=True)

    gms = []

    def fit_sklearn_gmr(r):
        gm = GaussianMixture(n_components=9, covariance_type="full", random_state=r).fit(joint)
        model = gmr.GMM(
            n_components=9, priors=gm.weights_, means=gm.means_, covariances=gm.covariances_
        )
        gms.append(gm)
        return model

    models = []
    fit_runs, _ = time_runs(args.em_repeats, lambda r: models.append(fit_sklearn_gmr(r)))
    for r in range(len(models), args.accuracy_seeds):
        models.append(fit_sklearn_gmr(r))
    learners.append(
        summarise(
            "gmr_sklearn_em",
            {"n_components": 9, "covariance_type": "full", "n_init": 1, "max_iter": 100,
             "tol": 1e-3, "reg_covar": 1e-6, "init_params": "kmeans",
             "conditioning": "gmr.GMM(priors=weights_, means=means_, covariances=covariances_).predict"},
            fit_runs,
            [lambda X, m=m: m.predict(INPUTS, X) for m in models],
            test_in,
            test_out,
            args.repeats,
            args.calls,
            f"EM iterations per fit: {[int(g.n_iter_) for g in gms]}; converged: "
            f"{[bool(g.converged_) for g in gms]}; random_state 0..{len(models)} scored, "
            f"0..{args.em_repeats} timed; "
            "fit time includes building the gmr.GMM",
            em_iterations=[g.n_iter_ for g in gms],
        )
    )

    gmr_models = []

    def fit_gmr(r):
        m = gmr.GMM(n_components=9, random_state=r)
        m.from_samples(joint, R_diff=1e-4, n_iter=100, init_params="kmeans++")
        gmr_models.append(m)

    fit_runs, _ = time_runs(args.gmr_repeats, fit_gmr)
    for r in range(len(gmr_models), args.gmr_accuracy_seeds):
        fit_gmr(r)
    learners.append(
        summarise(
            "gmr_from_samples",
            {"n_components": 9, "R_diff": 1e-4, "n_iter": 100, "init_params": "kmeans++"},
            fit_runs,
            [lambda X, m=m: m.predict(INPUTS, X) for m in gmr_models],
            test_in,
            test_out,
            args.repeats,
            args.calls,
            f"gmr's own EM; its responsibility-change stop in practice runs to the "
            f"100-iteration cap; random_state 0..{len(gmr_models)} scored, 0..{args.gmr_repeats} timed",
        )
    )

    def fit_elm(r):
        np.random.seed(r)
        elm = hpelm.ELM(3, 2)
        elm.add_neurons(45, "sigm")
        elm.train(train_in, train_out)
        return elm

    elms = []
    fit_elm(0)
    fit_runs, _ = time_runs(args.repeats, lambda r: elms.append(fit_elm(r)))
    learners.append(
        summarise(
            "elm_hpelm",
            {"inputs": 3, "outputs": 2, "neurons": 45, "func": "sigm", "precision": "double",
             "norm": None},
            fit_runs,
            [e.predict for e in elms],
            test_in,
            test_out,
            args.repeats,
            args.calls,
            f"np.random.seed 0..{args.repeats}; RMSE is the mean over those seeds; "
            "hpelm's sigm is 1/(1+exp(+a)), the mirror of the usual sign",
        )
    )

    def sweep(_):
        bics, iters = [], []
        for k in range(1, 16):
            gm = GaussianMixture(n_components=k, covariance_type="full", random_state=0).fit(joint)
            bics.append(float(gm.bic(joint)))
            iters.append(int(gm.n_iter_))
        return bics, iters

    sweep_runs, (bics, iters) = time_runs(args.sweep_repeats, sweep)
    print(f"bic sweep 1..15: {statistics.median(sweep_runs):.2f} s", file=sys.stderr)

    report = {
        "side": "python",
        "python": platform.python_version(),
        "versions": {
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "scikit-learn": sklearn.__version__,
            "gmr": importlib.metadata.version("gmr"),
            "hpelm": importlib.metadata.version("hpelm"),
            "threadpoolctl": importlib.metadata.version("threadpoolctl"),
        },
        "threadpools": [
            {k: t.get(k) for k in ("user_api", "internal_api", "num_threads", "version", "architecture", "prefix")}
            for t in threadpool_info()
        ],
        "blas_threads": blas,
        "env": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")},
        "train_rows": int(train_in.shape[0]),
        "test_rows": int(test_in.shape[0]),
        "normalisation_check_max_abs": scale_err,
        "repeats": {"fit": args.repeats, "em_fit": args.em_repeats, "gmr_fit": args.gmr_repeats,
                    "accuracy_seeds": args.accuracy_seeds, "gmr_accuracy_seeds": args.gmr_accuracy_seeds,
                    "sweep": args.sweep_repeats, "single_calls": args.calls},
        "learners": learners,
        "bic_sweep": {
            "ks": "1..15",
            "n_init": 1,
            "time_s": statistics.median(sweep_runs),
            "runs_s": sweep_runs,
            "bic": bics,
            "n_iter": iters,
            "best_k": int(np.argmin(bics)) + 1,
        },
    }
    with open(args.out, "w") as f:
        json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
