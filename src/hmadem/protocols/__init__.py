"""Virtual tests: a model folder in, a run folder and a frozen result out.

- :func:`uniaxial` compression to failure, :func:`modulus` (150 microstrain load-unload
  cycle), :func:`idt` (indirect tension of a disk), :func:`tension` (direct tension of
  a dogbone, Eq. 4) -> :class:`TestResult`
- :func:`quasi_elastic` E*(f) from E*_AM(f) -> :class:`QuasiElasticResult`
- :func:`static_plate_test` the exact linear quasi-static plate test (no LAMMPS), the
  limit a quasi-static modulus run must reach
- ``analyse_*`` reduce a time series (DataFrame) without LAMMPS

All of them run LAMMPS through :mod:`hmadem.lmp.driver` with the plain decks of
lammps_inputs/. SI units throughout. Importing this package loads numpy only.
"""

from .idt import analyse_idt, idt  # noqa: F401
from .modulus import analyse_modulus, modulus  # noqa: F401
from .quasi_elastic import QuasiElasticResult, quasi_elastic  # noqa: F401
from .results import TestResult, quasi_static_metrics  # noqa: F401
from .static import static_plate_test  # noqa: F401
from .tension import tension  # noqa: F401
from .uniaxial import analyse_uniaxial, uniaxial  # noqa: F401
