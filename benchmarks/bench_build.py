"""Build times and peak memory of the assembly stage at the paper's sizes.

    python benchmarks/bench_build.py            # both cases, each in a fresh process
    python benchmarks/bench_build.py --case rect

Cases: ``rect`` = the paper's 25 x 50 mm window at R = 0.127 mm (~22k disks) from a
synthetic section; ``idt`` = a 150 mm IDT disk at R = 0.127 mm (~315k disks). Each
stage is timed (synthesis, lattice, assemble, data file, coefficients, figure, the
whole model folder); peak memory is the Python heap peak (tracemalloc, includes numpy
arrays) of the assembly build and the process's maximum resident set size.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

CASES = {
    "rect": {"synth": {"width_mm": 25.0, "height_mm": 50.0}, "shape": "rect"},
    "idt": {"synth": {"diameter_mm": 150.0}, "shape": "disk"},
}


def run_case(name: str) -> dict:
    from hmadem.assembly.build import assemble, density_from_micro
    from hmadem.assembly.figures import plot_assembly
    from hmadem.assembly.lattice import hex_disk, hex_rect
    from hmadem.lmp.folder import write_model
    from hmadem.image.synth import SynthParams, synthesize
    from hmadem.lmp.coeffs import write_coefficients
    from hmadem.lmp.datafile import write_data
    from hmadem.materials import load_library
    from hmadem.micro import MicroOptions, mixture_micro

    case = CASES[name]
    r = 0.127e-3
    out: dict = {"case": name, "radius_m": r}
    t = time.perf_counter()
    sec = synthesize(SynthParams(target_fraction=0.5, seed=1, px_per_mm=10.0, **case["synth"]))
    out["synthesize_s"] = time.perf_counter() - t
    s = sec.m_per_px
    window = None
    if case["shape"] == "disk":
        d = case["synth"]["diameter_mm"] * 1e-3
        h, w = sec.labels.shape
        window = (0.5 * (w * s - d), 0.5 * (h * s - d), d, d)

    t = time.perf_counter()
    if case["shape"] == "disk":
        hex_disk(window[2], r)
    else:
        hex_rect(25e-3, 50e-3, r)
    out["lattice_s"] = time.perf_counter() - t

    micro = mixture_micro(load_library().mixture("ac5_neat"), MicroOptions(radius=r))
    kw = dict(radius=r, shape=case["shape"], window=window, density=density_from_micro(micro))
    t = time.perf_counter()
    assemble(sec.labels, s, **kw)
    out["assemble_first_s"] = time.perf_counter() - t  # includes importing scipy
    t = time.perf_counter()
    asm = assemble(sec.labels, s, **kw)
    out["assemble_s"] = time.perf_counter() - t
    tracemalloc.start()
    assemble(sec.labels, s, **kw)
    out["assemble_peak_heap_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    c = asm.counts()
    out.update({"atoms": c["atoms_total"], "bonds": c["bonds_total"],
                "aggregate_fraction": asm.meta["aggregate_fraction"],
                "true_fraction": sec.true_fraction})
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t = time.perf_counter()
        write_data(asm, tmp / "m.data")
        out["write_data_s"] = time.perf_counter() - t
        out["data_file_mb"] = (tmp / "m.data").stat().st_size / 2**20
        t = time.perf_counter()
        write_coefficients(tmp / "c.in", micro)
        out["write_coefficients_s"] = time.perf_counter() - t
        t = time.perf_counter()
        plot_assembly(asm, tmp / "m.png")
        out["plot_s"] = time.perf_counter() - t
        t = time.perf_counter()
        write_model(tmp / "model", asm, micro, {"benchmark": name})
        out["write_model_s"] = time.perf_counter() - t
    out["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", choices=sorted(CASES), help="run one case in this process")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.case:
        res = run_case(args.case)
        print(json.dumps(res))
        return 0
    results = []
    for name in CASES:
        proc = subprocess.run([sys.executable, __file__, "--case", name], capture_output=True,
                              text=True, check=True)
        results.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    keys = ["atoms", "bonds", "aggregate_fraction", "true_fraction", "synthesize_s", "lattice_s",
            "assemble_first_s", "assemble_s", "assemble_peak_heap_mb", "write_data_s", "data_file_mb",
            "write_coefficients_s", "plot_s", "write_model_s", "max_rss_mb"]
    print(f"{'':24s}" + "".join(f"{r['case']:>14s}" for r in results))
    for k in keys:
        cells = []
        for r in results:
            v = r[k]
            cells.append(f"{v:>14,d}" if isinstance(v, int) else f"{v:>14.3f}")
        print(f"{k:24s}" + "".join(cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
