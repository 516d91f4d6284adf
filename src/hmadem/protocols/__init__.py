"""Virtual tests: a model folder in, a run folder and a frozen result out.

- :func:`uniaxial` compression to failure, :func:`modulus` (150 microstrain load-unload
  cycle), :func:`idt` (indirect tension of a disk), :func:`tension` (direct tension of
  a dogbone, Eq. 4) -> :class:`TestResult`
- :func:`quasi_elastic` E*(f) from E*_AM(f) -> :class:`QuasiElasticResult`
- :func:`static_plate_test` the exact linear quasi-static plate test (no LAMMPS), the
  limit a quasi-static modulus run must reach
- ``analyse_*`` reduce a time series (DataFrame) without LAMMPS
- :mod:`.registry` the protocols by name (run function, analysis, deck, default rate,
  options class): :data:`PROTOCOLS`, :func:`get_protocol`

All of them run LAMMPS through :mod:`hmadem.lmp.driver` with the plain decks of
lammps_inputs/. SI units throughout. Importing this package loads numpy only.
"""

from ._run import rejected_runs, slower_rate
from .idt import analyse_idt, idt
from .modulus import analyse_modulus, modulus
from .quasi_elastic import QuasiElasticResult, quasi_elastic
from .registry import PROTOCOLS, Protocol
from .registry import get as get_protocol
from .results import TestResult, quasi_static_metrics
from .static import static_plate_test
from .tension import tension
from .uniaxial import analyse_uniaxial, uniaxial

__all__ = ["PROTOCOLS", "Protocol", "QuasiElasticResult", "TestResult", "analyse_idt",
           "analyse_modulus", "analyse_uniaxial", "get_protocol", "idt", "modulus",
           "quasi_elastic", "quasi_static_metrics", "rejected_runs", "slower_rate", "static_plate_test", "tension",
           "uniaxial"]
