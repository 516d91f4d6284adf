"""Regenerate ``driver_run/``: a real run folder of the virtual-test runner, tiny.

A 2 x 2.5 mm synthetic section (90 disks with the plates, seed 2) built by
``hmadem build`` and compressed to failure by :func:`hmadem.lmp.driver.run_protocol`
(uniaxial, 3 particle/bond dump frames). Only the files :mod:`hmadem.post` reads are
kept (no restarts, no log: log.lammps is git-ignored), the model folder goes to
``driver_run/model`` and run.json's absolute ``model_dir`` is replaced by ``model``.
A head of the ``fix ave/time`` file is kept as ``timeseries_head.txt`` beside it.

    python tests/data/post/make_driver_run.py
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent
KEEP = ("run.json", "timeseries.csv", "broken_bonds.txt", "particles.lammpstrj", "bonds.dump")


def main() -> None:
    from hmadem.lmp.driver import RunSettings, run_protocol

    out = HERE / "driver_run"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        subprocess.run([sys.executable, "-m", "hmadem.cli", "build", "--synthetic", "--width-mm", "2",
                        "--height-mm", "2.5", "--seed", "2", "--no-figure", "-o", str(tmp / "m")],
                       check=True, capture_output=True)
        run_protocol("uniaxial", tmp / "m", tmp / "r",
                     RunSettings(dump_every=1500, bond_dump_every=1500, max_strain=0.02,
                                 restart_every_chunks=0, progress=False))
        shutil.rmtree(out, ignore_errors=True)
        (out / "model").mkdir(parents=True)
        for f in KEEP:
            shutil.copy(tmp / "r" / f, out / f)
        for f in ("model.data", "coeffs.in", "model.json"):
            shutil.copy(tmp / "m" / f, out / "model" / f)
        rj = json.loads((out / "run.json").read_text())
        rj["model_dir"] = "model"
        (out / "run.json").write_text(json.dumps(rj, indent=2) + "\n")
        lines = (tmp / "r" / "timeseries.txt").read_text().splitlines(keepends=True)
        (HERE / "timeseries_head.txt").write_text("".join(lines[:12]))
    print(f"wrote {out}")


if __name__ == "__main__":  # pragma: no cover
    main()
