"""hmadem.lab (Eqs. 1-6, lab records) and the ``hmadem lab`` CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from datafiles import LAB_IDT_CYCLIC, LAB_ITS_RAMP

from hmadem import lab
from hmadem.cli import main
from hmadem.errors import InputError
from hmadem.lab import (
    KIM_150MM,
    IDTCoefficients,
    LabRecord,
    cyclic_amplitudes,
    idt_coefficients,
    idt_dynamic_modulus,
    idt_gauge_deformations,
    idt_poisson_ratio,
    indirect_compressive_strength,
    indirect_tensile_strength,
    peak_load,
    read_lab_record,
    reduce_idt_modulus_record,
    reduce_strength,
    reduce_strength_record,
    shear_strength,
    strength_from_load,
)

# ----------------------------------------------------------------- synthetic records
#
# The CSVs in tests/data/lab are written by these generators (see
# test_committed_records_are_reproducible); the known values below are their truth.

CYCLIC = dict(  # 5 Hz IDT E* test of an elastic disk E = 2000 MPa, nu = 0.35, d = 32 mm
    f=5.0, cycles=8, spc=40, p_amp=750.0, p_mean=800.0, e_pa=2000e6, nu=0.35,
    thickness=0.032, lag_deg=25.0, noise=0.003, seed=20240601,
)
RAMP = dict(peak_kn=12.5, t_peak=2.0, n=61, seed=7)  # ramp to failure at 12.5 kN, t = 2 s


def make_cyclic(f, cycles, spc, p_amp, p_mean, e_pa, nu, thickness, lag_deg, noise, seed):
    """Haversine-like cyclic IDT record; dv recorded negative (shortening), with creep."""
    rng = np.random.default_rng(seed)
    dv_amp, dh_amp = idt_gauge_deformations(p_amp, e_pa, nu, thickness)  # Kim's signs
    dv_amp, dh_amp = abs(dv_amp), dh_amp
    n = cycles * spc + 1
    t = np.arange(n) / (spc * f)
    ramp = np.clip(t * f / 2, 0, 1)  # two conditioning cycles of growing amplitude
    w, lag = 2 * math.pi * f, math.radians(lag_deg)
    load = p_mean + ramp * p_amp * np.sin(w * t) + noise * p_amp * rng.standard_normal(n)
    creep = 2e-6 * t  # m/s
    dv = -(creep + ramp * dv_amp * np.sin(w * t - lag)) + noise * dv_amp * rng.standard_normal(n)
    dh = 0.5 * creep + ramp * dh_amp * np.sin(w * t - lag) + noise * dh_amp * rng.standard_normal(n)
    return pd.DataFrame({
        "time_s": np.round(t, 6), "load_kn": np.round(load / 1e3, 7),
        "dv_mm": np.round(dv * 1e3, 8), "dh_mm": np.round(dh * 1e3, 8),
    })


def make_ramp(peak_kn, t_peak, n, seed):
    """Load rising linearly to ``peak_kn`` at ``t_peak`` then dropping (post-peak)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 3.0, n)
    load = np.where(t <= t_peak, peak_kn * t / t_peak, peak_kn * (1 - 0.8 * (t - t_peak)))
    load = load - 0.01 * rng.random(n) * (np.abs(t - t_peak) > 1e-9)  # never above the peak
    dv, dh = -0.5 * t, 0.2 * t
    return pd.DataFrame({"time_s": np.round(t, 6), "load_kn": np.round(load, 4),
                         "dv_mm": np.round(dv, 6) + 0.0, "dh_mm": np.round(dh, 6)})


def test_committed_records_are_reproducible():
    got = pd.read_csv(LAB_IDT_CYCLIC)
    pd.testing.assert_frame_equal(got, make_cyclic(**CYCLIC), check_exact=False, rtol=1e-9)
    got = pd.read_csv(LAB_ITS_RAMP, comment="#")
    pd.testing.assert_frame_equal(got, make_ramp(**RAMP), check_exact=False, rtol=1e-9)


# --------------------------------------------------------------------------- Eq. 1


def test_kim_preset_is_the_papers():
    c = KIM_150MM
    assert (c.beta1, c.beta2, c.gamma1, c.gamma2) == (-0.0202307, -0.0062774, 0.0054818, 0.0174723)
    assert (c.strip_width_m, c.diameter_m, c.gauge_m) == pytest.approx((0.019, 0.150, 0.0508))


def test_hondros_integration_reproduces_kims_coefficients():
    c = idt_coefficients(0.019, 0.150, 0.0508)
    for name in ("beta1", "beta2", "gamma1", "gamma2"):
        assert getattr(c, name) == pytest.approx(getattr(KIM_150MM, name), rel=5e-4), name


def test_hondros_narrow_strip_tends_to_point_load_solution():
    # Point load (Frocht): on the horizontal diameter sigma_x = 2P/(pi D t) (1-4x^2/D^2)^2/(1+4x^2/D^2)^2
    # and sigma_y = -2P/(pi D t) (4/(1+4x^2/D^2)^2 - 1). Hondros' f = (a/D) g as a -> 0.
    from scipy.integrate import quad

    dia, gauge, a = 0.150, 0.0508, 1e-5
    u = lambda x: 4 * x * x / dia**2  # noqa: E731
    gx = quad(lambda x: ((1 - u(x)) / (1 + u(x))) ** 2, -gauge / 2, gauge / 2)[0]
    gy = quad(lambda x: -(4 / (1 + u(x)) ** 2 - 1), -gauge / 2, gauge / 2)[0]
    c = idt_coefficients(a, dia, gauge)
    assert c.gamma1 / (a / dia) == pytest.approx(gx, rel=1e-3)
    assert c.gamma2 / (a / dia) == pytest.approx(-gy, rel=1e-3)


def test_eq1_hand_computation():
    # P = 1000 N, a = 19 mm, d = 32 mm, Dv = -10 um (shortening), Dh = +4 um (extension)
    # 2P/(pi a d)             = 2000 / (pi * 0.019 * 0.032)            = 1.047072e6 N/m^2
    # b1 g2 - b2 g1           = -0.0202307*0.0174723 + 0.0062774*0.0054818 = -3.190654e-4 m^2
    # g2 Dv - b2 Dh           = -0.0174723e-5 + 0.0062774*4e-6           = -1.496134e-7 m^2
    # E* = 1.047072e6 * 2132.599 m^-1 ... = 2.232985e9 Pa
    e = idt_dynamic_modulus(1000.0, 0.019, 0.032, -10e-6, 4e-6)
    assert e == pytest.approx(2.232985e9, rel=1e-6)
    assert idt_poisson_ratio(-10e-6, 4e-6) == pytest.approx(0.174482, rel=1e-5)
    # the same readings given as magnitudes
    assert idt_dynamic_modulus(1000.0, 0.019, 0.032, 10e-6, 4e-6, signs="magnitude") == e


@pytest.mark.parametrize("e_mpa,nu", [(2000, 0.35), (500, 0.45), (12000, 0.2), (3000, 0.0)])
def test_eq1_inverts_the_elastic_disk_solution(e_mpa, nu):
    dv, dh = idt_gauge_deformations(750.0, e_mpa * 1e6, nu, 0.032)
    assert dv < 0 < dh  # loaded disk: vertical gauge shortens, horizontal extends
    assert idt_dynamic_modulus(750.0, 0.019, 0.032, dv, dh) == pytest.approx(e_mpa * 1e6, rel=1e-12)
    assert idt_poisson_ratio(dv, dh) == pytest.approx(nu, abs=1e-12)


def test_eq1_paper_strain_level():
    # E = 2 GPa, P = 750 N on a 32 mm slice: Dh / 50.8 mm ~ 90 microstrain (paper: 80-100)
    _, dh = idt_gauge_deformations(750.0, 2e9, 0.35, 0.032)
    assert 80 < dh / 0.0508 * 1e6 < 100


def test_eq1_broadcasts():
    e = idt_dynamic_modulus(np.array([500.0, 1000.0]), 0.019, 0.032, -10e-6, 4e-6)
    assert isinstance(e, np.ndarray) and e[1] == pytest.approx(2 * e[0])


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(dv_m=10e-6), r"idt_dynamic_modulus\(\): dv_m must be negative"),
        (dict(dh_m=-4e-6), r"idt_dynamic_modulus\(\): dh_m must be positive"),
        (dict(load_n=-1000.0), r"load_n must be positive, got -1000.0"),
        (dict(thickness_m=0.0), r"thickness_m must be positive"),
        (dict(load_n=float("nan")), r"load_n must be finite"),
        (dict(load_n="1 kN"), r"load_n must be a number, got '1 kN'"),
        (dict(strip_width_m=0.025), r"strip_width_m must match the coefficients' strip width \(19 mm\)"),
        (dict(signs="abs"), r"signs must be one of"),
        (dict(dv_m=-10e-6, signs="magnitude"), r"dv_m must be a positive magnitude"),
    ],
)
def test_eq1_bad_input(kwargs, match):
    args = dict(load_n=1000.0, strip_width_m=0.019, thickness_m=0.032, dv_m=-10e-6, dh_m=4e-6)
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        idt_dynamic_modulus(**args)


def test_idt_coefficients_bad_input():
    with pytest.raises(InputError, match=r"IDTCoefficients\(\): gauge_m must be positive"):
        IDTCoefficients(-0.02, -0.006, 0.005, 0.017, 0.019, 0.15, 0.0)
    with pytest.raises(InputError, match=r"idt_coefficients\(\): gauge_m must be shorter"):
        idt_coefficients(0.019, 0.15, 0.2)


# ------------------------------------------------------------------------ Eqs. 2-6


def test_its_ics_hand_computation():
    # P = 10 kN, D = 150 mm, t = 32 mm: 2P/(pi D t) = 20000 / 0.0150796 = 1.326291 MPa
    its = indirect_tensile_strength(10e3, 0.150, 0.032)
    assert its == pytest.approx(1.326291e6, rel=1e-6)
    assert indirect_compressive_strength(10e3, 0.150, 0.032) == pytest.approx(3 * its, rel=1e-12)


def test_p_over_a_matches_table2_orders():
    # Table 2: neat AM tensile strength 448 kPa on the 645 mm^2 dogbone -> P = 288.96 N
    assert strength_from_load(288.96, 645e-6) == pytest.approx(448e3, rel=1e-6)
    # neat AM compressive strength 3.1 MPa on a 25 mm cylinder -> P = 3.1e6 * pi * 0.025^2 / 4
    p = 3.1e6 * math.pi * 0.025**2 / 4
    assert strength_from_load(p, lab.circle_area(0.025)) == pytest.approx(3.1e6)
    assert shear_strength(1755.0, 1e-3) == pytest.approx(1.755e6)


@pytest.mark.parametrize("fn", [strength_from_load, shear_strength])
def test_p_over_a_bad_input(fn):
    with pytest.raises(InputError, match=rf"{fn.__name__}\(\): area_m2 must be positive, got 0.0"):
        fn(100.0, 0.0)
    with pytest.raises(InputError, match=r"load_n must be finite"):
        fn(np.array([1.0, np.nan]), 1e-3)


# -------------------------------------------------------------------------- records


def _write(tmp_path, text, name="rec.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_read_record_converts_units_and_averages_lvdts(tmp_path):
    p = _write(tmp_path, "# specimen A1\ntime_ms,load_kN,dv_front_mm,dv_back_mm,dh_um,temp_c\n"
                         "0,0.0,0.0,0.0,0,25\n500,1.5,-0.010,-0.012,4,25\n1000,3.0,-0.02,-0.02,8,25\n")
    r = read_lab_record(p)
    np.testing.assert_allclose(r.time_s, [0, 0.5, 1.0])
    np.testing.assert_allclose(r.load_n, [0, 1500, 3000])
    np.testing.assert_allclose(r.dv_m, [0, -11e-6, -20e-6])
    np.testing.assert_allclose(r.dh_m, [0, 4e-6, 8e-6])
    assert r.columns["dv"] == ("dv_front_mm", "dv_back_mm") and len(r) == 3
    with pytest.raises(ValueError):
        r.load_n[0] = 1.0  # read-only


@pytest.mark.parametrize(
    "text,match",
    [
        ("time_s,dv_mm\n0,1\n1,2\n", r"must have a load column \(load_n, load_kn\)"),
        ("time_s,load_kn\n0,1\n1,abc\n",
         r"column 'load_kn' .* must hold finite numbers, got 'abc' in data row 2"),
        ("time_s,load_kn\n0,1\n1,\n", r"got a missing value in data row 2"),
        ("time_s,load_kn\n0,1\n1,nan\n", r"got 'nan' in data row 2"),
        ("", r"is empty"),
        ("time_s,load_kn\n", r"has a header but no data rows"),
        ("time_s,load_lbf\n0,1\n1,2\n",
         r"column 'load_lbf' has unknown unit 'lbf'; known units for 'load': n, kn"),
        ("time,load_n\n0,1\n1,2\n", r"column 'time' must declare its unit"),
        ("time_s,load_n,load_kn\n0,1,1\n1,2,2\n", r"must have one load column"),
        ("time_s,load_n\n0,1\n0,2\n", r"time_s must increase strictly"),
    ],
)
def test_read_record_bad_input(tmp_path, text, match):
    with pytest.raises(InputError, match=r"read_lab_record\(\): .*" + match):
        read_lab_record(_write(tmp_path, text))


def test_read_record_missing_file_and_deformations(tmp_path):
    with pytest.raises(InputError, match=r"read_lab_record\(\): path must be an existing file"):
        read_lab_record(tmp_path / "nope.csv")
    p = _write(tmp_path, "time_s,load_n\n0,1\n1,2\n")
    with pytest.raises(InputError, match=r"must have a dv column"):
        read_lab_record(p, require_deformations=True)


def test_peak_load_of_ramp():
    rec = read_lab_record(LAB_ITS_RAMP)
    pk = peak_load(rec)
    assert pk.load_n == pytest.approx(12.5e3) and pk.time_s == pytest.approx(2.0)
    assert pk.dv_m == pytest.approx(-1e-3) and pk.dh_m == pytest.approx(0.4e-3)
    # compression recorded negative: the peak is of |load|
    neg = LabRecord(rec.time_s, -rec.load_n)
    assert peak_load(neg).load_n == pytest.approx(12.5e3) and peak_load(neg).dv_m is None
    assert pk.to_dict()["peak_load_n"] == pk.load_n


def test_reduce_strength_record_its():
    res = reduce_strength_record(LAB_ITS_RAMP, "its", diameter_m=0.150, thickness_m=0.032)
    assert res.strength_pa == pytest.approx(2 * 12.5e3 / (math.pi * 0.150 * 0.032))
    d = res.to_dict()
    assert d["its_pa"] == d["strength_pa"] == res.strength_pa and d["equation"] == "2"
    assert d["time_at_peak_s"] == pytest.approx(2.0)


def test_reduce_strength_kinds_and_errors():
    ics = reduce_strength("ics", 10e3, diameter_m=0.15, thickness_m=0.032)
    assert ics.strength_pa == pytest.approx(3.978874e6, rel=1e-6)  # 6 P / (pi D t)
    bond = reduce_strength("bond", 144.48, area_m2=645e-6)
    assert bond.strength_pa == pytest.approx(224e3, rel=1e-5) and "bond_strength_pa" in bond.to_dict()
    comp = reduce_strength("compressive", 1000.0, diameter_m=0.025)
    assert comp.area_m2 == pytest.approx(math.pi * 0.025**2 / 4)
    with pytest.raises(InputError, match=r"reduce_strength\(\): kind must be one of"):
        reduce_strength("flexural", 1.0, area_m2=1.0)
    with pytest.raises(InputError, match=r"kind 'its' needs diameter_m and thickness_m"):
        reduce_strength("its", 1.0, diameter_m=0.15)
    with pytest.raises(InputError, match=r"area_m2 is not used by kind 'ics'"):
        reduce_strength("ics", 1.0, diameter_m=0.15, thickness_m=0.03, area_m2=1.0)
    with pytest.raises(InputError, match=r"needs exactly one of area_m2 or diameter_m"):
        reduce_strength("shear", 1.0, area_m2=1e-3, diameter_m=0.06)


# ------------------------------------------------------------------ cyclic amplitudes


@pytest.fixture(scope="module")
def cyclic_record():
    return read_lab_record(LAB_IDT_CYCLIC)


def _truth():
    dv, dh = idt_gauge_deformations(CYCLIC["p_amp"], CYCLIC["e_pa"], CYCLIC["nu"], CYCLIC["thickness"])
    return CYCLIC["p_amp"], -dv, dh


@pytest.mark.parametrize("freq", [None, 5.0])
@pytest.mark.parametrize("method,rel", [("fit", 3e-3), ("peak", 1.5e-2)])
def test_cyclic_amplitudes_recover_known_values(cyclic_record, freq, method, rel):
    p, dv, dh = _truth()
    a = cyclic_amplitudes(cyclic_record, freq, n_cycles=5, method=method)
    assert a.frequency_hz == pytest.approx(5.0, rel=1e-3)
    assert a.frequency_source == ("estimated" if freq is None else "given")
    assert a.load_amplitude_n == pytest.approx(p, rel=rel)
    assert a.dv_amplitude_m == pytest.approx(dv, rel=rel)
    assert a.dh_amplitude_m == pytest.approx(dh, rel=rel)
    assert a.load_mean_n == pytest.approx(800.0, rel=1e-3)
    assert a.dv_phase_lag_deg == pytest.approx(25.0, abs=0.5)
    assert a.dh_phase_lag_deg == pytest.approx(25.0, abs=0.5)
    assert a.dv_inverted is True and a.dh_inverted is False  # dv recorded negative
    assert a.t_end_s - a.t_start_s == pytest.approx(1.0, abs=0.01)  # 5 cycles at 5 Hz
    assert a.dh_drift_m_per_s == pytest.approx(1e-6, rel=0.05)


def test_cyclic_amplitudes_exact_sinusoid_and_phase():
    t = np.linspace(0, 3, 601)  # 2 Hz: 6 cycles of 100 samples
    load = 1000 + 500 * np.cos(2 * math.pi * 2 * t)
    dh = 3e-6 * np.cos(2 * math.pi * 2 * t - math.radians(40))
    a = cyclic_amplitudes(LabRecord(t, load, dh_m=dh), 2.0, n_cycles=4)
    assert a.load_amplitude_n == pytest.approx(500, rel=1e-10)
    assert a.dh_amplitude_m == pytest.approx(3e-6, rel=1e-10)
    assert a.dh_phase_lag_deg == pytest.approx(40, abs=1e-8) and a.load_r2 == pytest.approx(1.0)
    assert a.dv_amplitude_m is None and a.to_dict()["dv_amplitude_m"] is None


def test_cyclic_amplitudes_bad_input(cyclic_record):
    msg = r"cyclic_amplitudes\(\): n_cycles must be <= the complete cycles in the record "
    with pytest.raises(InputError, match=msg + r"\(8 at 5 Hz\), got 9"):
        cyclic_amplitudes(cyclic_record, 5.0, n_cycles=9)
    with pytest.raises(InputError, match=r"must be sampled at >= 8 samples per cycle"):
        cyclic_amplitudes(cyclic_record, 25.0, n_cycles=5)
    with pytest.raises(InputError, match=r"method must be one of"):
        cyclic_amplitudes(cyclic_record, 5.0, method="rms")
    with pytest.raises(InputError, match=r"n_cycles must be a positive integer, got 0"):
        cyclic_amplitudes(cyclic_record, 5.0, n_cycles=0)
    with pytest.raises(InputError, match=r"frequency_hz must be positive"):
        cyclic_amplitudes(cyclic_record, -1.0)
    flat = LabRecord(np.arange(100) * 0.01, np.ones(100))
    with pytest.raises(InputError, match=r"estimate_frequency\(\): signal must vary"):
        cyclic_amplitudes(flat)


def test_reduce_idt_modulus_record(cyclic_record):
    res = reduce_idt_modulus_record(cyclic_record, thickness_m=0.032)
    assert res.modulus_pa == pytest.approx(2000e6, rel=5e-3)
    assert res.poisson_ratio == pytest.approx(0.35, abs=0.01)
    assert 80 < res.horizontal_microstrain < 100
    d = res.to_dict()
    assert d["modulus_pa"] == res.modulus_pa and d["coefficients"]["beta1_m"] == -0.0202307
    peak = reduce_idt_modulus_record(cyclic_record, thickness_m=0.032, method="peak", frequency_hz=5.0)
    assert peak.modulus_pa == pytest.approx(2000e6, rel=2e-2)


def test_reduce_idt_modulus_record_needs_deformations(tmp_path):
    p = _write(tmp_path, "time_s,load_n\n" + "".join(f"{i / 100},{math.sin(i / 5)}\n" for i in range(200)))
    with pytest.raises(InputError, match=r"must have a dv column"):
        reduce_idt_modulus_record(p, thickness_m=0.032)
    rec = LabRecord(np.arange(200) / 100, np.sin(np.arange(200) / 5))
    with pytest.raises(InputError, match=r"reduce_idt_modulus_record\(\): record must have dv and dh"):
        reduce_idt_modulus_record(rec, thickness_m=0.032)
    with pytest.raises(InputError, match=r"record must be a LabRecord or a CSV path"):
        reduce_idt_modulus_record(42, thickness_m=0.032)


# ---------------------------------------------------------------------------- CLI


def test_cli_its_summary_json(capsys):
    args = ["lab", "its", "--load-kn", "10", "--diameter-mm", "150", "--thickness-mm", "32"]
    assert main(args + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["its_pa"] == pytest.approx(1.326291e6, rel=1e-6) and out["peak_load_n"] == 10e3
    assert out["diameter_m"] == pytest.approx(0.15) and out["kind"] == "its"


def test_cli_strength_record_human(capsys):
    rc = main(["lab", "strength", str(LAB_ITS_RAMP), "--kind", "ics",
               "--diameter-mm", "150", "--thickness-mm", "32"])
    out = capsys.readouterr().out
    assert rc == 0 and "ics = 4973.6 kPa" in out and "P = 12.5 kN" in out


def test_cli_tensile_area(capsys):
    assert main(["lab", "tensile", "--load-n", "288.96", "--area-mm2", "645", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["tensile_strength_pa"] == pytest.approx(448e3, rel=1e-6)


def test_cli_idt_modulus_record(capsys):
    record = str(LAB_IDT_CYCLIC)
    rc = main(["lab", "idt-modulus", record, "--thickness-mm", "32", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["modulus_pa"] == pytest.approx(2000e6, rel=5e-3)
    assert out["amplitudes"]["frequency_hz"] == pytest.approx(5.0, rel=1e-3)
    rc = main(["lab", "idt-modulus", record, "--thickness-mm", "32",
               "--frequency-hz", "5", "--cycles", "4"])
    out = capsys.readouterr().out
    assert rc == 0 and "MPa at 5 Hz" in out and "microstrain" in out


def test_cli_idt_modulus_summary_and_other_geometry(capsys):
    dv, dh = idt_gauge_deformations(1000.0, 3e9, 0.3, 0.05, idt_coefficients(0.0127, 0.1, 0.0381))
    args = ["lab", "idt-modulus", "--load-kn", "1", "--dv-mm", str(-dv * 1e3), "--dh-mm", str(dh * 1e3),
            "--thickness-mm", "50", "--strip-width-mm", "12.7", "--diameter-mm", "100", "--gauge-mm", "38.1"]
    assert main(args + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["modulus_pa"] == pytest.approx(3e9, rel=1e-9) and out["poisson_ratio"] == pytest.approx(0.3)
    assert out["coefficients"]["source"].startswith("computed")


def test_cli_errors(capsys):
    rc = main(["lab", "its", "--load-kn", "10", "--diameter-mm", "150"])
    assert rc == 1 and "needs diameter_m and thickness_m" in capsys.readouterr().err
    rc = main(["lab", "its", str(LAB_ITS_RAMP), "--load-kn", "10",
               "--diameter-mm", "150", "--thickness-mm", "32"])
    assert rc == 1 and "not both" in capsys.readouterr().err
    rc = main(["lab", "idt-modulus", "--load-kn", "1", "--dv-mm", "0.01", "--thickness-mm", "32"])
    assert rc == 1 and "missing --dh-mm" in capsys.readouterr().err
    assert main(["lab"]) == 2
