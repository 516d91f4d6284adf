"""Issue 25's run findings: --np bounded by the machine, a time step so small that the
test would overflow LAMMPS's step counter refused before LAMMPS starts, and --resume of
a finished run refused instead of adding a chunk (which moved the peak)."""

import json
import os
import shutil

import pytest

from hmadem.cli import main
from hmadem.errors import InputError

from probes import fast, one_line_error

pytestmark = pytest.mark.robustness


@pytest.mark.parametrize("np_", ["0", "-3", "100000"])
def test_np_outside_1_to_4x_the_cores_is_one_line(np_, tiny_model, tmp_path, capsys):
    assert main(["run", "uniaxial", str(tiny_model), "-o", str(tmp_path / "r"), "--np", np_]) == 1
    line = one_line_error(capsys, "run")
    assert f"--np must be an integer from 1 to {4 * len(os.sched_getaffinity(0))}" in line
    assert not (tmp_path / "r").exists()


def test_a_time_step_that_overflows_the_step_count_is_refused(tiny_model, tmp_path, capsys):
    assert main(["run", "uniaxial", str(tiny_model), "-o", str(tmp_path / "r"), "--dt", "1e-15",
                 "--no-progress"]) == 1
    line = one_line_error(capsys, "run")
    assert "dt 1e-15 s: the test would take" in line and "2,147,483,647" in line
    assert not (tmp_path / "r" / "log.lammps").exists()


def test_resume_of_a_finished_run_is_refused_and_changes_nothing(full_run, tiny_model, tmp_path):
    from hmadem.lmp.driver import run_protocol

    run = tmp_path / "run"
    shutil.copytree(full_run, run)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert json.loads((run / "run.json").read_text())["status"] == "done"
    with pytest.raises(InputError, match="has finished \\(run.json status done\\): nothing to resume"):
        run_protocol("uniaxial", tiny_model, run, fast(), resume=True)
    after = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert after == before
