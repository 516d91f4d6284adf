"""Laboratory inputs of the reports: a measured stress-strain curve and measured
values per run, as CSV tables whose column names carry their units (converted to SI
here, once)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from .quantities import compression_positive

__all__ = ["read_lab_curve", "read_measured"]

_STRAIN_COLS = {"strain": 1.0, "strain_percent": 1e-2, "strain_pct": 1e-2,
                "microstrain": 1e-6, "strain_ue": 1e-6, "strain_microstrain": 1e-6}
_STRESS_COLS = {"stress_pa": 1.0, "stress_kpa": 1e3, "stress_mpa": 1e6}


def _read_table(path: str | os.PathLike, what: str):
    import pandas as pd

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{what} {p} does not exist")
    try:
        df = pd.read_csv(p)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"{what} {p} is not a readable CSV table: {exc}") from exc
    if df.empty:
        raise InputError(f"{what} {p} has no rows")
    return df


def _numbers(df, col: str, path, what: str) -> np.ndarray:
    """Column ``col`` as finite floats; InputError naming the first bad row otherwise."""
    import pandas as pd

    raw = df[col]
    num = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(num)
    if bad.any():
        i = int(np.argmax(bad))
        val = raw.iloc[i]
        shown = "an empty cell" if pd.isna(val) and not isinstance(val, str) else repr(val)
        raise InputError(f"{what} {path}: column {col!r} must hold finite numbers, got "
                         f"{shown} in data row {i + 1}")
    return num


def read_lab_curve(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """A laboratory stress-strain curve (CSV) as (strain, stress_pa), SI.

    Columns say their unit: one of strain | strain_percent | microstrain and one of
    stress_pa | stress_kpa | stress_mpa (compression positive, or it is flipped).
    """
    df = _read_table(path, "lab curve")
    cols = {c.strip().lower(): c for c in df.columns}
    e = next(((cols[c], k) for c, k in _STRAIN_COLS.items() if c in cols), None)
    s = next(((cols[c], k) for c, k in _STRESS_COLS.items() if c in cols), None)
    if e is None or s is None:
        raise InputError(f"lab curve {path}: needs a strain column ({', '.join(_STRAIN_COLS)}) and "
                         f"a stress column ({', '.join(_STRESS_COLS)}); it has {', '.join(df.columns)}")
    if len(df) < 2:
        raise InputError(f"lab curve {path}: needs at least 2 rows, got {len(df)}")
    return (compression_positive(_numbers(df, e[0], path, "lab curve") * e[1]),
            compression_positive(_numbers(df, s[0], path, "lab curve") * s[1]))


def read_measured(path: str | os.PathLike) -> dict[str, dict[str, float]]:
    """Measured (laboratory) values per run from a CSV: run -> {measured_*_pa: value}.

    Columns: ``run`` (run folder name) and any of modulus_pa | modulus_mpa and
    strength_pa | strength_kpa | strength_mpa (a ``measured_`` prefix is allowed).
    """
    df = _read_table(path, "measured values")
    cols = {c.strip().lower().removeprefix("measured_"): c for c in df.columns}
    if "run" not in cols:
        raise InputError(f"measured values {path}: needs a 'run' column (the run folder "
                         f"names); it has {', '.join(df.columns)}")
    found = {}
    for qty in ("modulus", "strength"):
        for unit, k in (("pa", 1.0), ("kpa", 1e3), ("mpa", 1e6)):
            c = cols.get(f"{qty}_{unit}")
            if c is not None:
                found[f"measured_{qty}_pa"] = (c, k)
                break
    if not found:
        raise InputError(f"measured values {path}: needs modulus_pa|modulus_mpa and/or "
                         f"strength_pa|strength_kpa|strength_mpa; it has {', '.join(df.columns)}")
    import pandas as pd

    out: dict[str, dict[str, float]] = {}
    for i, row in enumerate(df.itertuples(index=False), start=1):
        row = dict(zip(df.columns, row))
        cell = row[cols["run"]]
        name = "" if pd.isna(cell) else Path(str(cell).strip().rstrip("/")).name
        if not name:
            raise InputError(f"measured values {path}: data row {i} has no run name")
        if name in out:
            raise InputError(f"measured values {path}: run {name!r} has two rows (data row {i} "
                             "repeats it); keep one value per run")
        values = {}
        for key, (c, k) in found.items():
            cell = row[c]
            if pd.isna(cell) and not isinstance(cell, str):
                continue  # an empty cell: not measured
            v = pd.to_numeric(cell, errors="coerce")
            if not np.isfinite(v):
                raise InputError(f"measured values {path}: column {c!r} must hold finite "
                                 f"numbers, got {cell!r} in data row {i} (run {name!r})")
            if not v > 0:
                raise InputError(f"measured values {path}: column {c!r} must be positive, got "
                                 f"{cell!r} in data row {i} (run {name!r})")
            values[key] = float(v) * k
        out[name] = values
    return out
