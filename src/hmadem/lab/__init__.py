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

The modules, each importing only those above it: :mod:`.checks` (the number checks,
shared with :mod:`hmadem.correction`), :mod:`.equations` (Eqs. 1-6), :mod:`.records`
(CSV records, peak load), :mod:`.cyclic` (cyclic amplitudes), :mod:`.reduce` (records
through the equations). Every public name is importable from ``hmadem.lab``.
"""

from __future__ import annotations

from .cyclic import CYCLIC_METHODS, CyclicAmplitudes, cyclic_amplitudes, estimate_frequency
from .equations import (KIM_150MM, IDTCoefficients, circle_area, idt_coefficients,
                        idt_dynamic_modulus, idt_gauge_deformations, idt_poisson_ratio,
                        indirect_compressive_strength, indirect_tensile_strength,
                        shear_strength, strength_from_load)
from .records import COLUMN_UNITS, LabRecord, PeakLoad, peak_load, read_lab_record
from .reduce import (STRENGTH_KINDS, IDTModulusResult, StrengthResult,
                     reduce_idt_modulus_record, reduce_strength, reduce_strength_record)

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
