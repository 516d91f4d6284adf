"""Post-processing of a paper-sized run: read a 20k-disk, 50-frame run, make every figure.

    python benchmarks/bench_post.py                 # lattice run written by LAMMPS
    python benchmarks/bench_post.py --source driver # a real run of hmadem.lmp.driver
    python benchmarks/bench_post.py --json          # the timings as JSON

The run folder is generated on the fly, once, and cached under the temp folder
(``--regen`` rebuilds it): ``lattice`` = tests/data/post/make_lattice_run.py on a
141 x 142 hex lattice (20,022 disks, ~59k bonds, a fast plate so bonds break),
dumps every 10 steps (50 frames of particles, intact bonds and neighbour pairs,
``%.10g`` as the runner's decks); ``driver`` = ``hmadem build --synthetic`` 25 x 50 mm
(~22k disks) run by :func:`hmadem.lmp.driver.run_protocol` for 50 dump intervals.
Generation is not timed. Timed, in this order, in one process:

- open: the run folder and the header index of every dump
- frames: all particle frames through MDAnalysis (float64 arrays per frame)
- bonds / contacts: every frame of the ``dump local`` files (pandas)
- summary: :func:`hmadem.post.summary.summarize_run`
- one line per figure, drawn and encoded as PNG (force chains at the peak frame)
- report: the whole HTML report (draws its figures again)

Target: open + frames + bonds + summary + figures <= 20 s on one core.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 20.0


def lattice_run(cache: Path, regen: bool) -> Path:
    out = cache / "lattice_141x142_50f"
    if out.is_dir() and (out / "results.json").is_file() and not regen:
        return out
    sys.path.insert(0, str(ROOT / "tests" / "data" / "post"))
    from make_lattice_run import write_lattice_run

    import shutil

    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    write_lattice_run(out, nx=141, ny=142, radius=1.27e-4, n_frames=50, steps=490,
                      series_every=10, plate_speed=2.0, dt=1e-7, float_format="%.10g",
                      record_positions=False, strength_n=40.0)
    print(f"(generated {out} with LAMMPS in {time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return out


def driver_run(cache: Path, regen: bool) -> Path:
    out = cache / "driver_25x50"
    if out.is_dir() and (out / "timeseries.csv").is_file() and not regen:
        return out
    import shutil

    from hmadem.lmp.driver import RunSettings, run_protocol

    shutil.rmtree(out, ignore_errors=True)
    model = cache / "driver_model_25x50"
    shutil.rmtree(model, ignore_errors=True)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hmadem.cli", "build", "--synthetic", "--width-mm", "25",
                    "--height-mm", "50", "--seed", "1", "--no-figure", "-o", str(model)], check=True)
    run_protocol("uniaxial", model, out,
                 RunSettings(nout=10, nevery=1, chunk_rows=1, max_chunks=49, dump_every=10,
                             bond_dump_every=10, restart_every_chunks=0, progress=False))
    print(f"(generated {out} with the driver in {time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    return out


def bench(run_dir: Path) -> dict:
    from hmadem.post import figures as F
    from hmadem.post import quantities as q
    from hmadem.post import summary as S
    from hmadem.post.report import run_report
    from hmadem.post.run import open_run, read_local_dump

    t: dict[str, float] = {}
    sizes: dict[str, int] = {}

    def lap(name, t0):
        t[name] = time.perf_counter() - t0

    t0 = time.perf_counter()
    run = open_run(run_dir)
    for role in ("particles", "bonds", "contacts", "broken"):
        if run.has(role) and role != "broken":
            run.dump_index(role)
    lap("open + dump headers", t0)

    t0 = time.perf_counter()
    n = run.n_frames
    atoms = 0
    for i in range(n):
        fr = run.frame(i)
        atoms += len(fr.ids)
    lap(f"frames: {n} x {len(fr.ids)} disks (MDAnalysis)", t0)
    sizes.update(frames=n, disks=len(fr.ids))

    for role in ("bonds", "contacts"):
        if run.has(role):
            t0 = time.perf_counter()
            df = read_local_dump(run.dump_index(role))
            lap(f"{role}: all frames ({len(df):,} rows)", t0)
            sizes[f"{role}_rows"] = len(df)

    t0 = time.perf_counter()
    s = S.summarize_run(run)
    lap("summary (moduli, cracks, coordination, forces)", t0)

    t0 = time.perf_counter()
    figs = S.run_figures(run, summary=s)
    lap("figures: build all of one run", t0)
    for name, fig in figs.items():
        t0 = time.perf_counter()
        F.figure_bytes(fig, "png", dpi=100)
        lap(f"figure {name}: PNG", t0)
    t0 = time.perf_counter()
    bf = S.batch_figures([s], {run.name: run.curve()})
    for name, fig in bf.items():
        F.figure_bytes(fig, "png", dpi=100)
    lap(f"batch figures ({', '.join(bf)}): build + PNG", t0)
    t0 = time.perf_counter()
    fr, pairs = S.frame_pairs(run, S.peak_frame(run))
    seg, f = q.force_segments(fr.ids, fr.x, fr.y, pairs["id1"].to_numpy(), pairs["id2"].to_numpy(),
                              pairs["force_n"].to_numpy())
    F.figure_bytes(F.force_chains(seg, f), "svg")
    lap(f"force chains as SVG ({len(seg):,} lines, rasterized)", t0)
    sizes["force_chain_lines"] = len(seg)

    total = sum(t.values())
    t0 = time.perf_counter()
    html = run_report(run, summary=s)
    lap("HTML report (figures drawn again)", t0)
    sizes["report_bytes"] = len(html)
    return {"run": str(run_dir), "timings_s": t, "total_without_report_s": total,
            "target_s": TARGET_S, "sizes": sizes,
            "broken_bonds": s.get("broken_bonds_total"), "peak_stress_pa": s.get("peak_stress_pa")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source", choices=("lattice", "driver"), default="lattice")
    ap.add_argument("--cache", default=str(Path(tempfile.gettempdir()) / "hmadem-bench-post"))
    ap.add_argument("--regen", action="store_true", help="regenerate the run folder")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    run_dir = (lattice_run if args.source == "lattice" else driver_run)(cache, args.regen)
    res = bench(run_dir)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"run folder: {res['run']}  ({res['sizes']})")
    w = max(len(k) for k in res["timings_s"])
    for k, v in res["timings_s"].items():
        print(f"  {k:<{w}}  {v:7.2f} s")
    tot = res["total_without_report_s"]
    print(f"  {'read + summary + all figures':<{w}}  {tot:7.2f} s   (target <= {TARGET_S:.0f} s: "
          f"{'OK' if tot <= TARGET_S else 'OVER'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
