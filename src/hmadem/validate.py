"""Shared checks of numbers that come from users or from files (one place for them).

Each returns the value as a float or raises :class:`~hmadem.errors.InputError` with a
message that names ``what`` and shows the value, e.g. ``model.json: thickness_m must
be a positive number (m), got 'abc'``.
"""

from __future__ import annotations

import math
import numbers
import re
from typing import Any

from .errors import InputError

__all__ = ["NUMBER_TEXT", "number_text", "is_number", "finite_number", "positive_number",
           "all_finite"]


#: a plain decimal number as hmadem writes them (no nan, inf, hex, or underscores)
NUMBER_TEXT = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")


def number_text(text: Any) -> float | None:
    """The finite float a plain decimal number string stands for, else None."""
    if not isinstance(text, str) or not NUMBER_TEXT.match(text):
        return None
    v = float(text)
    return v if math.isfinite(v) else None


def is_number(value: Any) -> bool:
    """A real number (int, float or a numpy integer or float; not a bool, not a
    string), finite."""
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value))


def finite_number(value: Any, what: str, *, error: type[InputError] = InputError) -> float:
    """``value`` as a float if it is a finite real number; ``error`` (an InputError)
    otherwise, e.g. ``what must be a finite number, got 'abc'``."""
    if not is_number(value):
        raise error(f"{what} must be a finite number, got {value!r}")
    return float(value)


def positive_number(value: Any, what: str, unit: str = "", *,
                    error: type[InputError] = InputError) -> float:
    """``value`` as a float if it is a finite real number > 0; ``error`` (an
    InputError) otherwise, e.g. ``what must be a positive number (m), got -1``."""
    if not (is_number(value) and value > 0):
        raise error(f"{what} must be a positive number{f' ({unit})' if unit else ''}, "
                    f"got {value!r}")
    return float(value)


def all_finite(obj: Any, what: str, path: str = "") -> None:
    """Raise InputError naming the first non-finite float inside ``obj`` (nested dicts,
    lists, tuples, numpy scalars and arrays): what is written must be a number."""
    import numpy as np

    if isinstance(obj, dict):
        for k, v in obj.items():
            all_finite(v, what, f"{path}.{k}" if path else str(k))
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            all_finite(v, what, f"{path}[{i}]")
    elif isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and not np.all(np.isfinite(obj)):
            raise InputError(f"{what}: {path or 'value'} holds a non-finite number (NaN or "
                             "infinity); an input is out of range")
    elif isinstance(obj, (float, np.floating)) and not math.isfinite(float(obj)):
        raise InputError(f"{what}: {path or 'value'} = {float(obj)!r} is not finite; an "
                         "input is out of range")
