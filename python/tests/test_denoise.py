"""`denoise` smooths as `train --denoise` does: the CLI's model from the same
rows, and scipy's Savitzky-Golay filter within each segment."""

import json

import numpy as np
import pytest

import tendon_ik
from conftest import read_csv

TIP = ("x_mm", "y_mm", "z_mm")


def without_time(model_json: bytes):
    v = json.loads(model_json)
    v.pop("train_time_s")
    return v


def test_a_fit_on_denoised_columns_is_train_denoise(cli, data_csv, data, tmp_path):
    model = tmp_path / "m.json"
    cli("train", "--data", data_csv, "--model", "knn", "--k", 4, "--denoise", "--out", model)
    smooth = tendon_ik.denoise(data)
    X = np.column_stack([smooth[c] for c in TIP])
    Y = np.column_stack([smooth[c] for c in ("right", "left")])
    est = tendon_ik.KNN(4).fit(X, Y)
    assert without_time(est.model_.to_json()) == without_time(model.read_bytes())
    # Only the tip moved; the input is not changed in place.
    assert not np.array_equal(smooth["x_mm"], data["x_mm"])
    assert np.array_equal(smooth["right"], data["right"]) and np.array_equal(smooth["t_s"], data["t_s"])
    assert np.array_equal(read_csv(data_csv)["x_mm"], data["x_mm"])


def test_each_segment_is_scipys_savitzky_golay(data):
    signal = pytest.importorskip("scipy.signal")
    n = len(data["t_s"])
    labels = np.repeat(np.arange(n // 100 + 1), 100)[:n]
    labels[-7:] = 99  # a run shorter than the window stays as it is
    for window, order in [(11, 2), (7, 3)]:
        out = tendon_ik.denoise(data, ["y_mm", "z_mm"], segments=labels, window=window, order=order)
        for c in ("y_mm", "z_mm"):
            for lab in np.unique(labels):
                rows = labels == lab
                if rows.sum() < window:
                    assert np.array_equal(out[c][rows], data[c][rows])
                    continue
                want = signal.savgol_filter(data[c][rows], window, order, mode="interp")
                np.testing.assert_allclose(out[c][rows], want, rtol=0, atol=1e-9)
        assert np.array_equal(out["x_mm"], data["x_mm"])
    whole = tendon_ik.denoise(data, "x_mm", segments="whole")
    np.testing.assert_allclose(whole["x_mm"], signal.savgol_filter(data["x_mm"], 11, 2, mode="interp"), rtol=0, atol=1e-9)
    # A column of data names the segments as an array does.
    labelled = dict(data, run=labels)
    assert np.array_equal(tendon_ik.denoise(labelled, segments="run")["y_mm"], tendon_ik.denoise(data, segments=labels)["y_mm"])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(window=10), r"Savitzky-Golay window 10 must be odd and larger than the order 2"),
        (dict(window=3, order=3), r"window 3 must be odd and larger than the order 3"),
        (dict(columns=["x_mm", "nope"]), r"denoise: data has no column 'nope'"),
        (dict(segments=np.zeros(5)), r"5 segment labels for \d+ rows: give one label per row"),
        (dict(segments="sideways"), r"segments = 'sideways': expected protocol, whole, a column of data or one label per row"),
        (dict(window=11.0), r"denoise: window = 11.0 \(float\): expected a whole number"),
    ],
)
def test_bad_arguments_are_refused_naming_them(data, kwargs, message):
    with pytest.raises(ValueError, match=message):
        tendon_ik.denoise(data, **kwargs)


def test_protocol_segments_need_collects_columns(data):
    tip_only = {c: data[c] for c in TIP}
    with pytest.raises(ValueError, match=r"no column 'right', 'left', 'insertion_mm' \(segments='protocol' needs"):
        tendon_ik.denoise(tip_only)
    assert set(tendon_ik.denoise(tip_only, segments="whole")) == set(TIP)


def test_a_value_that_is_not_finite_is_refused_not_smoothed(data):
    """A NaN in the tip was passed on: spread over its window, or kept in a
    segment shorter than the window."""
    bad = dict(data, x_mm=data["x_mm"].copy())
    bad["x_mm"][10] = np.nan
    with pytest.raises(ValueError, match=r"^denoise: data\['x_mm'\]\[10\] is NaN: expected a finite number$"):
        tendon_ik.denoise(bad)
    bad["x_mm"][10] = np.inf
    with pytest.raises(ValueError, match=r"data\['x_mm'\]\[10\] is inf"):
        tendon_ik.denoise(bad, segments="whole")


def test_high_orders_keep_their_polynomials(data):
    """The weights came from the monomials' normal equations: a straight line came back 84 mm off at order 20 and NaN at 150."""
    n = len(data["t_s"])
    line = dict(data)
    line["y_mm"] = np.linspace(0.0, 50.0, n)
    for window, order in [(21, 20), (61, 30), (201, 150)]:
        out = tendon_ik.denoise(line, ["y_mm"], window=window, order=order)
        np.testing.assert_allclose(out["y_mm"], line["y_mm"], rtol=0, atol=1e-8)
