"""The disk assembly: plain arrays between the image stage and the LAMMPS writers."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..errors import InputError

# Atom types, fixed for every model so decks can rely on them.
AGGREGATE = 1  #: disks inside an aggregate
MATRIX = 2  #: asphalt-matrix disks not touching an aggregate disk
INTERFACE = 3  #: matrix disks touching an aggregate disk
PLATE_BOTTOM = 4  #: disks of the fixed bottom plate (or bottom loading strip)
PLATE_TOP = 5  #: disks of the moving top plate (or top loading strip)
ATOM_TYPE_NAMES = {AGGREGATE: "aggregate", MATRIX: "matrix", INTERFACE: "interface",
                   PLATE_BOTTOM: "plate_bottom", PLATE_TOP: "plate_top"}
N_ATOM_TYPES = 5

# Bond types.
BOND_AGGREGATE = 1  #: aggregate-aggregate contact bond
BOND_MATRIX = 2  #: contact bond between matrix or interface disks
BOND_INTERFACE = 3  #: aggregate-interface parallel bond
BOND_TYPE_NAMES = {BOND_AGGREGATE: "aggregate", BOND_MATRIX: "matrix",
                   BOND_INTERFACE: "interface"}
N_BOND_TYPES = 3


@dataclass(frozen=True, eq=False)
class Assembly:
    """A 2D assembly of disks (SI).

    positions: (N, 2) disk centres, m. radii: (N,) m. types: (N,) atom types above.
    bonds: (M, 2) zero-based indices into the disk arrays, i < j. bond_types: (M,).
    box: (xlo, xhi, ylo, yhi), m. thickness: out-of-plane thickness t, m.
    density: kg/m^3 per atom type (mass = density * pi r^2 * t, a disk).
    meta: provenance (plain JSON-able values).
    """

    positions: np.ndarray
    radii: np.ndarray
    types: np.ndarray
    bonds: np.ndarray
    bond_types: np.ndarray
    box: tuple[float, float, float, float]
    thickness: float = 1.0
    density: Mapping[int, float] = field(default_factory=dict)
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.radii)
        if self.positions.shape != (n, 2):
            raise InputError(f"Assembly(): positions must be ({n}, 2), got {self.positions.shape}")
        if self.types.shape != (n,):
            raise InputError(f"Assembly(): types must be ({n},), got {self.types.shape}")
        if self.bonds.ndim != 2 or self.bonds.shape[1:] != (2,) or len(self.bond_types) != len(self.bonds):
            raise InputError("Assembly(): bonds must be (M, 2) with M bond_types")
        if n and not np.all(self.radii > 0):
            raise InputError("Assembly(): all radii must be positive")
        if self.thickness <= 0:
            raise InputError(f"Assembly(): thickness must be positive, got {self.thickness}")
        for a in (self.positions, self.radii, self.types, self.bonds, self.bond_types):
            a.setflags(write=False)

    @property
    def n_atoms(self) -> int:
        return len(self.radii)

    @property
    def n_bonds(self) -> int:
        return len(self.bonds)

    def counts(self) -> dict[str, int]:
        """Disks per type name and bonds per bond type name."""
        out = {f"atoms_{name}": int(np.sum(self.types == t)) for t, name in ATOM_TYPE_NAMES.items()}
        out.update({f"bonds_{name}": int(np.sum(self.bond_types == t))
                    for t, name in BOND_TYPE_NAMES.items()})
        out["atoms_total"] = self.n_atoms
        out["bonds_total"] = self.n_bonds
        return out
