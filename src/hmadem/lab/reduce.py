"""Lab records reduced by the equations: IDT E* records (Eq. 1) and strengths (Eqs. 2-6)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from ..errors import InputError
from .checks import plausibility_warnings, positive_scalar
from .cyclic import CyclicAmplitudes, cyclic_amplitudes
from .equations import (KIM_150MM, IDTCoefficients, circle_area, idt_dynamic_modulus,
                        idt_poisson_ratio, indirect_compressive_strength,
                        indirect_tensile_strength, shear_strength, strength_from_load)
from .records import LabRecord, as_record, peak_load

__all__ = ["IDTModulusResult", "STRENGTH_KINDS", "StrengthResult", "reduce_idt_modulus_record",
           "reduce_strength", "reduce_strength_record"]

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
    #: values outside what a lab test gives (a unit mistake, most often)
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "equation": "1",
            "warnings": list(self.warnings),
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
    rec = as_record(func, record, require_deformations=True)
    if not rec.has_deformations:
        raise InputError(
            f"{func}(): record must have dv and dh columns (e.g. dv_mm, dh_mm), got "
            f"{sorted(rec.columns) or 'time and load only'}"
        )
    d = positive_scalar(func, "thickness_m", thickness_m)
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
        warnings=plausibility_warnings(modulus_pa=float(e), thickness_m=d,
                                       dv_amplitude_m=float(amps.dv_amplitude_m),
                                       dh_amplitude_m=float(amps.dh_amplitude_m)),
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
    #: values outside what a lab test gives (a unit mistake, most often)
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.warnings:
            object.__setattr__(self, "warnings", plausibility_warnings(
                diameter_m=self.diameter_m, thickness_m=self.thickness_m,
                area_m2=self.area_m2, strength_pa=self.strength_pa))

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "kind": self.kind,
            "warnings": list(self.warnings),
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
    p = positive_scalar(func, "peak_load_n", peak_load_n)
    if needs == "disk":
        if diameter_m is None or thickness_m is None:
            raise InputError(f"{func}(): kind {kind!r} needs diameter_m and thickness_m")
        if area_m2 is not None:
            raise InputError(
                f"{func}(): area_m2 is not used by kind {kind!r} (Eq. {eq}); give "
                "diameter_m and thickness_m"
            )
        d = positive_scalar(func, "diameter_m", diameter_m)
        t = positive_scalar(func, "thickness_m", thickness_m)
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
        d = positive_scalar(func, "diameter_m", diameter_m)
        area = circle_area(d)
    else:
        area = positive_scalar(func, "area_m2", area_m2)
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
    rec = as_record("reduce_strength_record", record)
    pk = peak_load(rec)
    return reduce_strength(
        kind, pk.load_n, diameter_m=diameter_m, thickness_m=thickness_m, area_m2=area_m2,
        time_at_peak_s=pk.time_s, source=rec.source,
    )

