"""Checks of scalar parameters before they reach the library.

Python's ``int()``, ``float()`` and ``bool()`` accept what a caller did not
mean: ``int(2.5)`` is 2, ``bool("false")`` is True, ``float("30")`` is 30.0,
and a negative whole number only fails in the native conversion, as an
``OverflowError`` that names no parameter. These checks take Python's and
numpy's numbers of the right kind, and refuse anything else with a
``ValueError`` naming the call, the parameter and what it expects.
"""

from __future__ import annotations

import numbers
from typing import Any, Optional

import numpy as np

#: The largest value of the library's unsigned 64-bit integers (seeds).
U64_MAX = 2**64 - 1


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


def _kind(value: Any) -> str:
    return f"{value!r} ({type(value).__name__})"


def whole(value: Any, where: str, name: str, minimum: int = 0, maximum: Optional[int] = None, optional: bool = False) -> Optional[int]:
    """``value`` as an ``int`` in ``[minimum, maximum]`` (``maximum`` None:
    up to what the library's 64-bit integers hold, unnamed, as the library
    names its own limits); None passes when ``optional``."""
    if value is None and optional:
        return None
    if maximum is None:
        expected = f"a whole number of at least {minimum}"
    else:
        expected = f"a whole number from {minimum} to {maximum}"
    if optional:
        expected += ", or None"
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{where}: {name} = {_kind(value)}: expected {expected}")
    v = int(value)
    if v < minimum or v > (U64_MAX if maximum is None else maximum):
        raise ValueError(f"{where}: {name} = {v}: expected {expected}")
    return v


def seed(value: Any, where: str) -> int:
    """A seed: a whole number the library's 64-bit seeds hold."""
    return whole(value, where, "seed", 0, U64_MAX)


def flag(value: Any, where: str, name: str) -> bool:
    """``value`` as a ``bool``: True or False (Python's or numpy's), nothing else."""
    if not _is_bool(value):
        raise ValueError(f"{where}: {name} = {_kind(value)}: expected True or False")
    return bool(value)


def real(value: Any, where: str, name: str, optional: bool = False) -> Optional[float]:
    """``value`` as a ``float``: an int or a float (Python's or numpy's), not a
    bool or a string; whether it is finite and in range the library checks,
    with its own message. None passes when ``optional``."""
    if type(value) is float:  # the common case, on the robot's step loop
        return value
    if value is None and optional:
        return None
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise ValueError(f"{where}: {name} = {_kind(value)}: expected a number")
    return float(value)


def reals(values: Any, where: str, name: str, optional: bool = False) -> Optional[list]:
    """``values`` as a list of floats, each checked by :func:`real` and named
    by its position (``speeds[1]``); None passes when ``optional``."""
    if values is None and optional:
        return None
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ValueError(f"{where}: {name} = {_kind(values)}: expected a sequence of numbers")
    return [real(v, where, f"{name}[{i}]") for i, v in enumerate(values)]


def text(value: Any, where: str, name: str, optional: bool = False) -> Optional[str]:
    """``value`` as a ``str``, nothing else; None passes when ``optional``."""
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise ValueError(f"{where}: {name} = {_kind(value)}: expected a name (a string)")
    return value


def names(value: Any, where: str, name: str, optional: bool = False) -> Optional[list]:
    """Column names: a comma-separated ``str`` (as the CLI's flags take them)
    or a sequence of ``str``."""
    if value is None and optional:
        return None
    if isinstance(value, str):
        return [c.strip() for c in value.split(",")]
    if isinstance(value, bytes) or not hasattr(value, "__iter__"):
        raise ValueError(f"{where}: {name} = {_kind(value)}: expected column names (a comma-separated string or a sequence of strings)")
    out = list(value)
    for i, v in enumerate(out):
        text(v, where, f"{name}[{i}]")
    return out


def wholes(values: Any, where: str, name: str, minimum: int = 1, optional: bool = False) -> Optional[list]:
    """A sequence of whole numbers (each as :func:`whole`)."""
    if values is None and optional:
        return None
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ValueError(f"{where}: {name} = {_kind(values)}: expected a sequence of whole numbers")
    return [whole(v, where, f"{name}[{i}]", minimum) for i, v in enumerate(values)]
