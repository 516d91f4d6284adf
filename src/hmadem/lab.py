"""Laboratory data reduction: the paper's Eqs. 1-6, and lab records.

Everything here is SI (N, m, Pa, s); units are converted only where a CSV column or a
CLI option declares them.

- Eq. 1, :func:`idt_dynamic_modulus`: E* of HMA from an IDT test (Kim et al.);
  :func:`idt_poisson_ratio` from the same readings; :func:`idt_coefficients` the
  beta1, beta2, gamma1, gamma2 of any geometry (Hondros); :data:`KIM_150MM` the paper's.
- Eq. 2, :func:`indirect_tensile_strength`: ITS = 2 P / (pi D t).
- Eq. 3, :func:`indirect_compressive_strength`: ICS = 6 P / (pi D t).
- Eqs. 4-5, :func:`strength_from_load`: sigma = P / A (tensile, bond, compressive).
- Eq. 6, :func:`shear_strength`: tau = P_s / A_s.

Lab records (:func:`read_lab_record`) are CSV files whose column names declare their
unit (``time_s``, ``load_kn``, ``dv_mm``, ``dh_um``, ...); :func:`peak_load` and
:func:`cyclic_amplitudes` read the failure load of a strength test and the
steady-state amplitudes of a cyclic IDT E* test, and
:func:`reduce_idt_modulus_record` / :func:`reduce_strength_record` chain them with the
equations.

Sign convention of Eq. 1 (see :func:`idt_dynamic_modulus`): the load P is the
compressive diametral load, positive; the vertical gauge deformation D_V is a
shortening and enters *negative*; the horizontal one D_H is an extension and enters
positive. This is the sign of Hondros' elastic solution from which Kim derived the
coefficients (beta1, beta2 < 0 because the vertical diameter shortens).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .errors import InputError
from .units import MM, UM

# --------------------------------------------------------------------------- checks


def _arr(func: str, name: str, value: Any) -> np.ndarray:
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


def _positive(func: str, name: str, value: Any) -> np.ndarray:
    a = _arr(func, name, value)
    if np.any(a <= 0):
        raise InputError(f"{func}(): {name} must be positive, got {_first_bad(value, a <= 0)}")
    return a


def _one(func: str, name: str, a: np.ndarray) -> float:
    if a.size != 1:
        raise InputError(f"{func}(): {name} must be a single number, got {a.size} values")
    return float(a.ravel()[0])


def _pos1(func: str, name: str, value: Any) -> float:
    """A single positive finite number."""
    return _one(func, name, _positive(func, name, value))


def _first_bad(value: Any, mask: np.ndarray) -> str:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return _scalar_repr(value)
    return f"{float(a[mask].ravel()[0])!r} (at least one element)"


def _out(a: np.ndarray) -> float | np.ndarray:
    """A float for 0-d results, the array otherwise."""
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else a


# ------------------------------------------------------------------- Eq. 1: IDT E*


@dataclass(frozen=True)
class IDTCoefficients:
    """Coefficients of Eq. 1 for one IDT geometry.

    beta1, beta2 (vertical gauge) and gamma1, gamma2 (horizontal gauge) are lengths in
    metres: the integrals over the gauge length of Hondros' dimensionless stresses
    (see :func:`idt_coefficients`). They hold only for the strip width, specimen
    diameter and gauge length they were computed for, which they carry.
    """

    beta1: float
    beta2: float
    gamma1: float
    gamma2: float
    strip_width_m: float
    diameter_m: float
    gauge_m: float
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("beta1", "beta2", "gamma1", "gamma2"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise InputError(f"IDTCoefficients(): {name} must be a finite number, got {v!r}")
        for name in ("strip_width_m", "diameter_m", "gauge_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"IDTCoefficients(): {name} must be positive, got {v!r}")
        if self.determinant == 0:
            raise InputError("IDTCoefficients(): beta1*gamma2 - beta2*gamma1 must not be 0")

    @property
    def determinant(self) -> float:
        """beta1 gamma2 - beta2 gamma1, m^2 (numerator of Eq. 1)."""
        return self.beta1 * self.gamma2 - self.beta2 * self.gamma1

    def to_dict(self) -> dict[str, Any]:
        return {
            "beta1_m": self.beta1,
            "beta2_m": self.beta2,
            "gamma1_m": self.gamma1,
            "gamma2_m": self.gamma2,
            "strip_width_m": self.strip_width_m,
            "diameter_m": self.diameter_m,
            "gauge_m": self.gauge_m,
            "source": self.source,
        }


#: The paper's coefficients (Kim et al.): 19 mm strip, 150 mm diameter, 50.8 mm gauge.
KIM_150MM = IDTCoefficients(
    beta1=-0.0202307,
    beta2=-0.0062774,
    gamma1=0.0054818,
    gamma2=0.0174723,
    strip_width_m=19 * MM,
    diameter_m=150 * MM,
    gauge_m=50.8 * MM,
    source="paper Eq. 1 (Kim et al.): 19 mm strip, 150 mm diameter, 50.8 mm gauge",
)

_SIGNS = ("kim", "magnitude")


def _check_strip(func: str, strip_width_m: float, coeffs: IDTCoefficients) -> None:
    if abs(strip_width_m - coeffs.strip_width_m) > 0.01 * coeffs.strip_width_m:
        raise InputError(
            f"{func}(): strip_width_m must match the coefficients' strip width "
            f"({coeffs.strip_width_m / MM:g} mm), got {strip_width_m / MM:g} mm; build "
            "coefficients for this geometry with idt_coefficients()"
        )


def _signed_deformations(func: str, dv_m: Any, dh_m: Any, signs: str):
    if signs not in _SIGNS:
        raise InputError(f"{func}(): signs must be one of {_SIGNS}, got {signs!r}")
    dv = _arr(func, "dv_m", dv_m)
    dh = _arr(func, "dh_m", dh_m)
    if signs == "magnitude":
        if np.any(dv <= 0):
            raise InputError(
                f"{func}(): dv_m must be a positive magnitude with signs='magnitude', "
                f"got {_first_bad(dv_m, dv <= 0)}"
            )
        if np.any(dh <= 0):
            raise InputError(
                f"{func}(): dh_m must be a positive magnitude with signs='magnitude', "
                f"got {_first_bad(dh_m, dh <= 0)}"
            )
        return -dv, dh
    if np.any(dv >= 0):
        raise InputError(
            f"{func}(): dv_m must be negative (vertical shortening, Kim's sign "
            f"convention; pass signs='magnitude' for magnitudes), got {_first_bad(dv_m, dv >= 0)}"
        )
    if np.any(dh <= 0):
        raise InputError(
            f"{func}(): dh_m must be positive (horizontal extension), got "
            f"{_first_bad(dh_m, dh <= 0)}"
        )
    return dv, dh


def idt_dynamic_modulus(
    load_n: Any,
    strip_width_m: float,
    thickness_m: Any,
    dv_m: Any,
    dh_m: Any,
    coeffs: IDTCoefficients = KIM_150MM,
    *,
    signs: str = "kim",
) -> float | np.ndarray:
    """Dynamic modulus from an IDT test, Eq. 1 (Kim et al.), Pa.

    E* = 2 P / (pi a d) * (beta1 gamma2 - beta2 gamma1) / (gamma2 D_V - beta2 D_H)

    load_n: load (amplitude) P, N, positive (compression along the vertical diameter).
    strip_width_m: loading strip width a, m (must match ``coeffs``).
    thickness_m: specimen thickness d, m.
    dv_m, dh_m: vertical and horizontal deformation (amplitudes) over the gauge length,
    m. With ``signs="kim"`` (default) they carry the signs of the elastic solution:
    D_V < 0 (the vertical diameter shortens), D_H > 0 (the horizontal one extends).
    With ``signs="magnitude"`` both are positive magnitudes and the signs are applied
    here. Either way a physically loaded specimen gives a positive modulus.

    Arrays broadcast; a scalar result is a float.
    """
    func = "idt_dynamic_modulus"
    if not isinstance(coeffs, IDTCoefficients):
        raise InputError(
            f"{func}(): coeffs must be an IDTCoefficients, got {type(coeffs).__name__}"
        )
    p = _positive(func, "load_n", load_n)
    a = _pos1(func, "strip_width_m", strip_width_m)
    d = _positive(func, "thickness_m", thickness_m)
    _check_strip(func, a, coeffs)
    dv, dh = _signed_deformations(func, dv_m, dh_m, signs)
    c = coeffs
    denom = c.gamma2 * dv - c.beta2 * dh
    if np.any(denom == 0):
        raise InputError(f"{func}(): gamma2*dv_m - beta2*dh_m must not be 0")
    e = 2.0 * p / (math.pi * a * d) * c.determinant / denom
    return _out(e)


def idt_poisson_ratio(
    dv_m: Any, dh_m: Any, coeffs: IDTCoefficients = KIM_150MM, *, signs: str = "kim"
) -> float | np.ndarray:
    """Poisson's ratio from the same IDT readings (Kim et al.), -.

    From D_V = k (beta1 + nu beta2) and D_H = k (gamma1 + nu gamma2), with
    k = 2 P / (pi a d E):  nu = (beta1 D_H - gamma1 D_V) / (gamma2 D_V - beta2 D_H).
    Signs as in :func:`idt_dynamic_modulus`.
    """
    func = "idt_poisson_ratio"
    dv, dh = _signed_deformations(func, dv_m, dh_m, signs)
    c = coeffs
    return _out((c.beta1 * dh - c.gamma1 * dv) / (c.gamma2 * dv - c.beta2 * dh))


def idt_gauge_deformations(
    load_n: float,
    modulus_pa: float,
    poisson_ratio: float,
    thickness_m: float,
    coeffs: IDTCoefficients = KIM_150MM,
) -> tuple[float, float]:
    """Forward model of Eq. 1: (D_V, D_H) in m of an elastic disk, Kim's signs.

    D_V = k (beta1 + nu beta2) < 0, D_H = k (gamma1 + nu gamma2), k = 2 P / (pi a d E)
    (plane stress, Hondros). Useful to design a test or to check a reduction.
    """
    func = "idt_gauge_deformations"
    p = _pos1(func, "load_n", load_n)
    e = _pos1(func, "modulus_pa", modulus_pa)
    nu = _one(func, "poisson_ratio", _arr(func, "poisson_ratio", poisson_ratio))
    if not -1.0 < nu < 1.0:
        raise InputError(f"{func}(): poisson_ratio must be in (-1, 1) (plane stress), got {nu!r}")
    d = _pos1(func, "thickness_m", thickness_m)
    k = 2.0 * p / (math.pi * coeffs.strip_width_m * d * e)
    return k * (coeffs.beta1 + nu * coeffs.beta2), k * (coeffs.gamma1 + nu * coeffs.gamma2)


def _hondros(s: np.ndarray | float, radius: float, alpha: float, axis: str):
    """Hondros' dimensionless stresses (f_x, f_y) on a diameter of a strip-loaded disk.

    sigma = 2 P / (pi a t) * f, with the load along y over a strip subtending 2 alpha.
    ``axis="h"``: point (s, 0) on the horizontal diameter; ``"v"``: (0, s).
    """
    q = (np.asarray(s, dtype=float) / radius) ** 2
    if axis == "h":
        a_ = (1 - q) * math.sin(2 * alpha) / (1 + 2 * q * math.cos(2 * alpha) + q * q)
        b_ = np.arctan((1 - q) / (1 + q) * math.tan(alpha))
    else:
        a_ = (1 - q) * math.sin(2 * alpha) / (1 - 2 * q * math.cos(2 * alpha) + q * q)
        b_ = np.arctan((1 + q) / (1 - q) * math.tan(alpha))
    return a_ - b_, -(a_ + b_)


def idt_coefficients(
    strip_width_m: float = 19 * MM, diameter_m: float = 150 * MM, gauge_m: float = 50.8 * MM
) -> IDTCoefficients:
    """beta1, beta2, gamma1, gamma2 of Eq. 1 for any IDT geometry (Hondros, plane stress).

    The gauge-length deformations of an elastic disk of modulus E and Poisson's ratio
    nu are integrals of Hondros' stresses: with sigma = 2P/(pi a d) f,
    D_V = 2P/(pi a d E) (beta1 + nu beta2), beta1 = int f_y dy, beta2 = -int f_x dy
    over the vertical gauge; D_H likewise with gamma1 = int f_x dx, gamma2 = -int f_y
    dx over the horizontal gauge (both centred). The strip subtends 2 alpha with
    sin(alpha) = a / D. For the paper's geometry this reproduces :data:`KIM_150MM` to
    about 0.03 %.
    """
    from scipy.integrate import quad

    func = "idt_coefficients"
    a = _pos1(func, "strip_width_m", strip_width_m)
    dia = _pos1(func, "diameter_m", diameter_m)
    g = _pos1(func, "gauge_m", gauge_m)
    if a >= dia / 2:
        raise InputError(f"{func}(): strip_width_m must be below half the diameter, got {a!r}")
    if g >= dia:
        raise InputError(f"{func}(): gauge_m must be shorter than the diameter, got {g!r}")
    radius = dia / 2
    alpha = math.asin(a / dia)
    h = g / 2

    def integral(axis: str, comp: int) -> float:
        val, _ = quad(lambda s: _hondros(s, radius, alpha, axis)[comp], -h, h, limit=200)
        return float(val)

    return IDTCoefficients(
        beta1=integral("v", 1),
        beta2=-integral("v", 0),
        gamma1=integral("h", 0),
        gamma2=-integral("h", 1),
        strip_width_m=a,
        diameter_m=dia,
        gauge_m=g,
        source="computed: Hondros plane-stress solution integrated over the gauge",
    )


# ------------------------------------------------------------------ Eqs. 2-6: strengths


def indirect_tensile_strength(peak_load_n: Any, diameter_m: Any, thickness_m: Any):
    """Indirect tensile strength, Eq. 2: ITS = 2 P / (pi D t), Pa.

    peak_load_n: load at failure P, N; diameter_m: D, m; thickness_m: t, m.
    """
    func = "indirect_tensile_strength"
    p = _positive(func, "peak_load_n", peak_load_n)
    d = _positive(func, "diameter_m", diameter_m)
    t = _positive(func, "thickness_m", thickness_m)
    return _out(2.0 * p / (math.pi * d * t))


def indirect_compressive_strength(peak_load_n: Any, diameter_m: Any, thickness_m: Any):
    """Indirect compressive strength, Eq. 3: ICS = 6 P / (pi D t), Pa."""
    func = "indirect_compressive_strength"
    p = _positive(func, "peak_load_n", peak_load_n)
    d = _positive(func, "diameter_m", diameter_m)
    t = _positive(func, "thickness_m", thickness_m)
    return _out(6.0 * p / (math.pi * d * t))


def strength_from_load(load_n: Any, area_m2: Any):
    """Uniaxial strength, Eqs. 4-5: sigma = P / A, Pa.

    Used for the direct tensile strength and the AM-aggregate bond strength (Eq. 4,
    failure load over the cross-section, e.g. 645 mm^2 for the dogbone) and for the
    uniaxial compressive strength (Eq. 5).
    """
    func = "strength_from_load"
    p = _positive(func, "load_n", load_n)
    a = _positive(func, "area_m2", area_m2)
    return _out(p / a)


def shear_strength(load_n: Any, area_m2: Any):
    """Direct shear strength, Eq. 6: tau = P_s / A_s, Pa (A_s: sheared area, m^2)."""
    func = "shear_strength"
    p = _positive(func, "load_n", load_n)
    a = _positive(func, "area_m2", area_m2)
    return _out(p / a)


def circle_area(diameter_m: float) -> float:
    """pi D^2 / 4, m^2 (cross-section of a cylinder of diameter D)."""
    d = _pos1("circle_area", "diameter_m", diameter_m)
    return math.pi * d * d / 4.0


# ------------------------------------------------------------------------ records

#: quantity -> {unit suffix: factor to SI}
COLUMN_UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "load": {"n": 1.0, "kn": 1e3},
    "dv": {"m": 1.0, "mm": MM, "um": UM},
    "dh": {"m": 1.0, "mm": MM, "um": UM},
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
        t = _arr(func, "time_s", self.time_s).ravel()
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
            a = _arr(func, name, v).ravel()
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


def _as_record(func: str, record: Any, **kw: Any) -> LabRecord:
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
    rec = _as_record("peak_load", record)
    i = int(np.argmax(np.abs(rec.load_n)))
    return PeakLoad(
        load_n=float(abs(rec.load_n[i])),
        time_s=float(rec.time_s[i]),
        index=i,
        dv_m=None if rec.dv_m is None else float(rec.dv_m[i]),
        dh_m=None if rec.dh_m is None else float(rec.dh_m[i]),
    )


# --------------------------------------------------------------- cyclic amplitudes

CYCLIC_METHODS = ("fit", "peak")
_MIN_SAMPLES_PER_CYCLE = 8


@dataclass(frozen=True)
class CyclicAmplitudes:
    """Steady-state amplitudes of a cyclic test over its last ``n_cycles`` cycles.

    Amplitudes are positive magnitudes (half the peak-to-peak), SI. Phase lags are the
    lag of each deformation behind the load, degrees, in (-90, 90]; a deformation
    channel recorded with the opposite sign of the load (a shortening read negative)
    is reported with ``*_inverted = True`` and its lag corrected for it. ``*_drift_*``
    is the linear drift (creep) removed, per second. ``*_r2`` is the R^2 of the
    sinusoid-plus-drift fit of each channel.
    """

    method: str
    frequency_hz: float
    frequency_source: str  #: "given" or "estimated"
    n_cycles: int
    t_start_s: float
    t_end_s: float
    n_samples: int
    load_amplitude_n: float
    load_mean_n: float
    load_r2: float
    dv_amplitude_m: float | None = None
    dh_amplitude_m: float | None = None
    dv_phase_lag_deg: float | None = None
    dh_phase_lag_deg: float | None = None
    dv_inverted: bool | None = None
    dh_inverted: bool | None = None
    dv_drift_m_per_s: float | None = None
    dh_drift_m_per_s: float | None = None
    dv_r2: float | None = None
    dh_r2: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "frequency_hz": self.frequency_hz,
            "frequency_source": self.frequency_source,
            "n_cycles": self.n_cycles,
            "t_start_s": self.t_start_s,
            "t_end_s": self.t_end_s,
            "n_samples": self.n_samples,
            "load_amplitude_n": self.load_amplitude_n,
            "load_mean_n": self.load_mean_n,
            "load_r2": self.load_r2,
            "dv_amplitude_m": self.dv_amplitude_m,
            "dh_amplitude_m": self.dh_amplitude_m,
            "dv_phase_lag_deg": self.dv_phase_lag_deg,
            "dh_phase_lag_deg": self.dh_phase_lag_deg,
            "dv_inverted": self.dv_inverted,
            "dh_inverted": self.dh_inverted,
            "dv_drift_m_per_s": self.dv_drift_m_per_s,
            "dh_drift_m_per_s": self.dh_drift_m_per_s,
            "dv_r2": self.dv_r2,
            "dh_r2": self.dh_r2,
        }


def estimate_frequency(time_s: Any, signal: Any) -> float:
    """Dominant frequency of a cyclic signal, Hz (FFT peak of the detrended signal).

    The record is resampled on a uniform grid, detrended, Hann-windowed and zero-padded
    8x; the FFT peak is refined by a parabola through the three highest bins.
    """
    func = "estimate_frequency"
    t = _arr(func, "time_s", time_s).ravel()
    y = _arr(func, "signal", signal).ravel()
    if t.size != y.size or t.size < 8:
        raise InputError(
            f"{func}(): time_s and signal must have the same length >= 8, got "
            f"{t.size}, {y.size}"
        )
    n = t.size
    dt = (t[-1] - t[0]) / (n - 1)
    tu = t[0] + dt * np.arange(n)
    yu = np.interp(tu, t, y)
    yu = yu - np.polyval(np.polyfit(tu - tu[0], yu, 1), tu - tu[0])
    if np.ptp(yu) <= 1e-12 * max(1.0, float(np.max(np.abs(y)))):
        raise InputError(f"{func}(): signal must vary, got a constant (or linear) signal")
    yu = yu * np.hanning(n)
    npad = 8 * int(2 ** math.ceil(math.log2(n)))
    spec = np.abs(np.fft.rfft(yu, npad))
    freqs = np.fft.rfftfreq(npad, dt)
    # skip the DC lobe: the Hann window's main lobe is 2 bins of the unpadded FFT wide
    lo = 2 * npad // n + 1
    if lo >= spec.size - 1:
        raise InputError(f"{func}(): record too short to estimate a frequency")
    k = lo + int(np.argmax(spec[lo:]))
    if 0 < k < spec.size - 1:
        y0, y1, y2 = np.log(spec[k - 1 : k + 2] + 1e-300)
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
    else:
        shift = 0.0
    f = float((k + shift) * (freqs[1] - freqs[0]))
    if f * (t[-1] - t[0]) < 1.0:
        raise InputError(
            f"{func}(): record must hold at least one cycle of its dominant frequency, "
            f"got {f * (t[-1] - t[0]):.2f} cycle(s)"
        )
    return f


def _design(tau: np.ndarray, omega: float) -> np.ndarray:
    return np.column_stack([np.ones_like(tau), tau, np.cos(omega * tau), np.sin(omega * tau)])


def _fit_channel(tau: np.ndarray, y: np.ndarray, omega: float):
    """Least squares y = c0 + c1 tau + A cos(w tau) + B sin(w tau)."""
    x = _design(tau, omega)
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    resid = y - x @ coef
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    ss_res = float(np.sum(resid**2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)
    return coef, ss_res, r2


def _window(func: str, t: np.ndarray, f: float, n_cycles: int) -> np.ndarray:
    period = 1.0 / f
    dt_med = float(np.median(np.diff(t)))
    if dt_med * f > 1.0 / _MIN_SAMPLES_PER_CYCLE:
        raise InputError(
            f"{func}(): record must be sampled at >= {_MIN_SAMPLES_PER_CYCLE} samples per "
            f"cycle, got {1.0 / (dt_med * f):.1f} at {f:g} Hz"
        )
    t_start = t[-1] - n_cycles * period
    available = (t[-1] - t[0]) * f
    if t_start < t[0] - 0.5 * dt_med:
        raise InputError(
            f"{func}(): n_cycles must be <= the complete cycles in the record "
            f"({int(math.floor(available + 1e-9))} at {f:g} Hz), got {n_cycles}"
        )
    return t >= t_start - 0.5 * dt_med


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def cyclic_amplitudes(
    record: LabRecord,
    frequency_hz: float | None = None,
    *,
    n_cycles: int = 5,
    method: str = "fit",
) -> CyclicAmplitudes:
    """Steady-state load and deformation amplitudes of a cyclic (IDT E*) test.

    The analysis window is the last ``n_cycles`` complete cycles at ``frequency_hz``;
    without a frequency it is estimated from the load (FFT peak, then refined by a
    bounded scalar minimisation of the sinusoid-fit residual with scipy). Each channel
    is fitted by least squares with ``c0 + c1 t + A cos(wt) + B sin(wt)`` (mean, linear
    drift, sinusoid). ``method="fit"`` takes the amplitude sqrt(A^2 + B^2) of that fit;
    ``method="peak"`` removes the fitted drift and averages half the peak-to-peak of
    each cycle. Phase lags always come from the fit.
    """
    func = "cyclic_amplitudes"
    rec = _as_record(func, record)
    if method not in CYCLIC_METHODS:
        raise InputError(f"{func}(): method must be one of {CYCLIC_METHODS}, got {method!r}")
    if isinstance(n_cycles, bool) or not isinstance(n_cycles, (int, np.integer)) or n_cycles < 1:
        raise InputError(f"{func}(): n_cycles must be a positive integer, got {n_cycles!r}")
    n_cycles = int(n_cycles)
    t, load = rec.time_s, rec.load_n
    if frequency_hz is None:
        f = estimate_frequency(t, load)
        source = "estimated"
        f = _refine_frequency(func, t, load, f, n_cycles)
    else:
        f = _pos1(func, "frequency_hz", frequency_hz)
        source = "given"
    mask = _window(func, t, f, n_cycles)
    tw = t[mask]
    t0 = t[-1] - n_cycles / f
    tau = tw - t0
    omega = 2 * math.pi * f

    def analyse(y: np.ndarray):
        coef, _, r2 = _fit_channel(tau, y, omega)
        amp_fit = float(math.hypot(coef[2], coef[3]))
        phase = float(math.atan2(coef[3], coef[2]))
        if method == "fit":
            amp = amp_fit
        else:
            detr = y - coef[0] - coef[1] * tau
            cyc = np.minimum(np.floor(tau * f), n_cycles - 1)
            halves = [
                0.5 * float(np.ptp(detr[cyc == k])) for k in range(n_cycles) if np.any(cyc == k)
            ]
            amp = float(np.mean(halves))
        return amp, phase, float(coef[0]), float(coef[1]), r2

    p_amp, p_phase, p_mean, _, p_r2 = analyse(load[mask])
    if p_amp == 0:
        raise InputError(f"{func}(): load must oscillate at {f:g} Hz, got a zero amplitude")
    out: dict[str, Any] = {}
    for name in ("dv", "dh"):
        y = getattr(rec, f"{name}_m")
        if y is None:
            continue
        amp, phase, _, drift, r2 = analyse(y[mask])
        lag = _wrap(phase - p_phase)
        inverted = abs(lag) > math.pi / 2
        if inverted:
            lag = _wrap(lag - math.pi)
        if lag == -math.pi / 2:
            lag = math.pi / 2
        out.update(
            {
                f"{name}_amplitude_m": amp,
                f"{name}_phase_lag_deg": math.degrees(lag),
                f"{name}_inverted": bool(inverted),
                f"{name}_drift_m_per_s": drift,
                f"{name}_r2": r2,
            }
        )
    return CyclicAmplitudes(
        method=method,
        frequency_hz=f,
        frequency_source=source,
        n_cycles=n_cycles,
        t_start_s=float(tw[0]),
        t_end_s=float(tw[-1]),
        n_samples=int(tw.size),
        load_amplitude_n=p_amp,
        load_mean_n=p_mean,
        load_r2=p_r2,
        **out,
    )


def _refine_frequency(func: str, t: np.ndarray, y: np.ndarray, f0: float, n_cycles: int) -> float:
    """Refine f0 by minimising the residual of the sinusoid fit over the last cycles."""
    from scipy.optimize import minimize_scalar

    duration = t[-1] - t[0]
    f = f0
    for _ in range(2):
        mask = _window(func, t, f, n_cycles)
        tw = t[mask]
        yw = y[mask]
        t_ref = tw[0]
        span = max(1.0 / duration, 0.02 * f)
        lo, hi = max(f - span, 0.5 * f), f + span

        def resid(freq: float) -> float:
            return _fit_channel(tw - t_ref, yw, 2 * math.pi * freq)[1]

        res = minimize_scalar(resid, bounds=(lo, hi), method="bounded", options={"xatol": f * 1e-7})
        f = float(res.x)
    return f


# --------------------------------------------------------------------- reductions


@dataclass(frozen=True)
class IDTModulusResult:
    """E* of one IDT E* record (Eq. 1 on the steady-state amplitudes), SI."""

    modulus_pa: float
    poisson_ratio: float
    frequency_hz: float
    load_amplitude_n: float
    dv_amplitude_m: float
    dh_amplitude_m: float
    dv_phase_lag_deg: float
    dh_phase_lag_deg: float
    horizontal_microstrain: float  #: D_H / gauge * 1e6 (paper kept 80-100)
    thickness_m: float
    coefficients: IDTCoefficients
    amplitudes: CyclicAmplitudes
    source: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "equation": "1",
            "modulus_pa": self.modulus_pa,
            "poisson_ratio": self.poisson_ratio,
            "frequency_hz": self.frequency_hz,
            "load_amplitude_n": self.load_amplitude_n,
            "dv_amplitude_m": self.dv_amplitude_m,
            "dh_amplitude_m": self.dh_amplitude_m,
            "dv_phase_lag_deg": self.dv_phase_lag_deg,
            "dh_phase_lag_deg": self.dh_phase_lag_deg,
            "horizontal_microstrain": self.horizontal_microstrain,
            "thickness_m": self.thickness_m,
            "coefficients": self.coefficients.to_dict(),
            "amplitudes": self.amplitudes.to_dict(),
        }


def reduce_idt_modulus_record(
    record: LabRecord | str | os.PathLike,
    *,
    thickness_m: float,
    coeffs: IDTCoefficients = KIM_150MM,
    frequency_hz: float | None = None,
    n_cycles: int = 5,
    method: str = "fit",
) -> IDTModulusResult:
    """E* of a cyclic IDT record: :func:`cyclic_amplitudes` then Eq. 1.

    The amplitudes are magnitudes; Eq. 1 gets D_V = -|dv|, D_H = +|dh| (Kim's signs),
    whatever sign the instrument recorded. The strip width is the coefficients'.
    """
    func = "reduce_idt_modulus_record"
    rec = _as_record(func, record, require_deformations=True)
    if not rec.has_deformations:
        raise InputError(
            f"{func}(): record must have dv and dh columns (e.g. dv_mm, dh_mm), got "
            f"{sorted(rec.columns) or 'time and load only'}"
        )
    d = _pos1(func, "thickness_m", thickness_m)
    amps = cyclic_amplitudes(rec, frequency_hz, n_cycles=n_cycles, method=method)
    if amps.dv_amplitude_m == 0 or amps.dh_amplitude_m == 0:
        raise InputError(f"{func}(): dv and dh must oscillate with the load, got a zero amplitude")
    e = idt_dynamic_modulus(
        amps.load_amplitude_n, coeffs.strip_width_m, d, amps.dv_amplitude_m,
        amps.dh_amplitude_m, coeffs, signs="magnitude",
    )
    nu = idt_poisson_ratio(amps.dv_amplitude_m, amps.dh_amplitude_m, coeffs, signs="magnitude")
    return IDTModulusResult(
        modulus_pa=float(e),
        poisson_ratio=float(nu),
        frequency_hz=amps.frequency_hz,
        load_amplitude_n=amps.load_amplitude_n,
        dv_amplitude_m=float(amps.dv_amplitude_m),
        dh_amplitude_m=float(amps.dh_amplitude_m),
        dv_phase_lag_deg=float(amps.dv_phase_lag_deg),
        dh_phase_lag_deg=float(amps.dh_phase_lag_deg),
        horizontal_microstrain=float(amps.dh_amplitude_m) / coeffs.gauge_m * 1e6,
        thickness_m=d,
        coefficients=coeffs,
        amplitudes=amps,
        source=rec.source,
    )


#: kind -> (equation, what it needs)
STRENGTH_KINDS: dict[str, tuple[str, str]] = {
    "its": ("2", "disk"),
    "ics": ("3", "disk"),
    "tensile": ("4", "area"),
    "bond": ("4", "area"),
    "compressive": ("5", "area"),
    "shear": ("6", "area"),
}

_STRENGTH_KEYS = {
    "its": "its_pa",
    "ics": "ics_pa",
    "tensile": "tensile_strength_pa",
    "bond": "bond_strength_pa",
    "compressive": "compressive_strength_pa",
    "shear": "shear_strength_pa",
}


@dataclass(frozen=True)
class StrengthResult:
    """A strength from a failure load (Eqs. 2-6), SI."""

    kind: str
    equation: str
    strength_pa: float
    peak_load_n: float
    diameter_m: float | None = None
    thickness_m: float | None = None
    area_m2: float | None = None
    time_at_peak_s: float | None = None
    source: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "kind": self.kind,
            "equation": self.equation,
            _STRENGTH_KEYS[self.kind]: self.strength_pa,
            "strength_pa": self.strength_pa,
            "peak_load_n": self.peak_load_n,
            "time_at_peak_s": self.time_at_peak_s,
            "diameter_m": self.diameter_m,
            "thickness_m": self.thickness_m,
            "area_m2": self.area_m2,
        }


def reduce_strength(
    kind: str,
    peak_load_n: float,
    *,
    diameter_m: float | None = None,
    thickness_m: float | None = None,
    area_m2: float | None = None,
    time_at_peak_s: float | None = None,
    source: str = "",
) -> StrengthResult:
    """Strength of ``kind`` from a failure load (summary values), Pa.

    ``its``/``ics`` (Eqs. 2-3) need ``diameter_m`` and ``thickness_m`` of the disk;
    ``tensile``, ``bond`` (Eq. 4), ``compressive`` (Eq. 5) and ``shear`` (Eq. 6) need
    the loaded area, ``area_m2``, or ``diameter_m`` alone for a circular section
    (pi D^2 / 4).
    """
    func = "reduce_strength"
    if kind not in STRENGTH_KINDS:
        raise InputError(f"{func}(): kind must be one of {tuple(STRENGTH_KINDS)}, got {kind!r}")
    eq, needs = STRENGTH_KINDS[kind]
    p = _pos1(func, "peak_load_n", peak_load_n)
    if needs == "disk":
        if diameter_m is None or thickness_m is None:
            raise InputError(f"{func}(): kind {kind!r} needs diameter_m and thickness_m")
        if area_m2 is not None:
            raise InputError(
                f"{func}(): area_m2 is not used by kind {kind!r} (Eq. {eq}); give "
                "diameter_m and thickness_m"
            )
        d = _pos1(func, "diameter_m", diameter_m)
        t = _pos1(func, "thickness_m", thickness_m)
        fn = indirect_tensile_strength if kind == "its" else indirect_compressive_strength
        s = fn(p, d, t)
        return StrengthResult(kind, eq, float(s), p, d, t, None, time_at_peak_s, source)
    if thickness_m is not None:
        raise InputError(
            f"{func}(): thickness_m is not used by kind {kind!r} (Eq. {eq}); give area_m2 "
            "or diameter_m (circular section)"
        )
    if (area_m2 is None) == (diameter_m is None):
        raise InputError(f"{func}(): kind {kind!r} needs exactly one of area_m2 or diameter_m")
    d = None
    if area_m2 is None:
        d = _pos1(func, "diameter_m", diameter_m)
        area = circle_area(d)
    else:
        area = _pos1(func, "area_m2", area_m2)
    fn = shear_strength if kind == "shear" else strength_from_load
    s = fn(p, area)
    return StrengthResult(kind, eq, float(s), p, d, None, area, time_at_peak_s, source)


def reduce_strength_record(
    record: LabRecord | str | os.PathLike,
    kind: str,
    *,
    diameter_m: float | None = None,
    thickness_m: float | None = None,
    area_m2: float | None = None,
) -> StrengthResult:
    """Strength of ``kind`` from a ramp-to-failure record: :func:`peak_load` then Eqs. 2-6."""
    rec = _as_record("reduce_strength_record", record)
    pk = peak_load(rec)
    return reduce_strength(
        kind, pk.load_n, diameter_m=diameter_m, thickness_m=thickness_m, area_m2=area_m2,
        time_at_peak_s=pk.time_s, source=rec.source,
    )


__all__ = [
    "COLUMN_UNITS",
    "CYCLIC_METHODS",
    "CyclicAmplitudes",
    "IDTCoefficients",
    "IDTModulusResult",
    "KIM_150MM",
    "LabRecord",
    "PeakLoad",
    "STRENGTH_KINDS",
    "StrengthResult",
    "circle_area",
    "cyclic_amplitudes",
    "estimate_frequency",
    "idt_coefficients",
    "idt_dynamic_modulus",
    "idt_gauge_deformations",
    "idt_poisson_ratio",
    "indirect_compressive_strength",
    "indirect_tensile_strength",
    "peak_load",
    "read_lab_record",
    "reduce_idt_modulus_record",
    "reduce_strength",
    "reduce_strength_record",
    "shear_strength",
    "strength_from_load",
]
