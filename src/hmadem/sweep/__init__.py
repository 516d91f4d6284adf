"""Parameter sweeps: TOML specs -> point configs with stable ids -> runs -> one table.

- :mod:`hmadem.sweep.spec`     spec files -> :class:`PointConfig` per point, id = hash
- :mod:`hmadem.sweep.store`    the sweep folder: configs, state markers, atomic results,
                               :func:`status`, :func:`collect` (a pandas table)
- :mod:`hmadem.sweep.execute`  :func:`run_point` (one point, the whole pipeline) and
                               :func:`run_sweep` (local process pool or Dask)
- :mod:`hmadem.sweep.refit`    Eqs. 18 and 21 refitted from a collected table, Fig. 9
"""

from .spec import PointConfig, Sweep, config_id, load_spec, parse_spec  # noqa: F401
from .store import Store, collect, status  # noqa: F401


def run_sweep(*args, **kwargs):
    """See :func:`hmadem.sweep.execute.run_sweep`."""
    from .execute import run_sweep as _run

    return _run(*args, **kwargs)


def run_point(*args, **kwargs):
    """See :func:`hmadem.sweep.execute.run_point`."""
    from .execute import run_point as _run

    return _run(*args, **kwargs)


def refit(*args, **kwargs):
    """See :func:`hmadem.sweep.refit.refit`."""
    from .refit import refit as _refit

    return _refit(*args, **kwargs)


__all__ = ["PointConfig", "Sweep", "Store", "collect", "config_id", "load_spec",
           "parse_spec", "refit", "run_point", "run_sweep", "status"]
