"""Reduction of virtual-test time series (no LAMMPS): synthetic series, exact answers."""

import math

import numpy as np
import pandas as pd
import pytest

from hmadem.lmp.driver import SERIES_COLUMNS, RunSettings, read_timeseries
from hmadem.protocols import analyse_idt, analyse_modulus, analyse_uniaxial, quasi_static_metrics
from hmadem.errors import InputError

E, NU, W, T = 2.0e9, 0.25, 0.02, 1.0


def series(strain, *, imbalance=0.0, broken=None, ke=1e-9, h0=0.05):
    """A series as fix series writes it, for a linear specimen: stress = E strain."""
    strain = np.asarray(strain, dtype=float)
    n = len(strain)
    stress = E * strain
    f = stress * W * T
    df = pd.DataFrame({
        "step": np.arange(1, n + 1) * 100,
        "time_s": np.arange(1, n + 1) * 1e-5,
        "disp_m": strain * h0,
        "strain_plate": strain,
        "strain_axial": strain * 0.9,
        "strain_lateral": strain * 0.9 * NU,
        "gauge_v_m": -strain * 0.9 * h0 / 2,
        "gauge_h_m": strain * 0.9 * NU * W / 2,
        "force_top_n": f * (1 + imbalance / 2),
        "force_bottom_n": f * (1 - imbalance / 2),
        "stress_top_pa": stress * (1 + imbalance / 2),
        "stress_bottom_pa": stress * (1 - imbalance / 2),
        "stress_pa": stress,
        "ke_j": np.full(n, ke),
        "bonds_1": np.full(n, 10.0), "bonds_2": np.full(n, 20.0), "bonds_3": np.full(n, 5.0),
        "work_j": 0.5 * f * strain * h0,
        "pin_force_x_n": np.zeros(n),
    })
    return df


def write_txt(df, path):
    with open(path, "w") as fh:
        fh.write("# Time-averaged data for fix series\n# TimeStep " +
                 " ".join(f"v_{c}" for c in SERIES_COLUMNS) + "\n")
        for _, r in df.iterrows():
            fh.write(f"{int(r['step'])} " + " ".join(f"{r[c]:.12g}" for c in SERIES_COLUMNS) + "\n")


def test_read_timeseries_derives_columns_and_keeps_the_last_duplicate(tmp_path):
    df = series(np.linspace(1e-5, 1e-3, 20))
    write_txt(df, tmp_path / "a.txt")
    # a resumed run appends a header and repeats step 2000 with another value
    extra = df.iloc[[19]].copy()
    extra["ke_j"] = 7.0
    with open(tmp_path / "a.txt", "a") as fh:
        fh.write("# Time-averaged data for fix series\n")
    with open(tmp_path / "b.txt", "w"):
        pass
    write_txt(extra, tmp_path / "b.txt")
    with open(tmp_path / "a.txt", "a") as fh:
        fh.write("".join(ln for ln in open(tmp_path / "b.txt") if not ln.startswith("#")))
    out = read_timeseries(tmp_path / "a.txt", initial_bonds=(12, 20, 8))
    assert len(out) == 20 and out["ke_j"].iloc[-1] == 7.0
    assert list(out["broken_1"].unique()) == [2] and out["broken_total"].iloc[0] == 5
    assert np.allclose(out["stored_energy_j"], 0.5 * out["force_top_n"] * out["disp_m"])
    assert np.allclose(out["imbalance"], 0.0)


def test_uniaxial_analysis_recovers_modulus_peak_and_poisson(tmp_path):
    up = np.linspace(1e-5, 2e-3, 60)
    down = np.linspace(2e-3, 2.4e-3, 10)[1:]
    df = series(np.concatenate([up, down]))
    df.loc[60:, "stress_pa"] = np.linspace(3.9e6, 2.0e6, 9)  # softening after the peak
    df.loc[60:, "bonds_2"] = 15
    write_txt(df, tmp_path / "s.txt")
    out = analyse_uniaxial(read_timeseries(tmp_path / "s.txt", initial_bonds=(10, 20, 5)), {})
    assert out["peak_stress_pa"] == pytest.approx(E * 2e-3)
    assert out["strain_at_peak"] == pytest.approx(2e-3)
    assert out["modulus_pa"] == pytest.approx(E / 0.9, rel=1e-9)
    assert out["modulus_plate_pa"] == pytest.approx(E, rel=1e-9)
    assert out["poisson_ratio"] == pytest.approx(NU, rel=1e-9)
    assert out["broken_bonds"]["matrix"] == 5 and out["broken_bonds_at_peak"]["total"] == 0
    assert out["quasi_static"] and out["imbalance_at_peak"] == pytest.approx(0.0, abs=1e-12)


def test_quasi_static_flag_follows_the_imbalance_at_the_peak(tmp_path):
    for imb, ok in ((0.01, True), (0.03, False)):
        df = series(np.linspace(1e-5, 1e-3, 30), imbalance=imb)
        write_txt(df, tmp_path / "q.txt")
        m = quasi_static_metrics(read_timeseries(tmp_path / "q.txt"))
        assert m["imbalance_at_peak"] == pytest.approx(imb, rel=1e-6)
        assert m["quasi_static"] is ok
    # KE / stored energy
    df = series(np.linspace(1e-5, 1e-3, 30), ke=1e-3)
    write_txt(df, tmp_path / "k.txt")
    d = read_timeseries(tmp_path / "k.txt")
    m = quasi_static_metrics(d)
    stored = 0.5 * E * 1e-3 * W * T * 1e-3 * 0.05
    assert m["ke_ratio_at_peak"] == pytest.approx(1e-3 / stored, rel=1e-6)


def test_modulus_analysis_fits_the_loading_branch_only(tmp_path):
    t_rev = 40e-5
    strain = np.concatenate([np.linspace(0, 150e-6, 41)[1:], np.linspace(150e-6, 0, 41)[1:]])
    df = series(strain)
    # unloading branch softer (hysteresis): the loading fit must not see it
    unl = df["time_s"] > t_rev
    df.loc[unl, "stress_pa"] = 0.5 * E * df.loc[unl, "strain_plate"]
    write_txt(df, tmp_path / "m.txt")
    out = analyse_modulus(read_timeseries(tmp_path / "m.txt"),
                          {"deck": {"t_reverse_s": t_rev, "tau_s": 0.0}})
    assert out["modulus_pa"] == pytest.approx(E / 0.9, rel=1e-9)
    assert out["modulus_unloading_pa"] == pytest.approx(0.5 * E / 0.9, rel=1e-9)
    assert out["strain_at_peak"] == pytest.approx(150e-6)


def test_idt_analysis_inverts_the_elastic_solution(tmp_path):
    from hmadem.lab import idt_coefficients, idt_gauge_deformations

    d, strip, gauge, e, nu = 0.1, 0.1 * 19 / 150, 0.1 * 50.8 / 150, 3e9, 0.3
    coeffs = idt_coefficients(strip, d, gauge)
    load = np.linspace(10, 4000, 40)
    dv, dh = idt_gauge_deformations(1.0, e, nu, T, coeffs)
    df = series(np.linspace(1e-6, 1e-4, 40))
    df["force_top_n"] = df["force_bottom_n"] = load
    df["gauge_v_m"], df["gauge_h_m"] = dv * load, dh * load
    write_txt(df, tmp_path / "i.txt")
    out = analyse_idt(read_timeseries(tmp_path / "i.txt"), {}, diameter_m=d, strip_width_m=strip,
                      thickness_m=T, gauge_m=gauge)
    assert out["its_pa"] == pytest.approx(2 * 4000 / (math.pi * d * T))
    assert out["ics_pa"] == pytest.approx(6 * 4000 / (math.pi * d * T))
    assert out["idt_modulus_pa"] == pytest.approx(e, rel=1e-9)
    assert out["idt_poisson_ratio"] == pytest.approx(nu, rel=1e-9)


def test_run_settings_refuse_impossible_values():
    for kw in ({"rate_m_s": -1.0}, {"stop_fraction": 1.5}, {"safety": 0.0}, {"nout": 0},
               {"dump_every": -1}, {"nout": 100, "nevery": 7}, {"max_strain": 0}):
        with pytest.raises(InputError):
            RunSettings(**kw)


def _failing_series(tmp_path, *, broken_from_row):
    """A uniaxial series that peaks at row 59 and softens; matrix bonds (20 of 35)
    break from ``broken_from_row`` on."""
    up = np.linspace(1e-5, 2e-3, 60)
    down = np.linspace(2e-3, 2.4e-3, 10)[1:]
    df = series(np.concatenate([up, down]))
    df.loc[60:, "stress_pa"] = np.linspace(3.9e6, 2.0e6, 9)
    df.loc[broken_from_row:, "bonds_2"] = 15
    write_txt(df, tmp_path / "s.txt")
    return read_timeseries(tmp_path / "s.txt", initial_bonds=(10, 20, 5))


def test_uniaxial_warns_when_the_modulus_window_includes_damage(tmp_path):
    """Bonds broken from the start of the modulus window: the warning is reported (it
    was appended after the warnings were frozen, and never seen)."""
    out = analyse_uniaxial(_failing_series(tmp_path, broken_from_row=1), {})
    assert any("the modulus includes damage" in w for w in out["warnings"])
    clean = analyse_uniaxial(_failing_series(tmp_path, broken_from_row=60), {})
    assert not any("damage" in w for w in clean["warnings"])


def test_uniaxial_warns_when_no_bond_broke_and_when_not_quasi_static(tmp_path):
    df = series(np.linspace(1e-5, 2e-3, 60), imbalance=0.05)
    write_txt(df, tmp_path / "s.txt")
    out = analyse_uniaxial(read_timeseries(tmp_path / "s.txt", initial_bonds=(10, 20, 5)), {})
    assert any("no bond broke" in w for w in out["warnings"])
    assert any("not quasi-static; lower rate_m_s" in w and "5 % > 2 %" in w
               for w in out["warnings"])
    assert out["quasi_static"] is False
