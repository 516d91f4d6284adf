"""``hmadem plot``: one figure of one or more runs, as PNG or SVG.

::

    hmadem plot curve RUN1 RUN2 [--lab lab.csv] -o curves.svg
    hmadem plot force-chains RUN [--frame N] [--window-mm X0 X1 Y0 Y1] -o chains.png
    hmadem plot cracks RUN -o cracks.png
    hmadem plot modulus-vs-fraction RUN ... -o fig9.png
    hmadem plot measured-vs-predicted RUN ... --measured lab.csv [--quantity strength]
    hmadem plot bounds RUN ... -o fig8.png
"""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import InputError
from ..post import figures as F
from ..post import quantities as q
from ..post import summary as S
from ._common import add_run_options, lab_curve, open_runs, summaries

__all__ = ["KINDS", "register", "run"]

KINDS = ("curve", "force-chains", "cracks", "modulus-vs-fraction", "measured-vs-predicted",
         "bounds")
_SINGLE = ("force-chains", "cracks")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plot",
        help="one figure of runs: curve, force-chains, cracks, modulus-vs-fraction, "
        "measured-vs-predicted, bounds",
        description="Draw one figure and write it as PNG or SVG (by the -o suffix). "
        "curve: stress-strain curves overlaid (Figs. 7, 11); force-chains: bond and contact "
        "forces of a frame (Fig. 6); cracks: broken bonds by type and their count vs strain; "
        "modulus-vs-fraction: E_i vs V_i (Fig. 9); measured-vs-predicted: with the line of "
        "equality (Figs. 10, 12; needs measured values); bounds: predicted E* between "
        "Voigt-Reuss and Hashin-Shtrikman bounds vs E*_AM (Fig. 8).",
    )
    p.add_argument("kind", choices=KINDS, metavar="KIND", help=", ".join(KINDS))
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run folder(s)")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="figure file, .png or .svg (default KIND.png in the current folder)")
    p.add_argument("--frame", type=int, default=None,
                   help="particle frame of force-chains (default: nearest the peak; -1 last)")
    p.add_argument("--window-mm", type=float, nargs=4, metavar=("X0", "X1", "Y0", "Y1"),
                   help="force-chains: enlarge this part of the specimen, mm (as Fig. 6b)")
    p.add_argument("--strain-unit", choices=("%", "microstrain"), default="%",
                   help="strain axis of curve (default %%)")
    p.add_argument("--quantity", choices=("modulus", "strength"), default="modulus",
                   help="measured-vs-predicted: modulus (E_c) or strength (S_c)")
    p.add_argument("--dpi", type=int, default=150,
                   help="PNG resolution, dots per inch, 10 to 1200 (default 150)")
    add_run_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    F.check_dpi(args.dpi, "plot: --dpi")
    out = Path(args.output) if args.output else Path(f"{args.kind}.png")
    if out.suffix.lower() not in (".png", ".svg"):
        raise InputError(f"plot: the figure file must end in .png or .svg, got {out.name!r}")
    runs = open_runs(args)
    if args.kind in _SINGLE and len(runs) != 1:
        raise InputError(f"plot {args.kind}: give exactly one RUN_DIR, got {len(runs)}")
    kind = args.kind
    if kind == "curve":
        fig = F.stress_strain({r.name: r.curve() for r in runs}, lab=lab_curve(args),
                              strain_unit=args.strain_unit)
    elif kind == "force-chains":
        r = runs[0]
        k = S.peak_frame(r) if args.frame is None else args.frame
        fr, pairs = S.frame_pairs(r, k)
        if not len(pairs):
            raise InputError(f"plot force-chains: run {r.path} has no bond or contact dump "
                             "at that frame")
        seg, f = q.force_segments(fr.ids, fr.x, fr.y, pairs["id1"].to_numpy(),
                                  pairs["id2"].to_numpy(), pairs["force_n"].to_numpy())
        window = None if args.window_mm is None else [v * 1e-3 for v in args.window_mm]
        fig = F.force_chains(seg, f, outline=S._outline(r, fr), window=window,
                             title=f"{r.name}: force chains (step {fr.step})")
    elif kind == "cracks":
        fig = _cracks(runs[0], args)
    else:
        ss = summaries(args, runs, frames=False)
        figs = S.batch_figures(ss, None, quantity=args.quantity)
        name = {"modulus-vs-fraction": "modulus_vs_fraction",
                "measured-vs-predicted": "measured_vs_predicted", "bounds": "bounds"}[kind]
        if name not in figs:
            need = {"modulus_vs_fraction": "a modulus and the model's aggregate_fraction",
                    "measured_vs_predicted": f"a measured {args.quantity} (--measured CSV, or "
                    f"measured_{args.quantity}_pa in results.json / run.json)",
                    "bounds": "a modulus and the model's materials (E of matrix and aggregate)"}
            raise InputError(f"plot {kind}: none of the runs has {need[name]}")
        fig = figs[name]
    F.save_figure(fig, out, dpi=args.dpi)
    print(f"wrote {out}")
    return 0


def _cracks(run, args):
    """Crack map and broken-bond count vs strain side by side."""
    from matplotlib.figure import Figure

    if not run.has("broken"):
        raise InputError(f"plot cracks: run {run.path} has no broken-bond dump")
    fig = Figure(figsize=(12.5, 5.6), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2, width_ratios=[1.1, 1])
    bb = run.broken_bonds()
    if not {"x_m", "y_m"} <= set(bb.columns):
        raise InputError(f"plot cracks: the broken-bond dump of {run.path} has no x, y columns")
    last = run.frame(-1) if run.has("particles") else None
    parts = None
    if last is not None:
        parts = {"x": last.x, "y": last.y, "types": last.types,
                 "radius": last.radius if last.radius is not None else run.model.get("radius_m", 0.0)}
    F.crack_map(bb["x_m"].to_numpy(), bb["y_m"].to_numpy(), bb["type"].to_numpy(),
                particles=parts, outline=S._outline(run, last) if last is not None else None,
                title=f"{run.name}: broken bonds", ax=ax1)
    bc = S.broken_curve(run)
    if bc is not None:
        total = sum(bc[1].values())
        F.broken_bonds(bc[0], bc[1], first_crack=q.first_crack_strain(bc[0], total),
                       strain_unit=args.strain_unit, title="broken bonds vs strain", ax=ax2)
    return fig
