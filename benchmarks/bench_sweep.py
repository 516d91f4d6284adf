"""Throughput of a 12-point modulus sweep, and how the pool shape changes it.

    python benchmarks/bench_sweep.py                    # 2x1 and 1x2 on this machine
    python benchmarks/bench_sweep.py --shapes 1x1,2x1,1x2 --width-mm 6 --height-mm 12
    python benchmarks/bench_sweep.py --dry-run          # the machinery alone (no LAMMPS)

Each shape ``WxR`` runs the same 12 points (4 aggregate fractions x 3 seeds, tiny
synthetic sections) into a fresh sweep folder with W workers of R MPI ranks each and
prints wall time, runs per minute and the mean time of one point. Not a test: it
prints numbers.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path


def spec(args: argparse.Namespace):
    from hmadem.sweep.spec import parse_spec

    base = {
        "protocol": "modulus",
        "mixture": args.mixture,
        "radius_mm": args.radius_mm,
        "section": {"source": "synthetic", "fraction": 0.4, "seed": 1,
                    "width_mm": args.width_mm, "height_mm": args.height_mm},
    }
    if args.run:
        import tomllib

        base["run"] = tomllib.loads(args.run)
    return parse_spec({"name": "bench", "base": base,
                       "axes": {"section.fraction": [0.3, 0.4, 0.5, 0.6],
                                "section.seed": [1, 2, 3]}})


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--shapes", default="2x1,1x2", help="pool shapes WORKERSxRANKS, comma-separated")
    p.add_argument("--mixture", default="ac5_neat")
    p.add_argument("--radius-mm", type=float, default=0.25)
    p.add_argument("--width-mm", type=float, default=5.0)
    p.add_argument("--height-mm", type=float, default=10.0)
    p.add_argument("--run", default="", help="run options as TOML text, e.g. 'max_strain = 1e-4'")
    p.add_argument("--dry-run", action="store_true", help="Eqs. 18/21 instead of LAMMPS")
    p.add_argument("--keep", metavar="DIR", help="keep the sweep folders under DIR")
    args = p.parse_args(argv)

    from hmadem.errors import HmademError
    from hmadem.sweep.execute import cpu_count, run_sweep

    sw = spec(args)
    shapes = []
    for s in args.shapes.split(","):
        w, _, r = s.strip().partition("x")
        shapes.append((int(w), int(r or 1)))
    runner = "hmadem.sweep.execute:paper_point" if args.dry_run else None
    print(f"{len(sw)}-point modulus sweep, {args.width_mm:g} x {args.height_mm:g} mm, "
          f"R = {args.radius_mm:g} mm, {cpu_count()} cores, runner: "
          f"{'dry (Eqs. 18/21)' if args.dry_run else 'LAMMPS'}")
    print(f"{'shape':>8} {'wall s':>8} {'runs/min':>9} {'s/point':>8} {'done':>5} {'failed':>6}")
    base = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="bench_sweep."))
    for w, r in shapes:
        out = base / f"w{w}_r{r}"
        t0 = time.perf_counter()
        try:
            rep = run_sweep(sw, out, workers=w, ranks_per_run=r, runner=runner, progress=False)
        except HmademError as exc:
            print(f"{w}x{r:<6} skipped: {str(exc).splitlines()[0]}")
            continue
        wall = time.perf_counter() - t0
        c = rep.status.counts
        per = [x["elapsed_s"] for x in rep.ran.values() if x.get("state") == "done"]
        mean = sum(per) / len(per) if per else float("nan")
        print(f"{w}x{r:<6} {wall:8.1f} {60 * c['done'] / wall:9.2f} {mean:8.2f} {c['done']:5d} "
              f"{c['failed']:6d}")
        for pid, err in list(rep.failed.items())[:2]:
            print(f"         failed {pid}: {err.splitlines()[0] if err else ''}")
    if not args.keep:
        import shutil

        shutil.rmtree(base, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
