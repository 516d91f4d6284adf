"""LAMMPS data files of a disk :class:`~hmadem.assembly.model.Assembly` (2D, bpm/sphere).

The file is read by a deck with::

    units           si
    dimension       2
    boundary        ...             (the deck's choice; z must be periodic in 2D)
    atom_style      bpm/sphere
    newton          on off          (bond newton off: BPM bonds that break need it)
    special_bonds   lj 0 1 1 coul 1 1 1
    read_data       model.data

Layout (verified against LAMMPS's read_data.rst and by reading the file back):

- ``Atoms # bpm/sphere`` with the columns ``atom-ID molecule-ID atom-type diameter
  density x y z``; atom IDs are the assembly's indices + 1; z = 0.
- ``Bonds`` with ``bond-ID bond-type atom-1 atom-2``.
- Molecule IDs: 1 specimen, 2 bottom plate, 3 top plate (for ``group ... molecule``).
- The z box is ``-R_max .. R_max``: in 2D it only has to straddle z = 0.
- Floats are written with ``.17g`` (round-trip exact).

THE MASS (checked by the tests): LAMMPS's read_data gives a finite-size particle the
mass ``density * 4/3 pi r^3`` -- a sphere's, also with ``dimension 2``. A disk of the
model has mass ``rho pi r^2 t``. The density column therefore holds the *equivalent
sphere density* ``rho_eq = 3 rho t / (4 r)``, so that read_data gives every atom its
disk mass with no ``set ... density/disc`` afterwards. The moment of inertia is not
stored: ``fix nve/bpm/sphere disc`` computes the disk's ``m r^2 / 2`` from the mass
and radius. Do not apply ``set density`` or ``set density/disc`` to these atoms.

:func:`read_data_file` reads such a file back (positions, radii, disk masses, types,
bonds, rigid bodies) as :class:`ModelArrays`, without LAMMPS.

No "extra bond/special per atom" headers are written by default: bonds only break in
these models, and read_data builds the 1-2 special lists from the Bonds section
(BPM bond styles need only 1-2 specials). Pass ``extra_bonds_per_atom`` /
``extra_special_per_atom`` to reserve room for bonds created later.
"""

from __future__ import annotations

import io as _io
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..assembly.model import (ATOM_TYPE_NAMES, BOND_TYPE_NAMES, N_ATOM_TYPES, N_BOND_TYPES,
                              PLATE_BOTTOM, PLATE_TOP, Assembly)
from ..errors import InputError
from ..safety import check_path

#: columns of the Atoms section of atom_style bpm/sphere
ATOM_COLUMNS = ("atom-ID", "molecule-ID", "atom-type", "diameter", "density", "x", "y", "z")
#: the atom_style string MDAnalysis needs for these files
MDANALYSIS_ATOM_STYLE = "id resid type diameter density x y z"
#: molecule IDs written
MOLECULE_SPECIMEN, MOLECULE_PLATE_BOTTOM, MOLECULE_PLATE_TOP = 1, 2, 3

#: atom types of the plates (held fixed in the stability analysis)
PLATE_TYPES = (PLATE_BOTTOM, PLATE_TOP)
#: molecule IDs from this one on are rigid aggregate bodies (hmadem.assembly.rigid)
RIGID_MOLECULE0 = MOLECULE_PLATE_TOP + 1

_CHUNK = 50_000


def disk_mass(radius: np.ndarray | float, density: np.ndarray | float,
              thickness: float) -> np.ndarray:
    """Mass of disks, kg: rho pi r^2 t."""
    return np.asarray(density, dtype=float) * math.pi * np.asarray(radius, dtype=float) ** 2 * thickness


def equivalent_sphere_density(radius: np.ndarray | float, density: np.ndarray | float,
                              thickness: float) -> np.ndarray:
    """The density (kg/m^3) a sphere of ``radius`` needs to have the mass of a disk of
    the same radius, ``density`` and ``thickness``: 3 rho t / (4 r)."""
    return 3.0 * np.asarray(density, dtype=float) * thickness / (4.0 * np.asarray(radius, dtype=float))


def atom_density(assembly: Assembly) -> np.ndarray:
    """Per-atom material density rho (kg/m^3) from ``assembly.density`` by type."""
    missing = sorted(set(np.unique(assembly.types).tolist()) - set(assembly.density))
    if missing:
        raise InputError(f"write_data(): assembly.density lacks atom type(s) {missing}; "
                         "give kg/m^3 for every type present")
    lut = np.zeros(N_ATOM_TYPES + 1)
    for t, v in assembly.density.items():
        if 1 <= int(t) <= N_ATOM_TYPES:
            lut[int(t)] = float(v)
    return lut[assembly.types]


def _molecules(types: np.ndarray, bodies: np.ndarray | None = None) -> np.ndarray:
    mol = np.full(types.shape, MOLECULE_SPECIMEN, dtype=np.int64)
    mol[types == PLATE_BOTTOM] = MOLECULE_PLATE_BOTTOM
    mol[types == PLATE_TOP] = MOLECULE_PLATE_TOP
    if bodies is not None:
        # rigid aggregates (hmadem.assembly.rigid): body k -> molecule ID 3 + k
        mol[bodies > 0] = MOLECULE_PLATE_TOP + bodies[bodies > 0]
    return mol


def _check(assembly: Assembly) -> None:
    if not isinstance(assembly, Assembly):
        raise InputError(f"write_data(): assembly must be an Assembly, got {type(assembly).__name__}")
    if assembly.n_atoms == 0:
        raise InputError("write_data(): the assembly has no atoms")
    t = assembly.types
    if t.min() < 1 or t.max() > N_ATOM_TYPES:
        raise InputError(f"write_data(): atom types must be 1-{N_ATOM_TYPES}, got {t.min()}..{t.max()}")
    if assembly.n_bonds:
        bt = assembly.bond_types
        if bt.min() < 1 or bt.max() > N_BOND_TYPES:
            raise InputError(f"write_data(): bond types must be 1-{N_BOND_TYPES}, got "
                             f"{bt.min()}..{bt.max()}")
        b = assembly.bonds
        if b.min() < 0 or b.max() >= assembly.n_atoms or np.any(b[:, 0] == b[:, 1]):
            raise InputError("write_data(): bonds must join two different atoms of the assembly")
    xlo, xhi, ylo, yhi = assembly.box
    p, r = assembly.positions, assembly.radii
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
        raise InputError("write_data(): positions and radii must be finite")
    if p[:, 0].min() < xlo or p[:, 0].max() >= xhi or p[:, 1].min() < ylo or p[:, 1].max() >= yhi:
        raise InputError(f"write_data(): atoms lie outside the box {assembly.box}")


def _write_rows(fh: IO[str], fmt: str, columns: list[np.ndarray]) -> None:
    """Write rows fast: one ``%`` formatting per chunk of rows."""
    n = len(columns[0])
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        block = [c[start:stop].tolist() for c in columns]
        flat = [v for row in zip(*block) for v in row]
        fh.write((fmt * (stop - start)) % tuple(flat))


def write_data(
    assembly: Assembly,
    path_or_file: str | os.PathLike | IO[str],
    *,
    title: str | None = None,
    extra_bonds_per_atom: int = 0,
    extra_special_per_atom: int = 0,
    bodies: np.ndarray | None = None,
) -> dict[str, Any]:
    """Write ``assembly`` as a LAMMPS data file for ``atom_style bpm/sphere`` (2D).

    ``path_or_file``: a path (validated with :func:`hmadem.safety.check_path`, since a
    deck will hand it to read_data; written atomically) or an open text file. Returns
    a summary dict (counts, box, the density convention). ``bodies`` (N,) ints: rigid
    aggregate bodies (:func:`hmadem.assembly.rigid.aggregate_bodies`; 0 = none), written
    as molecule IDs 4, 5, ... (the decks make each one rigid body).
    """
    _check(assembly)
    if bodies is not None:
        bodies = np.asarray(bodies)
        if bodies.shape != (assembly.n_atoms,) or not np.issubdtype(bodies.dtype, np.integer) \
                or (len(bodies) and bodies.min() < 0):
            raise InputError(f"write_data(): bodies must be ({assembly.n_atoms},) integers >= 0")
        if np.any(bodies[np.isin(assembly.types, (PLATE_BOTTOM, PLATE_TOP))] > 0):
            raise InputError("write_data(): plate disks cannot belong to a rigid aggregate body")
    for name, v in (("extra_bonds_per_atom", extra_bonds_per_atom),
                    ("extra_special_per_atom", extra_special_per_atom)):
        if not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"write_data(): {name} must be an integer >= 0, got {v!r}")
    if title is not None and ("\n" in title or "\r" in title):
        raise InputError("write_data(): title must be one line")
    n, m = assembly.n_atoms, assembly.n_bonds
    r = assembly.radii
    rho = atom_density(assembly)
    rho_eq = equivalent_sphere_density(r, rho, assembly.thickness)
    zhalf = float(r.max())
    xlo, xhi, ylo, yhi = assembly.box

    if hasattr(path_or_file, "write"):
        _write(path_or_file, assembly, rho_eq, zhalf, title, extra_bonds_per_atom,
               extra_special_per_atom, bodies)
    else:
        from ..io import atomic_file

        path = check_path(path_or_file, "LAMMPS data file path")
        with atomic_file(path) as fh:
            _write(fh, assembly, rho_eq, zhalf, title, extra_bonds_per_atom,
                   extra_special_per_atom, bodies)
    return {
        "atoms": n,
        "bonds": m,
        "atom_types": N_ATOM_TYPES,
        "bond_types": N_BOND_TYPES,
        "box_m": [xlo, xhi, ylo, yhi, -zhalf, zhalf],
        "atom_style": "bpm/sphere",
        "columns": list(ATOM_COLUMNS),
        "density_column": "equivalent sphere density 3 rho t / (4 r), kg/m^3, so that "
                          "read_data's sphere mass equals the disk mass rho pi r^2 t",
        "molecule_ids": {"specimen": MOLECULE_SPECIMEN, "plate_bottom": MOLECULE_PLATE_BOTTOM,
                         "plate_top": MOLECULE_PLATE_TOP,
                         **({"rigid_bodies": f"{MOLECULE_PLATE_TOP + 1}.."
                             f"{MOLECULE_PLATE_TOP + int(bodies.max())}"}
                            if bodies is not None and len(bodies) and bodies.max() > 0 else {})},
    }


def _write(fh: IO[str], asm: Assembly, rho_eq: np.ndarray, zhalf: float, title: str | None,
           extra_bonds: int, extra_special: int, bodies: np.ndarray | None = None) -> None:
    n, m = asm.n_atoms, asm.n_bonds
    xlo, xhi, ylo, yhi = asm.box
    g = ".17g"
    head = _io.StringIO()
    head.write(f"{title or 'hmadem disk assembly'} (LAMMPS data file, atom_style bpm/sphere, 2D, SI units)\n")
    head.write("# written by hmadem.lmp.datafile.write_data\n")
    head.write(f"# disk thickness t = {asm.thickness:{g}} m; density column = 3 rho t / (4 r) "
               "(equivalent sphere density: read_data's sphere mass = disk mass rho pi r^2 t)\n")
    head.write("# atom types: " + ", ".join(f"{t} {nm}" for t, nm in ATOM_TYPE_NAMES.items()) + "\n")
    head.write("# bond types: " + ", ".join(f"{t} {nm}" for t, nm in BOND_TYPE_NAMES.items()) + "\n")
    head.write("# molecule IDs: 1 specimen, 2 bottom plate, 3 top plate"
               + (", 4.. rigid aggregate bodies" if bodies is not None and np.any(bodies > 0) else "")
               + "\n")
    head.write("# material density rho (kg/m^3) by type: " + ", ".join(
        f"{t} {float(v):{g}}" for t, v in sorted(asm.density.items())) + "\n\n")
    head.write(f"{n} atoms\n{m} bonds\n{N_ATOM_TYPES} atom types\n{N_BOND_TYPES} bond types\n")
    if extra_bonds:
        head.write(f"{int(extra_bonds)} extra bond per atom\n")
    if extra_special:
        head.write(f"{int(extra_special)} extra special per atom\n")
    head.write(f"\n{xlo:{g}} {xhi:{g}} xlo xhi\n{ylo:{g}} {yhi:{g}} ylo yhi\n"
               f"{-zhalf:{g}} {zhalf:{g}} zlo zhi\n")
    head.write("\nAtoms # bpm/sphere\n\n")
    fh.write(head.getvalue())
    ids = np.arange(1, n + 1, dtype=np.int64)
    _write_rows(fh, "%d %d %d %.17g %.17g %.17g %.17g 0\n",
                [ids, _molecules(asm.types, bodies), asm.types.astype(np.int64), 2.0 * asm.radii,
                 rho_eq, asm.positions[:, 0], asm.positions[:, 1]])
    if m:
        fh.write("\nBonds\n\n")
        _write_rows(fh, "%d %d %d %d\n",
                    [np.arange(1, m + 1, dtype=np.int64), asm.bond_types.astype(np.int64),
                     asm.bonds[:, 0].astype(np.int64) + 1, asm.bonds[:, 1].astype(np.int64) + 1])


# ----------------------------------------------------------------------------- reading
@dataclass(frozen=True, eq=False)
class ModelArrays:
    """The parts of a model the time step depends on (SI).

    positions (N, 2) m; radii (N,) m; masses (N,) kg; types (N,) atom types;
    ids (N,) LAMMPS atom IDs; bonds (M, 2) zero-based indices; bond_types (M,).
    """

    positions: np.ndarray
    radii: np.ndarray
    masses: np.ndarray
    types: np.ndarray
    ids: np.ndarray
    bonds: np.ndarray
    bond_types: np.ndarray
    #: (N,) rigid body number per disk (0: none; molecule ID - 3 for IDs >= 4), or None
    bodies: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.radii)
        if self.positions.shape != (n, 2) or self.masses.shape != (n,) or self.types.shape != (n,):
            raise InputError("ModelArrays(): positions (N, 2), masses (N,) and types (N,) must "
                             f"match radii ({n},)")
        if n and (np.any(self.masses <= 0) or np.any(self.radii <= 0)
                  or not np.all(np.isfinite(self.masses))):
            raise InputError("ModelArrays(): masses and radii must be positive and finite")

    @property
    def n_atoms(self) -> int:
        return len(self.radii)

    @property
    def mobile(self) -> np.ndarray:
        """Mask of the disks that move under forces (not plates)."""
        return ~np.isin(self.types, PLATE_TYPES)


def _table(path: Path, rows: list[tuple[int, str]], width: int, dtype, section: str,
           columns: str) -> np.ndarray:
    """The first ``width`` columns of a data-file section as an array; InputError
    naming the file's line of the first row that is not ``width`` numbers."""
    try:
        words = [line.split() for _, line in rows]
        if all(len(w) >= width for w in words):
            return np.array([w[:width] for w in words], dtype=dtype)
    except (ValueError, OverflowError):
        pass
    for (n, line), w in zip(rows, words):
        try:
            if len(w) < width:
                raise ValueError
            np.array(w[:width], dtype=dtype)
        except (ValueError, OverflowError):
            raise InputError(f"read_data_file(): {path}, line {n}: a row of the {section} "
                             f"section must start with {width} numbers ({columns}), got "
                             f"{line[:120]!r}") from None
    raise InputError(f"read_data_file(): {path}: the {section} section is not readable")


def read_data_file(path: str | os.PathLike) -> ModelArrays:
    """Read the Atoms and Bonds sections of a bpm/sphere LAMMPS data file.

    Atoms columns: ``id mol type diameter density x y z``; the mass is LAMMPS's,
    ``density * 4/3 pi r^3`` (hmadem's data files store the equivalent sphere density
    so that this is the disk's mass). Independent of LAMMPS (pure text parsing): a
    second reading of the file besides LAMMPS's own, and not MDAnalysis's DATAParser
    because that drops the diameter and density columns the time step needs
    (hmadem.post reads the same file through MDAnalysis for ids, types and bonds).
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InputError(f"read_data_file(): cannot read {p}: {exc}") from exc
    lines = text.splitlines()
    sections: dict[str, list[tuple[int, str]]] = {}
    header = {}
    current = None
    known = {"Atoms", "Bonds", "Velocities", "Masses", "Pair Coeffs", "Bond Coeffs"}
    for n, raw in enumerate(lines[1:], start=2):
        line = raw.split("#", 1)[0].strip()
        if line in known:
            current = line
            sections[current] = []
            continue
        if not line:
            continue
        if current is None:
            m = re.match(r"^(\d+)\s+(atoms|bonds)$", line)
            if m:
                header[m.group(2)] = int(m.group(1))
            continue
        sections[current].append((n, line))
    if "Atoms" not in sections:
        raise InputError(f"read_data_file(): {p} has no Atoms section")
    atoms = _table(p, sections["Atoms"], 8, float, "Atoms", "id mol type diameter density x y z")
    bad = ~np.all(np.isfinite(atoms), axis=1)
    bad |= (atoms[:, 3] <= 0) | (atoms[:, 4] <= 0) | (atoms[:, :3] != np.rint(atoms[:, :3])).any(axis=1)
    if bad.any():
        n, line = sections["Atoms"][int(np.argmax(bad))]
        raise InputError(f"read_data_file(): {p}, line {n}: an atom needs integer id, mol and "
                         "type, a positive diameter and density and finite x y z; got "
                         f"{line[:120]!r}")
    order = np.argsort(atoms[:, 0])
    atoms = atoms[order]
    ids = atoms[:, 0].astype(np.int64)
    if len(ids) > 1 and np.any(np.diff(ids) == 0):
        raise InputError(f"read_data_file(): {p}: atom id {int(ids[np.argmax(np.diff(ids) == 0)])} "
                         "appears twice in the Atoms section")
    radii = 0.5 * atoms[:, 3]
    masses = atoms[:, 4] * 4.0 / 3.0 * math.pi * radii ** 3
    index = {int(i): k for k, i in enumerate(ids)}
    bonds = np.zeros((0, 2), dtype=np.int64)
    btypes = np.zeros(0, dtype=np.int64)
    if sections.get("Bonds"):
        b = _table(p, sections["Bonds"], 4, np.int64, "Bonds", "id type atom1 atom2")
        btypes = b[:, 1]
        lut = np.vectorize(index.__getitem__, otypes=[np.int64])
        try:
            bonds = np.column_stack([lut(b[:, 2]), lut(b[:, 3])])
        except KeyError as exc:
            raise InputError(f"read_data_file(): {p}: a bond names atom {exc} that does not exist") from exc
    if "atoms" in header and header["atoms"] != len(ids):
        raise InputError(f"read_data_file(): {p} declares {header['atoms']} atoms but lists {len(ids)}")
    if "bonds" in header and header["bonds"] != len(btypes):
        raise InputError(f"read_data_file(): {p} declares {header['bonds']} bonds but lists {len(btypes)}")
    mol = atoms[:, 1].astype(np.int64)
    bodies = np.where(mol >= RIGID_MOLECULE0, mol - RIGID_MOLECULE0 + 1, 0)
    return ModelArrays(atoms[:, 5:7].copy(), radii, masses, atoms[:, 2].astype(np.int64), ids,
                       bonds, btypes, bodies if np.any(bodies) else None)
