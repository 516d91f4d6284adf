"""``hmadem report``: a self-contained HTML report of one run or a batch of runs.

::

    hmadem report RUN_DIR                    # writes RUN_DIR/report.html
    hmadem report RUN1 RUN2 ... -o batch.html
    hmadem report RUN_DIR --json             # headline numbers (SI, unit-carrying keys)
"""

from __future__ import annotations

import argparse
from typing import Any

from ..post.report import write_report
from ._common import add_run_options, emit_json, lab_curve, open_runs, summaries

__all__ = ["register", "run"]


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
    runs = open_runs(args)
    ss = summaries(args, runs)
    if args.json:
        emit_json(ss[0] if len(ss) == 1 else {"runs": ss})
        if not args.output:
            return 0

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
