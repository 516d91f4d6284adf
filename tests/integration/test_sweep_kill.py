"""THE KILL TEST, with the real runner on tiny models (LAMMPS runs of a few seconds).

A small sweep (three good points and one impossible one) runs in a child process; a
worker is SIGKILLed in the middle of its point (its pid read from the point's running
marker), once its run has published a checkpoint; the batch goes on and records the
kill; rerunning the sweep runs exactly the killed point once more; the table is then
complete and no partial output is visible anywhere. The same spec on a Dask
LocalCluster (2 worker processes) gives the same ids and the same results.

The resume contract (docs/sweeps.md, "Resume"): the driver publishes a checkpoint
(``restart.<step>``) only complete, so a run killed after one is resumed by the next
attempt, on the same model folder (not rebuilt), from the newest checkpoint the
killed attempt left; the point then says ``resumed`` and not ``resume_failed``, and
its results are the uninterrupted run's to 1e-3 (a LAMMPS restart is not bitwise the
uninterrupted run: neighbour lists are rebuilt, sums reordered).
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from hmadem.sweep.execute import run_sweep
from hmadem.sweep.spec import load_spec
from hmadem.sweep.store import RUNNING, Store, collect, status

pytestmark = pytest.mark.lammps

SPEC = """
name = "kill"
mode = "points"
[base]
protocol = "modulus"
mixture = "ac5_neat"
radius_mm = 0.25
loading_rate_m_s = 0.02    # slowish: a few seconds of LAMMPS per point
[base.run]
restart_every_chunks = 2   # checkpoints early, so the rerun resumes the killed run
[base.section]
source = "synthetic"
fraction = 0.4
seed = 1
width_mm = 5
height_mm = 10
[[points]]
section.seed = 1
[[points]]
section.seed = 2
[[points]]
section.seed = 3
[[points]]                 # impossible: fewer than 3 disks across a 5 mm section
radius_mm = 2.0
"""


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    p = tmp_path_factory.mktemp("kill") / "spec.toml"
    p.write_text(SPEC)
    return p


def starts(root: Path, pid: str) -> int:
    return sum(1 for a in Store(root).attempts(pid) if a["event"] == "start")


def wait_for_victim(root: Path, good: set[str], timeout: float = 120.0) -> tuple[str, int]:
    """A good point whose LAMMPS run has written a checkpoint: (id, worker pid)."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        for pid in good:
            d = root / "points" / pid
            try:
                info = json.loads((d / RUNNING).read_text())
            except (OSError, ValueError):
                continue
            if list((d / "work" / "outputs").glob("restart.*")):  # inside the run
                return pid, int(info["pid"])
        time.sleep(0.05)
    raise AssertionError("no point reached its LAMMPS run")


def test_kill_rerun_and_dask_agree(spec, tmp_path):
    sweep = load_spec(spec)
    bad = next(p.id for p in sweep.points if p.radius_mm == 2.0)
    good = set(sweep.ids) - {bad}
    root = tmp_path / "local"
    code = (f"from hmadem.sweep.execute import run_sweep; "
            f"r = run_sweep({str(spec)!r}, {str(root)!r}, workers=2, progress=False); "
            f"print(r.status.summary())")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    victim, worker = wait_for_victim(root, good)
    os.kill(worker, signal.SIGKILL)
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, out
    # what the killed attempt left in its work folder: checkpoints and the model's manifest
    work = root / "points" / victim / "work" / "outputs"
    checkpoints = sorted(int(f.name.split(".")[1]) for f in work.glob("restart.*")
                         if f.name.split(".")[1].isdigit())
    assert checkpoints, "the victim was killed after its first checkpoint"
    manifest = json.loads((work / "model_manifest.json").read_text())

    # the batch went on: the others are done, the impossible point failed with its error
    store = Store(root)
    st = status(root)
    assert st.counts == {"done": 2, "failed": 2, "running": 0, "pending": 0, "damaged": 0}, out
    assert "SIGKILL" in store.state(victim).failed["error"]
    err = store.state(bad).failed["error"]
    assert "InputError" in err and "radius" in err
    assert not (root / "points" / victim / "result").exists()
    assert collect(root).set_index("id").loc[victim, "state"] == "failed"

    # rerun: exactly the killed (and the impossible) point run again
    rep = run_sweep(spec, root, workers=2, progress=False)
    assert set(rep.ran) == {victim, bad} and set(rep.skipped) == good - {victim}
    assert {p: starts(root, p) for p in good} == {p: 2 if p == victim else 1 for p in good}
    assert rep.status.counts == {"done": 3, "failed": 1, "running": 0, "pending": 0, "damaged": 0}

    # the table is complete and nothing partial is visible
    table = collect(root).set_index("id")
    done = table[table["state"] == "done"]
    assert set(done.index) == good
    assert (done["modulus_pa"] > 0).all() and done["v_i"].between(0.2, 0.7).all()
    for p in good:
        d = root / "points" / p
        assert not (d / "work").exists() and not list(d.glob(".result.*"))
        assert not (d / RUNNING).exists()
        json.loads((d / "result" / "results.json").read_text())  # complete JSON
        assert (d / "result" / "done.json").exists()

    # Dask LocalCluster, 2 worker processes, a fresh folder: same ids, same results
    rep_d = run_sweep(spec, tmp_path / "dask", dask_local=True, workers=2, progress=False)
    assert rep_d.executor == "dask"
    td = collect(tmp_path / "dask").set_index("id")
    assert sorted(td.index) == sorted(table.index)
    assert set(td[td["state"] == "done"].index) == good
    assert td.loc[bad, "state"] == "failed"
    others = sorted(good - {victim})
    for col in ("modulus_pa", "peak_stress_pa", "v_i", "v_i_disks", "n_disks"):
        pd.testing.assert_series_equal(done.loc[others, col], td.loc[others, col], rtol=1e-9)
    assert done.loc[victim, "v_i"] == td.loc[victim, "v_i"]
    # the killed point resumed (and resuming did not fail), on the model built by the
    # killed attempt, from the newest checkpoint that attempt left
    assert done.loc[victim, "resumed"] == True  # noqa: E712 - a numpy bool
    assert "resume_failed" not in done.columns or pd.isna(done.loc[victim, "resume_failed"])
    assert not any(bool(done.loc[p, "resumed"]) for p in others)
    result = root / "points" / victim / "result"
    assert json.loads((result / "model_manifest.json").read_text()) == manifest
    assert json.loads((result / "run.json").read_text())["resumed_from_step"] == checkpoints[-1]
    # and its results are the uninterrupted run's
    for col in ("modulus_pa", "peak_stress_pa"):
        assert done.loc[victim, col] == pytest.approx(td.loc[victim, col], rel=1e-3), col
