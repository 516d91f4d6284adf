"""Issue 15 item 9 and SIGTERM: a killed ``hmadem run --np 2`` leaves no mpirun or rank
running, and SIGTERM says what was saved and how to resume (real LAMMPS runs)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.robustness, pytest.mark.lammps]

SLOW = ["--rate-m-s", "0.0005", "--max-strain", "0.02", "--restart-every", "1",
        "--no-progress"]


def _start(tiny_model, out: Path, *extra):
    return subprocess.Popen([sys.executable, "-m", "hmadem.cli", "run", "uniaxial",
                             str(tiny_model), "-o", str(out), *SLOW, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _wait_for(path_glob, out: Path, timeout=120.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if list(out.glob(path_glob)):
            return
        time.sleep(0.1)
    raise AssertionError(f"no {path_glob} in {out} after {timeout} s")


def _processes_writing(out: Path) -> list[str]:
    """Command lines of live processes that name ``out`` (the run and its ranks)."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as fh:
                cmd = fh.read().replace(b"\0", b" ").decode(errors="replace")
            with open(f"/proc/{pid}/stat") as fh:
                state = fh.read().rsplit(")", 1)[-1].split()[0]
        except OSError:
            continue
        if str(out) in cmd and state != "Z":
            found.append(cmd)
    return found


def _gone(out: Path, timeout=30.0) -> list[str]:
    t0 = time.time()
    while time.time() - t0 < timeout:
        left = _processes_writing(out)
        if not left:
            return []
        time.sleep(0.2)
    return _processes_writing(out)


def test_sigkill_of_run_np_2_leaves_no_rank_running(tiny_model, tmp_path):
    out = tmp_path / "r"
    proc = _start(tiny_model, out, "--np", "2")
    try:
        _wait_for("restart.*", out)
        os.kill(proc.pid, signal.SIGKILL)  # only the hmadem process, not its group
        proc.wait(timeout=30)
        assert _gone(out) == []
    finally:
        with_group_killed(proc)
    # and the folder is free for the next run: the lock went with the ranks
    from hmadem.lmp.driver import run_protocol

    from probes import fast

    rec = run_protocol("uniaxial", tiny_model, out, fast(), overwrite=True)
    assert rec.info["steps"] > 0


def _terminated(tiny_model, out: Path, *extra) -> tuple[int, str]:
    """Start a run, send SIGTERM once it has a restart; (exit code, stderr)."""
    proc = _start(tiny_model, out, *extra)
    try:
        _wait_for("restart.*", out)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        with_group_killed(proc)
    return proc.returncode, err


def test_sigterm_says_what_was_saved_and_how_to_resume(tiny_model, tmp_path):
    out = tmp_path / "r"
    rc, err = _terminated(tiny_model, out)
    assert rc == 143
    assert "keeps the time series and restart." in err and "--resume" in err
    assert "Traceback" not in err
    rec = json.loads((out / "run.json").read_text())
    assert rec["status"] == "interrupted" and rec["latest_restart"].startswith("restart.")
    r = subprocess.run([sys.executable, "-m", "hmadem.cli", "report", str(out), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert json.loads(r.stdout)["complete"] is False


def test_sigterm_of_run_np_2_ends_every_rank(tiny_model, tmp_path):
    out = tmp_path / "r"
    rc, err = _terminated(tiny_model, out, "--np", "2")
    assert rc == 143
    assert "--resume" in err
    assert _gone(out) == []


def test_a_second_run_while_one_runs_is_refused(tiny_model, tmp_path):
    out = tmp_path / "r"
    proc = _start(tiny_model, out)
    try:
        _wait_for("run.json", out)
        r = subprocess.run([sys.executable, "-m", "hmadem.cli", "run", "uniaxial",
                            str(tiny_model), "-o", str(out), "--overwrite", "--no-progress"],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 1
        assert "in use by another hmadem run" in r.stderr
        assert r.stderr.count("\n") == 1
    finally:
        with_group_killed(proc)


def with_group_killed(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        pass
