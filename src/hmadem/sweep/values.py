"""Values of a sweep spec: checks that name the key, and the JSON round trip of options.

Everything here takes plain (TOML/JSON) values and either returns them cleaned or
raises :class:`~hmadem.errors.InputError` naming the key. An infinite option value
is recorded as ``"inf"`` / ``"-inf"`` (JSON has none) and turned back into a float by
:func:`dataclass_kwargs`.
"""

from __future__ import annotations

import difflib
import math
import types
from dataclasses import fields
from typing import Any, Iterable, Mapping

from ..errors import HmademError, InputError, UnsafeStringError
from ..safety import check_token

__all__ = [
    "check_keys",
    "dataclass_kwargs",
    "dataclass_options",
    "frozen",
    "integer",
    "is_number",
    "is_token",
    "number",
    "positive",
    "recorded_fields",
    "scalar_option",
    "string",
]


def frozen(d: Mapping[str, Any]) -> Mapping[str, Any]:
    """A read-only deep copy of a plain mapping (nested mappings frozen too)."""
    return types.MappingProxyType({k: frozen(v) if isinstance(v, Mapping) else
                                   (tuple(v) if isinstance(v, list) else v)
                                   for k, v in d.items()})


def check_keys(d: Mapping[str, Any], allowed: Iterable[str], where: str, what: str) -> None:
    allowed = tuple(allowed)
    for key in d:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise InputError(f"{where}: unknown {what} {key!r}{hint}; known: {', '.join(allowed)}")



def is_token(s: str) -> bool:
    try:
        check_token(s)
    except UnsafeStringError:
        return False
    return True


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def number(v: Any, key: str, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, hi_open: bool = False) -> float:
    if not is_number(v):
        raise InputError(f"{key} must be a number, got {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise InputError(f"{key} must be finite, got {v!r}")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise InputError(f"{key} must be {'>' if lo_open else '>='} {lo:g}, got {v!r}")
    if hi is not None and (x > hi or (hi_open and x == hi)):
        raise InputError(f"{key} must be {'<' if hi_open else '<='} {hi:g}, got {v!r}")
    return x + 0.0


def positive(v: Any, key: str) -> float:
    return number(v, key, lo=0.0, lo_open=True)


def integer(v: Any, key: str, *, lo: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"{key} must be an integer, got {v!r}")
    if lo is not None and v < lo:
        raise InputError(f"{key} must be >= {lo}, got {v!r}")
    return int(v)


def string(v: Any, key: str) -> str:
    if not isinstance(v, str):
        raise InputError(f"{key} must be a string, got {v!r}")
    return v


#: how an infinite option value is recorded (JSON has no inf)
_INF = {"inf": math.inf, "-inf": -math.inf}


def scalar_option(v: Any, key: str, *, allow_inf: bool = False) -> Any:
    """A free run/synth option: a finite number, a bool, a safe token, or a list of them.
    With ``allow_inf`` an infinite number is accepted and recorded as "inf"/"-inf"."""
    if isinstance(v, bool):
        return v
    if is_number(v):
        if isinstance(v, float) and math.isinf(v) and allow_inf:
            return "inf" if v > 0 else "-inf"
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(f"{key} must be finite, got {v!r}")
        return v + 0.0 if isinstance(v, float) else int(v)
    if isinstance(v, str):
        return check_token(v, key)
    if isinstance(v, list):
        return [scalar_option(x, f"{key}[{i}]") for i, x in enumerate(v)]
    raise InputError(f"{key} must be a number, bool, name or list of them, got {v!r}")


def dataclass_kwargs(cls: Any, recorded: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword arguments for ``cls`` from recorded (JSON) option values: lists back to
    tuples where the default is one, "inf"/"-inf" back to floats."""
    defaults = {f.name: f.default for f in fields(cls)}
    out = {}
    for k, v in recorded.items():
        d = defaults.get(k)
        if isinstance(v, str) and v in _INF and not (isinstance(d, str) and d == v):
            v = _INF[v]
        elif isinstance(v, (list, tuple)) and isinstance(d, tuple):
            v = tuple(v)
        out[k] = v
    return out


def dataclass_options(cls: Any, given: Mapping[str, Any], key: str, *,
                       skip: Iterable[str] = ()) -> dict[str, Any]:
    """Check ``given`` against the fields of dataclass ``cls`` and return every field
    (defaults filled in) as plain JSON values, constructing ``cls`` to run its checks."""
    skip = set(skip)
    names = [f.name for f in fields(cls) if f.name not in skip and f.init]
    check_keys(given, names, key, "option")
    clean = {}
    for k, v in given.items():
        if isinstance(v, str):
            clean[k] = check_token(v, f"{key}.{k}")
        else:
            clean[k] = scalar_option(v, f"{key}.{k}", allow_inf=True)
    try:
        obj = cls(**dataclass_kwargs(cls, clean))
    except (HmademError, TypeError, ValueError) as exc:
        raise InputError(f"{key}: {exc}") from None
    return recorded_fields(obj, key, skip=skip)


def recorded_fields(obj: Any, key: str, *, skip: Iterable[str] = ()) -> dict[str, Any]:
    """The init fields of dataclass instance ``obj`` but ``skip``, as plain JSON values
    (tuples as lists, infinities as "inf"/"-inf"); InputError naming ``key`` for a
    value that JSON cannot hold."""
    skip = set(skip)
    out = {}
    for f in fields(obj):
        if f.name in skip or not f.init:
            continue
        v = getattr(obj, f.name)
        if isinstance(v, tuple):
            v = list(v)
        if isinstance(v, float) and math.isinf(v):
            v = "inf" if v > 0 else "-inf"
        if v is not None and not isinstance(v, (bool, int, float, str, list)):
            raise InputError(f"{key}.{f.name}: cannot record a {type(v).__name__} in a sweep point")
        out[f.name] = v
    return out
