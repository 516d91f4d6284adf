"""Refitting Eqs. 18 and 21 from collected tables; Fig. 9."""

import numpy as np
import pandas as pd
import pytest

from hmadem.correction import modulus_eq18, strength_eq21
from hmadem.sweep.refit import PAPER, fig9, refit


def table(noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for e_mpa, cnf in ((391, 0.0), (679, 1.5), (472, 6.5)):
        for v in (0.35, 0.45, 0.55, 0.6):
            e = modulus_eq18(e_mpa * 1e6, v) * np.exp(noise * rng.standard_normal())
            s = strength_eq21(e_mpa * 1e6, v, cnf) * np.exp(noise * rng.standard_normal())
            rows.append({"state": "done", "protocol": "modulus", "e_am_pa": e_mpa * 1e6,
                         "e_am_mpa": e_mpa, "v_i": v, "cnf_percent": cnf, "modulus_pa": e})
            rows.append({"state": "done", "protocol": "uniaxial", "e_am_pa": e_mpa * 1e6,
                         "e_am_mpa": e_mpa, "v_i": v, "cnf_percent": cnf, "peak_stress_pa": s})
    rows.append({"state": "failed", "protocol": "modulus", "e_am_pa": 391e6, "e_am_mpa": 391,
                 "v_i": 0.5, "cnf_percent": 0.0})
    return pd.DataFrame(rows)


def test_exact_data_give_the_paper_coefficients(tmp_path):
    rep = refit(table(), figure=tmp_path / "fig9.png")
    assert rep.modulus.n == 12 and rep.strength.n == 12  # the failed row is left out
    for key, fit in (("eq18", rep.modulus), ("eq21", rep.strength)):
        for name, value in PAPER[key]["coefficients"].items():
            assert fit.coefficients[name] == pytest.approx(value, rel=1e-9, abs=1e-12)
        assert fit.r2 == pytest.approx(1.0)
    assert (tmp_path / "fig9.png").stat().st_size > 1000
    t = rep.table()
    assert list(t[t["relation"] == "eq18"]["quantity"]) == ["a", "b", "c", "R^2", "n"]
    assert t.set_index(["relation", "quantity"]).loc[("eq21", "d"), "paper"] == -0.031
    text = rep.text()
    assert "paper    1.983" in text and "paper    287.5" in text and "R^2" in text


def test_noisy_data_and_reports(tmp_path):
    rep = refit(table(noise=0.02, seed=3))
    assert rep.modulus.coefficients["c"] == pytest.approx(3.909, rel=0.1)
    assert 0.8 < rep.modulus.r2 < 1.0
    d = rep.to_dict()
    assert d["eq18"]["paper"]["coefficients"]["a"] == 1.983 and d["eq18"]["refit"]["n"] == 12


def test_too_little_data_is_reported_not_raised():
    t = table()
    one_e = t[(t["e_am_mpa"] == 391)]
    rep = refit(one_e)
    assert rep.modulus is None and "full rank" in rep.notes["eq18"]
    rep = refit(t[t["protocol"] == "modulus"])
    assert rep.strength is None and "no done uniaxial test" in rep.notes["eq21"]
    assert "not fitted" in rep.text()


def test_fig9_alone(tmp_path):
    t = table()
    p = fig9(t[t["protocol"] == "modulus"], tmp_path / "f.png")
    assert p.exists()


def test_quasi_static_only_leaves_out_flagged_runs():
    t = table()
    t["quasi_static"] = True
    t.loc[t.index[:4], "quasi_static"] = False
    rep = refit(t, quasi_static_only=True)
    assert rep.modulus.n + rep.strength.n == 24 - 4
