"""Executors with a stand-in runner (no LAMMPS): skip, retry, kill, Dask."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from hmadem.errors import InputError
from hmadem.sweep.execute import plan_pool, run_sweep
from hmadem.sweep.spec import load_spec
from hmadem.sweep.store import RUNNING, Store, collect, status


def spec_text(seeds=(1, 2, 3), fraction=0.4, extra=""):
    return f"""
name = "t"
[base]
protocol = "modulus"
mixture = "ac5_neat"
radius_mm = 0.25
{extra}
[base.section]
source = "synthetic"
fraction = {fraction}
seed = 1
width_mm = 5
height_mm = 10
[axes]
"section.seed" = {list(seeds)}
"""


def invocations(root: Path, pid: str) -> int:
    f = root / "points" / pid / "fake_invocations.log"
    return len(f.read_text().split()) if f.exists() else 0


def make_spec(tmp_path, seeds=(1, 2, 13)):
    p = tmp_path / "spec.toml"
    p.write_text(spec_text(seeds))
    return p


def test_plan_pool_fits_the_cores():
    assert plan_pool(None, 1, cores=2) == (2, 1)
    assert plan_pool(None, 2, cores=2) == (1, 2)
    assert plan_pool(None, 4, cores=2) == (1, 4)
    assert plan_pool(3, 1, cores=2) == (3, 1)
    with pytest.raises(InputError, match="ranks_per_run must be an integer >= 1"):
        plan_pool(None, 0)


def test_local_pool_skips_done_and_records_the_failing_point(tmp_path, fake_runner_env):
    spec = make_spec(tmp_path)
    root = tmp_path / "sw"
    sw = load_spec(spec)
    by_seed = {p.section.seed: p.id for p in sw.points}
    rep = run_sweep(spec, root, workers=2, runner=fake_runner_env, progress=False)
    assert rep.status.counts == {"done": 2, "failed": 1, "running": 0, "pending": 0, "damaged": 0}
    assert set(rep.failed) == {by_seed[13]}
    assert "ValueError: section seed 13 is impossible here" in rep.failed[by_seed[13]]
    st = Store(root).state(by_seed[13])
    assert "Traceback" in st.failed["traceback"] and "fake_runner.py" in st.failed["traceback"]
    # again: done points are skipped, the failed one is retried (and fails again)
    rep2 = run_sweep(spec, root, workers=2, runner=fake_runner_env, progress=False)
    assert sorted(rep2.skipped) == sorted([by_seed[1], by_seed[2]]) and list(rep2.ran) == [by_seed[13]]
    assert [invocations(root, by_seed[s]) for s in (1, 2, 13)] == [1, 1, 2]
    rep3 = run_sweep(spec, root, runner=fake_runner_env, progress=False, retry_failed=False)
    assert rep3.ran == {} and invocations(root, by_seed[13]) == 2
    table = collect(root)
    done = table[table["state"] == "done"].set_index("section.seed")
    assert done.loc[2, "modulus_pa"] == 1e6 * 391 * 1.4 + 2


def _wait_for_marker(root: Path, timeout: float = 30.0) -> tuple[str, dict]:
    t0 = time.time()
    while time.time() - t0 < timeout:
        for m in (root / "points").glob(f"*/{RUNNING}"):
            try:
                info = json.loads(m.read_text())
            except (OSError, ValueError):
                continue
            if (m.parent / "work" / "outputs" / "results.json").exists():
                return m.parent.name, info
        time.sleep(0.05)
    raise AssertionError("no point started running")


def test_sigkill_of_a_worker_mid_point_then_rerun(tmp_path, fake_runner_env, monkeypatch):
    monkeypatch.setenv("FAKE_RUNNER_DELAY", "1.5")
    spec = make_spec(tmp_path, seeds=(1, 2, 3))
    root = tmp_path / "sw"
    # drive the API in a child process so the test can kill its worker
    code = (f"from hmadem.sweep.execute import run_sweep; "
            f"r = run_sweep({str(spec)!r}, {str(root)!r}, workers=1, runner={fake_runner_env!r}, "
            f"progress=False); print(r.status.summary())")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    victim, info = _wait_for_marker(root)
    os.kill(info["pid"], signal.SIGKILL)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0
    st = Store(root).state(victim)
    assert st.state == "failed" and "SIGKILL" in st.failed["error"]
    assert not (root / "points" / victim / "result").exists()  # no partial result visible
    table = collect(root)
    assert table.set_index("id").loc[victim, "state"] == "failed"
    assert pd.isna(table.set_index("id").loc[victim].get("modulus_pa"))
    assert "partial" not in table.columns
    assert "2 done, 1 failed" in out

    monkeypatch.setenv("FAKE_RUNNER_DELAY", "0")
    rep = run_sweep(spec, root, workers=2, runner=fake_runner_env, progress=False)
    assert list(rep.ran) == [victim] and rep.status.complete
    ids = load_spec(spec).ids
    assert {i: invocations(root, i) for i in ids} == {i: 2 if i == victim else 1 for i in ids}
    table = collect(root).set_index("id")
    assert list(table["state"]) == ["done"] * 3
    assert bool(table.loc[victim, "resumed"]) is True  # the checkpoint of the killed attempt
    assert not any(bool(table.loc[i, "resumed"]) for i in ids if i != victim)
    for i in ids:
        res = json.loads((root / "points" / i / "result" / "results.json").read_text())
        assert "partial" not in res
        assert not list((root / "points" / i / "result").glob("*.restart"))


def test_sigkill_of_the_whole_batch_leaves_pending_points(tmp_path, fake_runner_env, monkeypatch):
    monkeypatch.setenv("FAKE_RUNNER_DELAY", "30")
    spec = make_spec(tmp_path, seeds=(1, 2))
    root = tmp_path / "sw"
    code = (f"from hmadem.sweep.execute import run_sweep; run_sweep({str(spec)!r}, {str(root)!r}, "
            f"workers=2, runner={fake_runner_env!r}, progress=False)")
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    victim, info = _wait_for_marker(root)
    os.killpg(proc.pid, signal.SIGKILL)  # the parent and its workers at once
    proc.wait()
    t0 = time.time()
    while status(root).counts["running"] and time.time() - t0 < 10:
        time.sleep(0.05)  # until the kernel has reaped the workers
    rep = status(root)
    assert rep.counts["running"] == 0 and rep.counts["pending"] == 2
    assert bool(rep.table.set_index("id").loc[victim, "stale_marker"]) is True
    monkeypatch.setenv("FAKE_RUNNER_DELAY", "0")
    rep = run_sweep(spec, root, runner=fake_runner_env, progress=False)
    assert rep.status.complete and len(rep.ran) == 2


def test_dask_local_cluster_gives_the_local_pool_table(tmp_path, fake_runner_env):
    spec = make_spec(tmp_path, seeds=(1, 2, 3))
    a = run_sweep(spec, tmp_path / "local", workers=2, runner=fake_runner_env, progress=False)
    b = run_sweep(spec, tmp_path / "dask", workers=2, dask_local=True, runner=fake_runner_env,
                  progress=False)
    assert b.executor == "dask" and a.status.complete and b.status.complete
    ta = collect(tmp_path / "local").set_index("id").sort_index()
    tb = collect(tmp_path / "dask").set_index("id").sort_index()
    assert list(ta.index) == list(tb.index) == sorted(load_spec(spec).ids)
    pd.testing.assert_series_equal(ta["modulus_pa"], tb["modulus_pa"])


def test_a_point_over_its_timeout_is_killed_and_recorded(tmp_path, fake_runner_env, monkeypatch):
    # the timeout counts from the worker's launch: 6 s leave a loaded machine time to
    # start Python and claim the point (killed before its claim, it would stay pending)
    monkeypatch.setenv("FAKE_RUNNER_DELAY", "60")
    spec = make_spec(tmp_path, seeds=(1,))
    rep = run_sweep(spec, tmp_path / "sw", runner=fake_runner_env, progress=False, timeout=6.0)
    (pid, err), = rep.failed.items()
    assert "timed out after 6 s" in err
    assert rep.ran[pid]["outcome"] == "killed" and rep.status.counts["failed"] == 1
