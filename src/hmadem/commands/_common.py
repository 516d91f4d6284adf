"""Helpers shared by the CLI subcommands."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..errors import InputError
from ..io import finite_or_none
from ..post.run import open_run, read_lab_curve, read_measured
from ..post.summary import summarize_run
from ..units import MICROSTRAIN

__all__ = ["emit_json", "add_run_options", "open_runs", "summaries", "lab_curve"]


def emit_json(data: Any) -> None:
    """Print ``data`` as strict JSON on stdout (numpy values allowed; NaN and infinity
    are printed as null)."""
    json.dump(finite_or_none(data), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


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
    return [open_run(p, model_dir=args.model_dir, plate=args.plate,
                     strain_column=args.strain_column, stress_column=args.stress_column)
            for p in args.runs]


def summaries(args: argparse.Namespace, runs: list, *, frames: bool = True) -> list[dict[str, Any]]:
    measured = read_measured(args.measured) if args.measured else {}
    unmatched = sorted(set(measured) - {r.name for r in runs})
    if measured and len(unmatched) == len(measured):
        raise InputError(f"--measured {args.measured}: none of its run names "
                         f"({', '.join(unmatched[:5])}) is a run given "
                         f"({', '.join(r.name for r in runs[:5])}); the names are the run folders'")
    if unmatched:
        print(f"hmadem: warning: --measured {args.measured}: no run given for "
              f"{', '.join(unmatched[:5])}{' ...' if len(unmatched) > 5 else ''}; those rows "
              "are not used", file=sys.stderr)
    out = []
    for r in runs:
        s = summarize_run(r, secant_at=args.secant_microstrain * MICROSTRAIN,
                          window=tuple(w * MICROSTRAIN for w in args.window_microstrain),
                          v_o=args.v_o, coordination_frames=frames)
        s.update(measured.get(r.name, {}))
        out.append(s)
    return out


def lab_curve(args: argparse.Namespace):
    return read_lab_curve(args.lab) if args.lab else None
