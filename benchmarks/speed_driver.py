"""Driver overhead: `hmadem run modulus MODEL` against plain `lmp -in in.modulus` with
the same deck variables (the driver's run.json), on the demo section, interleaved.
CPU time of each child process (getrusage), which the other users of shared cores
disturb far less than wall time, and the sum of LAMMPS's loop times.

    python benchmarks/speed_driver.py [--radius-mm 0.5] [--aggregate rigid] [--repeat 2]
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_common import CACHE, ROOT, build  # noqa: E402


def child_cpu(cmd, cwd=None) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=cwd)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def loops(log: Path) -> float:
    return sum(float(x) for x in re.findall(r"Loop time of ([0-9.eE+-]+) on", log.read_text()))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--radius-mm", type=float, default=0.5)
    ap.add_argument("--aggregate", default="rigid")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    d = build(seed=1, radius_mm=a.radius_mm, aggregate=a.aggregate)
    exe = Path(sys.executable).parent
    rows = []
    for k in range(a.repeat):
        out = CACHE / "driver" / f"drv{k}"
        c_drv = child_cpu([str(exe / "hmadem"), "run", "modulus", str(d), "-o", str(out),
                           "--overwrite", "--no-progress"])
        v = json.loads((out / "run.json").read_text())["deck_variables"]
        plain = CACHE / "driver" / f"plain{k}"
        plain.mkdir(parents=True, exist_ok=True)
        for f in plain.iterdir():
            f.unlink()
        v["out"] = str(plain)
        cmd = [str(exe / "lmp"), "-nocite", "-in", str(ROOT / "lammps_inputs" / "in.modulus"),
               "-log", str(plain / "log.lammps"), "-screen", "none"]
        for key, val in v.items():
            if key != "driver":
                cmd += ["-var", key, str(val)]
        c_lmp = child_cpu(cmd)
        rows.append((c_drv, c_lmp, loops(out / "log.lammps"), loops(plain / "log.lammps")))
        print(f"repetition {k + 1}: CPU driver {c_drv:.1f} s, plain lmp {c_lmp:.1f} s "
              f"(+{100 * (c_drv / c_lmp - 1):.1f} %); LAMMPS loop time driver "
              f"{rows[-1][2]:.1f} s, plain {rows[-1][3]:.1f} s")
    cd, cl = sum(r[0] for r in rows), sum(r[1] for r in rows)
    print(f"total CPU: driver {cd:.1f} s, plain {cl:.1f} s: overhead {100 * (cd / cl - 1):+.1f} % "
          f"(the driver's includes Python start-up, the time-step analysis and the analysis "
          f"of the series; the plain deck takes dt as given)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
