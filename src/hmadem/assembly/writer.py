"""The model folder: what ``hmadem build`` writes and the virtual tests read.

``write_model(dir, assembly, micro, provenance)`` writes, atomically (all or nothing):

- ``model.data``  LAMMPS data file (:func:`hmadem.lmp.datafile.write_data`)
- ``coeffs.in``   pair_coeff / bond_coeff include (:func:`hmadem.lmp.coeffs.write_coefficients`)
- ``model.json``  the sidecar: provenance (input file hash, scale, window, segmentation
  parameters -- whatever the caller passes), the assembly's geometry and counts per
  atom and bond type, V_i from the disks, R and t, the materials and micro parameters
  in SI with units in the keys, the coefficients and their mapping, the files' hashes
- ``model.png``   the disks coloured by type (:func:`hmadem.assembly.figures.plot_assembly`)
"""

from __future__ import annotations

import os
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping

from ..errors import InputError
from ..io import file_sha256
from ..io import plain as _plain
from ..safety import check_path
from .model import ATOM_TYPE_NAMES, BOND_TYPE_NAMES, Assembly

DATA_FILE = "model.data"
COEFF_FILE = "coeffs.in"
SIDECAR_FILE = "model.json"
FIGURE_FILE = "model.png"
SIDECAR_VERSION = 1


def model_sidecar(assembly: Assembly, micro, coeff_data: Mapping[str, Any],
                  provenance: Mapping[str, Any] | None = None, *, mixture=None,
                  data_summary: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``model.json`` content (without the file hashes)."""
    from .. import __version__

    counts = assembly.counts()
    meta = dict(assembly.meta)
    n_spec = counts["atoms_aggregate"] + counts["atoms_matrix"] + counts["atoms_interface"]
    side: dict[str, Any] = {
        "sidecar_version": SIDECAR_VERSION,
        "hmadem_version": __version__,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "provenance": _plain(provenance or {}),
        "geometry": {k: meta[k] for k in ("builder", "shape", "kind", "width_m", "height_m",
                                          "diameter_m", "centre_m", "window_m", "window_frame",
                                          "m_per_px", "image_shape_px", "specimen_extent_m",
                                          "strip_width_m", "plate_margin_m", "plates",
                                          "box_m", "lattice", "tol", "neck_width_m",
                                          "grip_length_m", "grip_width_m", "insert") if k in meta},
        "radius_m": float(assembly.radii.max()),
        "thickness_m": float(assembly.thickness),
        "aggregate_fraction": counts["atoms_aggregate"] / n_spec if n_spec else 0.0,
        "aggregate_fraction_definition": "aggregate disks / specimen disks (aggregate + matrix + interface)",
        "pixel_aggregate_fraction": meta.get("pixel_aggregate_fraction"),
        "counts": counts,
        "atom_types": {str(k): v for k, v in ATOM_TYPE_NAMES.items()},
        "bond_types": {str(k): v for k, v in BOND_TYPE_NAMES.items()},
        "dropped": {"outside": meta.get("dropped_outside", 0),
                    "islands": meta.get("dropped_islands", 0)},
        "density_kg_m3": {ATOM_TYPE_NAMES[int(k)]: float(v) for k, v in assembly.density.items()},
        "assembly_meta": _plain(meta),
        "micro": micro.to_dict(),
        "bond_model": coeff_data.get("bond_model", "bpm"),
        "aggregate": meta.get("aggregate", "bonded"),
        **({"rigid_bodies": {k: meta[k] for k in ("rigid_bodies", "rigid_body_disks",
                                                   "rigid_body_extent_max_m", "rigid_bonds_removed")}}
           if meta.get("aggregate") == "rigid" else {}),
        "coefficients": _plain(coeff_data),
        "lammps": {"data_file": _plain(data_summary or {}),
                   "expects": dict(coeff_data.get("expects", {}))},
    }
    if mixture is not None:
        side["materials"] = {"mixture": mixture.name,
                             "aggregate": mixture.aggregate.to_dict(),
                             "matrix": mixture.matrix.to_dict(),
                             "interface": mixture.interface.to_dict()}
    return side


def write_model(
    directory: str | os.PathLike,
    assembly: Assembly,
    micro,
    provenance: Mapping[str, Any] | None = None,
    *,
    mixture=None,
    coeff_options=None,
    figure: bool = True,
    overwrite: bool = False,
    aggregate: str = "bonded",
) -> dict[str, Any]:
    """Write the model folder ``directory`` (see the module docstring); returns the
    sidecar dict. ``micro`` is the :class:`~hmadem.micro.MixtureMicro` for the
    assembly's R and t; ``mixture`` (optional) adds the macro properties to the
    sidecar; ``coeff_options`` is a :class:`~hmadem.lmp.coeffs.CoeffOptions`. The
    folder is built beside ``directory`` and renamed into place only when every file
    is written; an existing folder is an error unless ``overwrite``. ``aggregate``:
    "bonded" (aggregate disks bonded like the rest) or "rigid" (each aggregate particle
    one rigid body, its internal bonds dropped: :mod:`hmadem.assembly.rigid`)."""
    from ..io import atomic_dir, write_json
    from ..lmp.coeffs import CoeffOptions, write_coefficients
    from ..lmp.datafile import write_data
    from .figures import plot_assembly

    if not isinstance(assembly, Assembly):
        raise InputError(f"write_model(): assembly must be an Assembly, got {type(assembly).__name__}")
    from .rigid import check_mode, rigid_assembly

    check_mode(aggregate, "write_model()")
    final = Path(check_path(directory, "model folder"))
    r = float(assembly.radii.max())
    if abs(r - micro.options.radius) > 1e-9 * r or abs(assembly.thickness - micro.options.thickness) > 1e-9:
        raise InputError(
            f"write_model(): the assembly (R = {r:g} m, t = {assembly.thickness:g} m) and the micro "
            f"parameters (R = {micro.options.radius:g} m, t = {micro.options.thickness:g} m) "
            "differ; compute mixture_micro with MicroOptions(radius=R, thickness=t)"
        )
    bodies = None
    if aggregate == "rigid":
        assembly, bodies = rigid_assembly(assembly)
    with atomic_dir(final, overwrite=overwrite) as tmp:
        summary = write_data(assembly, tmp / DATA_FILE,
                             title=f"hmadem model {micro.name}", bodies=bodies)
        coeff = write_coefficients(tmp / COEFF_FILE, micro, radius=r, thickness=assembly.thickness,
                                   density={int(k): float(v) for k, v in assembly.density.items()},
                                   options=coeff_options or CoeffOptions())
        side = model_sidecar(assembly, micro, coeff, provenance, mixture=mixture,
                             data_summary=summary)
        files = {"data": DATA_FILE, "coefficients": COEFF_FILE, "sidecar": SIDECAR_FILE}
        if figure:
            plot_assembly(assembly, tmp / FIGURE_FILE)
            files["figure"] = FIGURE_FILE
        side["files"] = files
        side["sha256"] = {DATA_FILE: file_sha256(tmp / DATA_FILE), COEFF_FILE: file_sha256(tmp / COEFF_FILE)}
        write_json(tmp / SIDECAR_FILE, side)
    return side
