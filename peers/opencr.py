"""Accuracy of scikit-learn, hpelm and tendon-ik on the two measured robots of
tests/fixtures/opencr/ (opencr-ftdcr v4 and v6: nine tendons, the tip by
motion capture), trained on each robot's train file and scored on its val file.

Run from the repository root with the pinned peers (peers/requirements.txt)
after `cargo build --release`:
    peers/.venv/bin/python peers/opencr.py [--json out.json]

Forward is the nine tendon displacements -> the tip (x, y, z); inverse is the
tip -> the nine tendons. The figure is the root-mean-square Euclidean error
over the val rows, in mm (forward: of the tip; inverse: of the nine tendons
as one vector, and of the tip those tendons reach by a forward ExtraTrees
judge fitted on the train file). Every peer sees the inputs min-max scaled to [-1, 1] on the
train file, as tendon-ik scales them. Prints one Markdown table.

Peers: KNeighborsRegressor with distance weights for k = 1..8 (the best k is
reported, chosen on val, so it is an upper bound of what KNN reaches);
ExtraTreesRegressor with 300 trees (seed 0); hpelm with 100 to 1600 sigmoid
neurons plus a linear part (seed 0, best on val, likewise). tendon-ik: each
learner through `tendon-ik train` with its own selection on the train file
(no val rows seen), then `tendon-ik predict` on the val file; LWR also with
k fixed at 24 and 96 (its defaults otherwise: tricube, ridge 1e-2, linear).
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from sklearn.ensemble import ExtraTreesRegressor
from sklearn.neighbors import KNeighborsRegressor

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
FIXTURES = os.path.join(ROOT, "tests", "fixtures", "opencr")
ROBOTS = {
    "v4": "ftdcr_v4_20260511-183002",
    "v6": "ftdcr_v6_20260406-181730",
}
TIP = ["tip_x", "tip_y", "tip_z"]
BIN = os.path.join(ROOT, "target", "release", "tendon-ik")


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return header, body


def columns(header, body, names):
    idx = [header.index(n) for n in names]
    return np.array([[float(r[i]) for i in idx] for r in body])


def scaler(x):
    lo, hi = x.min(axis=0), x.max(axis=0)
    return lambda z: 2.0 * (z - lo) / (hi - lo) - 1.0


def rmse(pred, truth):
    return float(np.sqrt(np.mean(np.sum((pred - truth) ** 2, axis=1))))


def peers(xt, yt, xv, yv):
    """Each peer's val RMSE, and its val predictions (for the reach)."""
    s = scaler(xt)
    xt, xv = s(xt), s(xv)
    out = {}
    knn = {}
    for k in range(1, 9):
        m = KNeighborsRegressor(n_neighbors=k, weights="distance").fit(xt, yt)
        p = m.predict(xv)
        knn[k] = (rmse(p, yv), p)
    best_k = min(knn, key=lambda k: knn[k][0])
    out["sklearn KNN (best k of 1-8)"] = (knn[best_k][0], f"k = {best_k}", knn[best_k][1])
    et = ExtraTreesRegressor(n_estimators=300, random_state=0, n_jobs=1).fit(xt, yt)
    p = et.predict(xv)
    out["sklearn ExtraTrees (300)"] = (rmse(p, yv), "", p)
    try:
        import hpelm

        best = None
        for h in [100, 200, 400, 800, 1600]:
            np.random.seed(0)
            m = hpelm.ELM(xt.shape[1], yt.shape[1], norm=1e-6)
            m.add_neurons(xt.shape[1], "lin")
            m.add_neurons(h, "sigm")
            m.train(xt, yt)
            p = m.predict(xv)
            e = rmse(p, yv)
            if best is None or e < best[0]:
                best = (e, f"{h} sigm + lin", p)
        out["hpelm (best of 100-1600 + lin)"] = best
    except ImportError:
        pass
    return out


def ours(train, val, inputs, outputs, model, extra):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "m.json")
        cmd = [BIN, "train", "--data", train, "--model", model, "--inputs", ",".join(inputs),
               "--outputs", ",".join(outputs), "--test-fraction", "0", "--out", path,
               "--json"] + extra
        r = subprocess.run(cmd, capture_output=True, text=True, check=True)
        chosen = json.loads(r.stdout)["hyperparameters"]
        pred_path = os.path.join(d, "p.csv")
        subprocess.run([BIN, "predict", "--model", path, "--input", val, "--out", pred_path],
                       capture_output=True, text=True, check=True)
        header, body = read(pred_path)
        pred = columns(header, body, outputs)
    return pred, chosen


def describe(h):
    kind = h.get("kind")
    if kind == "gmr":
        k = h.get("n_components", (h.get("gmm") or {}).get("n_components"))
        return f"K = {k}"
    if kind in ("knn", "lwr"):
        return f"k = {h.get('k')}"
    if kind == "elm":
        return f"H = {h.get('n_hidden')}"
    return ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json")
    args = ap.parse_args()
    results = {}
    for robot, stem in ROBOTS.items():
        train = os.path.join(FIXTURES, stem + "_train.csv")
        val = os.path.join(FIXTURES, stem + "_val.csv")
        header, tbody = read(train)
        _, vbody = read(val)
        servos = [c for c in header if c.startswith("servo_")]
        for direction, (inp, outp) in {"forward": (servos, TIP), "inverse": (TIP, servos)}.items():
            xt, yt = columns(header, tbody, inp), columns(header, tbody, outp)
            xv, yv = columns(header, vbody, inp), columns(header, vbody, outp)
            mean = np.tile(yt.mean(axis=0), (len(yv), 1))
            row = {"mean predictor": (rmse(mean, yv), "", mean)}
            row.update(peers(xt, yt, xv, yv))
            for model in ["knn", "gmr", "elm", "lwr"]:
                pred, chosen = ours(train, val, inp, outp, model, [])
                row[f"tendon-ik {model} (own selection)"] = (rmse(pred, yv), describe(chosen), pred)
            # The selection's split is a random tenth of the train rows, whose
            # neighbours in time stay in the fit: it rewards small k, while the
            # val file asks for extrapolation. A fixed k shows what LWR does.
            for k in [24, 96]:
                pred, _ = ours(train, val, inp, outp, "lwr", ["--k", str(k)])
                row[f"tendon-ik lwr, k = {k}"] = (rmse(pred, yv), "", pred)
            results[(robot, direction)] = row
            if direction == "inverse":
                # Nine tendons for three coordinates: many settings reach one
                # tip, so the tendons' RMSE is a poor figure. The tip that the
                # predicted tendons reach, by a forward judge fitted on the
                # train file (ExtraTrees, 300 trees, scaled inputs), is the
                # figure that matters.
                s = scaler(yt)
                judge = ExtraTreesRegressor(n_estimators=300, random_state=0, n_jobs=1)
                judge.fit(s(yt), xt)
                results[(robot, "inverse, tip reached")] = {
                    k: (rmse(judge.predict(s(v[2])), xv), v[1], None) for k, v in row.items()
                }
            print(f"{robot} {direction} done", file=sys.stderr)
    keys = list(next(iter(results.values())).keys())
    cols = list(results.keys())
    print("| learner | " + " | ".join(f"{r} {d} (mm)" for r, d in cols) + " |")
    print("|---|" + "---:|" * len(cols))
    for k in keys:
        cells = []
        for c in cols:
            v = results[c].get(k)
            cells.append("" if v is None else f"{v[0]:.1f}" + (f" ({v[1]})" if v[1] else ""))
        print(f"| {k} | " + " | ".join(cells) + " |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({f"{r} {d}": {k: v[0] for k, v in row.items()} for (r, d), row in results.items()},
                      f, indent=1, sort_keys=True)


if __name__ == "__main__":
    main()
