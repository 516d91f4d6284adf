"""What `hmadem demo` would cost with the speed levers: the demo's section (seed 1,
fraction 0.5, 25 x 50 mm, ac5_neat, uncalibrated), its modulus test and its
compression at the demo's 0.0125 m/s, at a chosen R, aggregate and bond model.
demo.py itself is not changed (its defaults are the lead's call).

    python benchmarks/speed_demo.py [--radius-mm 0.25] [--aggregate rigid] [--bond-model pfc]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_common import CACHE, build, unit  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--radius-mm", type=float, default=0.25)
    ap.add_argument("--aggregate", default="rigid")
    ap.add_argument("--bond-model", default="pfc")
    a = ap.parse_args()
    from hmadem import protocols

    u0 = unit()
    t0 = time.perf_counter()
    d = build(seed=1, radius_mm=a.radius_mm, aggregate=a.aggregate, bond_model=a.bond_model)
    t_build = time.perf_counter() - t0
    tag = f"demo_r{a.radius_mm:g}_{a.aggregate}_{a.bond_model}"
    m = protocols.modulus(d, CACHE / "runs" / f"{tag}_modulus", overwrite=True, progress=False)
    u = protocols.uniaxial(d, CACHE / "runs" / f"{tag}_uniaxial", overwrite=True, progress=False,
                           rate_m_s=0.0125)
    total = time.perf_counter() - t0
    u1 = unit()
    U = 0.5 * (u0 + u1)
    print(f"U = {U:.1f} s (before {u0:.1f}, after {u1:.1f}); demo section at R = {a.radius_mm} mm, "
          f"aggregate {a.aggregate}, {a.bond_model} bonds, {m.n_particles} disks")
    print(f"  build {t_build:.1f} s; modulus {m.run_time_s:.1f} s ({m.steps} steps of {m.dt_s:.3g} s, "
          f"E = {m.modulus_pa / 1e6:.0f} MPa, quasi-static {m.quasi_static}); uniaxial "
          f"{u.run_time_s:.1f} s ({u.steps} steps, S = {u.peak_stress_pa / 1e6:.3f} MPa, quasi-static "
          f"{u.quasi_static}, imbalance at peak {100 * u.imbalance_at_peak:.2f} %)")
    print(f"  total {total:.1f} s = {total / U:.2f} U (the demo adds its section synthesis and "
          f"report, a few seconds)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
