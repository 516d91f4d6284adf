"""``hmadem report``: a self-contained HTML report of one run or a batch of runs.

::

    hmadem report RUN_DIR                    # writes RUN_DIR/report.html
    hmadem report RUN1 RUN2 ... -o batch.html
    hmadem report RUN_DIR --json             # headline numbers (SI, unit-carrying keys)
"""

from __future__ import annotations

import argparse
from typing import Any


def add_run_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``report`` and ``plot``: how to read the runs."""
    p.add_argument("--model-dir", metavar="DIR",
                   help="model folder of the run(s) (default: run.json's model_dir, RUN/model, ...)")
    p.add_argument("--plate", choices=("top", "bottom", "mean"), default="mean",
                   help="plate stress of the curve: mean of both plates (default), top (the "
                   "loading plate) or bottom")
    p.add_argument("--strain-column", metavar="NAME",
                   help="time-series column of the strain (default: strain, then strain_axial ...)")
    p.add_argument("--stress-column", metavar="NAME",
                   help="time-series column of the stress in Pa (default: by --plate)")
    p.add_argument("--secant-microstrain", type=float, default=150.0,
                   help="strain of the secant modulus, microstrain (default 150, the paper's)")
    p.add_argument("--window-microstrain", type=float, nargs=2, default=(0.0, 150.0),
                   metavar=("LO", "HI"), help="strain window of the tangent fit, microstrain "
                   "(default 0 150)")
    p.add_argument("--v-o", type=float, default=0.59,
                   help="aggregate fraction V_o of the real mixture for Eqs. 19-22 (default 0.59)")
    p.add_argument("--lab", metavar="CSV", help="laboratory stress-strain curve to overlay "
                   "(columns strain|strain_percent|microstrain and stress_pa|stress_kpa|stress_mpa)")
    p.add_argument("--measured", metavar="CSV", help="measured values per run (columns run and "
                   "modulus_mpa|modulus_pa and/or strength_mpa|strength_kpa|strength_pa)")


def open_runs(args: argparse.Namespace) -> list:
    from ..post.run import open_run

    return [open_run(p, model_dir=args.model_dir, plate=args.plate,
                     strain_column=args.strain_column, stress_column=args.stress_column)
            for p in args.runs]


def summaries(args: argparse.Namespace, runs: list, *, frames: bool = True) -> list[dict[str, Any]]:
    from ..post.run import read_measured
    from ..post.summary import summarize_run
    from ..units import MICROSTRAIN

    measured = read_measured(args.measured) if args.measured else {}
    out = []
    for r in runs:
        s = summarize_run(r, secant_at=args.secant_microstrain * MICROSTRAIN,
                          window=tuple(w * MICROSTRAIN for w in args.window_microstrain),
                          v_o=args.v_o, coordination_frames=frames)
        s.update(measured.get(r.name, {}))
        out.append(s)
    return out


def lab_curve(args: argparse.Namespace):
    from ..post.run import read_lab_curve

    return read_lab_curve(args.lab) if args.lab else None


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "report",
        help="self-contained HTML report of one run or a batch of runs",
        description="Write one HTML file (figures embedded, no server needed) with the "
        "headline results, quasi-static checks, figures, run choices, model and provenance "
        "of a run; several runs give a batch report (table, curves, modulus vs V_i, "
        "measured vs predicted, bounds). --json prints the headline numbers instead "
        "(SI, unit-carrying keys) and writes a report only with -o.",
    )
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run folder(s)")
    p.add_argument("-o", "--output", metavar="HTML",
                   help="report file (default RUN_DIR/report.html; report.html for a batch)")
    p.add_argument("--json", action="store_true", help="print the headline numbers as JSON")
    p.add_argument("--quantity", choices=("modulus", "strength"), default="modulus",
                   help="what the batch's measured-vs-predicted figure compares (default modulus)")
    add_run_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ._common import emit_json

    runs = open_runs(args)
    ss = summaries(args, runs)
    if args.json:
        from ..io import finite_or_none

        emit_json(finite_or_none(ss[0] if len(ss) == 1 else {"runs": ss}))
        if not args.output:
            return 0
    from ..post.report import write_report

    out = write_report(runs, args.output, summaries=ss, quantity=args.quantity,
                       lab=lab_curve(args))
    if not args.json:
        bad = [s["run"] for s in ss if s.get("quasi_static_ok") is False]
        print(f"wrote {out} ({len(runs)} run{'s' if len(runs) > 1 else ''}"
              f"{'; quasi-static checks FAIL for ' + ', '.join(bad) if bad else ''})")
        for s in ss:
            if s.get("complete") is False:
                print(f"INCOMPLETE RUN {s['run']}: {s.get('incomplete_reason')}")
    return 0
