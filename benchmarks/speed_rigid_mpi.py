"""fix rigid against fix rigid/small on the paper-size rigid model (25 x 50 mm,
R = 0.127 mm, pfc bonds): per-step cost on 1 and 2 MPI ranks, ghost disks per rank, the
2-rank speed-up, and that both give the same forces; U measured in the same run.

    python benchmarks/speed_rigid_mpi.py [--steps 2000] [--repeat 2]

fix rigid/small keeps each body on one rank, so the ghost cutoff must cover the largest
stone; fix rigid (the decks' default, ``-var rigid_global 1``) sums the bodies over all
ranks and needs only the disks' own cutoff (docs/speed.md, "MPI").
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_common import build, unit  # noqa: E402
from speed_paper import loop_time  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    from hmadem.lmp.timestep import model_timestep

    d = build(radius_mm=0.127, aggregate="rigid")
    dt = model_timestep(d).dt_s
    u0 = unit()
    rows = [(k, g, n, loop_time(d, dt, n, a.steps, f"rigid_global{g}", extra={"rigid_global": g}))
            for k in range(a.repeat) for g in (0, 1) for n in (1, 2)]
    u1 = unit()
    print(f"U = {0.5 * (u0 + u1):.1f} s (before {u0:.1f}, after {u1:.1f}); paper-size rigid model, "
          f"{a.steps} steps of in.uniaxial, dt {dt:.3g} s")
    same = len({r[3]["plate_forces"] for r in rows}) == 1
    print(f"plate forces after the run identical in every run: {same}")
    for k in range(a.repeat):
        for g, name in ((0, "rigid/small"), (1, "rigid")):
            one, two = (next(r[3] for r in rows if r[:3] == (k, g, n)) for n in (1, 2))
            print(f"  repetition {k + 1} fix {name:11s}: 1 rank {1e3 * one['per_step_s']:.2f} ms/step, "
                  f"2 ranks {1e3 * two['per_step_s']:.2f} ms/step ({two['nghost_ave']:.0f} ghosts per rank), "
                  f"speed-up {one['per_step_s'] / two['per_step_s']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
