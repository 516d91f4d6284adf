"""Issue 15 items 2 and 6-9: a run folder is input when a run resumes, and every way a
run can end keeps its data and says what happened (real LAMMPS, a 48-disk model)."""

import json
import shutil

import numpy as np
import pytest

from hmadem.errors import InputError
from hmadem.lmp.driver import RunFolderLock, read_timeseries, run_protocol

from probes import fast, one_line_error

pytestmark = [pytest.mark.robustness, pytest.mark.lammps]


class Stop(Exception):
    pass


def _cut_after(n):
    count = [0]

    def cb(row):
        count[0] += 1
        if count[0] == n:
            raise Stop

    return cb


@pytest.fixture
def cut_run(tiny_model, tmp_path):
    """A uniaxial run broken off after 5 of 6 chunks (restarts at chunks 2 and 4)."""
    run = tmp_path / "cut"
    with pytest.raises(Stop):
        run_protocol("uniaxial", tiny_model, run, fast(), on_chunk=_cut_after(5))
    return run


def _rj(run):
    return json.loads((run / "run.json").read_text())


def _write_rj(run, **changes):
    d = _rj(run)
    d.update(changes)
    (run / "run.json").write_text(json.dumps(d))


# ---------------------------------------------------------------- item 2: run.json
def test_coeffs_override_in_run_json_is_not_followed(cut_run, tmp_path):
    evil = tmp_path / "evil.in"
    evil.write_text(f"shell touch {tmp_path / 'pwned'}\n")
    _write_rj(cut_run, coeffs_override=str(evil))
    with pytest.raises(InputError, match="give that file again"):
        run_protocol("uniaxial", cut_run.parent / "x", cut_run, resume=True)
    assert not (tmp_path / "pwned").exists()


def test_an_override_given_again_must_be_the_one_recorded(tiny_model, tmp_path):
    own = tmp_path / "own.in"
    shutil.copy(tiny_model / "coeffs.in", own)
    run = tmp_path / "run"
    with pytest.raises(Stop):
        run_protocol("uniaxial", tiny_model, run, fast(), coeffs=own, on_chunk=_cut_after(5))
    other = tmp_path / "other.in"
    shutil.copy(own, other)
    with pytest.raises(InputError, match="not .*other.in"):
        run_protocol("uniaxial", tiny_model, run, resume=True, coeffs=other)
    with pytest.raises(InputError, match="give that file again"):
        run_protocol("uniaxial", tiny_model, run, resume=True)
    rec = run_protocol("uniaxial", tiny_model, run, resume=True, coeffs=own)
    assert rec.info["resumed_from_step"] > 0


def test_an_override_the_run_did_not_have_is_refused_on_resume(cut_run, tiny_model):
    with pytest.raises(InputError, match="without a coefficient override"):
        run_protocol("uniaxial", tiny_model, cut_run, resume=True,
                     coeffs=tiny_model / "coeffs.in")


def test_the_overrides_file_is_checked_as_strictly(tiny_model, tmp_path):
    own = tmp_path / "own.in"
    own.write_text((tiny_model / "coeffs.in").read_text() + "shell ls\n")
    with pytest.raises(InputError, match=r"own\.in, line \d+"):
        run_protocol("uniaxial", tiny_model, tmp_path / "run", fast(), coeffs=own)


def test_a_tampered_model_coeffs_in_is_caught_on_resume(cut_run, tiny_model, tmp_path):
    model = tmp_path / "m2"
    shutil.copytree(tiny_model, model)
    _write_rj(cut_run, model_dir=str(model))
    with open(model / "coeffs.in", "a") as fh:
        fh.write(f"shell touch {tmp_path / 'pwned'}\n")
    with pytest.raises(InputError, match=r"coeffs\.in changed since the model was built"):
        run_protocol("uniaxial", tiny_model, cut_run, resume=True)
    assert not (tmp_path / "pwned").exists()


EXTRA_VARS = {
    "decks folder": {"decks": "/tmp"},
    "coeffs file": {"coeffs": "/etc/passwd"},
    "data file": {"data": "/etc/passwd"},
    "restart file": {"restart": "/etc/passwd"},
    "output folder": {"out": "/tmp"},
    "a string": {"pin": "yes; shell ls"},
    "a path": {"pin": "/etc/passwd"},
    "a variable": {"pin": "${x}"},
    "nan": {"local_damping": "nan"},
    "inf": {"local_damping": "inf"},
    "bad name": {"x y": "1"},
    "dollar name": {"$x": "1"},
    "not a mapping": ["pin", "1"],
}


@pytest.mark.parametrize("name", sorted(EXTRA_VARS))
def test_extra_vars_of_run_json_are_checked_on_resume(cut_run, name):
    _write_rj(cut_run, extra_vars=EXTRA_VARS[name])
    with pytest.raises(InputError, match="extra_vars"):
        run_protocol("uniaxial", cut_run, cut_run, resume=True)


@pytest.mark.parametrize("name", ["decks folder", "coeffs file", "a string", "nan"])
def test_extra_vars_given_to_a_new_run_are_checked(tiny_model, tmp_path, name):
    with pytest.raises(InputError, match="extra_vars"):
        run_protocol("uniaxial", tiny_model, tmp_path / "r", fast(), extra_vars=EXTRA_VARS[name])


RUN_JSON = {
    "not JSON": "{",
    "NaN": '{"protocol": "uniaxial", "dt_s": NaN}',
    "a list": "[1, 2]",
    "binary": "\udcff",
    "another protocol": '{"protocol": "modulus"}',
    "settings missing": '{"protocol": "uniaxial", "model_dir": "m", "dt_s": 1e-7, '
                        '"timestep_report": {}}',
    "settings unknown key": None,
    "settings bad value": None,
    "dt_s a string": None,
    "dt_s negative": None,
    "model_dir a number": None,
    "model_dir missing folder": None,
}


@pytest.mark.parametrize("name", sorted(RUN_JSON))
def test_a_damaged_run_json_is_one_line(cut_run, name):
    text = RUN_JSON[name]
    if text is not None:
        (cut_run / "run.json").write_text(text, errors="surrogateescape")
    else:
        d = _rj(cut_run)
        if name == "settings unknown key":
            d["settings"]["shell"] = 1
        elif name == "settings bad value":
            d["settings"]["max_strain"] = -1
        elif name == "dt_s a string":
            d["dt_s"] = "1e-7; shell ls"
        elif name == "dt_s negative":
            d["dt_s"] = -1e-7
        elif name == "model_dir a number":
            d["model_dir"] = 3
        elif name == "model_dir missing folder":
            d["model_dir"] = str(cut_run / "nowhere")
        (cut_run / "run.json").write_text(json.dumps(d))
    before = (cut_run / "timeseries.txt").read_text()
    with pytest.raises(InputError):
        run_protocol("uniaxial", cut_run, cut_run, resume=True)
    assert (cut_run / "timeseries.txt").read_text() == before  # nothing cut


GEOMETRY = {
    "shell line": ("geometry0.in", "shell touch /tmp/hmadem-pwned\n"),
    "print line": ("geometry0.in", "print hi\n"),
    "unknown variable": ("geometry0.in", "variable zzz equal 1\n"),
    "a formula": ("geometry0.in", "variable R equal v_x*2\n"),
    "a string style": ("gauge0.in", "variable L_v0 string 1\n"),
    "nan": ("gauge0.in", "variable L_h0 equal nan\n"),
    "repeated": ("gauge0.in", "variable L_h0 equal 1\n"),
    "include": ("gauge0.in", "include /etc/passwd\n"),
}


@pytest.mark.parametrize("name", sorted(GEOMETRY))
def test_geometry_files_a_resume_includes_are_checked(cut_run, tmp_path, name):
    fname, line = GEOMETRY[name]
    with open(cut_run / fname, "a") as fh:
        fh.write(line)
    with pytest.raises(InputError, match=rf"{fname}, line \d+"):
        run_protocol("uniaxial", cut_run, cut_run, resume=True)


@pytest.mark.parametrize("fname", ["geometry0.in", "gauge0.in"])
def test_a_missing_geometry_file_is_named(cut_run, fname):
    (cut_run / fname).unlink()
    with pytest.raises(InputError, match=f"{fname} is missing"):
        run_protocol("uniaxial", cut_run, cut_run, resume=True)


def test_a_geometry_file_lacking_a_value_is_refused(cut_run):
    (cut_run / "gauge0.in").write_text("variable L_v0 equal 1\n")
    with pytest.raises(InputError, match="lacks L_h0"):
        run_protocol("uniaxial", cut_run, cut_run, resume=True)


@pytest.mark.parametrize("bad", ['{"400": {"work_j": "nan"}}', '{"400": {"work_j": null}}',
                                 '{"400": 5}', "[", '{"400": {"work_j": NaN}}'])
def test_a_damaged_restart_record_is_refused(cut_run, bad):
    (cut_run / "restart_state.json").write_text(bad.replace("400", str(
        max(int(f.name.split(".")[1]) for f in cut_run.glob("restart.*")))))
    with pytest.raises(InputError, match="restart"):
        run_protocol("uniaxial", cut_run, cut_run, resume=True)


# ---------------------------------------------------------------- item 6: overwrite
def test_overwrite_removes_the_old_runs_restarts(tiny_model, cut_run):
    old = sorted(f.name for f in cut_run.glob("restart.*"))
    assert old
    with pytest.raises(Stop):  # a modulus run over the uniaxial one, cut before a restart
        run_protocol("modulus", tiny_model, cut_run, fast(), overwrite=True,
                     on_chunk=_cut_after(1))
    assert not list(cut_run.glob("restart.*"))
    assert not (cut_run / "restart_state.json").exists()
    with pytest.raises(InputError, match="no restart"):
        run_protocol("modulus", tiny_model, cut_run, resume=True)


def test_overwrite_keeps_files_that_are_not_the_runs(tiny_model, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    run_protocol("uniaxial", tiny_model, run, fast(restart_every_chunks=0), overwrite=True)
    assert (run / "notes.txt").read_text() == "mine"


# ---------------------------------------------------------------- item 7: restarts
def test_a_corrupt_newest_restart_falls_back_to_the_previous(cut_run, full_run, capfd):
    newest = max(cut_run.glob("restart.*"), key=lambda f: int(f.name.split(".")[1]))
    data = newest.read_bytes()
    newest.write_bytes(data[: len(data) // 3])  # a disk that filled up
    rec = run_protocol("uniaxial", cut_run, cut_run, resume=True)
    assert "resuming from" in capfd.readouterr().err
    assert rec.info["resumed_from_step"] < int(newest.name.split(".")[1])
    a = read_timeseries(full_run / "timeseries.txt")
    b = read_timeseries(cut_run / "timeseries.txt")
    assert np.array_equal(a["step"], b["step"])
    assert np.allclose(a["stress_pa"], b["stress_pa"], rtol=1e-6, atol=1e-6 * a["stress_pa"].abs().max())
    assert rec.info["broken_bonds_end"] == _rj(full_run)["info"]["broken_bonds_end"]
    assert (cut_run / f".corrupt-{newest.name}").exists()


def test_a_resume_with_no_readable_restart_cuts_nothing(cut_run):
    for f in cut_run.glob("restart.*"):
        f.write_bytes(b"garbage")
    files = {n: (cut_run / n).read_bytes() for n in ("timeseries.txt", "broken_bonds.txt")}
    with pytest.raises(InputError, match="no restart .* can be read"):
        run_protocol("uniaxial", cut_run, cut_run, resume=True)
    for n, data in files.items():
        assert (cut_run / n).read_bytes() == data


@pytest.mark.parametrize("content", [b"", b"\x00" * 1000, b"shell touch /tmp/x\n"])
def test_restart_files_that_are_not_restarts_are_skipped(cut_run, content):
    newest = max(cut_run.glob("restart.*"), key=lambda f: int(f.name.split(".")[1]))
    newest.write_bytes(content)
    rec = run_protocol("uniaxial", cut_run, cut_run, resume=True)
    assert rec.info["resumed_from_step"] < int(newest.name.split(".")[1])


def test_restarts_appear_only_complete(tiny_model, tmp_path):
    """LAMMPS writes under a temporary name; the driver renames a finished file."""
    seen = []
    run = tmp_path / "run"

    def look(row):
        seen.append(sorted(f.name for f in run.iterdir() if "restart" in f.name))

    run_protocol("uniaxial", tiny_model, run, fast(), on_chunk=look)
    assert any(n.startswith("restart.") for n in seen[-1])
    assert not list(run.glob(".restart-partial*"))
    deck = _rj(run)["deck_variables"]
    assert "restart_name" not in deck  # the plain-deck equivalent is unchanged


def test_a_torn_last_line_is_dropped_before_the_resume_appends(cut_run, full_run):
    with open(cut_run / "timeseries.txt", "a") as fh:
        fh.write("99999 1.0 2.")  # a line cut by the kill
    with open(cut_run / "broken_bonds.txt", "a") as fh:
        fh.write("garbage line\n")
    run_protocol("uniaxial", cut_run, cut_run, resume=True)
    a = read_timeseries(full_run / "timeseries.txt")
    b = read_timeseries(cut_run / "timeseries.txt")
    assert np.array_equal(a["step"], b["step"])


# ---------------------------------------------------------------- item 8: status
def test_run_json_says_done_failed_or_interrupted(tiny_model, tmp_path, full_run):
    assert _rj(full_run)["status"] == "done"
    run = tmp_path / "r"
    with pytest.raises(Stop):
        run_protocol("uniaxial", tiny_model, run, fast(), on_chunk=_cut_after(3))
    d = _rj(run)
    assert d["status"] == "failed" and "Stop" in d["error"] and d["last_step"] > 0

    def interrupt(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_protocol("uniaxial", tiny_model, run, fast(), overwrite=True, on_chunk=interrupt)
    assert _rj(run)["status"] == "interrupted"


@pytest.mark.parametrize("status", ["running", "failed", "interrupted"])
def test_report_of_an_unfinished_run_says_incomplete(full_run, tmp_path, status, capsys):
    from hmadem.cli import main

    run = tmp_path / "r"
    shutil.copytree(full_run, run)
    _write_rj(run, status=status)
    assert main(["report", str(run), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["complete"] is False and s["quasi_static_ok"] is False
    assert status in s["incomplete_reason"]
    assert any(n.startswith("INCOMPLETE RUN") for n in s["notes"])
    assert main(["report", str(run)]) == 0
    assert "INCOMPLETE RUN" in capsys.readouterr().out
    assert "INCOMPLETE RUN" in (run / "report.html").read_text()


def test_report_of_a_truncated_series_says_incomplete(full_run, tmp_path, capsys):
    from hmadem.cli import main

    run = tmp_path / "r"
    shutil.copytree(full_run, run)
    (run / "timeseries.csv").unlink()
    lines = (run / "timeseries.txt").read_text().splitlines(keepends=True)
    (run / "timeseries.txt").write_text("".join(lines[: len(lines) // 2]))
    assert main(["report", str(run), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["complete"] is False and "truncated" in s["incomplete_reason"]


def test_report_of_a_finished_run_is_complete(full_run, capsys):
    from hmadem.cli import main

    assert main(["report", str(full_run), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["complete"] is True and "incomplete_reason" not in s


# ---------------------------------------------------------------- item 9: the lock
def test_a_second_run_on_a_locked_folder_is_refused(tiny_model, tmp_path):
    run = tmp_path / "r"
    run.mkdir()
    lock = RunFolderLock(run)  # another run holds the folder
    try:
        with pytest.raises(InputError, match="in use by another hmadem run"):
            run_protocol("uniaxial", tiny_model, run, fast())
        assert not (run / "run.json").exists()
    finally:
        lock.release()
    run_protocol("uniaxial", tiny_model, run, fast(restart_every_chunks=0))  # free again


def test_a_resume_on_a_locked_folder_is_refused_before_cutting(cut_run):
    before = (cut_run / "timeseries.txt").read_bytes()
    lock = RunFolderLock(cut_run)
    try:
        with pytest.raises(InputError, match="in use"):
            run_protocol("uniaxial", cut_run, cut_run, resume=True)
    finally:
        lock.release()
    assert (cut_run / "timeseries.txt").read_bytes() == before


def test_the_lock_file_does_not_make_a_folder_non_empty(tiny_model, tmp_path):
    run = tmp_path / "r"
    with pytest.raises(InputError):  # fails before writing anything but the lock
        run_protocol("uniaxial", tiny_model, run, fast(dt_s=1.0))
    assert not run.exists()  # the empty folder it made is gone
    run.mkdir()
    RunFolderLock(run).release()
    run_protocol("uniaxial", tiny_model, run, fast(restart_every_chunks=0))


def test_cli_resume_of_a_damaged_run_is_one_line(cut_run, capsys):
    from hmadem.cli import main

    (cut_run / "run.json").write_text("{")
    rc = main(["run", "uniaxial", str(cut_run), "-o", str(cut_run), "--resume", "--no-progress"])
    assert rc == 1
    assert "run.json is not valid JSON" in one_line_error(capsys, "run")
