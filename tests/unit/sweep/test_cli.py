"""``hmadem sweep`` end to end with the dry-run runner (Eqs. 18/21, no LAMMPS)."""

import json

import pytest

from hmadem.cli import main

SPEC = """
name = "dry"
mode = "points"
[base]
protocol = "modulus"
mixture = "ac5_neat"
radius_mm = 0.25
[base.section]
source = "synthetic"
fraction = 0.4
seed = 1
width_mm = 8
height_mm = 16
[axes]
protocol = ["modulus", "uniaxial"]
"section.fraction" = [0.3, 0.5]
[[points]]
mixture = "ac5_neat"
[[points]]
mixture = "ac5_cnf1_5"
[[points]]
mixture = "ac5_cnf6_5"
"""


def test_run_status_collect_refit(tmp_path, capsys):
    spec = tmp_path / "dry.toml"
    spec.write_text(SPEC)
    out = tmp_path / "sw"
    assert main(["sweep", "run", str(spec), "-o", str(out), "--dry-run", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "12 points: ran 12 (12 done, 0 failed)" in text
    assert main(["sweep", "run", str(spec), "-o", str(out), "--dry-run", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["ran"] == {} and len(rep["skipped"]) == 12

    assert main(["sweep", "status", str(out)]) == 0
    assert "12 points: 12 done, 0 failed, 0 running, 0 pending" in capsys.readouterr().out
    assert main(["sweep", "status", str(out), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert st["counts"]["done"] == 12 and len(st["points"]) == 12

    assert main(["sweep", "collect", str(out), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 12 and {r["mixture"] for r in rows} == {"ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5"}
    assert (out / "results.parquet").exists() and (out / "results.csv").exists()

    assert main(["sweep", "refit", str(out), "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    for key in ("eq18", "eq21"):
        got, paper = fit[key]["refit"], fit[key]["paper"]
        assert got["n"] == 6
        for name, value in paper["coefficients"].items():
            assert got["coefficients"][name] == pytest.approx(value, rel=1e-6, abs=1e-9)
    assert (out / "fig9_modulus_vs_vi.png").exists()


def test_errors_are_one_line(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text(SPEC.replace('mixture = "ac5_cnf6_5"', 'mixture = "x; shell rm -rf ~"'))
    assert main(["sweep", "run", str(spec), "-o", str(tmp_path / "o"), "--dry-run"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("hmadem sweep: error: load_spec():") and "mixture" in err
    assert not (tmp_path / "o").exists()  # refused before anything was written
    assert main(["sweep", "status", str(tmp_path)]) == 1
    assert "not a sweep folder" in capsys.readouterr().err
