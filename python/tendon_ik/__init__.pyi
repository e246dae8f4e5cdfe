"""Type stubs of the tendon_ik package."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

from . import _native

__version__: str
FORMAT_VERSION: int
DEFAULT_INPUTS: Tuple[str, str, str]
DEFAULT_OUTPUTS: Tuple[str, str]

ArrayLike = npt.ArrayLike
Columns = Union[None, str, Sequence[str]]
Tip = Tuple[float, float, float]

class NotFittedError(ValueError, AttributeError): ...

class _IkEstimator:
    seed: int
    test_fraction: float
    dedup: bool
    inputs: Columns
    outputs: Columns
    history: Optional[str]
    refit: bool
    range: Optional[Sequence[int]]
    folds: Optional[int]
    validation: str
    scoring: str
    time_budget_s: Optional[float]
    model_: _native.Model
    n_features_in_: int
    n_outputs_: int
    selected_: Optional[Dict[str, Any]]
    test_scores_: Optional[Dict[str, Any]]
    hyperparameters_: Dict[str, Any]
    novelty_kind_: Optional[str]
    query_columns_: List[str]
    history_: str
    def fit(self, X: ArrayLike, y: ArrayLike, t_s: Optional[ArrayLike] = None) -> "_IkEstimator": ...
    def history_queries(self, X: ArrayLike, y: ArrayLike, t_s: Optional[ArrayLike] = None) -> Tuple[np.ndarray, np.ndarray]: ...
    @overload
    def predict(self, X: ArrayLike) -> np.ndarray: ...
    @overload
    def predict(self, X: ArrayLike, return_std: bool) -> Union[np.ndarray, Tuple[np.ndarray, np.ndarray]]: ...
    def predict_path(self, X: ArrayLike) -> np.ndarray: ...
    def predict_one(self, x: ArrayLike) -> np.ndarray: ...
    def novelty(self, X: ArrayLike) -> np.ndarray: ...
    def score(self, X: ArrayLike, y: ArrayLike) -> float: ...
    def save(self, path: Union[str, os.PathLike]) -> None: ...
    def get_params(self, deep: bool = ...) -> Dict[str, Any]: ...
    def set_params(self, **params: Any) -> "_IkEstimator": ...

class GMR(_IkEstimator):
    components: Optional[int]
    seeding: Optional[str]
    def __init__(self, components: Optional[int] = None, *, seeding: Optional[str] = None, seed: int = 1, test_fraction: float = 0.1, dedup: bool = False, inputs: Columns = None, outputs: Columns = None, history: Optional[str] = None, refit: bool = True, range: Optional[Sequence[int]] = None, folds: Optional[int] = None, validation: str = "blocked", scoring: str = "outputs", time_budget_s: Optional[float] = None) -> None: ...

class KNN(_IkEstimator):
    k: Optional[int]
    def __init__(self, k: Optional[int] = None, *, seed: int = 1, test_fraction: float = 0.1, dedup: bool = False, inputs: Columns = None, outputs: Columns = None, history: Optional[str] = None, refit: bool = True, range: Optional[Sequence[int]] = None, folds: Optional[int] = None, validation: str = "blocked", scoring: str = "outputs", time_budget_s: Optional[float] = None) -> None: ...

class ELM(_IkEstimator):
    hidden: Optional[int]
    ensemble: Optional[int]
    linear: bool
    repeats: Optional[int]
    ridge_criterion: Optional[str]
    def __init__(self, hidden: Optional[int] = None, *, ensemble: Optional[int] = None, linear: bool = False, repeats: Optional[int] = None, ridge_criterion: Optional[str] = None, seed: int = 1, test_fraction: float = 0.1, dedup: bool = False, inputs: Columns = None, outputs: Columns = None, history: Optional[str] = None, refit: bool = True, range: Optional[Sequence[int]] = None, folds: Optional[int] = None, validation: str = "blocked", scoring: str = "outputs", time_budget_s: Optional[float] = None) -> None: ...

class LWR(_IkEstimator):
    k: Optional[int]
    kernel: Optional[str]
    ridge: Optional[float]
    degree: Optional[int]
    def __init__(self, k: Optional[int] = None, *, kernel: Optional[str] = None, ridge: Optional[float] = None, degree: Optional[int] = None, seed: int = 1, test_fraction: float = 0.1, dedup: bool = False, inputs: Columns = None, outputs: Columns = None, history: Optional[str] = None, refit: bool = True, range: Optional[Sequence[int]] = None, folds: Optional[int] = None, validation: str = "blocked", scoring: str = "outputs", time_budget_s: Optional[float] = None) -> None: ...

ESTIMATORS: Dict[str, type]

def load(path: Union[str, os.PathLike]) -> _IkEstimator: ...
def from_model(model: _native.Model) -> _IkEstimator: ...

class VirtualRobot:
    def __init__(
        self,
        params: Union[None, Dict[str, Any], str, os.PathLike] = None,
        *,
        seed: int = 0,
        state: Union[None, str, os.PathLike] = None,
    ) -> None: ...
    def step(self, right_deg: float, left_deg: float, insertion_mm: float, dt_s: float) -> Tuple[Tip, Tip]: ...
    def reset(self, seed: int = 0) -> None: ...
    def save_state(self, path: Union[str, os.PathLike]) -> None: ...
    @property
    def step_index(self) -> int: ...
    @property
    def params(self) -> Dict[str, Any]: ...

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
) -> Dict[str, np.ndarray]: ...
def track(
    model: Optional[_IkEstimator] = None,
    trajectory: Union[str, os.PathLike, ArrayLike] = "circle",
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
) -> Dict[str, Any]: ...
MEASURED_COLUMNS: Tuple[str, str, str]
def denoise(
    data: Dict[str, Any],
    columns: Union[None, str, Sequence[str]] = None,
    *,
    segments: Any = "protocol",
    window: int = 11,
    order: int = 2,
) -> Dict[str, np.ndarray]: ...
def reproduce(
    out_dir: Union[str, os.PathLike],
    *,
    quick: bool = False,
    seed: int = 1,
    robot: Optional[VirtualRobot] = None,
    state: Union[None, str, os.PathLike] = None,
    hysteresis: Optional[bool] = None,
) -> Dict[str, Any]: ...
