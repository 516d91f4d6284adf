"""Unit conversions at the package's edges.

Inside hmadem everything is SI (m, N, Pa, kg, s) and 2D models carry an explicit
out-of-plane thickness ``t`` in metres (1 m by default, as PFC2D's unit-thickness
disks). Lab tables in kPa/MPa and image scales in mm are converted once, where they
are read, with these factors. Nothing else in the package should multiply by 1e6.
"""

from __future__ import annotations

MM = 1e-3  #: one millimetre in metres
UM = 1e-6  #: one micrometre in metres
KPA = 1e3  #: one kilopascal in pascals
MPA = 1e6  #: one megapascal in pascals
GPA = 1e9  #: one gigapascal in pascals
INCH = 25.4e-3  #: one inch in metres
MICROSTRAIN = 1e-6  #: one microstrain (dimensionless)

#: default out-of-plane thickness of 2D models, m (PFC2D's unit thickness)
DEFAULT_THICKNESS_M = 1.0

#: unit suffix -> factor to SI, for names that carry their unit (``elastic_modulus_mpa``,
#: lab columns ``load_kn``, ``dv_front_mm``, ``time_ms``): the one table of each
PRESSURE_UNITS = {"pa": 1.0, "kpa": KPA, "mpa": MPA, "gpa": GPA}
LENGTH_UNITS = {"m": 1.0, "mm": MM, "um": UM}
FORCE_UNITS = {"n": 1.0, "kn": 1e3}
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "min": 60.0}
#: strain display unit -> (factor from strain, label), for plots and tables
STRAIN_UNITS = {"%": (1e-2, "%"), "percent": (1e-2, "%"),
                "microstrain": (MICROSTRAIN, "microstrain"), "ue": (MICROSTRAIN, "microstrain")}

__all__ = ["MM", "UM", "KPA", "MPA", "GPA", "INCH", "MICROSTRAIN", "DEFAULT_THICKNESS_M",
           "PRESSURE_UNITS", "LENGTH_UNITS", "FORCE_UNITS", "TIME_UNITS", "STRAIN_UNITS",
           "split_unit"]


def split_unit(name: str, units: dict[str, float]) -> tuple[str, float] | None:
    """``('elastic_modulus', 1e6)`` for ``'elastic_modulus_mpa'`` and PRESSURE_UNITS:
    the name without its unit suffix and the suffix's factor to SI; None when the name
    does not end in ``_<unit>`` for one of ``units`` (suffixes are lower case)."""
    stem, sep, unit = name.rpartition("_")
    if not (sep and stem) or unit not in units:
        return None
    return stem, units[unit]
