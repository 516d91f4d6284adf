import json
from pathlib import Path
import subprocess
import sys

import pytest

from hmadem.cli import main
from hmadem.errors import EngineError, HmademError, MissingStyleError, UnsafeStringError
from hmadem.lmp import engine
from hmadem.lmp.checks import two_disk_bond_check

pytestmark = pytest.mark.lammps


def test_import_hmadem_does_not_load_heavy_modules():
    code = ("import sys, hmadem, hmadem.cli, hmadem.materials, hmadem.micro; "
            "hmadem.cli.build_parser(); "
            "print(sorted(m for m in ('lammps', 'cv2', 'MDAnalysis', 'matplotlib', 'pandas') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_engine_starts_and_has_every_required_style():
    with engine.Engine() as e:
        info = e.info()
        assert info["missing_styles"] == []
        assert info["lammps_version"] >= 20250722
        assert "BPM" in info["packages"] and "GRANULAR" in info["packages"]
        assert info["exceptions"] is True
        e.command("variable x equal 2.5*4")
        assert e.scalar("v_x") == 10.0


def test_missing_style_is_named():
    with engine.Engine() as e:
        missing = e.missing_styles([("fix", "nve/bpm/sphere"), ("pair", "no/such/style")])
        assert missing == ["pair no/such/style"]
        with pytest.raises(MissingStyleError, match="pair no/such/style"):
            e.require_styles([("pair", "no/such/style")])


def test_lammps_errors_carry_command_and_log_tail(tmp_path):
    log = tmp_path / "log.lammps"
    with engine.Engine(log=log) as e:
        e.command("units si")
        with pytest.raises(EngineError) as err:
            e.command("region r block 0 1 0 1 0 1 units parsecs")
    exc = err.value
    assert isinstance(exc, HmademError) and isinstance(exc, RuntimeError)
    assert "units parsecs" in str(exc) and "Unknown region units" in str(exc)
    assert "units si" in exc.deck  # the commands sent before
    assert "ERROR" in exc.log_tail and "LAMMPS (" in exc.log_tail


def test_unsafe_log_path_refused(tmp_path):
    with pytest.raises(UnsafeStringError, match="LAMMPS log path"):
        engine.Engine(log=tmp_path / "a b; shell rm -rf x")


def test_two_disk_bond_force_is_kr_dx():
    for kr, dx in ((1e8, 1e-6), (3.3e10, -2e-7)):
        r = two_disk_bond_check(kr=kr, dx=dx)
        assert r["bond_force_n"] == pytest.approx(-kr * dx, rel=1e-9)
        assert r["disk_mass_rel_error"] < 1e-12
        assert r["ok"]


def test_run_deck_plain_lmp(tmp_path):
    deck = tmp_path / "in.test"
    deck.write_text('variable y equal ${x}*2\nprint "Y=${y}"\n')
    proc = engine.run_deck(deck, variables={"x": 21}, log=tmp_path / "log.lammps")
    assert "Y=42" in (tmp_path / "log.lammps").read_text()
    assert proc.returncode == 0
    bad = tmp_path / "in.bad"
    bad.write_text("this_is_not_a_command\n")
    with pytest.raises(EngineError, match="Unknown command"):
        engine.run_deck(bad, log=tmp_path / "log2.lammps")
    with pytest.raises(UnsafeStringError):
        engine.run_deck(deck, variables={"x": "1; shell touch pwned"}, log=tmp_path / "l3")


def test_doctor_ok_and_json(capsys):
    assert main(["doctor", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and report["bond_check"]["ok"] and report["missing_styles"] == []
    assert report["mpi_support"] is True
    pl = report["plugin"]
    assert pl["loaded"] and pl["ok"] and pl["breaks_in_tension"]
    assert max(pl["pull_rel_err"], pl["parallel_pull_rel_err"], pl["low_mode_rel_err"]) < 1e-9
    assert Path(pl["plugin"]).is_file()


def test_doctor_names_a_plugin_that_cannot_be_built(monkeypatch, capsys):
    monkeypatch.setenv("HMADEM_MPICXX", "/nonexistent/mpicxx")
    monkeypatch.setenv("HMADEM_CACHE", "/nonexistent-cache-dir")
    monkeypatch.setattr("shutil.which", lambda name: None)
    monkeypatch.setattr("sys.executable", "/nonexistent/bin/python")
    assert main(["doctor"]) == 1
    assert "mpicxx" in capsys.readouterr().err


def test_doctor_fails_when_a_style_is_missing(monkeypatch, capsys):
    monkeypatch.setattr(engine, "REQUIRED_STYLES", engine.REQUIRED_STYLES + (("fix", "warp/drive"),))
    assert main(["doctor"]) == 1
    captured = capsys.readouterr()
    assert "fix warp/drive" in captured.err and "PROBLEMS" in captured.out
