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
import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_common import CACHE, ROOT, build, unit  # noqa: E402


def loop(model: Path, dt: float, nprocs: int, steps: int, rigid_global: int) -> dict:
    from hmadem.lmp.engine import run_deck
    from hmadem.lmp.plugin import ensure_plugin

    out = CACHE / "paper" / f"rigid_global{rigid_global}_np{nprocs}"
    out.mkdir(parents=True, exist_ok=True)
    v = {"data": model / "model.data", "coeffs": model / "coeffs.in", "out": out, "dt": dt,
         "decks": ROOT / "lammps_inputs", "bond_model": "pfc", "plugin": ensure_plugin(),
         "nchunk": steps, "nout": 500, "max_chunks": 1, "rate_m_s": 0.02,
         "rigid_global": rigid_global}
    run_deck(ROOT / "lammps_inputs" / "in.uniaxial", variables=v, log=out / "log.lammps", nprocs=nprocs)
    text = (out / "log.lammps").read_text()
    ghosts = re.findall(r"Nghost:\s+([0-9.]+) ave", text)
    forces = re.findall(r"^\s*\d+\s+\S+\s+\d+\s+(\S+)\s+(\S+)", text, re.M)
    return {"per_step_s": float(re.findall(r"Loop time of ([0-9.eE+-]+) on", text)[-1]) / steps,
            "ghosts": float(ghosts[-1]) if ghosts else 0.0, "forces": forces[-1] if forces else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    from hmadem.lmp.timestep import model_timestep

    d = build(radius_mm=0.127, aggregate="rigid")
    dt = model_timestep(d).dt_s
    u0 = unit()
    rows = [(k, g, n, loop(d, dt, n, a.steps, g)) for k in range(a.repeat) for g in (0, 1) for n in (1, 2)]
    u1 = unit()
    print(f"U = {0.5 * (u0 + u1):.1f} s (before {u0:.1f}, after {u1:.1f}); paper-size rigid model, "
          f"{a.steps} steps of in.uniaxial, dt {dt:.3g} s")
    same = len({r[3]["forces"] for r in rows}) == 1
    print(f"plate forces after the run identical in every run: {same}")
    for k in range(a.repeat):
        for g, name in ((0, "rigid/small"), (1, "rigid")):
            one, two = (next(r[3] for r in rows if r[:3] == (k, g, n)) for n in (1, 2))
            print(f"  repetition {k + 1} fix {name:11s}: 1 rank {1e3 * one['per_step_s']:.2f} ms/step, "
                  f"2 ranks {1e3 * two['per_step_s']:.2f} ms/step ({two['ghosts']:.0f} ghosts per rank), "
                  f"speed-up {one['per_step_s'] / two['per_step_s']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
