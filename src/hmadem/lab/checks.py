"""Checks of the numbers the lab equations take (shared with :mod:`hmadem.correction`).

Each takes the calling function's name and the argument's, and raises
:class:`~hmadem.errors.InputError` naming both and showing the value.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["as_array", "as_output", "first_bad", "positive_array", "positive_scalar",
           "single_value"]


def as_array(func: str, name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; InputError if it is not numeric or not finite."""
    if isinstance(value, (str, bytes)) or value is None or isinstance(value, bool):
        raise InputError(f"{func}(): {name} must be a number, got {value!r}")
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{func}(): {name} must be a number, got {value!r}") from None
    if a.size == 0:
        raise InputError(f"{func}(): {name} must not be empty")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{func}(): {name} must be finite, got {_show(value)}")
    return a


def _show(value: Any) -> str:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return _scalar_repr(value)
    bad = a[~np.isfinite(a)]
    return f"{float(bad.ravel()[0])!r} (at least one element)" if bad.size else "an array"


def _scalar_repr(value: Any) -> str:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return repr(value)
    return repr(float(value))


def positive_array(func: str, name: str, value: Any) -> np.ndarray:
    a = as_array(func, name, value)
    if np.any(a <= 0):
        raise InputError(f"{func}(): {name} must be positive, got {first_bad(value, a <= 0)}")
    return a


def single_value(func: str, name: str, a: np.ndarray) -> float:
    if a.size != 1:
        raise InputError(f"{func}(): {name} must be a single number, got {a.size} values")
    return float(a.ravel()[0])


def positive_scalar(func: str, name: str, value: Any) -> float:
    """A single positive finite number."""
    return single_value(func, name, positive_array(func, name, value))


def first_bad(value: Any, mask: np.ndarray) -> str:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return _scalar_repr(value)
    return f"{float(a[mask].ravel()[0])!r} (at least one element)"


def as_output(a: np.ndarray) -> float | np.ndarray:
    """A float for 0-d results, the array otherwise."""
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else a
