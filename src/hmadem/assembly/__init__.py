"""Phase maps -> :class:`~hmadem.assembly.model.Assembly` of typed, bonded disks.

- :mod:`.lattice`  hexagonal lattices of touching disks (rectangle, circle) and their moduli
- :mod:`.build`    :func:`assemble` (labels + scale + :class:`AssembleOptions` -> assembly
  with plates), :func:`single_phase`, :func:`single_phase_disk`, :func:`single_phase_by_count`
- :mod:`.figures`  :func:`plot_assembly` (PNG coloured by type, like the paper's Fig. 5)

The model folder that LAMMPS reads (model.data, coeffs.in, model.json) is written by
:mod:`hmadem.lmp.folder`, one layer up: this package knows nothing of LAMMPS.
Importing this package loads numpy only; scipy and matplotlib load when used.
"""

from .build import (AssembleOptions, assemble, density_from_micro, resolve_density,  # noqa: F401
                    single_phase, single_phase_by_count, single_phase_disk)
from .lattice import hex_disk, hex_lattice_moduli, hex_rect  # noqa: F401
from .model import Assembly  # noqa: F401

__all__ = ["AssembleOptions", "Assembly", "assemble", "density_from_micro", "hex_disk",
           "hex_lattice_moduli", "hex_rect", "plot_assembly", "resolve_density",
           "single_phase", "single_phase_by_count", "single_phase_disk"]


def plot_assembly(*args, **kwargs):
    """See :func:`hmadem.assembly.figures.plot_assembly` (imports matplotlib)."""
    from .figures import plot_assembly as _plot

    return _plot(*args, **kwargs)
