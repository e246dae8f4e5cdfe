"""Accuracy of scikit-learn, hpelm and tendon-ik on the two measured robots of
tests/fixtures/opencr/ (opencr-ftdcr v4 and v6: nine tendons, the tip by
motion capture), trained on each robot's train file and scored on its val file.

Run from the repository root with the pinned peers (peers/requirements.txt)
after `cargo build --release`:
    peers/.venv/bin/python peers/opencr.py [--json out.json]

Forward is the nine tendon displacements -> the tip (x, y, z); inverse is the
tip -> the nine tendons. The figure is the root-mean-square Euclidean error
over the val rows, in mm (forward: of the tip; inverse: of the nine tendons
as one vector, and of the tip those tendons reach through a forward judge).
The judge is the best forward model measured here, tendon-ik's LWR chosen by
`train --model lwr` with every default on the train file alone (the forward
table's "tendon-ik lwr (own selection)"); every method's predicted tendons,
ours and the peers', go through that one judge with `tendon-ik predict`. It
never sees a val row, so its error on the recorded val tendons (the "judge's
floor" row) is an honest out-of-sample figure; `--judge extratrees` gives
last session's judge (ExtraTrees, 300 trees, fitted on the train file) for
comparison. Every peer sees the inputs min-max scaled to [-1, 1] on the
train file, as tendon-ik scales them. Prints one Markdown table.

Peers: KNeighborsRegressor with distance weights for k = 1..8 (the best k is
reported, chosen on val, so it is an upper bound of what KNN reaches);
ExtraTreesRegressor with 300 trees (seed 0); hpelm with 25 to 1600 sigmoid
neurons plus a linear part (seed 0, best on val, likewise); scikit-learn's
GaussianMixture (full covariances, seed 0) on the joint [inputs, outputs]
turned into gmr's GMM and conditioned on the inputs, 1 to 60 components
(best on val, likewise). tendon-ik: each learner through `tendon-ik train`
with its own selection on the train file and no hyperparameter given (no
val rows seen; the GMM's component count and reg_covar are chosen
together, and a selected ELM is
saved as the ensemble of the five seeds its size was scored with), then
`tendon-ik predict` on the val file; the ELM also with
`--linear` (hpelm's linear part); LWR also with the shuffled validation of
earlier sessions (`--validation random`) and with k fixed at 96 (its
defaults otherwise: tricube, ridge 1e-2, linear). "tendon-ik best (own
selection)" is the best of the learners' own selections, chosen on val as
the peers' rows are. Inverse only, each learner also with `--score tip`
(every candidate scored by the tip its predicted tendons reach through a
forward LWR fitted on the same fold's fitting rows, docs/SELECTION.md), and
"tendon-ik best (--score tip)" the best of those four, chosen on val
likewise. Inverse, tip reached, also gives the recorded val tendons through
the judge: the judge's own error on commands the robot really ran.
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
    # Every k, for the inverse's best k by the tip reached (the best k by
    # the tendons' error is not the best by the tip).
    out["sklearn KNN, every k"] = {k: v[1] for k, v in knn.items()}
    et = ExtraTreesRegressor(n_estimators=300, random_state=0, n_jobs=1).fit(xt, yt)
    p = et.predict(xv)
    out["sklearn ExtraTrees (300)"] = (rmse(p, yv), "", p)
    try:
        import hpelm

        best = None
        for h in [25, 50, 100, 200, 400, 800, 1600]:
            np.random.seed(0)
            m = hpelm.ELM(xt.shape[1], yt.shape[1], norm=1e-6)
            m.add_neurons(xt.shape[1], "lin")
            m.add_neurons(h, "sigm")
            m.train(xt, yt)
            p = m.predict(xv)
            e = rmse(p, yv)
            if best is None or e < best[0]:
                best = (e, f"{h} sigm + lin", p)
        out["hpelm (best of 25-1600 + lin)"] = best
    except ImportError:
        pass
    try:
        from gmr import GMM
        from sklearn.mixture import GaussianMixture

        # The joint is scaled as tendon-ik's GMR scales it: [-1, 1] per column.
        sy = scaler(yt)
        joint = np.hstack([xt, sy(yt)])
        lo, hi = yt.min(axis=0), yt.max(axis=0)
        d_in = xt.shape[1]
        best = None
        for k in [1, 2, 5, 10, 15, 20, 30, 40, 60]:
            gm = GaussianMixture(n_components=k, covariance_type="full", random_state=0,
                                 reg_covar=1e-6, max_iter=500).fit(joint)
            g = GMM(n_components=k, priors=gm.weights_, means=gm.means_,
                    covariances=gm.covariances_)
            p = g.predict(np.arange(d_in), xv)
            p = (p + 1.0) / 2.0 * (hi - lo) + lo
            e = rmse(p, yv)
            if best is None or e < best[0]:
                best = (e, f"K = {k}", p)
        out["sklearn GaussianMixture + gmr (best of 1-60)"] = best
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


def write_csv(path, names, values):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in values:
            w.writerow([repr(float(v)) for v in row])


class LwrJudge:
    """tendon-ik's forward LWR, selected by `train` on the train file alone."""

    def __init__(self, train, servos):
        self.dir = tempfile.TemporaryDirectory()
        self.servos = servos
        self.model = os.path.join(self.dir.name, "judge.json")
        r = subprocess.run(
            [BIN, "train", "--data", train, "--model", "lwr", "--inputs", ",".join(servos),
             "--outputs", ",".join(TIP), "--test-fraction", "0", "--out", self.model, "--json"],
            capture_output=True, text=True, check=True)
        self.chosen = describe(json.loads(r.stdout)["hyperparameters"])

    def predict(self, tendons):
        src = os.path.join(self.dir.name, "q.csv")
        dst = os.path.join(self.dir.name, "tip.csv")
        write_csv(src, self.servos, tendons)
        subprocess.run([BIN, "predict", "--model", self.model, "--input", src, "--out", dst],
                       capture_output=True, text=True, check=True)
        header, body = read(dst)
        return columns(header, body, TIP)


class ExtraTreesJudge:
    """Last session's judge: ExtraTrees (300 trees, seed 0) on the train file."""

    def __init__(self, yt, xt):
        self.s = scaler(yt)
        self.m = ExtraTreesRegressor(n_estimators=300, random_state=0, n_jobs=1)
        self.m.fit(self.s(yt), xt)
        self.chosen = "ExtraTrees 300"

    def predict(self, tendons):
        return self.m.predict(self.s(tendons))


def describe(h):
    kind = h.get("kind")
    if kind == "gmr":
        gmm = h.get("gmm") or {}
        k = h.get("n_components", gmm.get("n_components"))
        reg = gmm.get("reg_covar")
        return f"K = {k}" + (f", reg {reg:g}" if reg not in (None, 1e-6) else "")
    if kind in ("knn", "lwr"):
        return f"k = {h.get('k')}"
    if kind == "elm":
        return f"H = {h.get('n_hidden')}" + (" + lin" if h.get("linear") else "")
    return ""


GMM_FIXTURE = os.path.join(FIXTURES, "sklearn_gmm_v6_inverse.json")


def write_gmm_fixture():
    """scikit-learn's GaussianMixture on the v6 inverse's joint, as the
    table's peer fits it (K = 20, reg_covar 1e-6, random_state 0): its
    k-means labels (the start of its EM), what its EM reaches from them, and
    gmr's conditional means of that mixture at the first val queries. The
    Rust test runs our EM from the same labels (tests/opencr.rs)."""
    from gmr import GMM
    from sklearn.cluster import KMeans
    from sklearn.mixture import GaussianMixture

    k, reg, queries = 20, 1e-6, 20
    stem = ROBOTS["v6"]
    header, tbody = read(os.path.join(FIXTURES, stem + "_train.csv"))
    _, vbody = read(os.path.join(FIXTURES, stem + "_val.csv"))
    servos = [c for c in header if c.startswith("servo_")]
    xt, yt = columns(header, tbody, TIP), columns(header, tbody, servos)
    s = scaler(xt)
    joint = np.hstack([s(xt), scaler(yt)(yt)])
    xv = s(columns(header, vbody, TIP))[:queries]
    # GaussianMixture's own start: KMeans(n_init=1) on a RandomState(0)
    # (BaseMixture.fit_predict and _initialize_parameters).
    labels = KMeans(n_clusters=k, n_init=1, random_state=np.random.RandomState(0)).fit(joint).labels_
    gm0 = GaussianMixture(n_components=k, covariance_type="full", random_state=0,
                          reg_covar=reg, max_iter=0).fit(joint)
    for j in range(k):
        assert np.allclose(gm0.means_[j], joint[labels == j].mean(axis=0), rtol=0, atol=1e-12)
    gm = GaussianMixture(n_components=k, covariance_type="full", random_state=0,
                         reg_covar=reg).fit(joint)
    g = GMM(n_components=k, priors=gm.weights_, means=gm.means_, covariances=gm.covariances_)
    import sklearn
    out = {
        "source": f"peers/opencr.py --write-gmm-fixture (scikit-learn {sklearn.__version__})",
        "robot": "v6", "n_components": k, "reg_covar": reg, "random_state": 0,
        "labels": labels.tolist(),
        "n_iter": int(gm.n_iter_), "converged": bool(gm.converged_),
        "mean_log_likelihood": float(gm.score(joint)),
        "weights": gm.weights_.tolist(), "means": gm.means_.tolist(),
        "queries": xv.tolist(), "gmr_predictions": g.predict(np.arange(3), xv).tolist(),
    }
    with open(GMM_FIXTURE, "w") as f:
        json.dump(out, f)
        f.write("\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json")
    ap.add_argument("--write-gmm-fixture", action="store_true",
                    help=f"write {os.path.relpath(GMM_FIXTURE, ROOT)} and stop")
    ap.add_argument("--directions", default="forward,inverse",
                    help="comma-separated: forward, inverse (default both)")
    ap.add_argument("--judge", default="lwr", choices=["lwr", "extratrees"],
                    help="the forward model the inverse's tendons are judged by")
    args = ap.parse_args()
    if args.write_gmm_fixture:
        write_gmm_fixture()
        return
    wanted = args.directions.split(",")
    results = {}
    for robot, stem in ROBOTS.items():
        train = os.path.join(FIXTURES, stem + "_train.csv")
        val = os.path.join(FIXTURES, stem + "_val.csv")
        header, tbody = read(train)
        _, vbody = read(val)
        servos = [c for c in header if c.startswith("servo_")]
        for direction, (inp, outp) in {"forward": (servos, TIP), "inverse": (TIP, servos)}.items():
            if direction not in wanted:
                continue
            xt, yt = columns(header, tbody, inp), columns(header, tbody, outp)
            xv, yv = columns(header, vbody, inp), columns(header, vbody, outp)
            mean = np.tile(yt.mean(axis=0), (len(yv), 1))
            row = {"mean predictor": (rmse(mean, yv), "", mean)}
            row.update(peers(xt, yt, xv, yv))
            knn_every_k = row.pop("sklearn KNN, every k")
            own = {}
            for model in ["knn", "gmr", "elm", "lwr"]:
                pred, chosen = ours(train, val, inp, outp, model, [])
                own[model] = (rmse(pred, yv), f"{model}, {describe(chosen)}", pred)
                row[f"tendon-ik {model} (own selection)"] = (own[model][0], describe(chosen), pred)
            best = min(own.values(), key=lambda v: v[0])
            row["tendon-ik best (own selection)"] = best
            pred, chosen = ours(train, val, inp, outp, "elm", ["--linear"])
            row["tendon-ik elm --linear (own selection)"] = (rmse(pred, yv), describe(chosen), pred)
            # The shuffled validation of earlier sessions: a random row's
            # neighbours in time stay in the fit, which rewards small k.
            pred, chosen = ours(train, val, inp, outp, "lwr", ["--validation", "random"])
            row["tendon-ik lwr --validation random"] = (rmse(pred, yv), describe(chosen), pred)
            pred, _ = ours(train, val, inp, outp, "lwr", ["--k", "96"])
            row["tendon-ik lwr, k = 96"] = (rmse(pred, yv), "", pred)
            if direction == "inverse":
                if args.judge == "lwr":
                    judge = LwrJudge(train, servos)
                else:
                    judge = ExtraTreesJudge(yt, xt)
                tipped = {}
                for model in ["knn", "gmr", "elm", "lwr"]:
                    pred, chosen = ours(train, val, inp, outp, model, ["--score", "tip"])
                    tipped[model] = (rmse(pred, yv), f"{model}, {describe(chosen)}", pred)
                    row[f"tendon-ik {model} --score tip"] = (tipped[model][0], describe(chosen), pred)
                # scikit-learn's k-means++ start for the GMR (an option, not
                # in the best-of rows: the seeding is not chosen on val).
                pred, chosen = ours(train, val, inp, outp, "gmr",
                                    ["--score", "tip", "--seeding", "greedy"])
                row["tendon-ik gmr --score tip --seeding greedy"] = (rmse(pred, yv), describe(chosen), pred)
            results[(robot, direction)] = row
            if direction == "inverse":
                # Nine tendons for three coordinates: many settings reach one
                # tip, so the tendons' RMSE is a poor figure. The tip that the
                # predicted tendons reach through the forward judge is the
                # figure that matters.
                reached = {k: (rmse(judge.predict(v[2]), xv), v[1], None) for k, v in row.items()}
                # scikit-learn's KNN with its k chosen on val by the tip
                # reached, the peer's upper bound by the figure judged.
                knn_tip = {k: rmse(judge.predict(p), xv) for k, p in knn_every_k.items()}
                k_tip = min(knn_tip, key=knn_tip.get)
                reached["sklearn KNN (best k of 1-8 by the tip reached)"] = (
                    knn_tip[k_tip], f"k = {k_tip}", None)
                # Chosen on val by the tip reached, as the peers' best k is.
                best_tip = min(tipped, key=lambda m: reached[f"tendon-ik {m} --score tip"][0])
                reached["tendon-ik best (--score tip)"] = (
                    reached[f"tendon-ik {best_tip} --score tip"][0],
                    tipped[best_tip][1], None)
                # The recorded val tendons through the same judge: its own
                # error on commands the robot really ran, a floor no
                # inverse is measured below with certainty.
                reached["recorded val tendons (the judge's floor)"] = (
                    rmse(judge.predict(yv), xv), judge.chosen, None)
                results[(robot, "inverse, tip reached")] = reached
            print(f"{robot} {direction} done: " + json.dumps({k: [round(v[0], 2), v[1]] for k, v in row.items()}),
                  file=sys.stderr, flush=True)
    keys = []
    for row in results.values():
        keys += [k for k in row if k not in keys]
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
