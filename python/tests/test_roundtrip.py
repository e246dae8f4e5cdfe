"""The CLI and Python read and write the same model files, bit for bit."""

import json

import numpy as np
import pytest

import tendon_ik
from conftest import read_csv


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def targets_csv(tmp_path, X):
    path = tmp_path / "targets.csv"
    with open(path, "w") as f:
        f.write("x_mm,y_mm,z_mm\n")
        for r in X:
            f.write(",".join(repr(float(v)) for v in r) + "\n")
    return path


def without_time(path):
    m = json.loads(open(path).read())
    m.pop("train_time_s")
    return m


CASES = [("knn", "--k", 2, tendon_ik.KNN), ("gmr", "--components", 3, tendon_ik.GMR), ("elm", "--hidden", 25, tendon_ik.ELM), ("lwr", "--k", 24, tendon_ik.LWR)]


@pytest.mark.parametrize("kind,flag,value,cls", CASES)
def test_a_cli_model_predicts_the_same_bits_in_python(cli, data_csv, xy, tmp_path, kind, flag, value, cls):
    model = tmp_path / "m.json"
    cli("train", "--data", data_csv, "--model", kind, flag, value, "--seed", 4, "--out", model)
    X = xy[0][::7] + 0.25  # off the training rows
    std_flag = [] if kind == "elm" else ["--std"]  # a single ELM has no spread
    cli("predict", *std_flag, "--model", model, "--input", targets_csv(tmp_path, X), "--out", tmp_path / "p.csv")
    want = read_csv(tmp_path / "p.csv")
    est = tendon_ik.load(model)
    assert isinstance(est, cls) and getattr(est, cls._param) == value
    got = est.predict(X)
    np.testing.assert_array_equal(bits(got), bits(np.column_stack([want["right"], want["left"]])))
    if kind == "gmr":
        _, std = est.predict(X, return_std=True)
        np.testing.assert_array_equal(bits(std), bits(np.column_stack([want["right_std"], want["left_std"]])))
    column = "novelty_log_density" if kind == "gmr" else "novelty_distance"
    np.testing.assert_array_equal(bits(est.novelty(X)), bits(want[column]))


@pytest.mark.parametrize("kind,flag,value,cls", CASES)
def test_a_python_model_is_the_cli_model_and_predicts_the_same_bits(cli, data_csv, xy, tmp_path, kind, flag, value, cls):
    X, Y = xy
    est = cls(value, seed=4).fit(X, Y)
    est.save(tmp_path / "py.json")
    cli("train", "--data", data_csv, "--model", kind, flag, value, "--seed", 4, "--out", tmp_path / "cli.json")
    # The same rows, seed and hyperparameter give the same file but the fit's wall time.
    assert without_time(tmp_path / "py.json") == without_time(tmp_path / "cli.json")
    Q = X[::5] - 0.5
    cli("predict", "--model", tmp_path / "py.json", "--input", targets_csv(tmp_path, Q), "--out", tmp_path / "p.csv")
    want = read_csv(tmp_path / "p.csv")
    np.testing.assert_array_equal(bits(est.predict(Q)), bits(np.column_stack([want["right"], want["left"]])))
    # train --json reports the same test scores as the estimator.
    r = json.loads(cli("train", "--data", data_csv, "--model", kind, flag, value, "--seed", 4, "--out", tmp_path / "again.json", "--json").stdout)
    assert r["test"] == est.test_scores_


def without_times(tree):
    """A report without its wall times (`*_time_s`), which differ run to run."""
    if isinstance(tree, dict):
        return {k: without_times(v) for k, v in tree.items() if not k.endswith("_time_s")}
    if isinstance(tree, list):
        return [without_times(v) for v in tree]
    return tree


def test_selection_matches_the_cli(cli, data_csv, xy, tmp_path):
    est = tendon_ik.KNN(seed=2).fit(*xy)
    r = json.loads(cli("train", "--data", data_csv, "--model", "knn", "--seed", 2, "--out", tmp_path / "k.json", "--json").stdout)
    assert without_times(est.selected_) == without_times(r["selected"])
    assert est.hyperparameters_ == r["hyperparameters"]


def test_the_file_is_the_bytes_save_writes(xy, tmp_path):
    est = tendon_ik.KNN(2).fit(*xy)
    est.save(tmp_path / "m.json")
    assert (tmp_path / "m.json").read_bytes() == est.model_.to_json()
