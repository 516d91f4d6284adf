"""hmadem.correction: Eqs. 18-22 against the paper's Tables 4-5, refits, bounds."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from hmadem.correction import (
    CNF_PERCENT,
    E_AM_1HZ_PA,
    V_O,
    corrected_modulus,
    corrected_strength,
    e_nu_to_k_g,
    fit_modulus_relation,
    fit_strength_relation,
    hashin_shtrikman_bounds,
    hashin_shtrikman_e_bounds,
    k_g_to_e_nu,
    modulus_cf,
    modulus_eq18,
    strength_cf,
    strength_eq21,
    voigt_reuss_bounds,
)
from hmadem.errors import InputError
from paper_tables import TABLE2, TABLE3, TABLE4, TABLE5

MIXES = {"ac5_neat": "neat", "ac5_cnf1_5": "1.5% CNF", "ac5_cnf6_5": "6.5% CNF"}
SWAPPED_MPA = {"ac5_neat": 391, "ac5_cnf1_5": 679, "ac5_cnf6_5": 472}  # Tables 3-5, Eqs. 18/21


def _rel(a, b):
    return (a - b) / b


# ------------------------------------------------------------------ Eqs. 18-22 vs tables


def test_eq18_hand_computation_and_units():
    # 1.983 * 391^0.787 * exp(3.909 * 0.59) = 1.983 * 109.51... * 10.0630... = 2182.65 MPa
    assert modulus_eq18(391e6, 0.59) == pytest.approx(2182.647e6, rel=1e-6)
    # Pa in, Pa out: the MPa regression is not applied to Pa numbers
    assert modulus_eq18(391e6, 0.59) / 1e6 == pytest.approx(1.983 * 391**0.787 * math.exp(3.909 * 0.59))


@pytest.mark.parametrize("mix,expected_mpa", [("ac5_neat", 2183), ("ac5_cnf1_5", 3370), ("ac5_cnf6_5", 2531)])
def test_eq18_at_vo_matches_table4_at_1hz(mix, expected_mpa):
    e = modulus_eq18(SWAPPED_MPA[mix] * 1e6, V_O) / 1e6
    assert e == pytest.approx(expected_mpa, abs=1)
    _, dem_ec = TABLE4[(mix, 1)]
    assert abs(_rel(e, dem_ec)) < 0.05  # +4.9 %, -2.6 %, -0.7 %


@pytest.mark.parametrize("mix,expected_kpa", [("ac5_neat", 4988), ("ac5_cnf1_5", 6401), ("ac5_cnf6_5", 4511)])
def test_eq21_at_vo_matches_table5(mix, expected_kpa):
    s = strength_eq21(SWAPPED_MPA[mix] * 1e6, V_O, CNF_PERCENT[MIXES[mix]]) / 1e3
    assert s == pytest.approx(expected_kpa, abs=1)
    _, dem_sc = TABLE5[mix]
    assert abs(_rel(s, dem_sc)) < 0.015  # +0.3 %, -1.1 %, -0.7 %


def test_table2_cnf_moduli_are_swapped():
    """Table 2 prints 472 MPa for 1.5 % CNF and 679 for 6.5 %; everything else says reverse."""
    printed = {m: TABLE2[m]["E_mpa"] for m in MIXES}
    assert printed == {"ac5_neat": 391, "ac5_cnf1_5": 472, "ac5_cnf6_5": 679}
    for mix in ("ac5_cnf1_5", "ac5_cnf6_5"):
        cnf = CNF_PERCENT[MIXES[mix]]
        _, dem_ec = TABLE4[(mix, 1)]
        _, dem_sc = TABLE5[mix]
        swapped_e = modulus_eq18(SWAPPED_MPA[mix] * 1e6, V_O) / 1e6
        printed_e = modulus_eq18(printed[mix] * 1e6, V_O) / 1e6
        swapped_s = strength_eq21(SWAPPED_MPA[mix] * 1e6, V_O, cnf) / 1e3
        printed_s = strength_eq21(printed[mix] * 1e6, V_O, cnf) / 1e3
        assert abs(_rel(swapped_e, dem_ec)) < 0.03 and abs(_rel(printed_e, dem_ec)) > 0.25
        assert abs(_rel(swapped_s, dem_sc)) < 0.015 and abs(_rel(printed_s, dem_sc)) > 0.18
    # Table 3: kn = 2 E t (t = 1 m) -> 782, 1358, 944 MPa-m = 2 x (391, 679, 472)
    for mix in MIXES:
        assert TABLE3[mix]["kn"] == pytest.approx(2 * SWAPPED_MPA[mix], abs=1)
    assert {MIXES[m]: v * 1e6 for m, v in SWAPPED_MPA.items()} == E_AM_1HZ_PA


def test_eq19_eq20_correction_factor():
    assert modulus_cf(0.59) == 1.0
    assert modulus_cf(0.55) == pytest.approx(math.exp(3.909 * 0.04))  # 1.16934
    assert modulus_cf(0.63) == pytest.approx(math.exp(-3.909 * 0.04))
    # Eq. 19's derivation: correcting Eq. 18 at any V_i gives Eq. 18 at V_o
    for vi in (0.45, 0.55, 0.7):
        e_i = modulus_eq18(500e6, vi)
        assert corrected_modulus(e_i, vi) == pytest.approx(modulus_eq18(500e6, V_O), rel=1e-12)
    np.testing.assert_allclose(modulus_cf(np.array([0.5, 0.59])), [math.exp(3.909 * 0.09), 1.0])


def test_eq21_eq22_correction_factor():
    assert strength_cf(0.59) == 1.0
    assert strength_cf(0.50) == pytest.approx((0.59 / 0.50) ** 0.655)
    for vi in (0.45, 0.55, 0.7):
        s_i = strength_eq21(600e6, vi, 1.5)
        assert corrected_strength(s_i, vi) == pytest.approx(strength_eq21(600e6, V_O, 1.5), rel=1e-12)


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda: modulus_eq18(-1.0, 0.5), r"modulus_eq18\(\): e_am_pa must be positive, got -1.0"),
        (lambda: modulus_eq18(391e6, 1.2),
         r"modulus_eq18\(\): v_i must be a volume fraction in \[0, 1\], got 1.2"),
        (lambda: modulus_eq18(391e6, float("nan")), r"v_i must be finite"),
        (lambda: modulus_eq18("391", 0.5), r"e_am_pa must be a number, got '391'"),
        (lambda: strength_eq21(391e6, 0.0, 0), r"strength_eq21\(\): v_i must be a volume fraction in \(0, 1\]"),
        (lambda: strength_eq21(391e6, 0.5, -1), r"cnf_percent must be >= 0, got -1"),
        (lambda: strength_cf(0.5, v_o=0.0), r"strength_cf\(\): v_o must be a volume fraction"),
        (lambda: corrected_modulus(0.0, 0.5), r"corrected_modulus\(\): e_i must be positive"),
        (lambda: modulus_eq18(391e6, 0.5, a=-2), r"a must be positive"),
    ],
)
def test_correction_bad_input(call, match):
    with pytest.raises(InputError, match=match):
        call()


# ---------------------------------------------------------------------------- fits


def _modulus_data(n=54, noise=0.0, seed=0, a=1.983, b=0.787, c=3.909):
    rng = np.random.default_rng(seed)
    e_am = rng.choice([391e6, 679e6, 472e6, 2500e6, 900e6, 180e6], n)  # 3 mixes x 3 frequencies
    v = rng.uniform(0.45, 0.70, n)
    e = modulus_eq18(e_am, v, a, b, c) * np.exp(noise * rng.standard_normal(n))
    return pd.DataFrame({"e_am_pa": e_am, "v_i": v, "modulus_pa": e})


def _strength_data(n=18, noise=0.0, seed=0, a=287.5, b=0.536, c=0.655, d=-0.031):
    rng = np.random.default_rng(seed)
    mix = rng.integers(0, 3, n)
    e_am = np.array([391e6, 679e6, 472e6])[mix] * rng.uniform(0.9, 1.1, n)
    cnf = np.array([0.0, 1.5, 6.5])[mix]
    v = rng.uniform(0.45, 0.70, n)
    s = strength_eq21(e_am, v, cnf, a, b, c, d) * np.exp(noise * rng.standard_normal(n))
    return pd.DataFrame({"e_am_pa": e_am, "v_i": v, "cnf_percent": cnf, "strength_pa": s})


def test_fit_modulus_exact_recovers_paper_coefficients():
    fit = fit_modulus_relation(_modulus_data())
    assert fit.coefficients == pytest.approx({"a": 1.983, "b": 0.787, "c": 3.909}, rel=1e-9)
    assert fit.r2 == pytest.approx(1.0, abs=1e-12) and fit.n == 54 and "MPa" in fit.form
    assert fit.to_dict()["coefficients"]["a"] == fit.coefficients["a"]
    # coefficients plug straight back into Eq. 18
    assert modulus_eq18(391e6, 0.59, **fit.coefficients) == pytest.approx(modulus_eq18(391e6, 0.59))


def test_fit_modulus_noisy():
    fit = fit_modulus_relation(_modulus_data(noise=0.05, seed=3))
    assert fit.coefficients["b"] == pytest.approx(0.787, abs=0.03)
    assert fit.coefficients["c"] == pytest.approx(3.909, abs=0.3)
    assert fit.coefficients["a"] == pytest.approx(1.983, rel=0.25)
    assert 0.9 < fit.r2 < 1.0


def test_fit_strength_exact_and_noisy():
    df = _strength_data()
    fit = fit_strength_relation(df.to_dict(orient="list"))  # a mapping works as well
    assert fit.coefficients == pytest.approx({"a": 287.5, "b": 0.536, "c": 0.655, "d": -0.031}, rel=1e-8)
    assert fit.r2 == pytest.approx(1.0, abs=1e-12) and fit.n == 18
    noisy = fit_strength_relation(_strength_data(n=200, noise=0.02, seed=5))
    assert noisy.coefficients["b"] == pytest.approx(0.536, abs=0.05)
    assert noisy.coefficients["c"] == pytest.approx(0.655, abs=0.1)
    assert noisy.coefficients["d"] == pytest.approx(-0.031, abs=0.01)


def test_fit_bad_input():
    df = _modulus_data(n=10)
    msg = r"fit_modulus_relation\(\): df must have more rows than the 3 coefficients to fit "
    with pytest.raises(InputError, match=msg + r"\(at least 4\), got 3"):
        fit_modulus_relation(df.iloc[:3])
    with pytest.raises(InputError, match=r"missing \['modulus_pa'\]"):
        fit_modulus_relation(df.drop(columns="modulus_pa"))
    bad = df.copy()
    bad.loc[4, "modulus_pa"] = -1.0
    with pytest.raises(InputError, match=r"column 'modulus_pa' must be positive, got -1.0 in row 4"):
        fit_modulus_relation(bad)
    bad = df.copy()
    bad.loc[2, "v_i"] = np.nan
    with pytest.raises(InputError, match=r"column 'v_i' must be finite, got nan in row 2"):
        fit_modulus_relation(bad)
    same_v = df.assign(v_i=0.59)
    with pytest.raises(InputError, match=r"rank-deficient"):
        fit_modulus_relation(same_v)
    with pytest.raises(InputError, match=r"column 'e_am_pa' must be numeric"):
        fit_modulus_relation(df.assign(e_am_pa="x"))
    sdf = _strength_data()
    with pytest.raises(InputError, match=r"fit_strength_relation\(\): the design must have full rank"):
        fit_strength_relation(sdf.assign(cnf_percent=1.5))
    with pytest.raises(InputError, match=r"at least 5\), got 4"):
        fit_strength_relation(sdf.iloc[:4])
    with pytest.raises(InputError, match=r"column 'v_i' must be a volume fraction in \(0, 1\]"):
        fit_strength_relation(sdf.assign(v_i=0.0))
    with pytest.raises(InputError, match=r"df must be a DataFrame"):
        fit_strength_relation(42)


# --------------------------------------------------------------------------- bounds


def test_voigt_reuss_hand():
    lo, hi = voigt_reuss_bounds(1.0, 3.0, 0.5)
    assert (lo, hi) == pytest.approx((1.5, 2.0))  # 1/(0.5/1 + 0.5/3), 0.5*1 + 0.5*3
    assert voigt_reuss_bounds(391e6, 50e9, 0.0) == pytest.approx((391e6, 391e6))
    assert voigt_reuss_bounds(391e6, 50e9, 1.0) == pytest.approx((50e9, 50e9))


def test_hs_3d_hand():
    hs = hashin_shtrikman_bounds(10.0, 5.0, 40.0, 20.0, 0.5)
    # K-: y = 4/3*5;  1/(0.5/(50/3) + 0.5/(140/3)) - 20/3 = 340/19
    assert hs.k_lower == pytest.approx(340 / 19)
    # K+: y = 4/3*20; 1/(0.5/(110/3) + 0.5/(200/3)) - 80/3
    assert hs.k_upper == pytest.approx(1 / (1.5 / 110 + 1.5 / 200) - 80 / 3)
    # G-: z = 5/6 (90 + 40)/(10 + 10) = 65/12; 1/(0.5/(10+z) + 0.5/(20+z)) - z
    z = 65 / 12
    assert hs.g_lower == pytest.approx(1 / (0.5 / (5 + z) + 0.5 / (20 + z)) - z)
    assert hs.e_lower == pytest.approx(9 * hs.k_lower * hs.g_lower / (3 * hs.k_lower + hs.g_lower))


def test_hs_2d_hand():
    hs = hashin_shtrikman_bounds(10.0, 5.0, 40.0, 20.0, 0.5, dim=2)
    assert hs.k_lower == pytest.approx(17.5)  # 1/(0.5/15 + 0.5/45) - 5
    assert hs.k_upper == pytest.approx(20.0)  # 1/(0.5/30 + 0.5/60) - 20
    assert hs.g_lower == pytest.approx(8.75)  # z = 10*5/20 = 2.5: 1/(0.5/7.5 + 0.5/22.5) - 2.5
    assert hs.e_lower == pytest.approx(4 * 17.5 * 8.75 / (17.5 + 8.75))


@pytest.mark.parametrize("dim", [2, 3])
def test_hs_bulk_bounds_coincide_for_equal_shear_moduli(dim):
    # Hill: with G1 = G2 the effective bulk modulus is exact, so HS- = HS+
    hs = hashin_shtrikman_bounds(5.0, 3.0, 50.0, 3.0, 0.37, dim=dim)
    assert hs.k_lower == pytest.approx(hs.k_upper, rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_bounds_ordering_and_end_points(dim):
    rng = np.random.default_rng(11)
    hi_nu = 0.49 if dim == 3 else 0.9
    for _ in range(200):
        e1, e2 = 10 ** rng.uniform(7, 11, 2)
        nu1, nu2 = rng.uniform(0.0, hi_nu, 2)
        f = rng.uniform(0, 1)
        k1, g1 = e_nu_to_k_g(e1, nu1, dim)
        k2, g2 = e_nu_to_k_g(e2, nu2, dim)
        hs = hashin_shtrikman_bounds(k1, g1, k2, g2, f, dim=dim)
        for lo, hi, a, b in ((hs.k_lower, hs.k_upper, k1, k2), (hs.g_lower, hs.g_upper, g1, g2)):
            reuss, voigt = voigt_reuss_bounds(a, b, f)
            assert reuss <= lo * (1 + 1e-12) and lo <= hi * (1 + 1e-12) and hi <= voigt * (1 + 1e-12)
        # for E with nu1 = nu2 (K, G proportional to E) the plain E means order as well
        hs_e = hashin_shtrikman_e_bounds(e1, nu1, e2, nu1, f, dim=dim)
        reuss, voigt = voigt_reuss_bounds(e1, e2, f)
        assert reuss <= hs_e.lower * (1 + 1e-12) <= hs_e.upper * (1 + 2e-12) <= voigt * (1 + 3e-12)
    for f in (0.0, 1.0):
        hs = hashin_shtrikman_e_bounds(391e6, 0.45, 50e9, 0.2, f, dim=dim)
        vr = voigt_reuss_bounds(391e6, 50e9, f)
        target = 391e6 if f == 0 else 50e9
        assert hs.lower == pytest.approx(target) and hs.upper == pytest.approx(target)
        assert vr.lower == pytest.approx(target) and vr.upper == pytest.approx(target)


@pytest.mark.parametrize("dim,nu_am", [(3, 0.45), (2, 0.5)])
def test_fig8_measured_and_dem_moduli_lie_within_bounds(dim, nu_am):
    """Fig. 8: at 1 Hz, V_o = 0.59, limestone 50 GPa: Reuss < HS- < E* (test, DEM) < HS+."""
    for mix, e_mpa in SWAPPED_MPA.items():
        measured, dem = TABLE4[(mix, 1)]
        hs = hashin_shtrikman_e_bounds(e_mpa * 1e6, nu_am, 50e9, 0.2, V_O, dim=dim)
        reuss, _ = voigt_reuss_bounds(e_mpa * 1e6, 50e9, V_O)
        assert reuss < hs.lower < min(measured, dem) * 1e6 and max(measured, dem) * 1e6 < hs.upper


@pytest.mark.parametrize("dim", [2, 3])
def test_e_nu_k_g_round_trip(dim):
    k, g = e_nu_to_k_g(1e9, 0.3, dim)
    assert g == pytest.approx(1e9 / 2.6)
    assert k == pytest.approx(1e9 / 1.2 if dim == 3 else 1e9 / 1.4)
    assert k_g_to_e_nu(k, g, dim) == pytest.approx((1e9, 0.3))


def test_bounds_bad_input():
    with pytest.raises(InputError, match=r"e_nu_to_k_g\(\): nu must be in \(-1, 0.5\) for dim=3, got 0.5"):
        e_nu_to_k_g(391e6, 0.5)
    with pytest.raises(InputError, match=r"hashin_shtrikman_bounds\(\): dim must be 2 or 3, got 1"):
        hashin_shtrikman_bounds(1, 1, 2, 2, 0.5, dim=1)
    msg = r"voigt_reuss_bounds\(\): v2 must be a volume fraction in \[0, 1\], got 1.5"
    with pytest.raises(InputError, match=msg):
        voigt_reuss_bounds(1.0, 2.0, 1.5)
    with pytest.raises(InputError, match=r"hashin_shtrikman_bounds\(\): g2 must be positive"):
        hashin_shtrikman_bounds(1, 1, 2, -2, 0.5)


# ------------------------------------------------------------ V_i-only fits (Fig. 9)


def test_fraction_exponent_recovers_eq18_c_and_prefactor():
    from hmadem.correction import fit_fraction_exponent, modulus_eq18

    v = np.array([0.4, 0.5, 0.6])
    e = modulus_eq18(391e6, v)  # exp(3.909 V) at fixed E*_AM
    fit = fit_fraction_exponent(v, e)
    assert fit.c == pytest.approx(3.909, rel=1e-10) and fit.n == 3
    assert fit.a == pytest.approx(1.983 * 391 ** 0.787 * 1e6, rel=1e-10)
    # two distinct fractions are enough (an exact line), one is not
    assert fit_fraction_exponent(v[:2], e[:2]).c == pytest.approx(3.909, rel=1e-10)
    with pytest.raises(InputError, match="at least 2 distinct aggregate fractions"):
        fit_fraction_exponent([0.5, 0.5], [1e9, 1.1e9])
    with pytest.raises(InputError, match="values must be positive"):
        fit_fraction_exponent([0.4, 0.5], [1e9, -1.0])


def test_fraction_power_recovers_eq21_c():
    from hmadem.correction import fit_fraction_power, strength_eq21

    v = np.array([0.4, 0.5, 0.6])
    s = strength_eq21(391e6, v, 1.5)
    fit = fit_fraction_power(v, s)
    assert fit.c == pytest.approx(0.655, rel=1e-10)
    with pytest.raises(InputError, match=r"v_i must be a volume fraction in \(0, 1\]"):
        fit_fraction_power([0.0, 0.5], [1.0, 2.0])
