"""Shared helpers of the speed benchmarks (benchmarks/speed_*.py; docs/speed.md).

build(dir, seed, mixture, radius_mm, aggregate, bond_model): a synthetic 25 x 50 mm
section (hmadem.image.synth, seeded) -> a model folder, cached by its arguments.
unit(): U of ../shared/bench/unit measured now (s).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CACHE = Path(os.environ.get("HMADEM_BENCH_DIR", "/tmp/hmadem_speed"))


def unit() -> float:
    lmp = Path(sys.executable).parent / "lmp"
    script = Path(os.environ.get("HMADEM_UNIT", "/work/shared/bench/unit"))
    out = subprocess.run([str(script), str(lmp)], capture_output=True, text=True, check=True).stdout
    return float(re.search(r"U = ([0-9.]+) s", out).group(1))


def build(seed: int = 1, mixture: str = "ac5_neat", radius_mm: float = 0.5,
          aggregate: str = "bonded", bond_model: str = "pfc", fraction: float = 0.5,
          width_mm: float = 25.0, height_mm: float = 50.0, damping_ratio: float = 0.1,
          tag: str = "") -> Path:
    from hmadem.assembly.build import assemble, density_from_micro
    from hmadem.lmp.folder import write_model
    from hmadem.image.synth import SynthParams, synthesize
    from hmadem.lmp.coeffs import CoeffOptions
    from hmadem.materials import load_library
    from hmadem.micro import MicroOptions, mixture_micro
    from dataclasses import replace

    name = (f"{mixture}_s{seed}_r{radius_mm:g}_{aggregate}_{bond_model}_f{fraction:g}"
            f"_{width_mm:g}x{height_mm:g}_z{damping_ratio:g}{tag}")
    d = CACHE / "models" / name
    if (d / "model.json").is_file():
        return d
    mix = load_library().mixture(mixture)
    sec = synthesize(SynthParams(width_mm=width_mm, height_mm=height_mm, target_fraction=fraction,
                                 seed=seed))
    r = radius_mm * 1e-3
    micro = mixture_micro(mix, MicroOptions(radius=r))
    asm = assemble(sec.labels, sec.m_per_px, radius=r, shape="rect")
    asm = replace(asm, density=density_from_micro(micro))
    d.parent.mkdir(parents=True, exist_ok=True)
    write_model(d, asm, micro, {"source": "benchmarks/speed_common.py", "seed": seed},
                mixture=mix, figure=False, overwrite=True, aggregate=aggregate,
                coeff_options=CoeffOptions(bond_model=bond_model, damping_ratio=damping_ratio))
    return d


class Timer:
    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *a):
        self.s = time.perf_counter() - self.t0
