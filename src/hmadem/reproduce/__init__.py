"""Reproduce the paper end to end: Tables 3-5 and Figs. 7-12 next to the paper's.

For each mixture of the bundled library (``ac5_neat``, ``ac5_cnf1_5``, ``ac5_cnf6_5``):

1. a section: the seeded synthetic one (:mod:`hmadem.image.synth`, the paper's 25 x 50
   mm window) or a user scan (segmented by :mod:`hmadem.image.segment`);
2. calibrated phases: the single-phase calibrations of :mod:`hmadem.calibrate` (cached
   by hash) give per-phase stiffness and strength scales of Eqs. 9-17;
3. the quasi-elastic E*(f) at 25, 5 and 1 Hz: the 150 microstrain modulus test with the
   matrix modulus replaced by E*_AM(f) (:mod:`hmadem.protocols.quasi_elastic`);
4. a compression to failure (:func:`hmadem.protocols.uniaxial`);
5. Eqs. 19-22 correct both for the section's aggregate fraction V_i;

then tables side by side with the paper's Tables 3, 4 and 5 (measured, the paper's DEM,
ours, differences in %), the figures of Figs. 6-12, one self-contained HTML report, the
targets of issue 7 with their outcome, and the wall time.

E*_AM per frequency (:func:`default_matrix_moduli`): 1 Hz is Table 2 (the bundled
library, CNF values as corrected in docs/paper-consistency.md). The paper gives no
E*_AM at 5 and 25 Hz; they are back-calculated from Eq. 18 so that Eq. 18 at the
mixture's actual aggregate fraction V_o = 0.59 returns Table 4's DEM E_c* at that
frequency (:func:`back_calculated_matrix_modulus`). Since Eq. 20 corrects every image
to V_o, E_c* = CF(V_i) E_i* = 1.983 E_am^0.787 exp(3.909 V_o) whatever V_i was, so

    E*_AM(f) [MPa] = ( E_c,DEM*(f) [MPa] / (1.983 exp(3.909 x 0.59)) )^(1 / 0.787).

Any of them can be replaced by the user (a TOML/JSON file, :func:`load_matrix_moduli`,
or :attr:`ReproduceOptions.matrix_moduli_pa`). Everything is SI inside; tables carry
their units in the column names. docs/reproduction.md describes the workflow and its
results.

The modules: :mod:`.inputs` (options, E*_AM, sections, calibrations, the model build),
:mod:`.runner` (the runs, the fraction sweep through :mod:`hmadem.sweep`),
:mod:`.tables` (Tables 3-5, targets, fits, CSV) and :mod:`.report` (figures, HTML).
"""

from __future__ import annotations

from .inputs import (PAPER_FREQUENCIES_HZ, PAPER_MIXTURES, ReproduceOptions,
                     applied_calibration, back_calculated_matrix_modulus,
                     default_matrix_moduli, e_am_source, load_matrix_moduli,
                     resolve_matrix_moduli, scan_section, section_model,
                     synthetic_section)
from .runner import run_reproduction
from .tables import (matrix_moduli_rows, percent_difference, table3_rows, table4_rows,
                     table5_rows, targets)

__all__ = ["PAPER_FREQUENCIES_HZ", "PAPER_MIXTURES", "ReproduceOptions",
           "applied_calibration", "back_calculated_matrix_modulus",
           "default_matrix_moduli", "e_am_source", "load_matrix_moduli", "matrix_moduli_rows",
           "percent_difference", "resolve_matrix_moduli", "run_reproduction", "scan_section",
           "section_model", "synthetic_section", "table3_rows", "table4_rows", "table5_rows", "targets"]
