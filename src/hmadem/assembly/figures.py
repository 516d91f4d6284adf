"""Pictures of assemblies: disks coloured by type, like the paper's Fig. 5.

Uses matplotlib's object API (``Figure`` + Agg canvas), so no pyplot state and no
display are touched; disks are one :class:`~matplotlib.collections.EllipseCollection`
in data units, which draws 300,000 disks in seconds.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..errors import InputError
from .model import ATOM_TYPE_NAMES, Assembly

#: colour per atom type (aggregate, matrix, interface, bottom plate, top plate)
TYPE_COLOURS = {1: "#8c8c8c", 2: "#2b2b2b", 3: "#d62728", 4: "#1f77b4", 5: "#1f77b4"}
TYPE_LABELS = {1: "aggregate", 2: "matrix", 3: "interface (parallel bonds)",
               4: "loading plates", 5: None}


def plot_assembly(assembly: Assembly, path: str | os.PathLike, *, title: str | None = None,
                  dpi: int = 200, width_in: float = 6.0, show_bonds: bool = False,
                  max_bonds: int = 200_000) -> dict[str, Any]:
    """Write a PNG of ``assembly`` at ``path`` (atomically): disks coloured by type, axes
    in mm, a legend with the counts. ``show_bonds`` draws the bonds as thin lines
    (skipped above ``max_bonds``). Returns ``{"path", "width_px", "height_px"}``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from ..io import atomic_file

    if not isinstance(assembly, Assembly):
        raise InputError(f"plot_assembly(): assembly must be an Assembly, got {type(assembly).__name__}")
    if assembly.n_atoms == 0:
        raise InputError("plot_assembly(): the assembly has no disks")
    mm = 1e3
    xy = assembly.positions * mm
    d = 2.0 * assembly.radii * mm
    lo = (xy - d[:, None] / 2).min(axis=0)
    hi = (xy + d[:, None] / 2).max(axis=0)
    span = np.maximum(hi - lo, 1e-12)
    pad = 0.02 * span.max()
    aspect = (span[1] + 2 * pad) / (span[0] + 2 * pad)
    height_in = float(np.clip(width_in * aspect, 2.0, 4.0 * width_in)) + 0.8
    fig = Figure(figsize=(width_in, height_in), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colours = np.array([TYPE_COLOURS.get(int(t), "#bcbd22") for t in assembly.types])
    coll = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=xy,
                             offset_transform=ax.transData, facecolors=colours,
                             edgecolors="none", linewidths=0)
    ax.add_collection(coll)
    if show_bonds and 0 < assembly.n_bonds <= max_bonds:
        segs = xy[assembly.bonds]
        ax.add_collection(LineCollection(segs, colors="#ffbf00", linewidths=0.2))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    counts = assembly.counts()
    handles = []
    for t, label in TYPE_LABELS.items():
        n = int(np.count_nonzero(assembly.types == t))
        if t == 4:
            n += int(np.count_nonzero(assembly.types == 5))
        if label is None or n == 0:
            continue
        handles.append(Patch(facecolor=TYPE_COLOURS[t], label=f"{label} ({n:,})"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12 if aspect < 1.2 else -0.06),
              ncol=2, fontsize=7, frameon=False)
    r_mm = float(np.median(assembly.radii)) * mm
    ax.set_title(title or f"{counts['atoms_total']:,} disks, R = {r_mm:.4g} mm, "
                 f"{counts['bonds_total']:,} bonds", fontsize=9)
    fig.tight_layout()
    with atomic_file(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    w, h = fig.canvas.get_width_height()
    return {"path": os.fspath(path), "width_px": int(w), "height_px": int(h),
            "type_names": dict(ATOM_TYPE_NAMES)}
