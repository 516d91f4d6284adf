"""A sweep point that leaves the plate speed to the protocol (``loading_rate_m_s =
"auto"``) runs the protocol's own run function, the one ``hmadem run`` calls: the
same rate choice, the same results, recorded in the run and in the sweep's table."""

import json

import pytest

from hmadem.lmp.settings import RunSettings
from hmadem.protocols import registry
from hmadem.sweep import collect, parse_spec, run_sweep

pytestmark = pytest.mark.lammps


def test_auto_rate_point_is_the_protocols_own_run(tmp_path):
    sweep = parse_spec({
        "name": "rate", "mode": "points",
        "base": {"protocol": "modulus", "mixture": "ac5_neat", "radius_mm": 0.25,
                 "loading_rate_m_s": "auto",
                 "section": {"source": "synthetic", "fraction": 0.4, "seed": 1,
                             "width_mm": 5, "height_mm": 10}},
        "points": [{}],
    })
    rep = run_sweep(sweep, tmp_path / "sw", workers=1, progress=False)
    assert rep.status.complete, rep.failed
    row = collect(tmp_path / "sw").iloc[0]
    result = tmp_path / "sw" / "points" / row["id"] / "result"
    choice = json.loads((result / "run.json").read_text())["rate_choice"]
    # the protocol chose the rate (its default, adapted if that failed its check), and
    # the sweep's table says so
    assert choice["how"] != "given by the user" and choice["fixed_default_m_s"] == registry.get("modulus").default_rate_m_s
    assert row["loading_rate_m_s"] == "auto" and bool(row["rate_given"]) is False
    assert row["rate_runs"] == len(choice["attempts"]) >= 1
    assert row["rate_m_s"] == choice["rate_m_s"]
    assert json.loads((result / "results.json").read_text())["extra"]["rate_choice"] == choice

    # the same model run by the protocol directly (as `hmadem run modulus` does)
    direct = registry.get("modulus").run(result / "model", tmp_path / "direct",
                                     RunSettings(progress=False))
    assert direct.extra["rate_choice"]["rate_m_s"] == choice["rate_m_s"]
    assert direct.modulus_pa == pytest.approx(row["modulus_pa"], rel=1e-9)
