"""History-aware models from Python: fitted on time-ordered rows as `train
--history` fits them, predicted on whole queries, as the CLI's files are."""

import json
import pickle

import numpy as np
import pytest

import tendon_ik
from conftest import read_csv

TIP = ("x_mm", "y_mm", "z_mm")
SERVOS = ("right", "left")


def columns(d, names):
    return np.column_stack([d[c] for c in names])


@pytest.fixture(scope="module")
def both_ways(cli, tmp_path_factory):
    """Two bidirectional collections (seeds 2 and 5): one to train, one to judge."""
    folder = tmp_path_factory.mktemp("history")
    paths = []
    for seed in (2, 5):
        path = folder / f"both{seed}.csv"
        cli("collect", "--protocol", "bidirectional", "--samples", 3000, "--seed", seed, "--out", path)
        paths.append(path)
    return paths


def without_time(model_json: bytes):
    v = json.loads(model_json)
    v.pop("train_time_s")
    return v


def test_a_history_model_from_the_cli_predicts_batches_of_whole_queries(cli, both_ways, tmp_path):
    """A loaded history model took neither its tip alone (the library refused
    three values) nor its whole query (the wrapper refused six): its batch
    width was the tip's, its query the tip and the direction."""
    model = tmp_path / "m.json"
    cli("train", "--data", both_ways[0], "--model", "knn", "--k", 4, "--history", "direction,lag=5", "--out", model)
    est = tendon_ik.load(model)
    assert est.n_features_in_ == 6
    assert est.query_columns_ == ["x_mm", "y_mm", "z_mm", "dir_x_mm", "dir_y_mm", "dir_z_mm"]
    assert est.history == est.history_ == "direction,lag=5"
    d = read_csv(both_ways[1])
    rows, Q = est.history_queries(columns(d, TIP), columns(d, SERVOS), d["t_s"])
    # The collection's sweeps are segments: each loses its first 5 rows.
    assert Q.shape == (len(rows), 6) and 0 < len(rows) < len(d["t_s"]) - 5 and rows[0] == 5
    batch = est.predict(Q)
    one_by_one = np.array([est.predict_one(q) for q in Q])
    assert np.array_equal(batch, one_by_one)
    with pytest.raises(ValueError, match=r"expecting 6 features as input \(x_mm, y_mm, z_mm, dir_x_mm, dir_y_mm, dir_z_mm\)"):
        est.predict(Q[:, :3])


@pytest.mark.parametrize(
    "cls, flag, value, spec",
    [
        (tendon_ik.KNN, "--k", 4, "direction,lag=5,weight=0.5"),
        (tendon_ik.ELM, "--hidden", 30, "prev-command,lag=3"),
        (tendon_ik.GMR, "--components", 3, "tangent,lag=2"),
    ],
)
def test_fit_with_history_is_train_with_history(cli, both_ways, tmp_path, cls, flag, value, spec):
    model = tmp_path / "m.json"
    report = json.loads(
        cli("train", "--data", both_ways[0], "--model", cls._kind, flag, value, "--history", spec, "--out", model, "--json").stdout
    )
    d = read_csv(both_ways[0])
    est = cls(value, history=spec).fit(columns(d, TIP), columns(d, SERVOS), t_s=d["t_s"])
    assert without_time(est.model_.to_json()) == without_time(model.read_bytes())
    assert est.test_scores_ == report["test"]
    assert est.model_.training_rows == report["train_rows"]


def test_history_queries_score_as_evaluate_scores(cli, both_ways, tmp_path):
    """Teacher forcing on the judge's rows: the queries `history_queries`
    builds, predicted, give `evaluate`'s RMSE."""
    d = read_csv(both_ways[0])
    est = tendon_ik.KNN(4, history="direction,lag=5").fit(columns(d, TIP), columns(d, SERVOS), t_s=d["t_s"])
    model = tmp_path / "m.json"
    est.save(model)
    want = json.loads(cli("evaluate", "--model", model, "--data", both_ways[1], "--json").stdout)
    judge = read_csv(both_ways[1])
    Y = columns(judge, SERVOS)
    rows, Q = est.history_queries(columns(judge, TIP), Y, judge["t_s"])
    assert want["rows"] == len(rows)
    err = est.predict(Q) - Y[rows]
    for j, name in enumerate(SERVOS):
        assert np.sqrt(np.mean(err[:, j] ** 2)) == pytest.approx(want["metrics"][name]["rmse"], rel=1e-12)


def test_without_times_the_rows_are_one_evenly_spaced_segment(xy):
    X, Y = xy
    est = tendon_ik.KNN(2, history="direction,lag=3", test_fraction=0.0).fit(X, Y)
    assert est.model_.training_rows == len(X) - 3
    rows, Q = est.history_queries(X, Y)
    assert np.array_equal(rows, np.arange(3, len(X)))
    assert np.array_equal(Q[:, 3:], X[3:] - X[:-3])


def test_history_refusals_name_what_is_wrong(xy):
    X, Y = xy
    t = np.arange(len(X), dtype=float)
    with pytest.raises(ValueError, match=r"history term 'sideways' is unknown: expected none or a comma-separated list of prev-command"):
        tendon_ik.KNN(2, history="sideways").fit(X, Y)
    with pytest.raises(ValueError, match=r"KNN: t_s orders the rows for history inputs; set history"):
        tendon_ik.KNN(2).fit(X, Y, t_s=t)
    backwards = t.copy()
    backwards[10] = backwards[9]
    with pytest.raises(ValueError, match=r"^t_s\[10\] = 9 is not after t_s\[9\] = 9: history inputs need rows in time order$"):
        tendon_ik.KNN(2, history="direction").fit(X, Y, t_s=backwards)
    with pytest.raises(ValueError, match=r"t_s has 10 values but the inputs have \d+ rows"):
        tendon_ik.KNN(2, history="direction").fit(X, Y, t_s=t[:10])
    with pytest.raises(ValueError, match=r"KNN: history = 5 \(int\)"):
        tendon_ik.KNN(2, history=5).fit(X, Y)


def test_the_history_survives_pickling_and_cloning(xy):
    X, Y = xy
    est = tendon_ik.ELM(20, history="direction,lag=2").fit(X, Y)
    back = pickle.loads(pickle.dumps(est))
    assert back.history_ == "direction,lag=2"
    rows, Q = est.history_queries(X, Y)
    assert np.array_equal(back.predict(Q), est.predict(Q))
    sklearn = pytest.importorskip("sklearn")
    twin = sklearn.base.clone(est).fit(X, Y)
    assert twin.get_params()["history"] == "direction,lag=2"
    assert np.array_equal(twin.predict(Q), est.predict(Q))


def test_track_maps_a_renamed_history_model_as_the_cli_maps_it(cli, both_ways, tmp_path):
    """`track` had no column mapping in Python, and the CLI's mapped static
    models only: a model on other names, its tip and servos in another
    order, is tracked with `tip_columns` and `command_columns` as `track
    --tip-columns --command-columns` tracks it."""
    text = both_ways[0].read_text()
    header, body = text.split("\n", 1)
    for a, b in [("x_mm", "px"), ("y_mm", "py"), ("z_mm", "pz"), ("right", "servo_a"), ("left", "servo_b")]:
        header = header.replace(a, b)
    renamed = tmp_path / "renamed.csv"
    renamed.write_text(header + "\n" + body)
    model = tmp_path / "r.json"
    cli("train", "--data", renamed, "--model", "knn", "--k", 4, "--inputs", "pz,px,py", "--outputs", "servo_b,servo_a",
        "--history", "prev-command,direction,lag=5", "--out", model)
    est = tendon_ik.load(model)
    for closed in (False, True):
        want = json.loads(
            cli("track", "--model", model, "--trajectory", "lines", "--laps", 1, "--json", "--tip-columns", "px,py,pz",
                "--command-columns", "servo_a,servo_b", *(["--closed-loop"] if closed else [])).stdout
        )
        got = tendon_ik.track(est, "lines", laps=1, closed_loop=closed, tip_columns="px,py,pz", command_columns=["servo_a", "servo_b"])
        for key in ("tracking_rmse_mm", "tracking_rmse_true_mm", "max_error_mm", "clamped_steps"):
            assert got[key] == want[key], key
    with pytest.raises(ValueError, match=r"map other names with tip_columns= and command_columns="):
        tendon_ik.track(est, "lines", laps=1)
    with pytest.raises(ValueError, match=r"mapping the model's columns onto the robot: tip_columns: column 'qq' is not among the model's inputs"):
        tendon_ik.track(est, "lines", laps=1, tip_columns="px,py,qq")
    with pytest.raises(ValueError, match=r"the constant-curvature IK \(model=None\) has none"):
        tendon_ik.track(None, "lines", laps=1, tip_columns="px,py,pz")
    with pytest.raises(ValueError, match=r"track: tip_columns\[2\] = 3 \(int\): expected a name"):
        tendon_ik.track(est, "lines", laps=1, tip_columns=["px", "py", 3])


def test_predict_path_runs_free_as_the_cli_predicts_a_file(cli, both_ways, tmp_path):
    """A path of targets gets the commands `tendon-ik predict` writes: the
    model fed its own earlier predictions (a static model: `predict`)."""
    model = tmp_path / "m.json"
    cli("train", "--data", both_ways[0], "--model", "elm", "--hidden", 30, "--history", "prev-command,direction,lag=3",
        "--out", model)
    est = tendon_ik.load(model)
    judge = read_csv(both_ways[1])
    targets = tmp_path / "targets.csv"
    X = columns(judge, TIP)[:400]
    np.savetxt(targets, X, delimiter=",", header="x_mm,y_mm,z_mm", comments="", fmt="%.17g")
    out = tmp_path / "commands.csv"
    cli("predict", "--model", model, "--input", targets, "--out", out)
    want = columns(read_csv(out), SERVOS)
    got = est.predict_path(X)
    assert np.array_equal(got, want)
    # The previous command is the model's own: not the recorded one.
    rows, Q = est.history_queries(X, columns(judge, SERVOS)[:400], judge["t_s"][:400])
    assert not np.array_equal(est.predict(Q), got[rows])
    static = tendon_ik.KNN(3).fit(X, columns(judge, SERVOS)[:400])
    assert np.array_equal(static.predict_path(X[:50]), static.predict(X[:50]))
    with pytest.raises(ValueError, match=r"path has 8 values per row, the model's tip has 3 \(x_mm, y_mm, z_mm\)"):
        est.predict_path(Q)


def test_history_queries_refuse_values_that_are_not_finite(xy):
    """A NaN tip became a NaN direction in the queries handed back."""
    X, Y = xy
    est = tendon_ik.KNN(2, history="direction").fit(X, Y)
    bad = X.copy()
    bad[4, 1] = np.nan
    with pytest.raises(ValueError, match=r"^history_queries: X\[4, 1\] \('y_mm'\) is NaN: expected a finite number$"):
        est.history_queries(bad, Y)


def test_history_options_without_a_term_and_tiny_weights_are_refused(xy):
    """`lag=5` alone used to fit a static model; a weight of 1e-310 failed later with a garbled message."""
    X, Y = xy
    for spec in ("lag=5", "weight=0.5", "lag=5,weight=2"):
        with pytest.raises(ValueError, match=r"history options '.*' without a term: give prev-command, prev-tip, direction or tangent"):
            tendon_ik.KNN(2, history=spec).fit(X, Y)
    with pytest.raises(ValueError, match=r"history weight '1e-310': expected a number from 0.01 to 100"):
        tendon_ik.KNN(2, history="direction,weight=1e-310").fit(X, Y)


def test_history_queries_refuse_a_motion_that_overflows(xy):
    """Finite tips of +-1e308 gave a -inf direction, handed back silently."""
    X, Y = xy
    est = tendon_ik.KNN(2, history="direction").fit(X, Y)
    bad = X.copy()
    bad[4, 0], bad[5, 0] = 1e308, -1e308
    with pytest.raises(ValueError, match=r"^X\[5\]: the tip's motion since X\[4\] is not a finite number"):
        est.history_queries(bad, Y)
