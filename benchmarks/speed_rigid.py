"""Rigid vs bonded aggregates on the same sections (docs/speed.md, docs/benchmarks.md).

For each mixture and seed: one synthetic section, built twice (aggregate bonded and
rigid, pfc bonds), each run through the modulus test and the uniaxial compression to
failure with the protocols' defaults; prints E, S, the quasi-static checks, the time
step, steps, wall time and U (measured in the same run).

    python benchmarks/speed_rigid.py [--size 12.5x25] [--radius-mm 0.5] [--jobs 2]
        [--seeds 1 2 3] [--mixtures ac5_neat ac5_cnf6_5] [--tests modulus uniaxial]
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_common import CACHE, build, unit  # noqa: E402


def one(job):
    from hmadem import protocols

    mixture, seed, agg, test, w, h, r, *rest = job
    zeta = rest[0] if rest else 0.0  # low_mode_damping
    rate = rest[1] if len(rest) > 1 else None  # a fixed plate speed (None: adaptive default)
    d = build(seed=seed, mixture=mixture, radius_mm=r, aggregate=agg, width_mm=w, height_mm=h)
    out = CACHE / "runs" / (f"{d.name}_{test}" + (f"_lmd{zeta:g}" if zeta else "")
                            + (f"_v{rate:g}" if rate else ""))
    res = getattr(protocols, test)(d, out, overwrite=True, progress=False, low_mode_damping=zeta,
                                   rate_m_s=rate)
    return {"mixture": mixture, "seed": seed, "aggregate": agg, "test": test,
            "modulus_pa": res.modulus_pa, "peak_stress_pa": res.peak_stress_pa,
            "quasi_static": res.quasi_static, "imbalance_at_peak": res.imbalance_at_peak,
            "dt_s": res.dt_s, "steps": res.steps, "run_time_s": res.run_time_s,
            "n_particles": res.n_particles, "broken": dict(res.broken_bonds)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="12.5x25")
    ap.add_argument("--radius-mm", type=float, default=0.5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--mixtures", nargs="+", default=["ac5_neat", "ac5_cnf6_5"])
    ap.add_argument("--tests", nargs="+", default=["modulus", "uniaxial"])
    ap.add_argument("--json", default=None)
    ap.add_argument("--aggregates", nargs="+", default=["rigid", "bonded"])
    ap.add_argument("--reuse", default=None,
                    help="a --json file of an earlier run: its rows of the aggregates not "
                         "run now are reused (same sections and settings)")
    ap.add_argument("--low-mode-damping", type=float, default=0.0, metavar="ZETA",
                    help="RunSettings.low_mode_damping of every run (docs/virtual-tests.md)")
    ap.add_argument("--rate-m-s", type=float, default=None,
                    help="one plate speed for every run (default: the protocols' adaptive one)")
    a = ap.parse_args()
    w, h = (float(v) for v in a.size.split("x"))
    jobs = [(m, s, agg, t, w, h, a.radius_mm, a.low_mode_damping, a.rate_m_s) for m in a.mixtures
            for s in a.seeds for t in a.tests for agg in a.aggregates]
    for j in jobs:   # build serially (cached)
        build(seed=j[1], mixture=j[0], radius_mm=j[6], aggregate=j[2], width_mm=w, height_mm=h)
    u0 = unit()
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(one, jobs))
    u1 = unit()
    U = 0.5 * (u0 + u1)
    if a.reuse:
        old = json.loads(Path(a.reuse).read_text())
        print(f"reusing the {sorted({r['aggregate'] for r in old['rows']} - set(a.aggregates))} rows "
              f"of {a.reuse} (U = {old['U_s']:.1f} s then; their U column uses it)")
        for r_ in old["rows"]:
            if r_["aggregate"] not in a.aggregates:
                r_["U_s"] = old["U_s"]
                rows.append(r_)
    print(f"U = {U:.1f} s (before {u0:.1f}, after {u1:.1f}); {a.jobs} runs at a time; "
          f"sections {a.size} mm, R = {a.radius_mm} mm, pfc bonds, low_mode_damping "
          f"{a.low_mode_damping:g}, rate {a.rate_m_s or 'adaptive'}")
    print(f"{'mixture':12s} {'seed':>4s} {'test':8s} {'agg':6s} {'E MPa':>8s} {'S MPa':>8s} "
          f"{'qs':>3s} {'imb%':>5s} {'dt ns':>6s} {'steps':>7s} {'wall s':>7s} {'U':>5s}")
    for r_ in rows:
        e = r_["modulus_pa"] or float("nan")
        s = r_["peak_stress_pa"] or float("nan")
        print(f"{r_['mixture']:12s} {r_['seed']:4d} {r_['test']:8s} {r_['aggregate']:6s} "
              f"{e / 1e6:8.1f} {s / 1e6:8.3f} {str(r_['quasi_static'])[0]:>3s} "
              f"{100 * (r_['imbalance_at_peak'] or 0):5.2f} {r_['dt_s'] * 1e9:6.1f} {r_['steps']:7d} "
              f"{r_['run_time_s']:7.1f} {r_['run_time_s'] / r_.get('U_s', U):5.2f}")
    print("\nrigid / bonded - 1:")
    key = lambda r_: (r_["mixture"], r_["seed"], r_["test"])  # noqa: E731
    by = {}
    for r_ in rows:
        by.setdefault(key(r_), {})[r_["aggregate"]] = r_
    for k, v in by.items():
        q = "modulus_pa" if k[2] == "modulus" else "peak_stress_pa"
        rr, bb = v["rigid"], v["bonded"]
        print(f"  {k[0]:12s} seed {k[1]} {k[2]:8s} {q}: {100 * (rr[q] / bb[q] - 1):+6.1f} %  "
              f"time {bb['run_time_s'] / rr['run_time_s']:.2f}x faster, "
              f"dt {rr['dt_s'] / bb['dt_s']:.2f}x")
    if a.json:
        Path(a.json).write_text(json.dumps({"U_s": U, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
