"""hmadem.presets: every choice of a preset is a real option of its stage, with a basis
and a source; the CLI applies a preset under the options given (no LAMMPS run)."""

import json
from dataclasses import fields

import pytest

from hmadem.cli import main
from hmadem.errors import InputError
from hmadem.lmp.build import BuildOptions
from hmadem.lmp.settings import RunSettings
from hmadem.presets import BASES, PRESETS, STAGES, Choice, get_preset


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_choice_is_an_option_of_its_stage(name):
    p = get_preset(name)
    assert {c.stage for c in p.choices} <= set(STAGES)
    for c in p.choices:
        assert c.basis in BASES and len(c.source) > 10, c
    BuildOptions.of(**p.options("build"))           # accepted as they are
    run = RunSettings(**p.options("run"))
    assert set(p.options("run")) <= {f.name for f in fields(RunSettings)}
    assert set(p.options("section")) <= {"width_m", "height_m"}
    assert set(p.options("model")) <= {"calibration"}
    assert json.loads(json.dumps(p.to_dict()))["name"] == name
    assert run.to_dict()  # serialisable


def test_paper_preset_is_what_the_paper_and_pfc2d_say():
    p = get_preset("paper")
    run, build = p.options("run"), p.options("build")
    assert run["rate_m_s"] == 0.05 and run["local_damping"] == 0.7
    assert run["timestep_rule"] == "pfc_local" and run["safety"] == 0.8
    assert build["radius_m"] == pytest.approx(0.127e-3) and build["thickness_m"] == 1.0
    assert build["bond_model"] == "pfc" and build["orientation"] == "square"
    assert build["damping_ratio"] == 0.0
    assert p.options("section") == {"width_m": 25e-3, "height_m": 50e-3}
    assert p.options("model") == {"calibration": None}
    stated = {c.option for c in p.choices if c.basis == "stated"}
    assert {"rate_m_s", "radius_m", "thickness_m", "width_m", "height_m", "bond_model"} <= stated


def test_unknown_preset_stage_and_basis_are_one_line_errors():
    with pytest.raises(InputError, match="unknown preset 'papr'.*paper"):
        get_preset("papr")
    with pytest.raises(InputError, match="stage must be one of"):
        get_preset("paper").options("runs")
    with pytest.raises(InputError, match="basis must be one of"):
        Choice("run", "rate_m_s", 1.0, "guess", "nowhere")


def test_run_settings_refuse_bad_damping_and_rule():
    with pytest.raises(InputError, match="local_damping must be a coefficient in \\[0, 1\\)"):
        RunSettings(local_damping=1.0)
    with pytest.raises(InputError, match="timestep_rule must be one of critical, pfc_local"):
        RunSettings(timestep_rule="pfc")


def test_cli_run_applies_the_preset_under_the_given_options():
    import argparse

    from hmadem.commands import run as cmd

    ap = argparse.ArgumentParser()
    cmd.register(ap.add_subparsers())
    args = ap.parse_args(["run", "uniaxial", "m", "-o", "r", "--preset", "paper",
                          "--rate-m-s", "0.01"])
    s = cmd._settings(args)
    assert (s.rate_m_s, s.local_damping, s.timestep_rule, s.safety) == (0.01, 0.7, "pfc_local", 0.8)
    assert "--preset" in cmd.rank_command(args) and "paper" in cmd.rank_command(args)
    plain = cmd._settings(ap.parse_args(["run", "uniaxial", "m", "-o", "r"]))
    assert (plain.local_damping, plain.timestep_rule) == (0.0, "critical")


def test_cli_build_preset_model_and_override(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["build", "--synthetic", "--seed", "1", "--preset", "paper", "--radius-mm", "1.0",
                 "--width-mm", "10", "--height-mm", "20", "--no-figure", "-o", str(out)]) == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["bond_model"] == "pfc" and meta["radius_m"] == pytest.approx(1e-3)
    text = json.dumps(meta)
    assert '"damping_ratio": 0.0' in text and '"orientation": "square"' in text
    assert main(["build", "--synthetic", "--preset", "nope", "-o", str(tmp_path / "x")]) == 1
    assert "unknown preset 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_cli_build_preset_disk_takes_its_diameter_not_the_rectangle(tmp_path):
    out = tmp_path / "d"
    assert main(["build", "--synthetic", "--preset", "paper", "--radius-mm", "1.0",
                 "--diameter-mm", "20", "--no-figure", "-o", str(out)]) == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["bond_model"] == "pfc" and '"shape": "disk"' in json.dumps(meta)


def test_cli_run_unknown_preset_fails_before_mpirun(tmp_path, capsys):
    assert main(["run", "uniaxial", str(tmp_path / "m"), "-o", str(tmp_path / "r"), "--np", "2",
                 "--preset", "nope"]) == 1
    assert "unknown preset 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
