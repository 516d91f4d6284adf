"""Issue 15, "tracebacks instead of one-line errors": every command turns OSError and
parse errors into ``hmadem CMD: error: ...`` with exit code 1, and leaves no partial or
hidden folder behind (output under /proc or /sys, on a read-only or a full file
system; -o . / .. / a file; a string thickness in model.json; --np 0)."""

import contextlib
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from hmadem.cli import main

from probes import one_line_error

pytestmark = pytest.mark.robustness

from datafiles import DRY_PROBE_SPEC
from datafiles import TINY_SECTION as IMAGE


def _mount(path: Path, opts: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    try:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)],
                           capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return False
    return r.returncode == 0


@pytest.fixture(scope="module")
def mounts(tmp_path_factory):
    """A read-only and a full file system (tmpfs; needs root, else those probes skip)."""
    root = tmp_path_factory.mktemp("fs")
    ro, full = root / "ro", root / "full"
    got = {}
    if _mount(ro, "size=64k,ro"):
        got["readonly"] = ro
    if _mount(full, "size=256k"):
        with contextlib.suppress(OSError), open(full / "filler", "wb") as fh:
            while True:
                fh.write(b"\0" * 4096)
                fh.flush()
        got["full"] = full
    yield got
    for p in got.values():
        subprocess.run(["umount", str(p)], capture_output=True)


PLACES = ["proc", "sys", "readonly", "full"]


def _place(mounts, where) -> Path:
    if where == "proc":
        return Path("/proc/hmadem-probe")
    if where == "sys":
        return Path("/sys/hmadem-probe")
    if where not in mounts:
        pytest.skip(f"cannot mount a {where} tmpfs here (not root?)")
    return mounts[where]


def _left_over(base: Path) -> list[str]:
    if not base.is_dir() or base.parts[1] in ("proc", "sys"):
        return []
    return sorted(p.name for p in base.iterdir() if p.name != "filler")


def _commands(where: Path, tiny_model, run_dir):
    out = where / "out"
    return {
        "build": ["build", "--single-phase", "ac5_neat", "--width-mm", "3", "--height-mm", "3",
                  "--no-figure", "-o", str(out)],
        "synth": ["synth", "--width-mm", "5", "--height-mm", "5", "--min-size-mm", "1",
                  "-o", str(out)],
        "segment": ["segment", str(IMAGE), "--mm-per-px", "0.25", "-o", str(out)],
        "run": ["run", "modulus", str(tiny_model), "-o", str(out), "--no-progress"],
        "report": ["report", str(run_dir), "-o", str(out / "report.html")],
        "sweep": ["sweep", "run", str(DRY_PROBE_SPEC), "-o", str(out),
                  "--dry-run", "--no-progress"],
    }


@pytest.fixture(scope="module")
def run_dir(tiny_model, tmp_path_factory):
    from hmadem.lmp.driver import RunSettings, run_protocol

    r = tmp_path_factory.mktemp("run") / "r"
    run_protocol("modulus", tiny_model, r, RunSettings(progress=False, max_chunks=2))
    return r


@pytest.mark.parametrize("where", PLACES)
@pytest.mark.parametrize("cmd", ["build", "synth", "segment", "run", "report", "sweep"])
def test_output_where_it_cannot_be_written_is_one_line(cmd, where, mounts, tiny_model, run_dir,
                                                       capsys):
    base = _place(mounts, where)
    before = _left_over(base)
    argv = _commands(base, tiny_model, run_dir)[cmd]
    capsys.readouterr()
    assert main(argv) == 1
    one_line_error(capsys, argv[0])
    assert _left_over(base) == before  # no partial or hidden folder


@pytest.mark.parametrize("cmd", ["build", "synth", "segment"])
@pytest.mark.parametrize("target", [".", "..", "/"])
def test_output_that_is_the_current_folder_or_above_is_refused(cmd, target, tmp_path, tiny_model,
                                                                 run_dir, monkeypatch, capsys):
    here = tmp_path / "a" / "b"
    here.mkdir(parents=True)
    monkeypatch.chdir(here)
    argv = _commands(Path("x"), tiny_model, run_dir)[cmd]
    argv[argv.index("-o") + 1] = target
    assert main(argv + ["--overwrite"]) == 1
    assert "name a new folder" in one_line_error(capsys, cmd)
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["b"]
    assert list(here.iterdir()) == []


@pytest.mark.parametrize("cmd", ["build", "synth", "segment", "demo"])
def test_output_that_is_a_file_is_refused(cmd, tmp_path, tiny_model, run_dir, capsys):
    f = tmp_path / "afile"
    f.write_text("keep me")
    if cmd == "demo":
        argv = ["demo", "-o", str(f)]
    else:
        argv = _commands(tmp_path, tiny_model, run_dir)[cmd]
        argv[argv.index("-o") + 1] = str(f)
    assert main(argv) == 1
    assert "is a file" in one_line_error(capsys, cmd)
    assert f.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


@pytest.mark.lammps
def test_run_into_a_file_is_refused(tiny_model, tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("x")
    assert main(["run", "modulus", str(tiny_model), "-o", str(f), "--no-progress"]) == 1
    assert "is a file" in one_line_error(capsys, "run")


@pytest.mark.parametrize("np_", ["0", "-1", "-5"])
def test_np_below_one_is_refused(tiny_model, tmp_path, capsys, np_):
    out = tmp_path / "r"
    assert main(["run", "modulus", str(tiny_model), "-o", str(out), "--np", np_]) == 1
    assert "--np must be an integer from 1 to" in one_line_error(capsys, "run")
    assert not out.exists()


THICKNESS = ['"abc"', '"1e-3"', '"1 m"', "-1", "0", "[1]", "true", "false", "1e999", "NaN",
             "Infinity", "-Infinity"]


@pytest.mark.parametrize("value", THICKNESS)
def test_a_bad_thickness_in_model_json_is_one_line(model_copy, tmp_path, capsys, value):
    js = model_copy / "model.json"
    text = js.read_text()
    d = json.loads(text)
    assert "thickness_m" in d
    js.write_text(json.dumps(d).replace(f'"thickness_m": {json.dumps(d["thickness_m"])}',
                                        f'"thickness_m": {value}'))
    out = tmp_path / "r"
    assert main(["run", "modulus", str(model_copy), "-o", str(out), "--no-progress"]) == 1
    line = one_line_error(capsys, "run")
    assert "model.json" in line
    assert not out.exists()


@pytest.mark.parametrize("content", ["{", "[]", "\x00", "", '{"radius_m": "big"}'])
def test_a_damaged_model_json_is_one_line(model_copy, tmp_path, capsys, content):
    (model_copy / "model.json").write_text(content)
    assert main(["run", "modulus", str(model_copy), "-o", str(tmp_path / "r"),
                 "--no-progress"]) == 1
    assert "model.json" in one_line_error(capsys, "run")


@pytest.mark.parametrize("missing", ["model.data", "coeffs.in"])
def test_a_model_folder_missing_a_file_is_one_line(model_copy, tmp_path, capsys, missing):
    (model_copy / missing).unlink()
    assert main(["run", "modulus", str(model_copy), "-o", str(tmp_path / "r"),
                 "--no-progress"]) == 1
    assert missing.split(".")[0] in one_line_error(capsys, "run")
    assert not (tmp_path / "r").exists()


def test_a_model_folder_that_does_not_exist_is_one_line(tmp_path, capsys):
    assert main(["run", "modulus", str(tmp_path / "nope"), "-o", str(tmp_path / "r")]) == 1
    one_line_error(capsys, "run")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("run", ["missing", "file", "empty"])
def test_report_of_a_run_folder_that_is_not_one(tmp_path, capsys, run):
    p = tmp_path / "x"
    if run == "file":
        p.write_text("x")
    elif run == "empty":
        p.mkdir()
    assert main(["report", str(p)]) == 1
    one_line_error(capsys, "report")


@pytest.mark.parametrize("damage", ["{", "[1, 2]", "\udcff"])
def test_report_of_a_run_with_a_damaged_run_json(run_dir, tmp_path, capsys, damage):
    r = tmp_path / "r"
    shutil.copytree(run_dir, r)
    (r / "run.json").write_text(damage, errors="surrogateescape")
    assert main(["report", str(r)]) == 1
    one_line_error(capsys, "report")


def test_report_of_a_run_whose_model_folder_is_gone(run_dir, tmp_path, capsys):
    r = tmp_path / "r"
    shutil.copytree(run_dir, r)
    d = json.loads((r / "run.json").read_text())
    d["model_dir"] = str(tmp_path / "gone")
    (r / "run.json").write_text(json.dumps(d))
    rc = main(["report", str(r), "--json"])
    out = capsys.readouterr()
    assert rc == 0 and "Traceback" not in out.err  # reported without the model's extras


@pytest.mark.parametrize("content", ["name = ", "[base\n", "\x00", "[base]\nprotocol = 3\n"])
def test_a_damaged_sweep_spec_is_one_line(tmp_path, capsys, content):
    spec = tmp_path / "s.toml"
    spec.write_text(content)
    assert main(["sweep", "run", str(spec), "-o", str(tmp_path / "o"), "--dry-run"]) == 1
    one_line_error(capsys, "sweep")


@pytest.mark.parametrize("content", ["[material.x\n", "\x00", "[material.x]\nkind = 1\n"])
def test_a_damaged_materials_file_is_one_line(tmp_path, capsys, content):
    f = tmp_path / "m.toml"
    f.write_text(content)
    assert main(["build", "--single-phase", "ac5_neat", "--materials", str(f), "--width-mm", "3",
                 "--height-mm", "3", "--no-figure", "-o", str(tmp_path / "o")]) == 1
    one_line_error(capsys, "build")
    assert not (tmp_path / "o").exists()


def test_debug_still_shows_the_traceback(tmp_path):
    with pytest.raises(OSError):
        main(["--debug", "build", "--single-phase", "ac5_neat", "--width-mm", "3",
              "--height-mm", "3", "--no-figure", "-o", "/proc/hmadem-probe/x"])


def test_no_hidden_folder_is_left_when_the_output_cannot_be_renamed(tmp_path, monkeypatch, capsys):
    """A failure at the very last step (the rename into place) leaves neither the
    temporary folder nor a half-replaced output."""
    out = tmp_path / "m"
    assert main(["build", "--single-phase", "ac5_neat", "--width-mm", "3", "--height-mm", "3",
                 "--no-figure", "-o", str(out)]) == 0
    before = sorted(p.name for p in out.iterdir())
    real = Path.rename
    failed = []

    def fail(self, target):  # the new folder cannot be moved in (once)
        if Path(target) == out and not failed:
            failed.append(self)
            raise OSError(28, "No space left on device", str(target))
        return real(self, target)

    monkeypatch.setattr(Path, "rename", fail)
    capsys.readouterr()
    assert main(["build", "--single-phase", "ac5_neat", "--width-mm", "3", "--height-mm", "3",
                 "--no-figure", "-o", str(out), "--overwrite"]) == 1
    assert "No space left" in one_line_error(capsys, "build")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m"]
    assert sorted(p.name for p in out.iterdir()) == before
