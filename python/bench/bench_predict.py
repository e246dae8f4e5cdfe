"""Single-row and batch prediction from Python against the same calls in Rust.

Build the package in release first (`maturin develop --release -m
python/Cargo.toml`), then, from the repository's root:

    python python/bench/bench_predict.py [--rounds 3]

It fits KNN, ELM, GMR and LWR on 20,000 collected rows, writes the model
files and the query rows to a folder, and alternates its own timings with
the Rust bench of the same files (`cargo bench -p tendon-ik-capi --bench
bindings`, divan), round by round, so that both sides see the same phases of
a shared machine. Every figure is a median: Python's over repeats of many
calls, divan's over its samples; the table shows the lowest of the rounds'
medians on each side, and the load average before each round.
"""

import argparse
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import tendon_ik

ROOT = Path(__file__).resolve().parents[2]
MODELS = [
    ("knn", "KNN k=2", lambda: tendon_ik.KNN(2)),
    ("elm", "ELM H=45", lambda: tendon_ik.ELM(45)),
    ("gmr", "GMR K=9", lambda: tendon_ik.GMR(9)),
    ("lwr", "LWR k=24", lambda: tendon_ik.LWR(24)),
]
UNITS = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def median_s(f, repeats, number, clock=time.perf_counter):
    """The median over `repeats` of the mean time of `number` calls; with
    `clock=time.thread_time` the calling thread's CPU time, which a loaded
    machine's time slicing does not inflate (single-row calls only: a batch
    works on rayon's threads)."""
    times = []
    for _ in range(repeats):
        t0 = clock()
        for _ in range(number):
            f()
        times.append((clock() - t0) / number)
    return statistics.median(times)


def write_csv(path, header, rows):
    with open(path, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(repr(float(v)) for v in r) + "\n")


def python_round(fitted, one, row, batch):
    out = {}
    for kind, est in fitted.items():
        model = est.model_
        out[kind] = {
            "predict(1 row)": median_s(lambda: est.predict(one), 15, 2000),
            "predict(1 row) cpu": median_s(lambda: est.predict(one), 15, 2000, time.thread_time),
            "Model.predict(1 row)": median_s(lambda: model.predict(one), 15, 2000),
            "Model.predict_row": median_s(lambda: model.predict_row(row), 15, 2000),
            "Model.predict_row cpu": median_s(lambda: model.predict_row(row), 15, 2000, time.thread_time),
            "predict(2000 rows)": median_s(lambda: est.predict(batch), 15, 20),
        }
    return out


def rust_round(folder):
    """divan's medians of the `bindings` bench, by kind: one row and the batch."""
    env = dict(os.environ, TENDON_IK_BENCH_DIR=str(folder))
    r = subprocess.run(
        ["cargo", "bench", "-q", "-p", "tendon-ik-capi", "--bench", "bindings"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        sys.exit(f"cargo bench failed:\n{r.stderr}")
    out, group = {}, None
    for line in r.stdout.splitlines():
        # The tree's own bars lead nested rows: drop them before the columns.
        cells = line.lstrip(" │├╰─").split("│")
        m = re.match(r"^([A-Za-z_0-9]+)\s*(.*)$", cells[0])
        if not m:
            continue
        name = m.group(1)
        if name.startswith("predict_"):
            group = name
            continue
        if group is None or len(cells) < 3 or name not in [k for k, _, _ in MODELS]:
            continue
        median = cells[2].split()
        value = float(median[0]) * UNITS[median[1]]
        key = "1 row" if group == "predict_one" else "2000 rows"
        out.setdefault(name, {})[key] = value
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="rounds of Python then Rust")
    ap.add_argument("--no-rust", action="store_true", help="Python only")
    args = ap.parse_args()

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}")
    data = tendon_ik.collect(samples=20_000, seed=1)
    X = np.column_stack([data[c] for c in ("x_mm", "y_mm", "z_mm")])
    y = np.column_stack([data[c] for c in ("right", "left")])
    batch = np.ascontiguousarray(X[:2000] + 0.1)
    one = np.ascontiguousarray(X[123:124] + 0.1)
    row = one[0].copy()
    folder = Path(tempfile.mkdtemp(prefix="tendon-ik-bench-"))
    write_csv(folder / "batch.csv", ("x_mm", "y_mm", "z_mm"), batch)
    write_csv(folder / "one.csv", ("x_mm", "y_mm", "z_mm"), one)
    fitted = {}
    for kind, _, make in MODELS:
        est = make().fit(X, y)
        est.save(folder / f"{kind}.json")
        fitted[kind] = est
    print(f"models and rows in {folder}")

    py_best, rs_best = {}, {}
    for i in range(args.rounds):
        load = " ".join(f"{v:.2f}" for v in os.getloadavg())
        print(f"round {i + 1}: load before Python {load}", flush=True)
        for kind, res in python_round(fitted, one, row, batch).items():
            for k, v in res.items():
                py_best.setdefault(kind, {})[k] = min(v, py_best.get(kind, {}).get(k, float("inf")))
        if args.no_rust:
            continue
        load = " ".join(f"{v:.2f}" for v in os.getloadavg())
        print(f"round {i + 1}: load before Rust {load}", flush=True)
        for kind, res in rust_round(folder).items():
            for k, v in res.items():
                rs_best.setdefault(kind, {})[k] = min(v, rs_best.get(kind, {}).get(k, float("inf")))

    print()
    print("| model | Python `predict` 1 row | (its CPU time) | `Model.predict` 1 row | `Model.predict_row` | (its CPU time) | Rust `predict_clamped` 1 row | Python `predict` 2,000 rows | Rust `predict_batch` 2,000 rows | batch ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for kind, name, _ in MODELS:
        p, r = py_best[kind], rs_best.get(kind, {})
        r1 = f"{r['1 row'] * 1e6:.2f} us" if "1 row" in r else "-"
        rb = f"{r['2000 rows'] * 1e3:.3f} ms" if "2000 rows" in r else "-"
        ratio = f"{p['predict(2000 rows)'] / r['2000 rows']:.2f}" if "2000 rows" in r else "-"
        print(
            f"| {name} | {p['predict(1 row)'] * 1e6:.2f} us | {p['predict(1 row) cpu'] * 1e6:.2f} us | {p['Model.predict(1 row)'] * 1e6:.2f} us | "
            f"{p['Model.predict_row'] * 1e6:.2f} us | {p['Model.predict_row cpu'] * 1e6:.2f} us | {r1} | {p['predict(2000 rows)'] * 1e3:.3f} ms | {rb} | {ratio} |"
        )


if __name__ == "__main__":
    main()
