"""Single-row and batch prediction from Python against the same calls in Rust.

Build the package in release first (`maturin develop --release` in python/)
and the CLI (`cargo build --release`). Prints the machine, then the median
of repeated timings:

    python python/bench/bench_predict.py
"""

import os
import platform
import statistics
import time

import numpy as np

import tendon_ik


def median_s(f, repeats, number):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def main():
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    data = tendon_ik.collect(samples=20_000, seed=1)
    X = np.column_stack([data[c] for c in ("x_mm", "y_mm", "z_mm")])
    y = np.column_stack([data[c] for c in ("right", "left")])
    batch = np.ascontiguousarray(X[:2000] + 0.1)
    one = np.ascontiguousarray(X[123:124] + 0.1)
    row = one[0].copy()
    for name, est in [("KNN k=2", tendon_ik.KNN(2)), ("ELM H=45", tendon_ik.ELM(45)), ("GMR K=9", tendon_ik.GMR(9))]:
        est.fit(X, y)
        model = est.model_
        t_pred = median_s(lambda: est.predict(one), 15, 2000)
        t_row = median_s(lambda: model.predict_row(row), 15, 2000)
        t_batch = median_s(lambda: est.predict(batch), 15, 20)
        t_native_batch = median_s(lambda: model.predict(batch), 15, 20)
        print(
            f"{name}: predict(1 row) {t_pred * 1e6:.2f} us, Model.predict_row {t_row * 1e6:.2f} us, "
            f"batch of 2000 {t_batch * 1e3:.3f} ms (native call {t_native_batch * 1e3:.3f} ms)"
        )


if __name__ == "__main__":
    main()
