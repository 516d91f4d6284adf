"""Lab records: CSV time series whose column names declare their unit, read to SI,
and the peak load of a strength test."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from ..units import FORCE_UNITS, LENGTH_UNITS, TIME_UNITS
from .checks import as_array

__all__ = ["COLUMN_UNITS", "LabRecord", "PeakLoad", "as_record", "peak_load", "read_lab_record"]

# ------------------------------------------------------------------------ records

#: quantity -> {unit suffix: factor to SI} (the tables of hmadem.units)
COLUMN_UNITS: dict[str, dict[str, float]] = {
    "time": TIME_UNITS, "load": FORCE_UNITS, "dv": LENGTH_UNITS, "dh": LENGTH_UNITS,
}


@dataclass(frozen=True, eq=False)
class LabRecord:
    """A time series from a lab test, SI: time s, load N, deformations m (or None).

    ``dv_m``/``dh_m`` are as recorded (signs are the instrument's); several LVDT
    columns of one quantity (``dv_front_mm``, ``dv_back_mm``) are averaged when read.
    ``columns`` maps each quantity to the CSV columns it came from.
    """

    time_s: np.ndarray
    load_n: np.ndarray
    dv_m: np.ndarray | None = None
    dh_m: np.ndarray | None = None
    source: str = ""
    columns: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        func = "LabRecord"
        t = as_array(func, "time_s", self.time_s).ravel()
        n = t.size
        if n < 2:
            raise InputError(f"{func}(): time_s must have at least 2 samples, got {n}")
        if np.any(np.diff(t) <= 0):
            i = int(np.argmax(np.diff(t) <= 0))
            raise InputError(
                f"{func}(): time_s must increase strictly, got {float(t[i])!r} then "
                f"{float(t[i + 1])!r} "
                f"at samples {i} and {i + 1}"
            )
        arrays = {"time_s": t}
        for name in ("load_n", "dv_m", "dh_m"):
            v = getattr(self, name)
            if v is None:
                if name == "load_n":
                    raise InputError(f"{func}(): load_n is required")
                continue
            a = as_array(func, name, v).ravel()
            if a.size != n:
                raise InputError(
                    f"{func}(): {name} must have {n} samples like time_s, got {a.size}"
                )
            arrays[name] = a
        for name, a in arrays.items():
            a = np.array(a, dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "columns", dict(self.columns))

    def __len__(self) -> int:
        return int(self.time_s.size)

    @property
    def has_deformations(self) -> bool:
        return self.dv_m is not None and self.dh_m is not None


def _parse_column(func: str, name: str) -> tuple[str, str, float] | None:
    """'dv_front_mm' -> ('dv', 'front', 1e-3); None for columns of other quantities."""
    tokens = name.strip().lower().split("_")
    qty = tokens[0]
    if qty not in COLUMN_UNITS:
        return None
    units = COLUMN_UNITS[qty]
    if len(tokens) < 2:
        raise InputError(
            f"{func}(): column {name!r} must declare its unit, e.g. "
            f"{', '.join(qty + '_' + u for u in units)}"
        )
    unit = tokens[-1]
    if unit not in units:
        raise InputError(
            f"{func}(): column {name!r} has unknown unit {unit!r}; known units for "
            f"{qty!r}: {', '.join(units)}"
        )
    label = "_".join(tokens[1:-1])
    if label and qty in ("time", "load"):
        raise InputError(f"{func}(): column {name!r}: only dv/dh columns may carry a label")
    return qty, label, units[unit]


def read_lab_record(
    path: str | os.PathLike, *, require_deformations: bool = False
) -> LabRecord:
    """Read a lab record CSV into SI.

    Columns are recognised by name, ``QUANTITY[_LABEL]_UNIT`` (case-insensitive):
    ``time_s|ms|min``, ``load_n|kn``, and the optional gauge deformations
    ``dv_m|mm|um`` (vertical) and ``dh_m|mm|um`` (horizontal). Several dv (or dh)
    columns with different labels (``dv_front_mm, dv_back_mm``) are averaged, as the
    paper averaged the LVDTs on both faces. Other columns are ignored; ``#`` starts a
    comment line. Every value of a used column must be a finite number.
    With ``require_deformations`` both dv and dh must be present.
    """
    import pandas as pd

    func = "read_lab_record"
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{func}(): path must be an existing file, got {str(path)!r}")
    try:
        df = pd.read_csv(p, comment="#", dtype=str, keep_default_na=False, skipinitialspace=True)
    except pd.errors.EmptyDataError:
        raise InputError(f"{func}(): {p} is empty (no header, no data)") from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputError(f"{func}(): {p} is not a readable CSV: {exc}") from None
    if len(df) == 0:
        raise InputError(f"{func}(): {p} has a header but no data rows")

    found: dict[str, list[tuple[str, float]]] = {}
    for col in df.columns:
        parsed = _parse_column(func, str(col))
        if parsed is None:
            continue
        qty, label, factor = parsed
        found.setdefault(qty, []).append((str(col), factor))
    for qty in ("time", "load"):
        if qty not in found:
            raise InputError(
                f"{func}(): {p} must have a {qty} column "
                f"({', '.join(qty + '_' + u for u in COLUMN_UNITS[qty])}), got columns "
                f"{list(map(str, df.columns))}"
            )
        if len(found[qty]) > 1:
            raise InputError(
                f"{func}(): {p} must have one {qty} column, got {[c for c, _ in found[qty]]}"
            )
    if require_deformations:
        for qty in ("dv", "dh"):
            if qty not in found:
                raise InputError(
                    f"{func}(): {p} must have a {qty} column ({qty}_mm, {qty}_um or "
                    f"{qty}_m), got columns {list(map(str, df.columns))}"
                )

    def column(col: str, factor: float) -> np.ndarray:
        raw = df[col].astype(str).str.strip()
        num = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(num)
        if bad.any():
            i = int(np.argmax(bad))
            val = raw.iloc[i]
            what = "a missing value" if val == "" else f"{val!r}"
            raise InputError(
                f"{func}(): column {col!r} of {p} must hold finite numbers, got {what} "
                f"in data row {i + 1}"
            )
        return num * factor

    values: dict[str, np.ndarray] = {}
    for qty, cols in found.items():
        arrays = [column(c, f) for c, f in cols]
        values[qty] = np.mean(arrays, axis=0)
    try:
        return LabRecord(
            time_s=values["time"],
            load_n=values["load"],
            dv_m=values.get("dv"),
            dh_m=values.get("dh"),
            source=str(p),
            columns={q: tuple(c for c, _ in cols) for q, cols in found.items()},
        )
    except InputError as exc:
        raise InputError(f"{func}(): {p}: {exc}") from None


def as_record(func: str, record: Any, **kw: Any) -> LabRecord:
    if isinstance(record, LabRecord):
        return record
    if isinstance(record, (str, os.PathLike)):
        return read_lab_record(record, **kw)
    raise InputError(
        f"{func}(): record must be a LabRecord or a CSV path, got {type(record).__name__}"
    )


@dataclass(frozen=True)
class PeakLoad:
    """The largest |load| of a record, with when it happened and the deformations then."""

    load_n: float  #: |P| at the peak, N
    time_s: float
    index: int
    dv_m: float | None
    dh_m: float | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "peak_load_n": self.load_n,
            "time_at_peak_s": self.time_s,
            "index": self.index,
            "dv_at_peak_m": self.dv_m,
            "dh_at_peak_m": self.dh_m,
        }


def peak_load(record: LabRecord) -> PeakLoad:
    """The sample with the largest |load| (the failure load of a strength test)."""
    rec = as_record("peak_load", record)
    i = int(np.argmax(np.abs(rec.load_n)))
    return PeakLoad(
        load_n=float(abs(rec.load_n[i])),
        time_s=float(rec.time_s[i]),
        index=i,
        dv_m=None if rec.dv_m is None else float(rec.dv_m[i]),
        dh_m=None if rec.dh_m is None else float(rec.dh_m[i]),
    )


