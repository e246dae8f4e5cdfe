"""tendon-ik from Python: learn the inverse kinematics of tendon-driven
surgical manipulators (Xu, Chen, Lau and Ren, 2016).

- :class:`GMR`, :class:`KNN`, :class:`ELM`: scikit-learn estimators whose
  ``fit`` is ``tendon-ik train`` on in-memory rows and whose ``save`` writes
  the CLI's model file; :func:`load` reads one.
- :class:`VirtualRobot`: the virtual manipulator, stepped command by command.
- :func:`collect`, :func:`track`, :func:`reproduce`: the CLI's ``collect``,
  ``track`` and ``reproduce``.

Everything runs in the Rust library; this package converts arrays and
errors (``ValueError`` with the CLI's messages, ``OSError`` for files).
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional, Sequence, Union

import numpy as np

from . import _check, _native
from ._estimators import DEFAULT_INPUTS, DEFAULT_OUTPUTS, ELM, ESTIMATORS, GMR, KNN, LWR, NotFittedError, from_model, load

__version__ = _native.__version__
#: The model file's layout version this build reads and writes.
FORMAT_VERSION = _native.FORMAT_VERSION

__all__ = [
    "GMR",
    "KNN",
    "LWR",
    "ELM",
    "ESTIMATORS",
    "NotFittedError",
    "VirtualRobot",
    "collect",
    "denoise",
    "from_model",
    "load",
    "reproduce",
    "track",
    "DEFAULT_INPUTS",
    "DEFAULT_OUTPUTS",
    "FORMAT_VERSION",
]


class VirtualRobot:
    """The virtual tendon-driven serpentine manipulator and its state.

    ``VirtualRobot()`` is the paper's robot; ``VirtualRobot({"joint_pitch_mm": 4.0})``
    changes some of its parameters (``effects`` may be given in part, e.g.
    ``{"effects": {"tracker_noise": False}}``); ``VirtualRobot(toml_text)`` or
    ``VirtualRobot("robot.toml")`` reads a full description as ``--robot`` does.
    ``seed`` seeds the EM tracker's session. ``state`` resumes a robot from
    a state file (``collect --state``'s, or :meth:`save_state`'s): its
    wear and actuator history, in a new tracker session.
    """

    def __init__(
        self,
        params: Union[None, Dict[str, Any], str, os.PathLike] = None,
        *,
        seed: int = 0,
        state: Union[None, str, os.PathLike] = None,
    ):
        seed = _check.seed(seed, "VirtualRobot")
        state = _path(state)
        if params is None:
            self._robot = _native.VirtualRobot(seed=seed, state=state)
        elif isinstance(params, dict):
            self._robot = _native.VirtualRobot(params_json=json.dumps(params), seed=seed, state=state)
        elif isinstance(params, os.PathLike) or (isinstance(params, str) and "\n" not in params and params.endswith(".toml")):
            self._robot = _native.VirtualRobot(toml_path=os.fspath(params), seed=seed, state=state)
        elif isinstance(params, str):
            self._robot = _native.VirtualRobot(toml=params, seed=seed, state=state)
        else:
            raise TypeError(f"VirtualRobot: expected None, a dict of parameters, TOML text or a .toml path, got {type(params).__name__}")

    def step(self, right_deg: float, left_deg: float, insertion_mm: float, dt_s: float):
        """Advances ``dt_s`` seconds under the servo and stage command; returns
        ``(measured_tip_mm, true_tip_mm)``, each an ``(x, y, z)`` tuple."""
        w = "VirtualRobot.step"
        return self._robot.step(
            _check.real(right_deg, w, "right_deg"),
            _check.real(left_deg, w, "left_deg"),
            _check.real(insertion_mm, w, "insertion_mm"),
            _check.real(dt_s, w, "dt_s"),
        )

    def reset(self, seed: int = 0) -> None:
        """Back to rest, with a new tracker session."""
        self._robot.reset(_check.seed(seed, "VirtualRobot.reset"))

    def save_state(self, path: Union[str, os.PathLike]) -> None:
        """Writes the robot's state (wear, actuator history) to ``path``,
        whole or not at all, for ``VirtualRobot(state=...)``, ``collect`` or
        ``track`` to resume."""
        self._robot.save_state(os.fspath(path))

    @property
    def step_index(self) -> int:
        """Steps since the start or the last reset."""
        return self._robot.step_index

    @property
    def params(self) -> Dict[str, Any]:
        """The robot's parameters (the fields of a robot TOML file)."""
        return json.loads(self._robot.params_json)

    def __repr__(self) -> str:
        return f"VirtualRobot(step_index={self.step_index})"


def _path(path: Union[None, str, os.PathLike]) -> Optional[str]:
    return None if path is None else os.fspath(path)


def _native_robot(robot: Optional[VirtualRobot]):
    if robot is None:
        return None
    if not isinstance(robot, VirtualRobot):
        raise TypeError(f"robot: expected a VirtualRobot, got {type(robot).__name__}")
    return robot._robot


def collect(
    samples: Optional[int] = None,
    seed: int = 0,
    robot: Optional[VirtualRobot] = None,
    settle: bool = True,
    state: Union[None, str, os.PathLike] = None,
    *,
    protocol: str = "paper",
    speeds: Optional[Sequence[float]] = None,
    tube_mm: Optional[Sequence[float]] = None,
) -> Dict[str, np.ndarray]:
    """A data-collection protocol (``tendon-ik collect``) on ``robot`` (the
    paper's when None): a dict of numpy arrays, one per column (t_s, x_mm,
    y_mm, z_mm, right, left, insertion_mm, x_true_mm, y_true_mm, z_true_mm,
    right_enc, left_enc, tube_mm). ``robot`` supplies the parameters; its
    state is not used. ``settle`` waits for the tip to stop after each jump
    of the command, as ``collect`` does; the waits are not rows. ``state``
    is ``--state``: a JSON (or ``.toml``) file of the robot's wear and
    actuator history, resumed when it exists and replaced by the state the
    run leaves (the drift of docs/ROBOT.md). ``protocol`` (paper,
    bidirectional, babble), ``speeds`` and ``tube_mm`` are the CLI's flags
    (docs/HYSTERESIS.md); without ``samples``, as many as keep the paper's
    sample period (the paper's 20,000 for its own protocol)."""
    w = "collect"
    return _native.collect(
        _check.whole(samples, w, "samples", optional=True),
        _check.seed(seed, w),
        _native_robot(robot),
        _check.flag(settle, w, "settle"),
        _path(state),
        _check.text(protocol, w, "protocol"),
        _check.reals(speeds, w, "speeds", optional=True),
        _check.reals(tube_mm, w, "tube_mm", optional=True),
    )


def track(
    model: Any = None,
    trajectory: Any = "circle",
    *,
    period_s: Optional[float] = None,
    radius_mm: float = 30.0,
    turns: float = 2.0,
    laps: int = 3,
    warmup_laps: int = 1,
    seed: int = 0,
    robot: Optional[VirtualRobot] = None,
    closed_loop: bool = False,
    kp: Optional[float] = None,
    ki: Optional[float] = None,
    state: Union[None, str, os.PathLike] = None,
    tip_columns: Union[None, str, Sequence[str]] = None,
    command_columns: Union[None, str, Sequence[str]] = None,
) -> Dict[str, Any]:
    """Tracks a trajectory on the robot (``tendon-ik track``) with ``model`` (a
    fitted estimator, or None for the constant-curvature IK) as feedforward.

    ``trajectory`` is a name (circle, circle-cw, figure-eight, lines, spiral),
    a CSV path, or an ``n x 4`` array of ``t_s, x_mm, y_mm, z_mm`` rows.
    Returns the tracking RMSE and maxima (mm), ``clamped_steps``,
    ``unreachable_steps`` (scored steps whose reference lies beyond the
    constant-curvature model's reach, which no IK can meet) and ``steps``, a
    dict of numpy arrays per scored control step (the columns of
    ``track --out``). A model with history inputs is fed them as ``track``
    feeds it; ``state`` is ``--state``, as for :func:`collect`.

    ``tip_columns`` and ``command_columns`` (``--tip-columns``,
    ``--command-columns``: a comma-separated string or a sequence of names)
    say which of the model's inputs are the robot's x, y, z and which
    outputs its right and left servo, for a model trained on other names;
    a side not given keeps ``collect``'s names. A history-aware model's
    history inputs follow its tip and commands.
    """
    w = "track"
    period_s = _check.real(period_s, w, "period_s", optional=True)
    radius_mm = _check.real(radius_mm, w, "radius_mm")
    turns = _check.real(turns, w, "turns")
    laps = _check.whole(laps, w, "laps", minimum=1)
    warmup_laps = _check.whole(warmup_laps, w, "warmup_laps")
    seed = _check.seed(seed, w)
    closed_loop = _check.flag(closed_loop, w, "closed_loop")
    kp = _check.real(kp, w, "kp", optional=True)
    ki = _check.real(ki, w, "ki", optional=True)
    tip_columns = _check.names(tip_columns, w, "tip_columns", optional=True)
    command_columns = _check.names(command_columns, w, "command_columns", optional=True)
    native_model = None
    if model is not None:
        native_model = model._fitted() if hasattr(model, "_fitted") else model
    rows = None
    name = None
    if isinstance(trajectory, (str, os.PathLike)):
        name = os.fspath(trajectory)
    else:
        rows = np.ascontiguousarray(trajectory, dtype=np.float64)
        if rows.ndim != 2:
            raise ValueError(f"trajectory: expected an n x 4 array of t_s, x_mm, y_mm, z_mm rows, got {rows.ndim}-D")
    return _native.track(
        native_model,
        name,
        rows,
        period_s,
        radius_mm,
        turns,
        laps,
        warmup_laps,
        seed,
        _native_robot(robot),
        closed_loop,
        kp,
        ki,
        _path(state),
        tip_columns,
        command_columns,
    )


#: The columns ``denoise`` smooths by default: ``collect``'s measured tip.
MEASURED_COLUMNS = ("x_mm", "y_mm", "z_mm")


def denoise(
    data: Dict[str, Any],
    columns: Union[None, str, Sequence[str]] = None,
    *,
    segments: Any = "protocol",
    window: int = 11,
    order: int = 2,
) -> Dict[str, np.ndarray]:
    """Savitzky-Golay smoothing of time-ordered columns, as ``train --denoise``
    smooths a CSV: a new dict, ``data`` with ``columns`` (default the measured
    tip, ``x_mm, y_mm, z_mm``: ``--denoise-columns``) smoothed and every
    other column as it was.

    ``data`` maps column names to 1-D arrays of one length (what
    :func:`collect` returns). The filter runs within each segment:
    ``segments="protocol"`` takes ``collect``'s sweeps (from its ``right``,
    ``left`` and ``insertion_mm``), ``"whole"`` the whole run, the name of a
    column of ``data`` or an array of one label per row the runs of equal
    labels (``--segment-column``). A segment shorter than ``window`` is left
    as it is; ``window`` must be odd and larger than ``order``.
    """
    w = "denoise"
    window = _check.whole(window, w, "window", minimum=1)
    order = _check.whole(order, w, "order")
    if not hasattr(data, "keys"):
        raise ValueError(f"{w}: data = {type(data).__name__}: expected a dict of columns (as collect returns)")
    smooth = list(MEASURED_COLUMNS) if columns is None else _check.names(columns, w, "columns")
    labels = None
    if isinstance(segments, str) and segments in ("protocol", "whole"):
        mode = segments
    else:
        mode = "labels"
        raw = data[segments] if isinstance(segments, str) and segments in data else segments
        if isinstance(raw, str):
            raise ValueError(f"{w}: segments = {raw!r}: expected protocol, whole, a column of data or one label per row")
        labels = [str(v) for v in np.asarray(raw).tolist()]
    needed = list(dict.fromkeys(smooth + (["right", "left", "insertion_mm"] if mode == "protocol" else [])))
    missing = [c for c in needed if c not in data]
    if missing:
        why = " (segments='protocol' needs collect's right, left and insertion_mm)" if mode == "protocol" else ""
        raise ValueError(f"{w}: data has no column {', '.join(repr(c) for c in missing)}{why}")
    arrays = [np.asarray(data[c], dtype=np.float64) for c in needed]
    for c, a in zip(needed, arrays):
        if a.ndim != 1 or len(a) != len(arrays[0]):
            raise ValueError(f"{w}: column {c!r} has shape {a.shape}: expected one value per row ({len(arrays[0])})")
    values = np.ascontiguousarray(np.column_stack(arrays)) if arrays else np.zeros((0, 0))
    smoothed = _native.denoise(needed, values, smooth, mode, labels, window, order)
    out = {k: np.array(v, copy=True) for k, v in data.items()}
    for j, c in enumerate(smooth):
        out[c] = smoothed[:, j].copy()
    return out


def reproduce(
    out_dir: Union[str, os.PathLike],
    *,
    quick: bool = False,
    seed: int = 1,
    robot: Optional[VirtualRobot] = None,
    state: Union[None, str, os.PathLike] = None,
    hysteresis: Optional[bool] = None,
) -> Dict[str, Any]:
    """The paper's whole pipeline (``tendon-ik reproduce``): writes
    ``out_dir`` (table1.md, table1.json, report.html, figures/) and returns
    Table 1 as a dict, with its Markdown under ``"markdown"``. ``state`` is
    ``--state``: a used robot every run starts from (read, never written).
    ``hysteresis`` is ``--hysteresis``: the report's section beyond the
    paper (hysteresis.md, figures 17 and on); None runs it unless ``quick``."""
    w = "reproduce"
    quick, seed = _check.flag(quick, w, "quick"), _check.seed(seed, w)
    if hysteresis is not None:
        hysteresis = _check.flag(hysteresis, w, "hysteresis")
    table_json, markdown = _native.reproduce(
        os.fspath(out_dir), quick, seed, _native_robot(robot), _path(state), hysteresis
    )
    table = json.loads(table_json)
    table["markdown"] = markdown
    return table
