"""The paper-size specimen (25 x 50 mm, R = 0.127 mm, ~22k disks): per-step cost
serial and on 2 MPI ranks, bonded vs rigid aggregates (pfc bonds), the time step of
each, the domain decomposition, and the estimated time of a compression to failure
and of the modulus test, all with U measured in the same run.

    python benchmarks/speed_paper.py [--steps 1000] [--t-fail-s S] [--t-mod-s S]

The full runs are not made here (they take tens of U); their cost is the per-step
cost times the steps: t_fail_s (physical time to the end of the uniaxial test) and
t_mod_s (the modulus cycle), by default those of the 25 x 50 mm section at R = 0.5 mm
(the same physical times at any R: the plate speed and strains do not depend on R).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_common import CACHE, ROOT, build, unit  # noqa: E402


def loop_time(model: Path, dt: float, nprocs: int, steps: int, tag: str,
              extra: dict | None = None) -> dict:
    """``steps`` steps of in.uniaxial on ``model`` (``extra``: more deck variables): the
    loop time per step, the decomposition and ghosts, the bond kernel's probe, and the
    plate forces at the end (to compare runs)."""
    from hmadem.lmp.engine import run_deck
    from hmadem.lmp.plugin import ensure_plugin

    out = CACHE / "paper" / f"{model.name}_{tag}_np{nprocs}"
    out.mkdir(parents=True, exist_ok=True)
    log = out / "log.lammps"
    v = {"data": model / "model.data", "coeffs": model / "coeffs.in", "out": out, "dt": dt,
         "decks": ROOT / "lammps_inputs", "bond_model": "pfc", "plugin": ensure_plugin(),
         "nchunk": steps, "nout": 500, "max_chunks": 1, "rate_m_s": 0.02, **(extra or {})}
    t0 = time.perf_counter()
    run_deck(ROOT / "lammps_inputs" / "in.uniaxial", variables=v, log=log, nprocs=nprocs)
    wall = time.perf_counter() - t0
    text = log.read_text()
    loop = float(re.findall(r"Loop time of ([0-9.eE+-]+) on", text)[-1])
    grid = re.findall(r"(\d+ by \d+ by \d+) MPI processor grid", text)
    ghosts = re.findall(r"Nghost:\s+([0-9.]+) ave\s+([0-9.]+) max", text)
    ghost = re.findall(r"comm_modify vel yes cutoff ([0-9.eE+-]+)", text)
    bond = float(re.findall(r"^Bond\s+\|\s+[0-9.eE+-]+\s+\|\s+([0-9.eE+-]+)", text, re.M)[-1])
    nb = int(re.findall(r"^\s+(\d+) bonds$", text, re.M)[0])
    forces = re.findall(r"^\s*\d+\s+\S+\s+\d+\s+(\S+)\s+(\S+)", text, re.M)
    return {"loop_s": loop, "per_step_s": loop / steps, "wall_s": wall,
            # machine-speed probe of this very run: the bond kernel's time per bond-step
            # (same code in every run; under load it swings 3x between runs)
            "bond_ns_per_bond_step": 1e9 * bond / (nb * steps) / nprocs,
            "grid": grid[-1] if grid else "?", "nghost_ave": float(ghosts[-1][0]) if ghosts else None,
            "ghost_cutoff_m": float(ghost[-1]) if ghost else None,
            "plate_forces": forces[-1] if forces else None}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--t-fail-s", type=float, default=None)
    ap.add_argument("--t-mod-s", type=float, default=None)
    ap.add_argument("--radius-mm", type=float, default=0.127)
    ap.add_argument("--aggregates", nargs="+", default=["rigid", "bonded"])
    ap.add_argument("--repeat", type=int, default=2, help="interleaved repetitions")
    a = ap.parse_args()
    from hmadem.lmp.timestep import model_timestep

    t_fail, t_mod = a.t_fail_s, a.t_mod_s
    if t_fail is None or t_mod is None:
        from hmadem import protocols

        d = build(radius_mm=0.5, aggregate="rigid")
        u = protocols.uniaxial(d, CACHE / "paper" / "r05_uniaxial", overwrite=True, progress=False)
        m = protocols.modulus(d, CACHE / "paper" / "r05_modulus", overwrite=True, progress=False)
        t_fail = t_fail or u.steps * u.dt_s
        t_mod = t_mod or m.steps * m.dt_s
        print(f"R = 0.5 mm reference (rigid): uniaxial {u.steps} steps x {u.dt_s:.3g} s = "
              f"{t_fail:.4g} s (quasi-static {u.quasi_static}); modulus {m.steps} steps = {t_mod:.4g} s")
    U0 = unit()
    import json

    models = {}
    for agg in a.aggregates:
        t0 = time.perf_counter()
        d = build(radius_mm=a.radius_mm, aggregate=agg)
        tb = time.perf_counter() - t0
        t0 = time.perf_counter()
        rep = model_timestep(d)
        models[agg] = (d, rep, tb, time.perf_counter() - t0,
                       json.loads((d / "model.json").read_text()))
    rows = []
    for k in range(a.repeat):
        for n in (1, 2):
            for agg, (d, rep, tb, tt, side) in models.items():
                r = loop_time(d, rep.dt_s, n, a.steps, agg)
                r.update({"aggregate": agg, "np": n, "dt_s": rep.dt_s, "disks": side["counts"]["atoms_total"],
                          "bonds": side["counts"]["bonds_total"], "build_s": tb, "timestep_s": tt,
                          "dt_undamped_s": rep.dt_undamped_s, "dt_critical_s": rep.dt_critical_s})
                rows.append(r)
    U1 = unit()
    U = 0.5 * (U0 + U1)
    print(f"U = {U:.1f} s (before {U0:.1f}, after {U1:.1f}); R = {a.radius_mm} mm, 25 x 50 mm, "
          f"pfc bonds; {a.steps} steps of in.uniaxial per measurement")
    print(f"{'agg':6s} {'np':>2s} {'disks':>6s} {'bonds':>6s} {'dt ns':>6s} {'us/step':>8s} "
          f"{'grid':>10s} {'ghost mm':>8s} {'Nghost':>7s} {'probe ns':>8s} {'fail s':>8s} {'fail U':>7s} {'mod s':>7s} {'mod U':>6s}")
    for r in rows:
        nf, nm = t_fail / r["dt_s"], t_mod / r["dt_s"]
        f_s, m_s = nf * r["per_step_s"], nm * r["per_step_s"]
        print(f"{r['aggregate']:6s} {r['np']:2d} {r['disks']:6d} {r['bonds']:6d} {r['dt_s'] * 1e9:6.2f} "
              f"{r['per_step_s'] * 1e6:8.0f} {r['grid']:>10s} {1e3 * (r['ghost_cutoff_m'] or 0):8.2f} "
              f"{r['nghost_ave'] or 0:7.0f} {r['bond_ns_per_bond_step']:8.0f} {f_s:8.0f} {f_s / U:7.2f} {m_s:7.0f} {m_s / U:6.2f}")
    for agg in models:
        mine = [r for r in rows if r["aggregate"] == agg]
        for k in range(a.repeat):
            p1 = [r for r in mine if r["np"] == 1][k]["per_step_s"]
            p2 = [r for r in mine if r["np"] == 2][k]["per_step_s"]
            print(f"  {agg}: repetition {k + 1}: np 2 speed-up {p1 / p2:.2f}x")
    for r in rows[:len(models)]:
        print(f"  {r['aggregate']}: build {r['build_s']:.1f} s, time-step analysis {r['timestep_s']:.1f} s, "
              f"dt_critical {r['dt_critical_s']:.3g} s (undamped {r['dt_undamped_s']:.3g} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
