"""Fault injection (issue 25, deliverable 5): a pfc compression on 2 MPI ranks killed
with SIGKILL at three seeded random points, resumed each time with --resume, ends as
the uninterrupted run does.

The model: a seeded two-phase synthetic section 6 x 12 mm at R = 0.25 mm (339 disks,
856 bonds: contact bonds in the aggregate and the matrix, parallel bonds at the
interface), bond_style hmadem/pfc, the default settings (damping ratio 0.1: the fast
path with dashpots), compression to failure, a restart every chunk. Each kill sends
SIGKILL to every process of the run at once (the `hmadem run` parent, mpirun, its proxy
and both ranks: nothing is told, nothing flushes), at a seeded random time after the run
passed a seeded random step, one in each third of the run.

What must hold:
- every resume starts from a restart the killed run published, and the last attempt
  finishes (status done, stopped at the peak's fall);
- the peak stress, its strain and the break records (step, type, atoms, mode of each)
  are the uninterrupted run's. Tolerance: a resumed 2-rank run is a new LAMMPS: atoms are
  redistributed and neighbour and bond lists rebuilt from the restart, so forces may be
  summed in another order and differ in the last bits, and a fracture run amplifies such
  differences. The check therefore allows 1e-6 relative on the peak and its strain (a
  lost or doubled chunk, a wrong state or a bond back intact moves the peak by percents)
  and requires the same records (the assertion shows the first difference). Seen on
  this machine (seed 25: kills after steps 5155, 20389, 29816 of 33970; resumed from
  5160, 21070, 30530): peak 1963928.21976 Pa against 1963928.23597 (8e-9 relative), the
  same strain at the peak, the same 160 records;
- broken_bonds.txt holds each bond at most once (no record written twice: the plugin
  cuts the file back to the restart step, and so does the driver), and the break count
  of results.json is its number of records.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hmadem.lmp.plugin import read_breaks

sys.path.insert(0, str(Path(__file__).parent))
from vt_models import hma_model  # noqa: E402

pytestmark = [pytest.mark.lammps, pytest.mark.slow]

SEED = 25
RANKS = 2
COLS = ["step", "type", "id1", "id2", "mode"]
HMADEM = [sys.executable, "-m", "hmadem.cli"]


def _cmd(model: Path, run: Path, *extra: str) -> list[str]:
    return [*HMADEM, "run", "uniaxial", str(model), "-o", str(run), "--np", str(RANKS),
            "--restart-every", "1", "--no-progress", "--json", *extra]


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            kids = []
        out += [int(k) for k in kids]
        todo += [int(k) for k in kids]
    return out


def _sigkill_all(proc: subprocess.Popen) -> None:
    """SIGKILL to the run and every process under it (mpirun, its proxy, the ranks),
    all at once: pids gathered first, then killed; then reaped."""
    pids = _descendants(proc.pid)
    for p in [proc.pid, *pids]:
        try:
            os.kill(p, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{p}").exists() and "zombie" not in _state(p) for p in pids):
        assert time.monotonic() < deadline, "a rank survived SIGKILL"
        time.sleep(0.1)


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].split("\n")[0].lower()
    except (OSError, IndexError):
        return "zombie"


def _last_step(run: Path) -> int:
    f = run / "timeseries.txt"
    try:
        rows = [ln.split() for ln in f.read_text().splitlines() if ln and not ln.startswith("#")]
    except OSError:
        return -1
    for r in reversed(rows):
        try:
            return int(float(r[0]))
        except (ValueError, IndexError):
            continue
    return -1


def _finish(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out)


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    return hma_model(tmp_path_factory.mktemp("fi") / "m", 6.0, 12.0, seed=3, bond_model="pfc")


@pytest.fixture(scope="module")
def uninterrupted(model, tmp_path_factory) -> tuple[dict, Path]:
    run = tmp_path_factory.mktemp("full") / "run"
    proc = subprocess.Popen(_cmd(model, run), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return _finish(proc), run


def test_killed_three_times_and_resumed_ends_as_the_uninterrupted_run(model, uninterrupted, tmp_path):
    full, full_dir = uninterrupted
    total = int(full["steps"])
    assert full["stopped_by"] == "peak" and full["broken_bonds"]["total"] > 20
    rng = random.Random(SEED)
    # one kill in each third of the run, after the first restart, at a random moment
    targets = [int(total * rng.uniform(lo, lo + 0.27)) for lo in (0.05, 0.35, 0.65)]
    delays = [rng.uniform(0.0, 0.5) for _ in targets]

    run = tmp_path / "run"
    resumed_from = []
    for k, (target, delay) in enumerate(zip(targets, delays)):
        proc = subprocess.Popen(_cmd(model, run, *(["--resume"] if k else [])),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 600
        while _last_step(run) < target:
            assert proc.poll() is None, f"attempt {k} ended before step {target}: " + proc.stderr.read()[-2000:]
            assert time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(delay)
        assert proc.poll() is None, f"attempt {k} finished before its kill"
        _sigkill_all(proc)
        proc.stdout.close()
        proc.stderr.close()
        if k:
            resumed_from.append(json.loads((run / "run.json").read_text())["resumed_from_step"])
    final = subprocess.Popen(_cmd(model, run, "--resume"), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    res = _finish(final)
    record = json.loads((run / "run.json").read_text())
    resumed_from.append(record["resumed_from_step"])
    assert record["status"] == "done"
    # each resume started from a restart of the attempt before (later than the one before)
    assert all(s > 0 for s in resumed_from) and resumed_from == sorted(resumed_from), resumed_from
    assert res["stopped_by"] == full["stopped_by"] and res["steps"] == full["steps"]

    print("fault injection:", json.dumps({"targets": targets, "resumed_from": resumed_from,
          "peak": [full["peak_stress_pa"], res["peak_stress_pa"]],
          "strain": [full["strain_at_peak"], res["strain_at_peak"]]}))
    for key in ("peak_stress_pa", "strain_at_peak"):
        assert res[key] == pytest.approx(full[key], rel=1e-6, abs=0), (key, res[key], full[key])

    brk, brk_full = read_breaks(run / "broken_bonds.txt"), read_breaks(full_dir / "broken_bonds.txt")
    assert not brk.duplicated(["id1", "id2"]).any(), "a break recorded twice"
    assert len(brk) == res["broken_bonds"]["total"]
    assert brk[COLS].equals(brk_full[COLS]), _first_difference(brk[COLS], brk_full[COLS])


def _first_difference(a, b) -> str:
    n = min(len(a), len(b))
    for i in range(n):
        if not a.iloc[i].equals(b.iloc[i]):
            return f"{len(a)} vs {len(b)} records; first difference at {i}: {a.iloc[i].tolist()} vs {b.iloc[i].tolist()}"
    return f"{len(a)} vs {len(b)} records, the first {n} the same"
