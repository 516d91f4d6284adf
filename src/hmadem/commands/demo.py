"""``hmadem demo``: the whole chain on the embedded default data."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="the main job: synthetic section -> model -> modulus and strength tests -> report",
        description="Build a seeded synthetic AC5 section, run a 150 microstrain modulus test "
        "and a compression to failure in LAMMPS, correct both for the aggregate fraction "
        "(Eqs. 19-22) and write an HTML report.",
    )
    p.add_argument("-o", "--out", default="hmadem-demo", help="output folder [hmadem-demo]")
    p.add_argument("--mixture", default="ac5_neat", help="mixture of the library [ac5_neat]")
    p.add_argument("--fraction", type=float, default=0.5, help="target aggregate fraction [0.5]")
    p.add_argument("--seed", type=int, default=1, help="seed of the synthetic section [1]")
    p.add_argument("--radius-mm", type=float, default=0.5,
                   help="disk radius, mm [0.5; the paper's resolution is 0.127]")
    p.add_argument("--calibration", metavar="SOURCE", default="bundled",
                   help="single-phase calibration scales: 'bundled' (hmadem's own, at the "
                        "paper's 5,000-disk specimens), a cache DIR of hmadem calibrate, or "
                        "'none' for Eqs. 9-17 as they are [bundled]")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..demo import DemoOptions, run_demo
    from ..units import MM
    from ._common import emit_json

    opts = DemoOptions(mixture=args.mixture, fraction=args.fraction, seed=args.seed,
                       radius=args.radius_mm * MM,
                       calibration=None if args.calibration == "none" else args.calibration,
                       progress=False if args.no_progress else None)
    say = (lambda s: None) if args.json else print
    from pathlib import Path

    from ..errors import InputError

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {args.out} is a file; choose another name (-o)")
    made = not out.exists()
    try:
        r = run_demo(args.out, opts, overwrite=args.overwrite, say=say)
    except BaseException:
        if made and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # a failed demo leaves no empty folder behind
        raise
    if args.json:
        emit_json(r)
        return 0
    print()
    print(f"mixture {r['mixture']}, {r['n_disks']:,} disks, V_i = {r['aggregate_fraction']:.3f}")
    print(f"modulus E_i          = {r['modulus_pa'] / 1e6:10.1f} MPa   corrected E_c (Eq. 20) = "
          f"{r['corrected_modulus_pa'] / 1e6:8.1f} MPa")
    print(f"compressive strength = {r['compressive_strength_pa'] / 1e6:10.3f} MPa   corrected S_c (Eq. 22) = "
          f"{r['corrected_compressive_strength_pa'] / 1e6:8.3f} MPa")
    print(f"quasi-static checks: modulus {'pass' if r['quasi_static_modulus'] else 'FAIL'}, "
          f"compression {'pass' if r['quasi_static_uniaxial'] else 'FAIL'}{_spread(r)}")
    print(f"report: {r['report']}   ({r['wall_time_s']:.0f} s)")
    return 0


def _spread(r) -> str:
    """The compression's largest and 99th-percentile instantaneous imbalance: a few
    bond-break spikes (docs/virtual-tests.md) or a loading too fast."""
    m, p = r.get("imbalance_instant_max_uniaxial"), r.get("imbalance_instant_p99_uniaxial")
    if m is None or p is None:
        return ""
    return f" (largest instantaneous imbalance {100 * m:.2g} %, 99th percentile {100 * p:.2g} %)"
