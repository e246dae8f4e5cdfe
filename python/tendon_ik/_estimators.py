"""scikit-learn estimators over the library's IkModel.

One generic base, :class:`_IkEstimator`, holds everything: a learner is a
subclass naming its kind, its hyperparameter (the CLI's flag) and a
docstring. ``fit`` calls the library's ``train_rows`` (what ``tendon-ik
train`` runs after reading its CSV), ``predict`` the model's batch
prediction, ``predict(X, return_std=True)`` asks the model for its standard
deviation, and pickling goes through the model file's bytes.
"""

from __future__ import annotations

import inspect
import os
import json
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _check, _native

try:  # scikit-learn is optional: with it the estimators are its own kind.
    from sklearn.base import BaseEstimator as _SkBase
    from sklearn.base import RegressorMixin as _SkRegressor
    from sklearn.exceptions import NotFittedError

    _BASES: tuple = (_SkRegressor, _SkBase)
except ImportError:  # pragma: no cover - exercised without scikit-learn only
    _BASES = (object,)

    class NotFittedError(ValueError, AttributeError):
        """Raised when a method needs a fitted estimator."""


#: Column names used when a width matches ``collect``'s and none are given,
#: so a model fitted on its tip and servos drives ``track`` and the CLI.
DEFAULT_INPUTS = ("x_mm", "y_mm", "z_mm")
DEFAULT_OUTPUTS = ("right", "left")

#: numpy's float64 type, compared by identity on the fast path of `predict`
#: (another dtype object, even an equal one, takes the slow path, which converts).
_F64 = np.dtype(np.float64)


def _names(given: Union[None, str, Sequence[str]], width: int, default: Sequence[str], prefix: str, what: str) -> List[str]:
    if given is None:
        if width == len(default):
            return list(default)
        return [f"{prefix}{j}" for j in range(width)]
    names = [c.strip() for c in given.split(",")] if isinstance(given, str) else [str(c) for c in given]
    if len(names) != width:
        raise ValueError(f"{what} names {len(names)} columns but the data has {width}")
    return names


def _matrix(X: Any, what: str) -> np.ndarray:
    """A C-contiguous float64 2-D array, without a copy where X is one."""
    if hasattr(X, "toarray") or type(X).__module__.startswith("scipy.sparse"):
        raise TypeError(f"{what}: sparse input is not supported; pass a dense array (X.toarray())")
    if X is None:
        raise ValueError(f"{what} is None: expected an array of numbers")
    a = np.asarray(X)
    if np.iscomplexobj(a):
        raise ValueError(f"{what}: Complex data not supported")
    # Text and times are not measurements: numpy would turn '1.5' and a
    # datetime into numbers, where scikit-learn refuses them.
    if a.dtype.kind in "USMm" or (a.dtype.kind == "O" and any(isinstance(v, (str, bytes)) for v in a.flat)):
        raise ValueError(f"{what}: dtype {a.dtype} holds text or times, not numbers: pass an array of numbers")
    # Anything else that is not a number fails in numpy's own conversion.
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(
            f"{what}: expected a 2-D array (rows are samples), got {a.ndim}-D; "
            "Reshape your data with X.reshape(-1, 1) for one feature or X.reshape(1, -1) for one sample"
        )
    return a


class _IkEstimator(*_BASES):
    """Shared by every learner; a subclass sets ``_kind`` and ``_param``."""

    _kind: str = ""
    _param: str = ""
    #: The learner's own ``train`` flags beside its hyperparameter, and how
    #: each is checked.
    _own: Dict[str, Any] = {}

    def __init__(
        self,
        *,
        seed=1,
        test_fraction=0.1,
        dedup=False,
        inputs=None,
        outputs=None,
        history=None,
        refit=True,
        range=None,
        folds=None,
        validation="blocked",
        scoring="outputs",
        time_budget_s=None,
    ):
        self.seed = seed
        self.test_fraction = test_fraction
        self.dedup = dedup
        self.inputs = inputs
        self.outputs = outputs
        self.history = history
        self.refit = refit
        self.range = range
        self.folds = folds
        self.validation = validation
        self.scoring = scoring
        self.time_budget_s = time_budget_s

    def _options(self, where: str) -> Dict[str, Any]:
        """``train``'s flags beside the hyperparameter, checked, for the library."""
        o = {
            "refit": _check.flag(self.refit, where, "refit"),
            "range": _check.wholes(self.range, where, "range", optional=True),
            "folds": _check.whole(self.folds, where, "folds", minimum=1, optional=True),
            "validation": _check.text(self.validation, where, "validation"),
            "score": _check.text(self.scoring, where, "scoring"),
            "time_budget_s": _check.real(self.time_budget_s, where, "time_budget_s", optional=True),
        }
        for name, check in self._own.items():
            o[name] = check(getattr(self, name), where, name)
        return o

    # -- scikit-learn's parameter protocol, also without scikit-learn ------
    if _BASES == (object,):  # pragma: no cover - without scikit-learn only

        @classmethod
        def _get_param_names(cls) -> List[str]:
            sig = inspect.signature(cls.__init__)
            return sorted(p.name for p in sig.parameters.values() if p.name != "self" and p.kind != p.VAR_KEYWORD)

        def get_params(self, deep: bool = True) -> Dict[str, Any]:
            return {k: getattr(self, k) for k in self._get_param_names()}

        def set_params(self, **params: Any) -> "_IkEstimator":
            valid = self._get_param_names()
            for k, v in params.items():
                if k not in valid:
                    raise ValueError(f"invalid parameter {k!r} for {type(self).__name__}: expected one of {valid}")
                setattr(self, k, v)
            return self

        def score(self, X: Any, y: Any) -> float:
            """R^2 of the predictions, averaged over the outputs (scikit-learn's ``score``)."""
            y = np.asarray(y, dtype=np.float64)
            p = self.predict(X)
            y2, p2 = y.reshape(len(y), -1), p.reshape(len(p), -1)
            ss_res = ((y2 - p2) ** 2).sum(axis=0)
            ss_tot = ((y2 - y2.mean(axis=0)) ** 2).sum(axis=0)
            return float(np.mean(1.0 - ss_res / ss_tot))

    def __sklearn_tags__(self):  # only called by scikit-learn
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        tags.input_tags.sparse = False
        tags.non_deterministic = False
        return tags

    # -- fitting ------------------------------------------------------------
    def fit(self, X: Any, y: Any, t_s: Any = None) -> "_IkEstimator":
        """Fits as ``tendon-ik train`` does: holds out ``test_fraction`` of the
        rows for the test scores (``test_scores_``), selects the
        hyperparameter on a validation split when it is None, fits the model
        on [-1, 1]-scaled rows. The GIL is released during the fit.

        With ``history`` set, X (the tip, ``n x n_tip``) and y (the applied
        commands) are rows in time order and ``t_s`` their times in seconds
        (strictly increasing; a gap over 3 median steps starts a new
        segment; None: one evenly spaced segment). Each row's history is the
        row ``lag`` before it in its segment, the first ``lag`` rows of each
        segment are not fitted, and the fitted model takes whole queries
        (``query_columns_``), as ``train --history`` does."""
        if y is None:
            raise ValueError(f"{type(self).__name__} requires y to be passed, but the target y is None")
        Xa = _matrix(X, "X")
        ya = np.asarray(y) if not hasattr(y, "toarray") else y
        y1d = getattr(ya, "ndim", 2) == 1
        Ya = _matrix(np.asarray(ya).reshape(-1, 1) if y1d else ya, "y")
        if Xa.shape[0] != Ya.shape[0]:
            raise ValueError(f"X has {Xa.shape[0]} rows but y has {Ya.shape[0]}: every row of X pairs with one of y")
        if Xa.shape[1] == 0:
            raise ValueError(f"X has 0 feature(s) (shape={Xa.shape}) while a minimum of 1 is required.")
        if Xa.shape[0] == 0:
            raise ValueError(f"X has 0 samples (shape {Xa.shape}): at least 2 are required")
        inputs = _names(self.inputs, Xa.shape[1], DEFAULT_INPUTS, "x", "inputs")
        outputs = _names(self.outputs, Ya.shape[1], DEFAULT_OUTPUTS, "y", "outputs")
        where = type(self).__name__
        history = self.history
        if history is not None:
            history = _check.text(history, where, "history")
        times = None
        if t_s is not None:
            if history is None:
                raise ValueError(f"{where}: t_s orders the rows for history inputs; set history (e.g. 'direction,lag=5') or leave t_s out")
            times = np.ascontiguousarray(t_s, dtype=np.float64)
            if times.ndim != 1:
                raise ValueError(f"{where}: t_s is {times.ndim}-D: expected one time per row of X")
        model = _native.Model.fit(
            self._kind,
            _check.whole(getattr(self, self._param), where, self._param, minimum=1, optional=True),
            Xa,
            Ya,
            inputs,
            outputs,
            seed=_check.seed(self.seed, where),
            test_fraction=_check.real(self.test_fraction, where, "test_fraction"),
            dedup=_check.flag(self.dedup, where, "dedup"),
            history=history,
            t_s=times,
            options=self._options(where),
        )
        self._set_model(model, y1d)
        return self

    def _set_model(self, model: "_native.Model", y1d: bool) -> None:
        self.model_ = model
        self.n_features_in_ = model.n_inputs
        self.query_columns_ = list(model.query_columns)
        self.history_ = model.history
        self.n_outputs_ = len(model.output_columns)
        self._y1d = y1d
        report = json.loads(model.report_json) if model.report_json else {}
        self.selected_ = report.get("selected")
        self.test_scores_ = report.get("test")
        self.hyperparameters_ = json.loads(model.hyperparameters_json)

    # -- predicting -----------------------------------------------------------
    def _fitted(self) -> "_native.Model":
        model = getattr(self, "model_", None)
        if model is None:
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet. Call 'fit' with appropriate arguments before using this estimator."
            )
        return model

    def _query(self, X: Any, model: "_native.Model") -> np.ndarray:
        Xa = _matrix(X, "X")
        n = model.n_inputs
        if Xa.shape[1] != n:
            raise ValueError(
                f"X has {Xa.shape[1]} features, but {type(self).__name__} is expecting {n} features as input "
                f"({', '.join(model.query_columns)})"
            )
        return Xa

    def history_queries(self, X: Any, y: Any, t_s: Any = None):
        """The whole queries of time-ordered rows, as ``fit`` and ``tendon-ik
        evaluate`` build them (the previous command is y's): ``(rows,
        queries)``, the 0-based rows of X that have a history and one query
        each, for ``predict``. A static model gives every row and X itself."""
        model = self._fitted()
        Xa = _matrix(X, "X")
        ya = np.asarray(y)
        Ya = _matrix(ya.reshape(-1, 1) if ya.ndim == 1 else ya, "y")
        times = None if t_s is None else np.ascontiguousarray(t_s, dtype=np.float64)
        if times is not None and times.ndim != 1:
            raise ValueError(f"t_s is {times.ndim}-D: expected one time per row of X")
        return model.history_queries(Xa, Ya, times)

    def _shape(self, Y: np.ndarray) -> np.ndarray:
        return Y[:, 0] if getattr(self, "_y1d", False) else Y

    def predict(self, X: Any, return_std: bool = False):
        """The outputs of every row of X, in raw units, clamped to the range
        seen in training; with ``return_std=True`` also their predictive
        standard deviation (a ``ValueError`` for a model without one). The
        GIL is released during a batch."""
        model = self._fitted()
        # A C-contiguous float64 matrix of the model's width is what
        # `_query` would return unchanged: skipping its conversions is most
        # of the cost of a one-row call.
        if (
            type(X) is np.ndarray
            and X.dtype is _F64
            and X.ndim == 2
            and X.flags.c_contiguous
            and X.shape[1] == model.n_inputs
        ):
            Xa = X
        else:
            Xa = self._query(X, model)
        Y = self._shape(model.predict(Xa))
        if not return_std:
            return Y
        std = model.predict_std(Xa)
        if std is None:
            raise ValueError(f"{type(self).__name__} ({model.kind}) has no predictive standard deviation")
        return Y, self._shape(std)

    def predict_path(self, X: Any) -> np.ndarray:
        """The commands for a path of target tips (``n x`` the tip's width, in
        time order), run free as ``tendon-ik predict`` runs a file: a model
        with history is fed its own predictions ``lag`` rows before (the
        first ``lag`` rows: the centre of the training commands) and those
        rows' tips. A static model gives ``predict(X)``."""
        model = self._fitted()
        return self._shape(model.predict_path(_matrix(X, "X")))

    def predict_one(self, x: Any) -> np.ndarray:
        """One query (a 1-D array of ``n_features_in_`` numbers): the control-loop path."""
        return self._fitted().predict_row(np.ascontiguousarray(x, dtype=np.float64))

    def novelty(self, X: Any) -> np.ndarray:
        """How far each row lies from the training inputs: the log density
        under the input marginal for GMR (higher is more familiar), the
        distance to the nearest training input in the model's scaled units
        for KNN and ELM (``novelty_kind_`` says which)."""
        model = self._fitted()
        kind, values = model.novelty(self._query(X, model))
        self.novelty_kind_ = kind
        return values

    # -- files and pickling -----------------------------------------------
    def save(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes the model file, in the CLI's format (``tendon-ik predict --model`` reads it).
        ``path`` is a ``str`` or ``os.PathLike`` (anything else is a ``TypeError``, not a file
        named after its ``str``)."""
        self._fitted().save(_path(path, f"{type(self).__name__}.save"))

    def __getstate__(self) -> Dict[str, Any]:
        state = self.__dict__.copy()
        model = state.pop("model_", None)
        if model is not None:
            state["_model_json"] = bytes(model.to_json())
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        data = state.pop("_model_json", None)
        self.__dict__.update(state)
        if data is not None:
            self.model_ = _native.Model.from_json(data, "<pickle>")


_COMMON_DOC = """
    seed : int, default 1
        Seed of the splits, the initialisation and the random weights (``--seed``).
    test_fraction : float, default 0.1
        Rows held out for ``test_scores_`` (``--test-fraction``), as the CLI
        holds them out; 0 fits on every row.
    dedup : bool, default False
        Drop exact duplicate rows instead of refusing them (``--dedup``).
    inputs, outputs : str or list of str, optional
        Column names stored in the model file (``--inputs``, ``--outputs``):
        by default ``collect``'s names where the width is 3 (x_mm,y_mm,z_mm)
        and 2 (right,left), else x0, x1, ... and y0, y1, ...
    refit : bool, default True
        Refit the model on every row after the test scores (False is
        ``--no-refit``: the model the scores came from).
    range : list of int, optional
        The values the search tries, exactly (``--range``); None grows a
        grid until the choice is inside it.
    folds : int, optional
        k-fold cross-validation with this many folds (``--folds``; 1: one
        validation split); None is ``train``'s default.
    validation : {"blocked", "random"}, default "blocked"
        How the folds are drawn (``--validation``): contiguous stretches, as
        a time-ordered recording needs, or rows dealt at random.
    scoring : {"outputs", "tip"}, default "outputs"
        What a candidate is scored by (``--score``; named as scikit-learn's
        searches name it, since ``score`` is the estimator's method): its
        outputs' error, or for an inverse map the tip its commands reach
        through a forward model of the same fold.
    time_budget_s : float, optional
        Stop growing the searched range after this many seconds
        (``--time-budget-s``).
    history : str, optional
        Inputs from the rows before (``--history``), e.g. ``"direction,lag=5"``
        or ``"prev-command,weight=0.5"``; None (or ``"none"``) fits the static
        map. ``fit(X, y, t_s)`` then takes rows in time order, and
        ``predict`` whole queries (the tip, then the history:
        ``query_columns_``, built by ``history_queries`` or a control loop).

    Attributes
    ----------
    model_ : tendon_ik._native.Model
        The fitted model (the CLI's model file).
    n_features_in_, n_outputs_ : int
        ``n_features_in_`` is the width of a query: X's at fit, plus the
        history inputs with a history.
    query_columns_ : list of str
        The names of a query's values (the inputs, then the history's).
    history_ : str
        The fitted history spec (``"none"`` for a static model).
    selected_ : dict or None
        The sweep's choice when the hyperparameter was None.
    test_scores_ : dict or None
        Scores on the held-out rows, per output column.
"""


_GMR_DOC = """\
    seeding : {"plain", "greedy", "both"}, optional
        How k-means++ draws each EM start's centres (``--seeding``): one
        draw per centre (the default), the best of 2 + ln K draws as
        scikit-learn's KMeans, or both scored by the search.
"""

_ELM_DOC = """\
    ensemble : int, optional
        ELMs of seeds ``seed``, ``seed + 1``, ... averaged (``--ensemble``);
        their spread is ``predict(X, return_std=True)``'s. None: one ELM for
        a given size, the search's seeds for a selected one.
    linear : bool, default False
        Pass the inputs through as linear columns beside the neurons
        (``--linear``, hpelm's ``lin`` neurons).
    repeats : int, optional
        Seeds per hidden size in the search (``--repeats``).
    ridge_criterion : {"gcv", "press"}, optional
        How each candidate's ridge is chosen (``--ridge-criterion``).
"""

_LWR_DOC = """\
    kernel : {"tricube", "gaussian"}, optional
        The neighbours' weight by distance (``--kernel``; default tricube).
    ridge : float, optional
        Penalty on the local slopes, relative to the neighbours' spread
        (``--ridge``; default 1e-2).
    degree : {0, 1}, optional
        1 fits a local line, 0 the kernel-weighted mean (``--degree``).
"""


class GMR(_IkEstimator):
    __doc__ = (
        "Gaussian mixture regression (the CLI's ``--model gmr``); ``predict(X, return_std=True)``\n"
        "    gives the conditional standard deviation.\n\n    Parameters\n    ----------\n"
        "    components : int, optional\n        Gaussian components (``--components``); None selects them by BIC.\n"
        + _GMR_DOC
        + _COMMON_DOC
    )
    _kind, _param = "gmr", "components"

    _own = {"seeding": lambda v, w, n: _check.text(v, w, n, optional=True)}

    def __init__(self, components=None, *, seeding=None, seed=1, test_fraction=0.1, dedup=False, inputs=None, outputs=None, history=None, refit=True, range=None, folds=None, validation="blocked", scoring="outputs", time_budget_s=None):
        self.components = components
        self.seeding = seeding
        super().__init__(seed=seed, test_fraction=test_fraction, dedup=dedup, inputs=inputs, outputs=outputs, history=history, refit=refit, range=range, folds=folds, validation=validation, scoring=scoring, time_budget_s=time_budget_s)


class KNN(_IkEstimator):
    __doc__ = (
        "k-nearest-neighbours regression, distance-weighted (the CLI's ``--model knn``).\n\n"
        "    Parameters\n    ----------\n"
        "    k : int, optional\n        Neighbours (``--k``); None selects k on a validation split.\n" + _COMMON_DOC
    )
    _kind, _param = "knn", "k"


    def __init__(self, k=None, *, seed=1, test_fraction=0.1, dedup=False, inputs=None, outputs=None, history=None, refit=True, range=None, folds=None, validation="blocked", scoring="outputs", time_budget_s=None):
        self.k = k
        super().__init__(seed=seed, test_fraction=test_fraction, dedup=dedup, inputs=inputs, outputs=outputs, history=history, refit=refit, range=range, folds=folds, validation=validation, scoring=scoring, time_budget_s=time_budget_s)


class ELM(_IkEstimator):
    __doc__ = (
        "Extreme learning machine (the CLI's ``--model elm``).\n\n    Parameters\n    ----------\n"
        "    hidden : int, optional\n        Hidden neurons (``--hidden``); None selects the size by a sweep.\n"
        + _ELM_DOC
        + _COMMON_DOC
    )
    _kind, _param = "elm", "hidden"

    _own = {
        "ensemble": lambda v, w, n: _check.whole(v, w, n, minimum=1, optional=True),
        "linear": _check.flag,
        "repeats": lambda v, w, n: _check.whole(v, w, n, minimum=1, optional=True),
        "ridge_criterion": lambda v, w, n: _check.text(v, w, n, optional=True),
    }

    def __init__(self, hidden=None, *, ensemble=None, linear=False, repeats=None, ridge_criterion=None, seed=1, test_fraction=0.1, dedup=False, inputs=None, outputs=None, history=None, refit=True, range=None, folds=None, validation="blocked", scoring="outputs", time_budget_s=None):
        self.hidden = hidden
        self.ensemble = ensemble
        self.linear = linear
        self.repeats = repeats
        self.ridge_criterion = ridge_criterion
        super().__init__(seed=seed, test_fraction=test_fraction, dedup=dedup, inputs=inputs, outputs=outputs, history=history, refit=refit, range=range, folds=folds, validation=validation, scoring=scoring, time_budget_s=time_budget_s)


class LWR(_IkEstimator):
    __doc__ = (
        "Locally weighted linear regression on the k nearest neighbours, tricube "
        "weights (the CLI's ``--model lwr``).\n\n"
        "    Parameters\n    ----------\n"
        "    k : int, optional\n        Neighbours (``--k``); None selects k on a validation split.\n" + _LWR_DOC
        + _COMMON_DOC
    )
    _kind, _param = "lwr", "k"

    _own = {
        "kernel": lambda v, w, n: _check.text(v, w, n, optional=True),
        "ridge": lambda v, w, n: _check.real(v, w, n, optional=True),
        "degree": lambda v, w, n: _check.whole(v, w, n, optional=True),
    }

    def __init__(self, k=None, *, kernel=None, ridge=None, degree=None, seed=1, test_fraction=0.1, dedup=False, inputs=None, outputs=None, history=None, refit=True, range=None, folds=None, validation="blocked", scoring="outputs", time_budget_s=None):
        self.k = k
        self.kernel = kernel
        self.ridge = ridge
        self.degree = degree
        super().__init__(seed=seed, test_fraction=test_fraction, dedup=dedup, inputs=inputs, outputs=outputs, history=history, refit=refit, range=range, folds=folds, validation=validation, scoring=scoring, time_budget_s=time_budget_s)


ESTIMATORS = {"gmr": GMR, "knn": KNN, "elm": ELM, "lwr": LWR}


def _path(path: Any, what: str) -> str:
    """`path` as ``os.fspath`` gives it, a ``str``: ``None``, numbers and bytes are refused."""
    try:
        p = os.fspath(path)
    except TypeError:
        raise TypeError(f"{what}: path = {path!r} ({type(path).__name__}): expected a str or os.PathLike") from None
    if not isinstance(p, str):
        raise TypeError(f"{what}: path = {path!r} ({type(path).__name__}): expected a str or os.PathLike of str")
    return p


def load(path: Union[str, "os.PathLike[str]"]):
    """Reads a model file written by ``tendon-ik train`` (or ``save``) into the
    estimator of its kind, fitted."""
    model = _native.Model.load(_path(path, "load"))
    return from_model(model)


def _find(tree: Any, key: str) -> Any:
    """The first value under `key` anywhere in a JSON tree."""
    if isinstance(tree, dict):
        if key in tree:
            return tree[key]
        for v in tree.values():
            found = _find(v, key)
            if found is not None:
                return found
    return None


def from_model(model: "_native.Model"):
    """The estimator of the model's kind around an already fitted model, its
    parameters read from the model's hyperparameters."""
    cls = ESTIMATORS[model.kind]
    hyper = json.loads(model.hyperparameters_json)
    est = cls(inputs=list(model.input_columns), outputs=list(model.output_columns), test_fraction=0.0)
    value = _find(hyper, {"gmr": "n_components", "knn": "k", "elm": "n_hidden", "lwr": "k"}[model.kind])
    if value is not None:
        setattr(est, cls._param, value)
    seed = _find(hyper, "seed")
    if seed is not None:
        est.seed = seed
    if model.history != "none":
        est.history = model.history
    # The learner's own flags the file records, so a clone refits alike.
    for name in cls._own:
        if name in ("repeats", "ridge_criterion"):
            continue  # the search's, not recorded in the model
        value = _find(hyper, name)
        if value is not None:
            setattr(est, name, value)
    est._set_model(model, False)
    return est
