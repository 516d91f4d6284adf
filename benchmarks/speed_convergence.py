"""Convergence in R: E and S of one section at R = 0.5, 0.25 and 0.127 mm.

    python benchmarks/speed_convergence.py [--size 12.5x25] [--aggregate rigid]
        [--seed 1] [--mixture ac5_neat] [--jobs 2] [--low-mode-damping ZETA]

Prints E (modulus test) and S (uniaxial peak) per R, their change from the previous
R, steps, wall time and U (measured in the same run).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_common import build, unit  # noqa: E402
from speed_rigid import one  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="12.5x25")
    ap.add_argument("--aggregate", default="rigid")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mixture", default="ac5_neat")
    ap.add_argument("--radii", type=float, nargs="+", default=[0.5, 0.25, 0.127])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--low-mode-damping", type=float, default=0.0, metavar="ZETA",
                    help="RunSettings.low_mode_damping of every run (docs/virtual-tests.md)")
    a = ap.parse_args()
    w, h = (float(v) for v in a.size.split("x"))
    jobs = [(a.mixture, a.seed, a.aggregate, t, w, h, r, a.low_mode_damping) for r in a.radii
            for t in ("modulus", "uniaxial")]
    for j in jobs:
        build(seed=j[1], mixture=j[0], radius_mm=j[6], aggregate=j[2], width_mm=w, height_mm=h)
    u0 = unit()
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(one, jobs))
    u1 = unit()
    U = 0.5 * (u0 + u1)
    for r_, j in zip(rows, jobs):
        r_["radius_mm"] = j[6]
    print(f"U = {U:.1f} s (before {u0:.1f}, after {u1:.1f}); section {a.size} mm, {a.mixture} "
          f"seed {a.seed}, aggregate {a.aggregate}, pfc bonds, low_mode_damping {a.low_mode_damping:g}, "
          f"{a.jobs} runs at a time")
    prev = {}
    print(f"{'R mm':>6s} {'test':8s} {'disks':>6s} {'value':>10s} {'change':>8s} {'qs':>3s} "
          f"{'steps':>7s} {'wall s':>7s} {'U':>5s}")
    for r_ in rows:
        q = "modulus_pa" if r_["test"] == "modulus" else "peak_stress_pa"
        v = r_[q]
        ch = "" if r_["test"] not in prev else f"{100 * (v / prev[r_['test']] - 1):+.1f} %"
        prev[r_["test"]] = v
        print(f"{r_['radius_mm']:6.3f} {r_['test']:8s} {r_['n_particles']:6d} {v / 1e6:10.3f} {ch:>8s} "
              f"{str(r_['quasi_static'])[0]:>3s} {r_['steps']:7d} {r_['run_time_s']:7.1f} "
              f"{r_['run_time_s'] / U:5.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps({"U_s": U, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
