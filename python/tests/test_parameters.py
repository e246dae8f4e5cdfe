"""Parameters of the wrong type are refused by name, never coerced: a
`closed_loop="false"` that ran the closed loop, a `k=2.5` that fitted k = 2
or a negative seed that surfaced as numpy's OverflowError would each hide
a mistake behind a plausible result."""

import numpy as np
import pytest

import tendon_ik


@pytest.mark.parametrize(
    "make,message",
    [
        (lambda: tendon_ik.KNN(k=2.5), r"^KNN: k = 2.5 \(float\): expected a whole number of at least 1, or None$"),
        (lambda: tendon_ik.KNN(k=True), r"^KNN: k = True \(bool\): expected a whole number of at least 1, or None$"),
        (lambda: tendon_ik.GMR(components="3"), r"^GMR: components = '3' \(str\): expected a whole number"),
        (lambda: tendon_ik.ELM(hidden=-1), r"^ELM: hidden = -1: expected a whole number of at least 1, or None$"),
        (lambda: tendon_ik.LWR(k=0), r"^LWR: k = 0: expected a whole number of at least 1, or None$"),
        (lambda: tendon_ik.KNN(2, seed=-1), r"^KNN: seed = -1: expected a whole number from 0 to 18446744073709551615$"),
        (lambda: tendon_ik.KNN(2, seed=2**64), r"^KNN: seed = 18446744073709551616: expected a whole number from 0 to"),
        (lambda: tendon_ik.KNN(2, dedup="no"), r"^KNN: dedup = 'no' \(str\): expected True or False$"),
        (lambda: tendon_ik.KNN(2, test_fraction="0.1"), r"^KNN: test_fraction = '0.1' \(str\): expected a number$"),
        (lambda: tendon_ik.KNN(2, test_fraction=True), r"^KNN: test_fraction = True \(bool\): expected a number$"),
    ],
)
def test_estimator_parameters_of_the_wrong_kind_are_refused_at_fit(xy, make, message):
    est = make()  # scikit-learn's rule: the constructor stores, `fit` checks
    with pytest.raises(ValueError, match=message):
        est.fit(*xy)


def test_numpy_scalars_are_whole_numbers_and_flags(xy):
    est = tendon_ik.KNN(k=np.int64(3), seed=np.uint64(7), dedup=np.bool_(False), test_fraction=np.float32(0.25)).fit(*xy)
    assert est.hyperparameters_["k"] == 3
    assert len(est.predict(xy[0][:4])) == 4


@pytest.mark.parametrize(
    "call,message",
    [
        (lambda: tendon_ik.collect(samples=2.5, seed=1), r"^collect: samples = 2.5 \(float\): expected a whole number"),
        (lambda: tendon_ik.collect(samples=2000, seed=-1), r"^collect: seed = -1: expected a whole number from 0 to"),
        (lambda: tendon_ik.collect(samples=2000, seed=1, settle="no"), r"^collect: settle = 'no' \(str\): expected True or False$"),
        (lambda: tendon_ik.track(None, "circle", closed_loop="false"), r"^track: closed_loop = 'false' \(str\): expected True or False$"),
        (lambda: tendon_ik.track(None, "circle", laps=-1), r"^track: laps = -1: expected a whole number of at least 1$"),
        (lambda: tendon_ik.track(None, "circle", warmup_laps=1.5), r"^track: warmup_laps = 1.5 \(float\): expected a whole number"),
        (lambda: tendon_ik.track(None, "circle", radius_mm="30"), r"^track: radius_mm = '30' \(str\): expected a number$"),
        (lambda: tendon_ik.track(None, "circle", seed=-2), r"^track: seed = -2: expected a whole number from 0 to"),
        (lambda: tendon_ik.VirtualRobot(seed=-1), r"^VirtualRobot: seed = -1: expected a whole number from 0 to"),
        (lambda: tendon_ik.VirtualRobot().reset(seed=1.5), r"^VirtualRobot.reset: seed = 1.5 \(float\): expected a whole number"),
        (lambda: tendon_ik.VirtualRobot().step("30", 0.0, 20.0, 0.0325), r"^VirtualRobot.step: right_deg = '30' \(str\): expected a number$"),
        (lambda: tendon_ik.VirtualRobot().step(30.0, 0.0, 20.0, True), r"^VirtualRobot.step: dt_s = True \(bool\): expected a number$"),
    ],
)
def test_workflow_parameters_of_the_wrong_kind_are_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_workflow_numbers_accept_numpy_scalars():
    out = tendon_ik.collect(samples=np.int32(2000), seed=np.uint8(3), settle=np.bool_(True))
    assert len(out["t_s"]) > 0
    robot = tendon_ik.VirtualRobot(seed=np.int64(2))
    measured, true = robot.step(np.float32(10.0), 0, 20, 0.0325)
    assert len(measured) == 3 and len(true) == 3


def test_reproduce_refuses_a_flag_of_the_wrong_kind_before_writing(tmp_path):
    out = tmp_path / "never"
    with pytest.raises(ValueError, match=r"^reproduce: quick = 'yes' \(str\): expected True or False$"):
        tendon_ik.reproduce(out, quick="yes")
    assert not out.exists()
