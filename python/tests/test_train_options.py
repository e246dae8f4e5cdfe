"""The estimators take `train`'s other flags: each fit equals `tendon-ik
train` with the same flags on the same rows, to the model file."""

import json

import numpy as np
import pytest

import tendon_ik


def without_time(model_json: bytes):
    v = json.loads(model_json)
    v.pop("train_time_s")
    return v


CASES = [
    (tendon_ik.ELM(30, ensemble=3, linear=True), ["--model", "elm", "--hidden", 30, "--ensemble", 3, "--linear"]),
    (tendon_ik.ELM(range=[10, 20], repeats=2, ridge_criterion="press"),
     ["--model", "elm", "--range", "10,20", "--repeats", 2, "--ridge-criterion", "press"]),
    (tendon_ik.LWR(16, kernel="gaussian", ridge=1e-3, degree=0),
     ["--model", "lwr", "--k", 16, "--kernel", "gaussian", "--ridge", 1e-3, "--degree", 0]),
    (tendon_ik.GMR(3, seeding="greedy"), ["--model", "gmr", "--components", 3, "--seeding", "greedy"]),
    (tendon_ik.KNN(range=[2, 4, 8], folds=3, validation="random", scoring="tip", refit=False),
     ["--model", "knn", "--range", "2,4,8", "--folds", 3, "--validation", "random", "--score", "tip", "--no-refit"]),
    (tendon_ik.GMR(range=[1, 2, 3], time_budget_s=60.0), ["--model", "gmr", "--range", "1-3", "--time-budget-s", 60]),
]


@pytest.mark.parametrize("est, flags", CASES, ids=[" ".join(map(str, f)) for _, f in CASES])
def test_options_fit_as_train_with_the_flags(cli, data_csv, xy, tmp_path, est, flags):
    X, Y = xy
    model = tmp_path / "m.json"
    report = json.loads(cli("train", "--data", data_csv, *flags, "--out", model, "--json").stdout)
    est.fit(X, Y)
    assert without_time(est.model_.to_json()) == without_time(model.read_bytes())
    assert est.test_scores_ == report["test"]
    assert (est.selected_ or {}).get("value") == (report["selected"] or {}).get("value")


def test_an_ensemble_gives_the_elm_a_standard_deviation(xy):
    X, Y = xy
    with pytest.raises(ValueError, match=r"has no predictive standard deviation"):
        tendon_ik.ELM(30).fit(X, Y).predict(X[:5], return_std=True)
    mean, std = tendon_ik.ELM(30, ensemble=4).fit(X, Y).predict(X[:5], return_std=True)
    assert mean.shape == std.shape == (5, 2)
    assert np.all(std > 0)


def test_no_refit_keeps_the_held_out_rows_out(xy):
    X, Y = xy
    kept = tendon_ik.KNN(4, refit=False).fit(X, Y)
    refit = tendon_ik.KNN(4).fit(X, Y)
    assert kept.model_.training_rows < refit.model_.training_rows == len(X)


@pytest.mark.parametrize(
    "est, message",
    [
        (tendon_ik.LWR(8, kernel="box"), r"kernel: .*box"),
        (tendon_ik.LWR(8, degree=2), r"degree"),
        (tendon_ik.GMR(2, seeding="best"), r"seeding = \"best\": expected plain, greedy or both"),
        (tendon_ik.GMR(2, seeding=3), r"GMR: seeding = 3 \(int\): expected a name"),
        (tendon_ik.ELM(10, ensemble=0), r"ELM: ensemble = 0: expected a whole number of at least 1"),
        (tendon_ik.ELM(10, linear="yes"), r"ELM: linear = 'yes' \(str\): expected True or False"),
        (tendon_ik.ELM(ridge_criterion="loo"), r"ridge_criterion = \"loo\": expected gcv or press"),
        (tendon_ik.KNN(range=[0, 2]), r"KNN: range\[0\] = 0: expected a whole number of at least 1"),
        (tendon_ik.KNN(range=5), r"KNN: range = 5 \(int\): expected a sequence of whole numbers"),
        (tendon_ik.KNN(folds=0), r"KNN: folds = 0"),
        (tendon_ik.KNN(validation="shuffled"), r"validation: "),
        (tendon_ik.KNN(scoring="r2"), r"score: "),
        (tendon_ik.KNN(refit="no"), r"KNN: refit = 'no' \(str\): expected True or False"),
    ],
)
def test_bad_options_are_refused_naming_them(xy, est, message):
    X, Y = xy
    with pytest.raises(ValueError, match=message):
        est.fit(X, Y)


def test_a_loaded_model_carries_its_own_flags(xy, tmp_path):
    """`load` sets the flags the model file records, so `clone(...).fit`
    refits the same learner."""
    X, Y = xy
    for est in (tendon_ik.LWR(16, kernel="gaussian", ridge=1e-3, degree=0), tendon_ik.ELM(30, ensemble=3, linear=True),
                tendon_ik.GMR(3, seeding="greedy")):
        est.fit(X, Y)
        path = tmp_path / "m.json"
        est.save(path)
        back = tendon_ik.load(path)
        for name in type(est)._own:
            if name not in ("repeats", "ridge_criterion"):
                assert getattr(back, name) == getattr(est, name), name
        sklearn = pytest.importorskip("sklearn")
        again = sklearn.base.clone(back).set_params(test_fraction=0.1).fit(X, Y)
        assert without_time(again.model_.to_json()) == without_time(est.model_.to_json())
