"""A stand-in point runner for testing the sweep machinery without LAMMPS.

Importable by the worker processes through PYTHONPATH (see conftest.py). It logs each
invocation, writes a partial results.json first (which must never become visible),
sleeps ``FAKE_RUNNER_DELAY`` seconds, then writes the final one. Seed 13 fails.
"""

import json
import os
import time
from pathlib import Path


def run(config, workdir, *, ranks=1, resume=True):
    workdir = Path(workdir)
    out = workdir / "outputs"
    out.mkdir(parents=True, exist_ok=True)
    with open(workdir.parent / "fake_invocations.log", "a") as fh:
        fh.write(f"{os.getpid()}\n")
    if config.section.seed == 13:
        raise ValueError("section seed 13 is impossible here")
    resumed = resume and (out / "checkpoint.restart").exists()
    (out / "checkpoint.restart").write_text("half way")
    (out / "results.json").write_text('{"partial": tru')  # a torn file, on purpose
    time.sleep(float(os.environ.get("FAKE_RUNNER_DELAY", "0")))
    v_i = config.section.fraction
    results = {"modulus_pa": 1e6 * config.e_am_mpa * (1 + v_i) + config.section.seed,
               "peak_stress_pa": 1e3 * config.e_am_mpa * v_i, "resumed": resumed}
    (out / "results.json").write_text(json.dumps(results))
    return {"v_i": v_i, **results}
