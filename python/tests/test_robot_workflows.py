"""The robot, collect, track and reproduce give the CLI's numbers."""

import json

import numpy as np
import pytest

import tendon_ik
from conftest import read_csv


def test_collect_is_the_clis_table(data):
    got = tendon_ik.collect(samples=1500, seed=3)
    assert list(got) == list(data)
    for c in data:
        np.testing.assert_array_equal(got[c], data[c], err_msg=c)


def test_robot_steps_replay_collect_bit_for_bit():
    """Stepping the robot with collect's applied commands at its sample period
    gives collect's measured and true tip: the same `step`, driven from Python.
    Without the settling waits, whose steps are not rows of the table."""
    data = tendon_ik.collect(samples=1500, seed=3, settle=False)
    robot = tendon_ik.VirtualRobot(seed=3)
    dt = data["t_s"][1] - data["t_s"][0]
    for i in range(300):
        measured, true = robot.step(data["right"][i], data["left"][i], data["insertion_mm"][i], dt)
        assert measured == (data["x_mm"][i], data["y_mm"][i], data["z_mm"][i]), i
        assert true == (data["x_true_mm"][i], data["y_true_mm"][i], data["z_true_mm"][i]), i
    assert robot.step_index == 300


def test_robot_params_and_toml():
    paper = tendon_ik.VirtualRobot()
    quiet = tendon_ik.VirtualRobot({"effects": {"tracker_noise": False, "tracker_distortion": False}})
    assert quiet.params["effects"]["tracker_noise"] is False
    assert quiet.params["effects"]["friction"] == paper.params["effects"]["friction"]
    m, t = quiet.step(30.0, 0.0, 20.0, 0.03)
    assert m == t  # without the tracker's noise and distortion the measurement is the tip
    # A positive right command bends toward +y (the library's doc example).
    for _ in range(100):
        _, t = paper.step(30.0, 0.0, 20.0, 0.03)
    # Gravity along -z (the robot horizontal) sags the tip below the bending plane.
    assert t[1] > 5.0 and t[2] < 0.0


def test_track_is_the_clis_run(cli, data_csv, tmp_path):
    model = tmp_path / "knn.json"
    cli("train", "--data", data_csv, "--model", "knn", "--k", 2, "--out", model)
    for args, py in [
        ((), dict()),
        (("--model", model), dict(model=tendon_ik.load(model))),
        (("--model", model, "--trajectory", "figure-eight", "--closed-loop"), dict(model=tendon_ik.load(model), trajectory="figure-eight", closed_loop=True)),
    ]:
        want = json.loads(cli("track", "--laps", 1, "--json", *args).stdout)
        got = tendon_ik.track(laps=1, **py)
        assert got["tracking_rmse_mm"] == want["tracking_rmse_mm"]
        assert got["tracking_rmse_true_mm"] == want["tracking_rmse_true_mm"]
        assert got["max_error_mm"] == want["max_error_mm"]
        assert got["clamped_steps"] == want["clamped_steps"]
        assert got["unreachable_steps"] == want["unreachable_steps"]
        assert len(got["steps"]["t_s"]) == want["samples"]


def test_track_an_array_trajectory_and_refuse_a_mirrored_model(xy):
    t = np.linspace(0.0, 10.0, 50)
    rows = np.column_stack([t, np.full_like(t, 45.0), 10 * np.sin(t), 10 * np.cos(t)])
    r = tendon_ik.track(None, rows, laps=1)
    assert np.isfinite(r["tracking_rmse_mm"]) and r["ik"] == "cc"
    assert r["unreachable_steps"] == 0
    far = tendon_ik.track(None, np.array([[0.0, 45, 0, 0], [4, 45, 200, 0], [8, 45, 0, 0]]), laps=1)
    assert far["unreachable_steps"] > len(far["steps"]["t_s"]) // 2
    mirrored = tendon_ik.KNN(2, outputs="left,right").fit(*xy)
    with pytest.raises(ValueError, match="tracking needs a model from the tip"):
        tendon_ik.track(mirrored)


def without_times(tree):
    """The table without wall times, the one thing two runs differ in."""
    if isinstance(tree, dict):
        return {k: without_times(v) for k, v in tree.items() if not k.endswith("time_s")}
    if isinstance(tree, list):
        return [without_times(v) for v in tree]
    return tree


def test_reproduce_quick_writes_the_clis_table(cli, tmp_path):
    table = tendon_ik.reproduce(tmp_path / "py", quick=True, seed=2, hysteresis=True)
    cli("reproduce", "--quick", "--seed", 2, "--quiet", "--hysteresis", "on", "--out", tmp_path / "cli")
    for name in ["table1.json", "hysteresis.json"]:
        want = json.loads((tmp_path / "cli" / name).read_text())
        got_file = json.loads((tmp_path / "py" / name).read_text())
        assert without_times(got_file) == without_times(want), name
    assert without_times(got_file)["rows"], "a study with rows"
    assert (tmp_path / "py" / "report.html").exists()
    assert "markdown" in table
    # Quick runs leave the section out unless asked.
    tendon_ik.reproduce(tmp_path / "plain", quick=True, seed=2)
    assert not (tmp_path / "plain" / "hysteresis.md").exists()
    with pytest.raises(ValueError, match="hysteresis = "):
        tendon_ik.reproduce(tmp_path / "bad", quick=True, hysteresis="yes")


def test_a_model_with_history_tracks_as_the_cli_tracks_it(cli, tmp_path):
    """`track` fed a history-aware model the target alone (and panicked on
    the width in a debug build): it must feed the history, as the CLI does,
    open and closed loop."""
    data = tmp_path / "both.csv"
    cli("collect", "--protocol", "bidirectional", "--samples", 4000, "--seed", 2, "--out", data)
    model = tmp_path / "knn_history.json"
    cli("train", "--data", data, "--model", "knn", "--k", 4, "--history", "direction,lag=5", "--out", model)
    for args, closed in [((), False), (("--closed-loop",), True)]:
        want = json.loads(cli("track", "--model", model, "--laps", 1, "--json", *args).stdout)
        got = tendon_ik.track(tendon_ik.load(model), laps=1, closed_loop=closed)
        assert got["tracking_rmse_mm"] == want["tracking_rmse_mm"]
        assert got["tracking_rmse_true_mm"] == want["tracking_rmse_true_mm"]


def test_state_files_resume_and_are_written_as_the_clis(cli, tmp_path):
    """`state=` is `--state`: the same seeds from the same start leave the
    same file, byte for byte, whether Python or the CLI ran them; a run
    resumes what the last one left."""
    ours, theirs = tmp_path / "py.json", tmp_path / "cli.json"
    tendon_ik.collect(samples=2000, seed=3, state=ours)
    cli("collect", "--samples", 2000, "--seed", 3, "--state", theirs, "--out", tmp_path / "c.csv")
    assert ours.read_bytes() == theirs.read_bytes()
    first = json.loads(ours.read_text())["steps"]
    r = tendon_ik.track(None, "circle", laps=1, seed=4, state=ours)
    want = json.loads(cli("track", "--laps", 1, "--seed", 4, "--state", theirs, "--json").stdout)
    assert r["tracking_rmse_mm"] == want["tracking_rmse_mm"]
    assert ours.read_bytes() == theirs.read_bytes()
    assert json.loads(ours.read_text())["steps"] > first
    # A used robot tracks differently from a new one (its tendons have crept).
    new = tendon_ik.track(None, "circle", laps=1, seed=4)
    assert new["tracking_rmse_mm"] != r["tracking_rmse_mm"]


def test_reproduce_refuses_a_state_inside_the_folder_it_replaces(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "table1.json").write_text("{}")  # a previous run's folder
    state = out / "state.json"
    tendon_ik.collect(samples=2000, seed=1, state=state)
    before = state.read_bytes()
    with pytest.raises(ValueError, match=r"state .*state.json lies inside the results folder .*res: a run replaces the whole folder"):
        tendon_ik.reproduce(out, quick=True, state=state)
    assert state.read_bytes() == before


def test_a_stepped_robot_saves_its_state_and_resumes_from_it(cli, tmp_path):
    """`save_state` writes what `collect --state` reads, and
    `VirtualRobot(state=...)` resumes a file `collect` wrote: the step count
    carries over, and so does the wear (the first step of a worn robot puts
    the true tip elsewhere than a new robot's)."""
    robot = tendon_ik.VirtualRobot(seed=1)
    for k in range(40):
        robot.step(20.0 * np.sin(0.1 * k), 10.0, 20.0, 0.0325)
    path = tmp_path / "stepped.json"
    robot.save_state(path)
    assert json.loads(path.read_text())["steps"] == 40
    cli("collect", "--samples", 2000, "--seed", 2, "--state", path, "--out", tmp_path / "c.csv")
    used = tendon_ik.VirtualRobot(seed=3, state=path)
    assert used.step_index == json.loads(path.read_text())["steps"] > 40
    new = tendon_ik.VirtualRobot(seed=3)
    assert used.step(0.0, 0.0, 20.0, 0.0325)[1] != new.step(0.0, 0.0, 20.0, 0.0325)[1]
    with pytest.raises(OSError, match="missing.json"):
        tendon_ik.VirtualRobot(state=tmp_path / "missing.json")


@pytest.mark.parametrize(
    "py,args",
    [
        (dict(protocol="bidirectional", samples=6000, seed=2), ("--protocol", "bidirectional", "--samples", 6000, "--seed", 2)),
        (dict(protocol="babble", speeds=[1.5], samples=3000, seed=4), ("--protocol", "babble", "--speeds", "1.5", "--samples", 3000, "--seed", 4)),
        (dict(samples=2000, seed=1, tube_mm=[0.0, 14.0]), ("--samples", 2000, "--seed", 1, "--tube-mm", "0,14")),
    ],
)
def test_collect_runs_every_protocol_as_the_cli(cli, tmp_path, py, args):
    """The both-ways data of the hysteresis work, from Python: `protocol`,
    `speeds` and `tube_mm` are `collect`'s flags, the same columns to the bit."""
    out = tmp_path / "c.csv"
    cli("collect", "--out", out, *args)
    want = read_csv(out)
    got = tendon_ik.collect(**py)
    assert list(got) == list(want)
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)


def test_collect_takes_the_protocols_own_sample_count_and_refuses_bad_ones():
    # Without `samples`, as many as keep the paper's sample period: the
    # paper's 20,000, and three times that both ways at speeds 1 and 2.
    assert len(tendon_ik.collect(seed=1)["t_s"]) == 20_000
    with pytest.raises(ValueError, match=r"^collect: protocol = 'sideways' \(str\): expected one of paper, bidirectional, babble$"):
        tendon_ik.collect(protocol="sideways")
    with pytest.raises(ValueError, match="speeds shape the bidirectional and babble protocols, not the paper's"):
        tendon_ik.collect(speeds=[2.0])
    with pytest.raises(ValueError, match=r"collect parameter `speeds` = 50: each speed must be in \[0.05, 20\]"):
        tendon_ik.collect(protocol="bidirectional", speeds=[50.0], samples=100)
    with pytest.raises(ValueError, match=r"^collect: speeds\[1\] = 'fast' \(str\): expected a number$"):
        tendon_ik.collect(protocol="babble", speeds=[1.0, "fast"])


def test_a_trajectory_array_names_its_bad_values_by_index():
    """A NaN point was tracked, and the run failed on "the model's commands
    are not finite"; a time out of order was "trajectory file trajectory,
    row 8" for trajectory[6]."""
    rows = np.c_[np.arange(10) * 0.05, np.full(10, 40.0), np.zeros(10), np.zeros(10)]
    rows[4, 2] = np.nan
    with pytest.raises(ValueError, match=r"^trajectory\[4, 2\] \('y_mm'\) is NaN: expected a finite number$"):
        tendon_ik.track(None, rows)
    rows[4, 2] = 0.0
    rows[6, 0] = rows[5, 0]
    with pytest.raises(ValueError, match=r"^trajectory\[6, 0\] \('t_s'\) = 0.25 is not after trajectory\[5, 0\] = 0.25: rows must be in increasing time$"):
        tendon_ik.track(None, rows)
