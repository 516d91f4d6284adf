"""Issue 25, deliverable 4, "symlinks in a run folder write outside it" and
"--overwrite deletes what is not its own": a run never writes through a link of its
run folder (the lock, log.lammps, ...), and ``--overwrite`` of build, segment and synth
replaces only that command's own files: never an input, never a foreign file or
subfolder, never through a link; a second writer that finished first is not replaced.
The run probes are refused before LAMMPS starts (no engine needed)."""

import json
import os
import shutil

import pytest

from hmadem.cli import main
from hmadem.errors import InputError
from hmadem.io import atomic_dir

from datafiles import TINY_SECTION
from probes import one_line_error

pytestmark = pytest.mark.robustness

SEGMENT = ["--mm-per-px", "0.25"]


@pytest.fixture
def victim(tmp_path):
    """A file outside every folder a command is given, which must stay as it is."""
    f = tmp_path / "victim.txt"
    f.write_text("precious\n")
    return f


@pytest.fixture
def used_run(tmp_path):
    """A run folder that an earlier run wrote into (so --overwrite has work to do)."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text("{}")
    (run / "timeseries.txt").write_text("# TimeStep v_time_s\n")
    return run


def _run(capsys, model, run, *flags):
    rc = main(["run", "uniaxial", str(model), "-o", str(run), "--no-progress", *flags])
    assert rc == 1
    return one_line_error(capsys, "run")


# ---------------------------------------------------------------- links in a run folder
@pytest.mark.lammps
@pytest.mark.parametrize("flag", ["--overwrite", "--resume"])
def test_lock_linked_to_a_file_is_refused_and_the_file_kept(capsys, tiny_model, full_run,
                                                            tmp_path, victim, flag):
    run = tmp_path / "copy"
    shutil.copytree(full_run, run)
    if flag == "--resume":  # a finished run is not resumed at all (refused before the lock)
        rj = json.loads((run / "run.json").read_text())
        (run / "run.json").write_text(json.dumps({**rj, "status": "interrupted"}))
    (run / ".hmadem-run.lock").unlink(missing_ok=True)
    (run / ".hmadem-run.lock").symlink_to(victim)
    before = {f.name: f.read_bytes() for f in run.iterdir() if not f.is_symlink()}
    err = _run(capsys, tiny_model, run, flag)
    assert ".hmadem-run.lock" in err and "symbolic link" in err
    assert victim.read_text() == "precious\n"
    assert {f.name: f.read_bytes() for f in run.iterdir() if not f.is_symlink()} == before


def test_dangling_lock_link_creates_nothing_outside(capsys, tiny_model, used_run, tmp_path):
    target = tmp_path / "elsewhere" / "created.lock"
    target.parent.mkdir()
    (used_run / ".hmadem-run.lock").symlink_to(target)
    err = _run(capsys, tiny_model, used_run, "--overwrite")
    assert ".hmadem-run.lock" in err
    assert not target.exists() and list(target.parent.iterdir()) == []


@pytest.mark.parametrize("name", ["log.lammps", "timeseries.txt", "broken_bonds.txt"])
def test_output_linked_outside_is_refused(capsys, tiny_model, used_run, victim, name):
    (used_run / name).unlink(missing_ok=True)
    (used_run / name).symlink_to(victim)
    err = _run(capsys, tiny_model, used_run, "--overwrite")
    assert name in err and "symbolic link" in err
    assert victim.read_text() == "precious\n"
    assert (used_run / name).is_symlink()  # refused, not silently removed either


# ---------------------------------------------------------------- --overwrite: inputs
def test_segment_overwrite_of_the_input_folder_keeps_the_scan(capsys, tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    scan = d / "scan.png"
    shutil.copy(TINY_SECTION, scan)
    assert main(["segment", str(scan), *SEGMENT, "-o", str(d), "--overwrite"]) == 1
    err = one_line_error(capsys, "segment")
    assert "input" in err and "scan.png" in err
    assert scan.read_bytes() == TINY_SECTION.read_bytes()
    assert [f.name for f in d.iterdir()] == ["scan.png"]


def test_segment_overwrite_refuses_an_input_of_an_own_name(capsys, tmp_path):
    """Even a scan called labels.png (a name segment writes) is an input, not output."""
    d = tmp_path / "d"
    assert main(["segment", str(TINY_SECTION), *SEGMENT, "-o", str(d)]) == 0
    capsys.readouterr()
    scan = d / "labels.png"
    before = scan.read_bytes()
    assert main(["segment", str(scan), "--mask", *SEGMENT, "-o", str(d), "--overwrite"]) == 1
    assert "input" in one_line_error(capsys, "segment")
    assert scan.read_bytes() == before


def test_build_overwrite_of_the_image_folder_keeps_the_image(capsys, tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    scan = d / "scan.png"
    shutil.copy(TINY_SECTION, scan)
    rc = main(["build", "--image", str(scan), "--mm-per-px", "0.25", "--radius-mm", "0.5",
               "--no-figure", "-o", str(d), "--overwrite"])
    assert rc == 1
    assert "scan.png" in one_line_error(capsys, "build")
    assert scan.read_bytes() == TINY_SECTION.read_bytes()


# ---------------------------------------------------------------- --overwrite: foreign files
def _segment(out, *extra):
    return main(["segment", str(TINY_SECTION), *SEGMENT, "-o", str(out), *extra])


def _synth(out, *extra):
    return main(["synth", "--width-mm", "6", "--height-mm", "6", "--px-per-mm", "4",
                 "--fraction", "0.2", "-o", str(out), *extra])


def _build(out, *extra):
    return main(["build", "--single-phase", "limestone", "--width-mm", "3", "--height-mm", "3",
                 "--radius-mm", "0.25", "--no-figure", "-o", str(out), *extra])


COMMANDS = {"segment": _segment, "synth": _synth, "build": _build}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("foreign", ["notes.txt", "runs/"])
def test_overwrite_refuses_a_folder_with_foreign_entries(capsys, tmp_path, command, foreign):
    write = COMMANDS[command]
    out = tmp_path / "out"
    assert write(out) == 0
    own = sorted(f.name for f in out.iterdir())
    if foreign.endswith("/"):
        (out / foreign).mkdir()
        (out / foreign / "result.json").write_text("{}")
    else:
        (out / foreign).write_text("mine")
    capsys.readouterr()
    assert write(out, "--overwrite") == 1
    err = one_line_error(capsys, command)
    assert foreign in err and "does not write" in err
    assert sorted(f.name for f in out.iterdir()) == sorted(own + [foreign.rstrip("/")])
    assert [f.name for f in tmp_path.iterdir()] == ["out"]  # no temporary folder left


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_overwrite_of_its_own_output_still_works(capsys, tmp_path, command):
    write = COMMANDS[command]
    out = tmp_path / "out"
    assert write(out) == 0
    own = sorted(f.name for f in out.iterdir())
    assert write(out, "--overwrite") == 0
    assert sorted(f.name for f in out.iterdir()) == own


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_overwrite_through_a_link_is_refused(capsys, tmp_path, command):
    write = COMMANDS[command]
    real = tmp_path / "real"
    assert write(real) == 0
    before = {f.name: f.read_bytes() for f in real.iterdir()}
    link = tmp_path / "link"
    link.symlink_to(real)
    capsys.readouterr()
    for given in (str(link), str(link) + "/"):
        assert write(given, "--overwrite") == 1
        assert "symbolic link" in one_line_error(capsys, command)
    assert link.is_symlink()
    assert {f.name: f.read_bytes() for f in real.iterdir()} == before


# ---------------------------------------------------------------- two writers, one folder
def test_second_writer_into_one_folder_is_refused_without_overwrite(tmp_path):
    """Two segment runs started into one new folder: the one that finishes second
    must not replace the first's output (it refused nothing before, both exited 0)."""
    out = tmp_path / "out"
    with pytest.raises(InputError, match="another command"):
        with atomic_dir(out) as slow:
            (slow / "labels.png").write_text("slow")
            with atomic_dir(out) as fast:  # started later, finished first
                (fast / "labels.png").write_text("fast")
    assert (out / "labels.png").read_text() == "fast"
    assert [f.name for f in tmp_path.iterdir()] == ["out"]


def test_second_segment_into_one_folder_refused(capsys, tmp_path, monkeypatch):
    """The same through the CLI: a segment run whose folder was written by another
    while it worked exits 1 and leaves the other's output."""
    import hmadem.commands.segment as seg

    out = tmp_path / "out"
    real_plot = seg.plot_phase_map
    done = []

    def plot_meanwhile(*a, **kw):  # the other run finishes while this one writes
        if not done:
            done.append(1)
            assert _segment(out) == 0
        return real_plot(*a, **kw)

    monkeypatch.setattr(seg, "plot_phase_map", plot_meanwhile)
    assert _segment(out) == 1
    assert "another command" in one_line_error(capsys, "segment")
    assert sorted(os.listdir(out)) == sorted(
        ["phase_map.png", "labels.png", "measurements.json", "aggregates.csv",
         "size_distribution.csv", "overlay.png"])
