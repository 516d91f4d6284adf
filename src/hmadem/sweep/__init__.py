"""Parameter sweeps: TOML specs -> point configs with stable ids -> runs -> one table.

The modules, each importing only those above it:

- :mod:`hmadem.sweep.values`   checks of spec values, the JSON round trip of options
- :mod:`hmadem.sweep.spec`     spec files -> :class:`PointConfig` per point, id = hash;
                               the protocols a point may run (from
                               :mod:`hmadem.protocols.registry`)
- :mod:`hmadem.sweep.store`    the sweep folder: configs, state markers, atomic results,
                               :func:`status`, :func:`collect` (a pandas table)
- :mod:`hmadem.sweep.point`    :func:`run_point`: one point, model folder to results
- :mod:`hmadem.sweep.worker`   one point in its own process (``python -m``)
- :mod:`hmadem.sweep.execute`  :func:`run_sweep`: many points, local process pool or Dask
- :mod:`hmadem.sweep.refit`    Eqs. 18 and 21 refitted from a collected table, Fig. 9
"""

from .execute import SweepReport, run_sweep
from .point import run_point
from .refit import refit
from .spec import PointConfig, Sweep, config_id, load_spec, parse_spec
from .store import Store, collect, status

__all__ = ["PointConfig", "Sweep", "SweepReport", "Store", "collect", "config_id", "load_spec",
           "parse_spec", "refit", "run_point", "run_sweep", "status"]
