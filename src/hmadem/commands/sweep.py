"""``hmadem sweep``: run parameter sweeps, see their state, collect and refit results."""

from __future__ import annotations

import argparse

from ..sweep.execute import run_sweep
from ..sweep.refit import refit
from ..sweep.store import DRY_RUNNER, collect, status
from ._common import emit_json

__all__ = ["register", "run", "status_cmd", "collect_cmd", "refit_cmd"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep",
        help="parameter sweeps: run a spec, show status, collect a table, refit Eqs. 18/21",
        description="Parameter sweeps over the whole pipeline. A spec (TOML) gives a [base] "
        "point and [axes] (grid) or [[points]]; each point's folder is named by the hash of "
        "its resolved parameters, so running a spec again skips the points already done. "
        "See docs/sweeps.md.",
    )
    ss = p.add_subparsers(dest="sweep_command", metavar="SUBCOMMAND")

    r = ss.add_parser("run", help="run every point of a spec not done yet",
                      description="Run the points of SPEC into a sweep folder (default: the "
                      "spec's `output`). Done points are skipped, failed ones retried; a failing "
                      "point is recorded and the others go on. Exit code 1 if any point failed.")
    r.add_argument("spec", metavar="SPEC", help="the sweep spec (TOML)")
    r.add_argument("-o", "--output", metavar="DIR", help="the sweep folder")
    r.add_argument("--workers", type=int, default=None, metavar="N",
                   help="points run at once (default: cores // ranks-per-run)")
    r.add_argument("--ranks-per-run", type=int, default=1, metavar="R",
                   help="MPI ranks of each LAMMPS run (default 1)")
    dask = r.add_mutually_exclusive_group()
    dask.add_argument("--scheduler", metavar="ADDRESS",
                      help="run the points as tasks on this Dask scheduler (its workers must "
                      "see the sweep folder)")
    dask.add_argument("--dask-local", action="store_true",
                      help="start a Dask LocalCluster of N worker processes for this run")
    r.add_argument("--no-retry-failed", action="store_true", help="leave failed points alone")
    r.add_argument("--no-resume", action="store_true",
                   help="restart interrupted runs from the beginning, not from their checkpoint")
    r.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="seconds allowed per point (then it is killed and recorded failed)")
    r.add_argument("--dry-run", action="store_true",
                   help="build each section but evaluate Eqs. 18/21 instead of running LAMMPS")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--json", action="store_true", help="print the report as JSON")
    r.set_defaults(func=run)

    s = ss.add_parser("status", help="done / failed / running / pending points of a sweep folder")
    s.add_argument("dir", metavar="DIR", help="the sweep folder")
    s.add_argument("--json", action="store_true", help="JSON: counts and one record per point")
    s.add_argument("--all", action="store_true", help="list every point, not only unfinished ones")
    s.set_defaults(func=status_cmd)

    c = ss.add_parser("collect", help="one table of parameters and results (Parquet + CSV)")
    c.add_argument("dir", metavar="DIR", help="the sweep folder")
    c.add_argument("--json", action="store_true", help="print the table as JSON records")
    c.add_argument("--materials", action="store_true",
                   help="include the material snapshot columns (materials.*)")
    c.set_defaults(func=collect_cmd)

    f = ss.add_parser("refit", help="refit Eqs. 18 and 21 from the done points, draw Fig. 9")
    f.add_argument("dir", metavar="DIR", help="the sweep folder (or a results .parquet/.csv)")
    f.add_argument("--strength-column", default="peak_stress_pa",
                   help="the results column taken as the compressive strength S_i")
    f.add_argument("--quasi-static-only", action="store_true",
                   help="leave out runs whose results say quasi_static = false")
    f.add_argument("--no-figure", action="store_true", help="do not draw Fig. 9")
    f.add_argument("--json", action="store_true", help="print the report as JSON")
    f.set_defaults(func=refit_cmd)

    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run(args: argparse.Namespace) -> int:
    report = run_sweep(
        args.spec, args.output, workers=args.workers, ranks_per_run=args.ranks_per_run,
        scheduler=args.scheduler, dask_local=args.dask_local,
        retry_failed=not args.no_retry_failed, resume=not args.no_resume,
        progress=not (args.no_progress or args.json), timeout=args.timeout,
        runner=DRY_RUNNER if args.dry_run else None,
    )
    if args.json:
        emit_json({"root": report.root, "ids": report.ids, "ran": report.ran,
                   "skipped": report.skipped, "elapsed_s": report.elapsed_s,
                   "executor": report.executor, "workers": report.workers,
                   "ranks_per_run": report.ranks_per_run,
                   "status": report.status.to_dict() if report.status else None})
    else:
        print(report.summary())
        for pid, err in report.failed.items():
            print(f"  failed {pid}: {err.splitlines()[0] if err else ''}")
        for pid in report.interrupted:
            print(f"  interrupted {pid}: its worker ended before it ran the point; it is "
                  "still pending (run the spec again)")
        print(f"sweep folder: {report.root}")
    return 1 if (report.failed or report.interrupted) else 0


def status_cmd(args: argparse.Namespace) -> int:
    rep = status(args.dir)
    if args.json:
        emit_json(rep.to_dict())
        return 0
    print(rep.summary())
    table = rep.table if args.all else rep.table[rep.table["state"] != "done"]
    if len(table):
        import pandas as pd

        cols = ["id", "state", "protocol", "mixture", "attempts", "pid", "started", "error"]
        with pd.option_context("display.width", 200, "display.max_colwidth", 70,
                               "display.max_rows", 500):
            print(table[cols].fillna("").to_string(index=False))
    return 0


def collect_cmd(args: argparse.Namespace) -> int:
    from pathlib import Path

    table = collect(args.dir, include_materials=args.materials)
    if args.json:
        emit_json(table.astype(object).where(table.notna(), None).to_dict("records"))
        return 0
    root = Path(args.dir).resolve()
    n_done = int((table["state"] == "done").sum()) if len(table) else 0
    print(f"{len(table)} points ({n_done} done), {len(table.columns)} columns")
    print(f"wrote {root / 'results.parquet'} and {root / 'results.csv'}")
    return 0


def refit_cmd(args: argparse.Namespace) -> int:
    rep = refit(args.dir, strength_column=args.strength_column,
                quasi_static_only=args.quasi_static_only,
                figure=None if args.no_figure else True)
    if args.json:
        emit_json(rep.to_dict())
    else:
        print(rep.text())
    return 0
