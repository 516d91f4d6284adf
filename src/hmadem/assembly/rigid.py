"""Rigid aggregates: every aggregate particle one rigid body (docs/speed.md).

The aggregate of hot mix asphalt is 50-150 times stiffer than the matrix and never
breaks in the virtual tests, yet its bonds set the time step and are half of all
bonds. With ``aggregate="rigid"`` each triangulated aggregate region of the model
(aggregate disks joined by aggregate-aggregate bonds, bond type 1, that are edges of
bonded triangles; see :func:`aggregate_bodies`) becomes one rigid body: its disks get a molecule ID of their own (>= :data:`MOLECULE_BODY0`) in
model.data, its internal bonds are dropped, and the decks (lammps_inputs/common.in)
integrate it with ``fix rigid molecule`` (or ``fix rigid/small``, deck variable
``rigid_global 0``), exclude the pairs inside it and keep
the interface bonds (type 3) acting on it. The time step then comes from the
deformable phases (:mod:`hmadem.lmp.timestep` treats the bodies).

The decks find the bodies from the molecule IDs alone, so a coeffs.in rewritten by a
calibration keeps them rigid.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError
from .model import AGGREGATE, BOND_AGGREGATE, Assembly

#: aggregate representations of ``hmadem build --aggregate``
AGGREGATE_MODES = ("rigid", "bonded")
#: molecule ID of the first rigid body in model.data (1 specimen, 2/3 plates)
MOLECULE_BODY0 = 4


def check_mode(mode: str, who: str = "aggregate") -> str:
    if mode not in AGGREGATE_MODES:
        raise InputError(f"{who}: aggregate must be one of {AGGREGATE_MODES}, got {mode!r}")
    return mode


def _triangle_bonds(b: np.ndarray) -> np.ndarray:
    """Mask of the bonds of ``b`` that are an edge of a bonded triangle."""
    from collections import defaultdict

    nb = defaultdict(set)
    for i, j in b.tolist():
        nb[i].add(j)
        nb[j].add(i)
    return np.array([bool(nb[i] & nb[j]) for i, j in b.tolist()], dtype=bool)


def aggregate_bodies(assembly: Assembly, rule: str = "triangles") -> np.ndarray:
    """Per-disk body number: 0 for disks that are not in a body, 1..B for the B
    bodies, numbered by their lowest disk index.

    ``rule="triangles"`` (default): aggregate disks joined by aggregate bonds that are
    an edge of a bonded triangle. A chain of single bonds (a one-disk-wide neck or
    appendage of a stone as the lattice resolves it) is a hinge in the bonded model
    (contact bonds carry no moment): it is not welded into a body, its disks and bonds
    stay deformable. Welding the necks too (``rule="connected"``: every connected
    aggregate region one body) stiffened one section by 14 % against the bonded
    model, 7.5 % with this rule (docs/speed.md). A disk left alone (fewer than two
    disks in its component) stays a deformable disk: fix rigid/small refuses
    one-particle bodies."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    if not isinstance(assembly, Assembly):
        raise InputError(f"aggregate_bodies(): expected an Assembly, got {type(assembly).__name__}")
    if rule not in ("connected", "triangles"):
        raise InputError(f"aggregate_bodies(): rule must be 'connected' or 'triangles', got {rule!r}")
    n = assembly.n_atoms
    agg = assembly.types == AGGREGATE
    sel = assembly.bond_types == BOND_AGGREGATE
    b = assembly.bonds[sel]
    b = b[agg[b[:, 0]] & agg[b[:, 1]]]
    if rule == "triangles" and len(b):
        b = b[_triangle_bonds(b)]
    g = sp.coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    out = np.zeros(n, dtype=np.int64)
    # renumber the components of aggregate disks 1..B in order of first appearance
    size = np.bincount(lab, minlength=n)
    idx = np.flatnonzero(agg & (size[lab] >= 2))
    if len(idx) == 0:
        return out
    _, first, inv = np.unique(lab[idx], return_index=True, return_inverse=True)
    order = np.argsort(np.argsort(first))
    out[idx] = order[inv] + 1
    return out


def body_extents(assembly: Assembly, bodies: np.ndarray) -> np.ndarray:
    """Per body (index 0 = body 1), m: the bound on the extent ``fix rigid/small``
    measures (from the disk nearest the centre of the body's bounding box to the
    farthest disk edge) that lammps_inputs/common.in computes for the ghost cutoff:
    d_min + d_max + radius, d the disks' distances from the bounding-box centre."""
    nb = int(bodies.max()) if len(bodies) else 0
    out = np.zeros(nb)
    if nb == 0:
        return out
    sel = np.flatnonzero(bodies > 0)
    k = bodies[sel] - 1
    x, y = assembly.positions[sel, 0], assembly.positions[sel, 1]
    lo_x = np.full(nb, np.inf); hi_x = np.full(nb, -np.inf)
    lo_y = np.full(nb, np.inf); hi_y = np.full(nb, -np.inf)
    np.minimum.at(lo_x, k, x); np.maximum.at(hi_x, k, x)
    np.minimum.at(lo_y, k, y); np.maximum.at(hi_y, k, y)
    d = np.hypot(x - 0.5 * (lo_x + hi_x)[k], y - 0.5 * (lo_y + hi_y)[k])
    dmin = np.full(nb, np.inf); dmax = np.zeros(nb)
    np.minimum.at(dmin, k, d); np.maximum.at(dmax, k, d)
    reach = dmin[k] + dmax[k] + assembly.radii[sel]
    np.maximum.at(out, k, reach)
    return out


def rigid_assembly(assembly: Assembly, rule: str = "triangles") -> tuple[Assembly, np.ndarray]:
    """The assembly without the bonds inside aggregate bodies, and the per-disk body
    numbers (:func:`aggregate_bodies`). The meta gains ``aggregate: "rigid"``, the
    body count, the largest body extent and the number of bonds dropped."""
    bodies = aggregate_bodies(assembly, rule)
    bi, bj = bodies[assembly.bonds[:, 0]], bodies[assembly.bonds[:, 1]]
    inside = (bi > 0) & (bi == bj)
    ext = body_extents(assembly, bodies)
    meta = dict(assembly.meta)
    meta.update({"aggregate": "rigid", "rigid_bodies": int(bodies.max()),
                 "rigid_body_disks": int(np.count_nonzero(bodies)),
                 "rigid_body_extent_max_m": float(ext.max()) if len(ext) else 0.0,
                 "rigid_bonds_removed": int(np.count_nonzero(inside))})
    out = replace(assembly, bonds=assembly.bonds[~inside].copy(),
                  bond_types=assembly.bond_types[~inside].copy(), meta=meta)
    return out, bodies
