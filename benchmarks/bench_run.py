"""Cost of the virtual tests on this machine. Not a test: it prints numbers.

    python benchmarks/bench_run.py                 # all parts
    python benchmarks/bench_run.py --parts steps,overhead
    python benchmarks/bench_run.py --parts paper --paper-rate 0.05 --nprocs 2

Parts:

- ``steps``: particle-steps per second of a fixed-length uniaxial run (plain deck,
  LAMMPS loop time summed over the chunks), serial and with 2 MPI ranks, on a
  two-phase model of the paper's size class (``--steps-model``: 25 x 50 mm at
  R = 0.127 mm, about 22k disks, by default).
- ``overhead``: the same run through the Python driver (hmadem.lmp.driver) and
  through plain ``lmp -in`` (same deck, same variables): wall times and the driver's
  overhead in per cent (target <= 3 %).
- ``paper``: the paper-size specimen (25 x 50 mm at R = 0.127 mm, ~22k disks)
  compressed to failure with the default settings (or ``--paper-rate``,
  ``--density-scaling``): wall time, steps, imbalance at the peak, quasi-static flag.

Models are built once in ``--work`` (default: a temporary folder) from a seeded
synthetic section with hmadem's own builders.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def build(out: Path, width_mm: float, height_mm: float, radius_m: float, seed: int = 1) -> Path:
    if (out / "model.json").is_file():
        return out
    from hmadem.assembly import assemble
    from hmadem.lmp.folder import write_model
    from hmadem.image.synth import SynthParams, synthesize
    from hmadem.materials import load_library
    from hmadem.micro import MicroOptions, mixture_micro

    sec = synthesize(SynthParams(width_mm=width_mm, height_mm=height_mm, target_fraction=0.5,
                                 seed=seed, px_per_mm=max(10.0, 2.0 / (radius_m * 1e3))))
    mix = load_library().mixture("ac5_neat")
    asm = assemble(sec.labels, sec.m_per_px, radius=radius_m,
                   density={"aggregate": mix.aggregate.density, "matrix": mix.matrix.density})
    write_model(out, asm, mixture_micro(mix, MicroOptions(radius=radius_m)), {"bench": True},
                mixture=mix, figure=False)
    return out


def loop_time(log: Path) -> tuple[float, int]:
    """Sum of LAMMPS's 'Loop time' over the runs of a log, and the steps they made."""
    total, steps = 0.0, 0
    for m in re.finditer(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps", log.read_text()):
        total += float(m.group(1))
        steps += int(m.group(2))
    return total, steps


def fixed_run_variables(model: Path, work: Path, chunks: int, nout: int) -> dict:
    """Deck variables of a fixed-length run (a driver run of 1 chunk gives them)."""
    from hmadem.lmp.driver import RunSettings, run_protocol

    probe = work / "probe"
    shutil.rmtree(probe, ignore_errors=True)
    run_protocol("uniaxial", model, probe, RunSettings(progress=False, max_chunks=1, nout=nout,
                                                       restart_every_chunks=0))
    v = json.loads((probe / "run.json").read_text())["deck_variables"]
    v["max_chunks"] = str(chunks)
    return v


def run_plain(variables: dict, out: Path, nprocs: int) -> tuple[float, float, int]:
    from hmadem.lmp.engine import run_deck

    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    v = dict(variables, out=str(out))
    t = time.perf_counter()
    run_deck(v["decks"] + "/in.uniaxial", variables=v, log=out / "log.lammps", nprocs=nprocs)
    wall = time.perf_counter() - t
    lt, steps = loop_time(out / "log.lammps")
    return wall, lt, steps


def part_steps(args, model: Path, work: Path) -> dict:
    natoms = json.loads((model / "model.json").read_text())["counts"]["atoms_total"]
    v = fixed_run_variables(model, work, args.chunks, args.nout)
    out = {}
    for n in (1, 2):
        wall, lt, steps = run_plain(v, work / f"steps_np{n}", n)
        out[f"np{n}"] = {"natoms": natoms, "steps": steps, "loop_time_s": lt, "wall_s": wall,
                         "particle_steps_per_s": natoms * steps / lt,
                         "us_per_particle_step": 1e6 * lt / (natoms * steps)}
        print(f"steps  np={n}: {natoms} atoms x {steps} steps, loop {lt:.2f} s, wall {wall:.2f} s "
              f"-> {natoms * steps / lt / 1e6:.3f} M particle-steps/s "
              f"({1e6 * lt / (natoms * steps):.3f} us per particle-step)", flush=True)
    out["speedup_np2"] = out["np2"]["particle_steps_per_s"] / out["np1"]["particle_steps_per_s"]
    return out


def part_overhead(args, model: Path, work: Path) -> dict:
    from hmadem.lmp.driver import RunSettings, run_protocol

    v = fixed_run_variables(model, work, args.chunks, args.nout)
    res = {}
    for rep in range(args.repeat):
        wall_p, lt_p, steps = run_plain(v, work / "ovh_plain", 1)
        d = work / "ovh_driver"
        shutil.rmtree(d, ignore_errors=True)
        t = time.perf_counter()
        rec = run_protocol("uniaxial", model, d, RunSettings(
            progress=False, max_chunks=args.chunks, nout=args.nout, restart_every_chunks=0))
        wall_d = time.perf_counter() - t
        lt_d, steps_d = loop_time(d / "log.lammps")
        assert steps_d == steps, (steps_d, steps)
        res.setdefault("plain_wall_s", []).append(wall_p)
        res.setdefault("driver_wall_s", []).append(wall_d)
        res.setdefault("plain_loop_s", []).append(lt_p)
        res.setdefault("driver_loop_s", []).append(lt_d)
        res["driver_timestep_analysis_s"] = rec.info["run_time_s"] - rec.info["lammps_loop_time_s"]
    best = {k: min(v_) for k, v_ in res.items() if isinstance(v_, list)}
    res["overhead_wall_percent"] = 100 * (best["driver_wall_s"] / best["plain_wall_s"] - 1)
    res["overhead_loop_percent"] = 100 * (best["driver_loop_s"] / best["plain_loop_s"] - 1)
    print(f"overhead: plain lmp {best['plain_wall_s']:.2f} s wall ({best['plain_loop_s']:.2f} s loop), "
          f"driver {best['driver_wall_s']:.2f} s wall ({best['driver_loop_s']:.2f} s loop): "
          f"{res['overhead_wall_percent']:+.1f} % wall, {res['overhead_loop_percent']:+.1f} % loop",
          flush=True)
    return res


def part_paper(args, model: Path, work: Path) -> dict:
    settings = {"progress": sys.stderr.isatty(), "density_scaling": args.density_scaling}
    if args.paper_rate:
        settings["rate_m_s"] = args.paper_rate
    out = work / f"paper_np{args.nprocs}_{args.paper_rate or 'default'}"
    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "hmadem.cli", "run", "uniaxial", str(model), "-o", str(out),
           "--json", "--np", str(args.nprocs)]
    if args.paper_rate:
        cmd += ["--rate-m-s", str(args.paper_rate)]
    if args.density_scaling:
        cmd += ["--density-scaling"]
    if not settings["progress"]:
        cmd += ["--no-progress"]
    t = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if proc.returncode:
        print(proc.stderr[-2000:], file=sys.stderr)
        return {"error": proc.stderr[-2000:]}
    r = json.loads(proc.stdout)
    keep = ("peak_stress_pa", "strain_at_peak", "imbalance_at_peak", "imbalance_max",
            "ke_ratio_at_peak", "quasi_static", "steps", "dt_s", "run_time_s",
            "particle_steps_per_s", "n_particles", "nprocs", "rate_m_s", "stopped_by")
    res = {k: r.get(k) for k in keep}
    res["wall_s"] = wall
    print(f"paper: {r['n_particles']} atoms, {r['steps']} steps of {r['dt_s']:.3g} s at "
          f"{r['rate_m_s']} m/s on {r['nprocs']} rank(s): {wall:.0f} s wall; peak "
          f"{r['peak_stress_pa'] / 1e6:.3f} MPa, imbalance at peak "
          f"{100 * r['imbalance_at_peak']:.2f} % (quasi-static: {r['quasi_static']})", flush=True)
    return res


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--parts", default="steps,overhead,paper")
    p.add_argument("--work", help="folder for models and runs (kept)")
    p.add_argument("--steps-model", default="25x50@0.127", help="WxH@R in mm for steps/overhead")
    p.add_argument("--chunks", type=int, default=10, help="chunks of the fixed-length runs")
    p.add_argument("--nout", type=int, default=200, help="steps per chunk of the fixed-length runs")
    p.add_argument("--repeat", type=int, default=2, help="repetitions of the overhead pair")
    p.add_argument("--paper-rate", type=float, default=None, help="plate speed, m/s (default: hmadem's)")
    p.add_argument("--density-scaling", action="store_true")
    p.add_argument("--nprocs", type=int, default=2)
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = p.parse_args(argv)

    work = Path(args.work) if args.work else Path(tempfile.mkdtemp(prefix="hmadem-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    m = re.fullmatch(r"([0-9.]+)x([0-9.]+)@([0-9.]+)", args.steps_model)
    if not m:
        p.error("--steps-model must look like 25x50@0.127 (mm)")
    w, h, r = (float(g) for g in m.groups())
    t = time.perf_counter()
    model = build(work / f"model_{w:g}x{h:g}_{r:g}", w, h, r * 1e-3)
    print(f"model {model.name}: built in {time.perf_counter() - t:.1f} s", flush=True)
    paper = build(work / "model_25x50_0.127", 25.0, 50.0, 0.127e-3)
    figures: dict = {"work": str(work)}
    for part in args.parts.split(","):
        part = part.strip()
        if part == "steps":
            figures["steps"] = part_steps(args, model, work)
        elif part == "overhead":
            figures["overhead"] = part_overhead(args, model, work)
        elif part == "paper":
            figures["paper"] = part_paper(args, paper, work)
        else:
            p.error(f"unknown part {part!r}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    print(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
