"""Pickling through the model file, and bad input as Python exceptions with
the library's messages."""

import pickle

import numpy as np
import pytest

import tendon_ik


@pytest.mark.parametrize("cls,value", [(tendon_ik.KNN, 2), (tendon_ik.GMR, 3), (tendon_ik.ELM, 30)])
def test_pickle_round_trip_predicts_the_same_bits(xy, cls, value):
    X, Y = xy
    est = cls(value).fit(X, Y)
    back = pickle.loads(pickle.dumps(est))
    assert back.get_params() == est.get_params()
    assert back.model_.to_json() == est.model_.to_json()
    np.testing.assert_array_equal(back.predict(X[:50]), est.predict(X[:50]))
    assert back.test_scores_ == est.test_scores_


def test_unfitted_pickles_and_refuses_to_predict(xy):
    est = pickle.loads(pickle.dumps(tendon_ik.KNN(3)))
    assert est.k == 3
    with pytest.raises(tendon_ik.NotFittedError, match="not fitted yet"):
        est.predict(xy[0])


def test_bad_training_rows_name_the_row_and_column(xy):
    X, Y = xy[0].copy(), xy[1]
    X[4, 1] = np.nan
    with pytest.raises(ValueError, match=r"^X\[4, 1\] \('y_mm'\) is NaN: expected a finite number$"):
        tendon_ik.KNN(2).fit(X, Y)
    with pytest.raises(ValueError, match="X has 3 rows but y has"):
        tendon_ik.KNN(2).fit(X[:3], Y)
    with pytest.raises(ValueError, match="test-fraction 0.95 is outside"):
        tendon_ik.KNN(2, test_fraction=0.95).fit(xy[0], Y)
    with pytest.raises(ValueError, match=r"^row 1 of X and y repeats row 0 exactly in every value: a sample logged twice biases the fit; remove it or set dedup=True$"):
        tendon_ik.KNN(2).fit(np.vstack([xy[0][:1], xy[0][:3]]), np.vstack([Y[:1], Y[:3]]))
    with pytest.raises(ValueError, match="cannot fit knn|k"):
        tendon_ik.KNN(0).fit(xy[0], Y)


def test_bad_queries_are_refused(xy):
    est = tendon_ik.KNN(2).fit(*xy)
    with pytest.raises(ValueError, match=r"X has 2 features, but KNN is expecting 3 features as input \(x_mm, y_mm, z_mm\)"):
        est.predict(xy[0][:, :2])
    q = xy[0][:3].copy()
    q[2, 0] = np.inf
    with pytest.raises(ValueError, match=r"^X\[2, 0\] \('x_mm'\) is inf: expected a finite number$"):
        est.predict(q)
    # KNN has a spread (its neighbours'); a single ELM has none.
    assert est.predict(xy[0][:3], return_std=True)[1].shape == (3, 2)
    elm = tendon_ik.ELM(25).fit(*xy)
    with pytest.raises(ValueError, match="has no predictive standard deviation"):
        elm.predict(xy[0][:3], return_std=True)


def test_model_files_errors(tmp_path):
    with pytest.raises(OSError, match="missing.json"):
        tendon_ik.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "tendon-ik-model", "format_version": 99}')
    with pytest.raises(ValueError, match="bad.json"):
        tendon_ik.load(bad)


def test_model_paths_that_are_not_paths_are_refused(tmp_path, monkeypatch, xy):
    """save(None) wrote a file named 'None', save(b"m.json") one named "b'm.json'"."""
    monkeypatch.chdir(tmp_path)
    est = tendon_ik.KNN(2).fit(*xy)
    for bad in (None, 5, b"m.json"):
        with pytest.raises(TypeError, match=r"KNN.save: path = .*: expected a str or os.PathLike"):
            est.save(bad)
        with pytest.raises(TypeError, match=r"^load: path = .*: expected a str or os.PathLike"):
            tendon_ik.load(bad)
    assert list(tmp_path.iterdir()) == []
    est.save(tmp_path / "m.json")
    assert tendon_ik.load(str(tmp_path / "m.json")).k == 2


def test_robot_errors():
    with pytest.raises(ValueError, match="joint_pitch_mm"):
        tendon_ik.VirtualRobot({"joint_pitch_mm": 0.0})
    with pytest.raises(ValueError, match="no_such_field"):
        tendon_ik.VirtualRobot({"no_such_field": 1.0})
    r = tendon_ik.VirtualRobot()
    with pytest.raises(ValueError, match="right_deg"):
        r.step(float("nan"), 0.0, 20.0, 0.03)


@pytest.mark.parametrize("cls,value", [(tendon_ik.KNN, 2), (tendon_ik.ELM, 30), (tendon_ik.LWR, 24)])
def test_every_layout_of_a_query_predicts_the_bits_of_the_fast_path(xy, cls, value):
    # `predict` passes a C-contiguous float64 matrix straight through and one
    # row by the single-row path; every other layout is converted first, and
    # a wrong width is refused either way with the same message.
    X, Y = xy
    est = cls(value).fit(X, Y)
    rows = np.ascontiguousarray(X[:7])
    want = est.predict(rows)
    assert want.shape == (7, 2) and want.flags.c_contiguous
    swapped = rows.astype(rows.dtype.newbyteorder(">"))
    for other in (np.asfortranarray(rows), rows.tolist(), swapped):
        np.testing.assert_array_equal(est.predict(other), want)
    for i in (0, 6):
        one = rows[i : i + 1]
        got = est.predict(one)
        assert got.shape == (1, 2) and got.flags.writeable
        np.testing.assert_array_equal(got, want[i : i + 1])
        np.testing.assert_array_equal(est.predict(one.tolist()), want[i : i + 1])
        np.testing.assert_array_equal(est.predict_one(rows[i]), want[i])
    strided = np.repeat(rows, 2, axis=0)[::2]
    assert not strided.flags.c_contiguous
    np.testing.assert_array_equal(est.predict(strided), want)
    for bad in (np.ascontiguousarray(X[:3, :2]), X[:3, :2].tolist()):
        with pytest.raises(ValueError, match="X has 2 features, but .* is expecting 3 features"):
            est.predict(bad)


def test_errors_name_values_by_their_numpy_index(xy):
    """Python counts from 0: an error named X's rows from 1 ("inputs row
    5" for X[4]), and a batch prediction named no row at all, while the
    same messages counted a query's values from 0."""
    X, Y = xy[0].copy(), xy[1].copy()
    Y[6, 1] = np.inf
    with pytest.raises(ValueError, match=r"^y\[6, 1\] \('left'\) is inf: expected a finite number$"):
        tendon_ik.KNN(2).fit(X, Y)
    X[3, 2] = 1e308
    with pytest.raises(ValueError, match=r"^X\[3, 2\] \('z_mm'\) is 1e308: beyond"):
        tendon_ik.KNN(2).fit(X, xy[1])
    est = tendon_ik.KNN(2).fit(*xy)
    q = xy[0][:20].copy()
    q[13, 2] = np.nan
    for call in (est.predict, lambda a: est.predict(a, return_std=True), est.novelty):
        with pytest.raises(ValueError, match=r"^X\[13, 2\] \('z_mm'\) is NaN: expected a finite number$"):
            call(q)
    far = xy[0][:20].copy()
    far[11, 0] = 1e200
    with pytest.raises(ValueError, match=r"^X\[11, 0\] \('x_mm'\) is 1e200: .* half-ranges of the training inputs"):
        est.predict(far)
    hist = tendon_ik.KNN(2, history="direction").fit(*xy)
    with pytest.raises(ValueError, match=r"^X\[13, 2\] \('z_mm'\) is NaN: expected a finite number$"):
        hist.predict_path(q)
    t = np.arange(len(xy[0]), dtype=float)
    t[8] = np.nan
    with pytest.raises(ValueError, match=r"^t_s\[8\] = NaN is not a finite number$"):
        tendon_ik.KNN(2, history="direction").fit(*xy, t)


def test_text_and_times_are_refused_not_converted(xy):
    """Numeric strings and datetimes were turned into numbers; scikit-learn refuses them."""
    X, Y = xy
    for bad in (X.astype(str), X.astype(object).astype(str).astype(object), X.astype("datetime64[s]")):
        with pytest.raises(ValueError, match=r"^X: dtype .* holds text or times, not numbers"):
            tendon_ik.KNN(2).fit(bad, Y)
    est = tendon_ik.KNN(2).fit(X, Y)
    with pytest.raises(ValueError, match=r"holds text or times"):
        est.predict(X[:3].astype(str))
