"""Direct-tension specimens (the paper's Sect. 3.4.2): the matrix dogbone and the dogbone
with an aggregate block cast in across its neck (the interface bond-strength test).

Both are bonded-disk assemblies whose two ends are grips: the disks of the end regions
take the plate types (:data:`~hmadem.assembly.model.PLATE_BOTTOM`,
:data:`~hmadem.assembly.model.PLATE_TOP`) and keep their bonds to the specimen, so the
plate motion of ``lammps_inputs/in.tension`` pulls the specimen through them (bonds
between two grip disks are dropped: the grips move as wholes). Eq. 4 then gives the
tensile or bond strength as the peak grip force over the neck's section, ``W t``.

The outline, in the specimen's frame (y along the pull): a neck of width ``w`` and
length ``w`` in the middle, cosine tapers of length ``w`` to the grip width
``1.5 w``, and grips of length ``grip_length`` (default ``w / 2``) at both ends. The
block of the bond test is ``w`` x ``w`` in the neck, across its whole width, so the
load crosses two aggregate-matrix interfaces, as the lab's 25 mm cube in a 25.4 mm
briquette. Units SI (m).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from ..validate import positive_number
from .build import LABEL_AGGREGATE, LABEL_MATRIX, LABEL_OUTSIDE, assemble
from .model import PLATE_BOTTOM, PLATE_TOP, Assembly

__all__ = ["GRIP_WIDTH_FACTOR", "dogbone_labels", "dogbone"]

#: grip width / neck width
GRIP_WIDTH_FACTOR = 1.5
#: pixels per disk radius of the outline image the lattice is cut from
_PX_PER_RADIUS = 4


def _profile(y: np.ndarray, w: float, taper: float, grip: float) -> np.ndarray:
    """Half-width of the dogbone at height y (0 at the bottom end), m."""
    wg = GRIP_WIDTH_FACTOR * w
    length = 2 * (grip + taper) + w
    d = np.minimum(y, length - y)  # distance from the nearer end
    s = np.clip((d - grip) / taper, 0.0, 1.0)  # 0 in the grip, 1 at the neck
    return 0.5 * (wg - (wg - w) * 0.5 * (1.0 - np.cos(np.pi * s)))


def dogbone_labels(neck_width: float, m_per_px: float, *, grip_length: float | None = None,
                   insert: bool = False) -> np.ndarray:
    """The dogbone's phase map (0 outside, 1 matrix, 2 aggregate block when ``insert``),
    top row first (image frame), ``m_per_px`` metres per pixel."""
    w = positive_number(neck_width, "dogbone(): neck_width", "m")
    s = positive_number(m_per_px, "dogbone(): m_per_px", "m")
    grip = (0.5 * w if grip_length is None
            else positive_number(grip_length, "dogbone(): grip_length", "m"))
    length = 2 * (grip + w) + w
    wg = GRIP_WIDTH_FACTOR * w
    ny, nx = int(np.ceil(length / s)), int(np.ceil(wg / s))
    if ny * nx > 50_000_000:
        raise InputError(f"dogbone_labels(): {ny} x {nx} px outline is too large; "
                         "raise m_per_px")
    y = (ny - 1 - np.arange(ny) + 0.5) * s  # pixel centres, y up from the bottom end
    x = (np.arange(nx) + 0.5) * s - 0.5 * wg
    half = _profile(y, w, w, grip)
    lab = np.where(np.abs(x)[None, :] <= half[:, None], LABEL_MATRIX, LABEL_OUTSIDE)
    if insert:
        block = (np.abs(y - 0.5 * length) <= 0.5 * w)[:, None] & (np.abs(x) <= 0.5 * w)[None, :]
        lab = np.where(block & (lab != LABEL_OUTSIDE), LABEL_AGGREGATE, lab)
    return lab.astype(np.int64)


def dogbone(neck_width: float, radius: float, *, insert: bool = False,
            grip_length: float | None = None, thickness: float = 1.0,
            density: Mapping[Any, float] | None = None, orientation: str = "rows") -> Assembly:
    """A direct-tension dogbone of disks of ``radius`` (m), neck ``neck_width`` (m), with
    bonded grips at both ends; ``insert`` casts an aggregate block across the neck (the
    interface bond test). ``meta`` records ``shape = "dogbone"`` and ``neck_width_m``,
    which :mod:`hmadem.lmp.driver` uses as the load-bearing width W. ``orientation``:
    the lattice's (:mod:`hmadem.assembly.lattice`)."""
    r = positive_number(radius, "dogbone(): radius", "m")
    w = positive_number(neck_width, "dogbone(): neck_width", "m")
    if w < 6 * r:
        raise InputError(f"dogbone(): neck_width {w:g} m holds fewer than 3 disks of radius "
                         f"{r:g} m across; widen it to at least {6 * r:g} m")
    grip = (0.5 * w if grip_length is None
            else positive_number(grip_length, "dogbone(): grip_length", "m"))
    if grip < 4 * r:
        raise InputError(f"dogbone(): grip_length {grip:g} m is under two rows of disks of "
                         f"radius {r:g} m; give at least {4 * r:g} m")
    s = r / _PX_PER_RADIUS
    labels = dogbone_labels(w, s, grip_length=grip, insert=insert)
    ny, nx = labels.shape
    asm = assemble(labels, s, radius=r, shape="rect", window=(0.0, 0.0, nx * s, ny * s),
                   thickness=thickness, density=density, plates=False,
                   require_two_phases=insert, orientation=orientation)
    return _grips(asm, grip, w, insert)


def _grips(asm: Assembly, grip: float, neck: float, insert: bool) -> Assembly:
    """Re-type the end regions as grips and drop the bonds inside each grip."""
    y = asm.positions[:, 1]
    lo, hi = y.min(), y.max()
    types = asm.types.copy()
    bottom = y <= lo + grip
    top = y >= hi - grip
    types[bottom] = PLATE_BOTTOM
    types[top] = PLATE_TOP
    grip_atom = bottom | top
    both = grip_atom[asm.bonds[:, 0]] & grip_atom[asm.bonds[:, 1]]
    bonds, bond_types = asm.bonds[~both], asm.bond_types[~both]
    meta = dict(asm.meta)
    meta.update({"builder": "dogbone", "shape": "dogbone", "neck_width_m": float(neck),
                 "grip_length_m": float(grip), "grip_width_m": GRIP_WIDTH_FACTOR * neck,
                 "insert": "aggregate block across the neck" if insert else "none",
                 "plates": "grips bonded to the specimen ends"})
    out = replace(asm, types=types, bonds=bonds, bond_types=bond_types)
    meta.update({"counts": out.counts(), "specimen_disks": int(np.count_nonzero(~grip_atom))})
    return replace(out, meta=meta)
