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
