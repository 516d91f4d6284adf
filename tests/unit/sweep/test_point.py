"""One point in this process: the real model build, a stand-in protocol (no LAMMPS).

The sweep reads the run's results.json and keeps its own record (V_i, counts, resume
facts, how the rate was chosen) in the store: it never rewrites what the protocol
wrote."""

import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import pytest

from hmadem.protocols import registry
from hmadem.sweep import point
from hmadem.sweep.spec import parse_spec


def config(**over):
    base = {"protocol": "modulus", "mixture": "ac5_neat", "radius_mm": 0.25,
            "section": {"source": "synthetic", "fraction": 0.4, "seed": 1, "width_mm": 5,
                        "height_mm": 10}}
    base.update(over)
    return parse_spec({"base": base, "axes": {"section.seed": [1]}}).points[0]


@pytest.fixture
def protocol(monkeypatch):
    """A stand-in run function: writes results.json as a protocol does, records its calls."""
    calls = []

    def run(model_dir, run_dir, settings, *, resume, overwrite):
        calls.append({"model_dir": model_dir, "rate_m_s": settings.rate_m_s, "resume": resume})
        (Path(run_dir) / "results.json").write_text('{"modulus_pa": 1.5e9, "note": "as written"}')
        return SimpleNamespace(extra={"rate_choice": {"attempts": [{}, {}], "rate_m_s": 0.001}})

    real = registry.get
    monkeypatch.setattr(registry, "get", lambda name: replace(real(name), run=run))
    return calls


def test_run_point_builds_the_model_and_leaves_results_json_alone(tmp_path, protocol):
    cfg = config()
    rec = point.run_point(cfg, tmp_path)
    out = tmp_path / "outputs"
    assert (out / "results.json").read_text() == '{"modulus_pa": 1.5e9, "note": "as written"}'
    section = json.loads((out / "section.json").read_text())
    assert rec["v_i"] == section["v_i"] and 0.2 < rec["v_i"] < 0.6
    assert rec["n_disks"] == section["n_disks"] > 100 and rec["n_bonds"] > rec["n_disks"]
    assert rec["sweep_point"] == cfg.id and rec["resumed"] is False
    assert rec["rate_given"] is True and rec["rate_runs"] == 2
    assert protocol == [{"model_dir": str(out / "model"), "rate_m_s": 0.05, "resume": False}]
    model = json.loads((out / "model" / "model.json").read_text())
    assert model["provenance"]["sweep_point"] == cfg.id


def test_auto_rate_reaches_the_protocol_as_none(tmp_path, protocol):
    rec = point.run_point(config(loading_rate_m_s="auto"), tmp_path)
    assert protocol[0]["rate_m_s"] is None and rec["rate_given"] is False


def test_a_second_attempt_reuses_the_intact_model(tmp_path, protocol):
    cfg = config()
    point.run_point(cfg, tmp_path)
    manifest = (tmp_path / "outputs" / "model_manifest.json").read_text()
    model_json = (tmp_path / "outputs" / "model" / "model.json").read_text()
    point.run_point(cfg, tmp_path)  # no checkpoint: the run starts afresh, the model stays
    assert (tmp_path / "outputs" / "model" / "model.json").read_text() == model_json
    assert (tmp_path / "outputs" / "model_manifest.json").read_text() == manifest
    assert [c["resume"] for c in protocol] == [False, False]


@pytest.mark.parametrize("lattice", ["columns", "square"])
def test_the_lattice_orientation_reaches_the_model(lattice, tmp_path):
    info = point.point_model(config(lattice=lattice), tmp_path / "m")
    model = json.loads((tmp_path / "m" / "model.json").read_text())
    assert model["geometry"]["lattice_orientation"] == lattice and info["n_disks"] > 100
    point.point_model(config(), tmp_path / "r")
    assert json.loads((tmp_path / "r" / "model.json").read_text())["geometry"]["lattice_orientation"] == "rows"
