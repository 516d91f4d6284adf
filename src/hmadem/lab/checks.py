"""Checks of the numbers the lab equations take (shared with :mod:`hmadem.correction`).

Each takes the calling function's name and the argument's, and raises
:class:`~hmadem.errors.InputError` naming both and showing the value.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["PLAUSIBLE", "as_array", "as_output", "first_bad", "plausibility_warnings",
           "positive_array", "positive_scalar", "single_value"]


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


# ------------------------------------------------------------------- plausibility
#: what a laboratory test of HMA, its mastic or its stones can give, SI: (low, high,
#: the unit the values are usually given in, its factor to SI). A value outside is
#: most often a unit mistake (metres typed where mm are asked, microns as mm).
PLAUSIBLE: dict[str, tuple[float, float, str, float]] = {
    "diameter_m": (5e-3, 1.0, "mm", 1e-3),
    "thickness_m": (2e-3, 0.5, "mm", 1e-3),
    "area_m2": (5e-6, 0.25, "mm^2", 1e-6),
    "strength_pa": (1e3, 5e8, "kPa", 1e3),
    "modulus_pa": (1e6, 2e11, "MPa", 1e6),
    "dv_amplitude_m": (1e-8, 5e-4, "um", 1e-6),
    "dh_amplitude_m": (1e-8, 5e-4, "um", 1e-6),
}


def plausibility_warnings(**values: float | None) -> tuple[str, ...]:
    """One warning per value outside :data:`PLAUSIBLE` (None values skipped), naming
    the value, the range and the likely unit mistake (the power of 1000 that brings
    it into the range)."""
    out = []
    for key, v in values.items():
        if v is None or key not in PLAUSIBLE or not np.isfinite(v) or v == 0:
            continue
        lo, hi, unit, k = PLAUSIBLE[key]
        if lo <= abs(v) <= hi:
            continue
        name = key.rsplit("_", 1)[0]
        off = next((f for f in (1e3, 1e6, 1e9) if lo <= abs(v) * f <= hi), None)
        big = next((f for f in (1e3, 1e6, 1e9) if lo <= abs(v) / f <= hi), None)
        if off is not None:
            why = (f"about {off:.0e} times too small: a length in m typed where mm are asked?"
                   if key.endswith(("diameter_m", "thickness_m", "area_m2"))
                   else f"about {off:.0e} times too small: check the units of the inputs")
        elif big is not None:
            why = (f"about {big:.0e} times too large: microns typed as mm?"
                   if key.endswith(("amplitude_m", "diameter_m", "thickness_m", "area_m2")) else
                   f"about {big:.0e} times too large: lengths in m typed where mm are asked "
                   "(or microns as mm)?")
        else:
            why = "check the units of the inputs"
        out.append(f"{name} = {v / k:.4g} {unit} is outside what a lab test gives "
                   f"({lo / k:g} to {hi / k:g} {unit}); {why}")
    return tuple(out)
