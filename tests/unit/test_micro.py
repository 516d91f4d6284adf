"""Eqs. 9-17 against the paper's Table 3, entry by entry, to the paper's rounding."""

import math

import pytest

from hmadem.errors import InputError, MaterialError
from hmadem.materials import load_library
from hmadem.micro import (MicroOptions, friction_angle, friction_angle_tangent,
                          mixture_micro, phase_micro, series, table3)
from paper_tables import TABLE2, TABLE3

LIB = load_library()
MIXES = [LIB.mixture(n) for n in ("ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5")]


def _round_like(value, printed):
    """Round ``value`` to the number of decimals the paper printed ``printed`` with."""
    text = repr(printed)
    decimals = len(text.split(".")[1]) if "." in text else 0
    return round(value, decimals)


@pytest.mark.parametrize("name", ["limestone", "ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5"])
@pytest.mark.parametrize("key, factor", [("kn", 1e-6), ("ks", 1e-6), ("sn", 1), ("ss", 1)])
def test_phase_entries_match_table3(name, key, factor):
    p = phase_micro(LIB.material(name))
    assert _round_like(getattr(p, key) * factor, TABLE3[name][key]) == TABLE3[name][key]


@pytest.mark.parametrize("mix", MIXES, ids=lambda m: m.name)
@pytest.mark.parametrize("key, factor", [("kpn", 1e-9), ("kps", 1e-9), ("sigma_pt", 1e-3),
                                         ("tau_po", 1e-3)])
def test_interface_entries_match_table3(mix, key, factor):
    itf = mixture_micro(mix).interface
    expected = TABLE3[itf.name][key]
    assert _round_like(getattr(itf, key) * factor, expected) == expected


def test_table3_kn_needs_the_swapped_cnf_moduli():
    """kn = 2 E t with Table 2's printed E* gives 944 / 1,358 MPa-m for 1.5 / 6.5 % CNF;
    Table 3 has 1,358 / 944: the two printed moduli are swapped (docs/paper-consistency.md)."""
    for name, other in (("ac5_cnf1_5", "ac5_cnf6_5"), ("ac5_cnf6_5", "ac5_cnf1_5")):
        printed = 2 * TABLE2[name]["E_mpa"]
        assert printed != TABLE3[name]["kn"]
        assert printed == TABLE3[other]["kn"]
        assert round(phase_micro(LIB.material(name)).kn * 1e-6) == TABLE3[name]["kn"]


def test_friction_entries_the_tables_support():
    """mu = tan(phi) (Eq. 15) with Table 2's phi reproduces Table 3's 1.1 (limestone) and
    0.60 (neat) to the printed rounding; it gives 0.445 and 0.577 for the CNF matrices
    where Table 3 prints 0.50 and 0.55, values no method of the paper gives (below)."""
    assert round(phase_micro(LIB.material("limestone")).mu, 1) == 1.1
    assert round(phase_micro(LIB.material("ac5_neat")).mu, 1) == 0.6
    cnf15 = phase_micro(LIB.material("ac5_cnf1_5")).mu
    cnf65 = phase_micro(LIB.material("ac5_cnf6_5")).mu
    assert cnf15 == pytest.approx(math.tan(math.radians(24)))
    assert cnf65 == pytest.approx(math.tan(math.radians(30)))
    assert abs(cnf15 - TABLE3["ac5_cnf1_5"]["mu"]) > 0.05
    assert abs(cnf65 - TABLE3["ac5_cnf6_5"]["mu"]) > 0.02
    # the interfaces take the matrix's friction, as in Table 3
    for mix in MIXES:
        m = mixture_micro(mix)
        assert m.interface.mu == m.matrix.mu
        assert TABLE3[m.interface.name]["mu"] == TABLE3[m.matrix.name]["mu"]


def test_mohr_coulomb_tangent_geometry():
    # the line through (0, c) with slope tan(phi) is tangent to the circle centre R, radius R
    for c, sc in ((0.85e6, 3.1e6), (1.0, 10.0), (4.0, 10.0)):
        phi = math.radians(friction_angle_tangent(c, sc))
        r = sc / 2
        distance = abs(r * math.tan(phi) + c) / math.hypot(1, math.tan(phi))
        assert distance == pytest.approx(r, rel=1e-12)
    # Griffith: tau_o = 2 sigma_t (Eq. 17) -> for neat AM phi = 29.94 deg, close to Table 2's 30
    neat = LIB.material("ac5_neat")
    assert friction_angle(neat, "griffith") == pytest.approx(29.94, abs=0.01)
    assert friction_angle(neat, "mohr_coulomb") == pytest.approx(32.52, abs=0.01)
    # limestone has no measured tau_o: Mohr-Coulomb refuses, Griffith gives 22.5 deg (not 47)
    lime = LIB.material("limestone")
    with pytest.raises(MaterialError, match="no shear_strength"):
        friction_angle(lime, "mohr_coulomb")
    assert friction_angle(lime, "griffith") == pytest.approx(22.52, abs=0.01)
    with pytest.raises(MaterialError, match="below sigma_c / 2"):
        friction_angle_tangent(2.0, 3.0)


def test_series_and_contact_stiffness():
    assert series(2.0, 2.0) == 1.0
    m = mixture_micro(MIXES[0])
    assert m.interface.kn_contact == pytest.approx(1e11 * 782e6 / (1e11 + 782e6))
    assert m.interface.kn_contact < m.matrix.kn < m.aggregate.kn
    with pytest.raises(InputError):
        series(0.0, 1.0)


def test_radius_thickness_and_options_scale_as_the_equations_say():
    base = mixture_micro(MIXES[0])
    big = mixture_micro(MIXES[0], MicroOptions(radius=0.25e-3, thickness=0.5))
    assert big.matrix.kn == pytest.approx(base.matrix.kn * 0.5)  # kn = 2 E t
    assert big.matrix.sn == pytest.approx(base.matrix.sn * 0.25e-3 / 0.127e-3 * 0.5)  # 2 st R t
    # k_pn = kn / (2 R t): independent of t, inversely proportional to R
    assert big.interface.kpn == pytest.approx(base.interface.kpn * 0.127 / 0.25)
    ser = mixture_micro(MIXES[0], MicroOptions(interface_stiffness="series"))
    assert ser.interface.kpn == pytest.approx(base.interface.kn_contact / (2 * 0.127e-3))
    gr = mixture_micro(MIXES[0], MicroOptions(interface_shear_strength="griffith"))
    assert gr.interface.tau_po == 2 * 224e3


@pytest.mark.parametrize("kwargs", [dict(radius=0), dict(thickness=-1.0),
                                    dict(friction_method="guess"),
                                    dict(parallel_bond_radius_multiplier=float("nan")),
                                    dict(interface_stiffness="x")])
def test_bad_options(kwargs):
    with pytest.raises(InputError, match="MicroOptions"):
        MicroOptions(**kwargs)


def test_table3_frame_layout():
    t = table3(MIXES)
    assert list(t.columns) == ["limestone", "ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5",
                               "limestone_ac5_neat", "limestone_ac5_cnf1_5",
                               "limestone_ac5_cnf6_5"]
    assert t.loc["k_n (MPa-m)", "ac5_neat"] == pytest.approx(782)
    assert math.isnan(t.loc["k_pn (GPa/m; paper: GPa-m)", "limestone"])


def test_scaled_multiplies_and_keeps_series_consistent():
    from hmadem.micro import scaled

    m = mixture_micro(MIXES[0])
    s = scaled(m, stiffness=2.0, strength=0.5)
    assert s.aggregate.kn == 2 * m.aggregate.kn and s.matrix.ks == 2 * m.matrix.ks
    assert s.matrix.sn == 0.5 * m.matrix.sn and s.aggregate.ss == 0.5 * m.aggregate.ss
    assert s.interface.kpn == 2 * m.interface.kpn
    assert s.interface.sigma_pt == 0.5 * m.interface.sigma_pt
    assert s.interface.kn_contact == pytest.approx(2 * m.interface.kn_contact)
    per = scaled(m, aggregate=(3.0, 1.0), matrix=(1.0, 2.0))
    assert per.aggregate.kn == 3 * m.aggregate.kn and per.matrix.kn == m.matrix.kn
    assert per.interface.kn_contact == pytest.approx(series(3 * m.aggregate.kn, m.matrix.kn))
    assert per.interface.tau_po == 2 * m.interface.tau_po
    assert m.aggregate.kn == mixture_micro(MIXES[0]).aggregate.kn  # input untouched
    with pytest.raises(InputError, match="stiffness multiplier"):
        scaled(m, stiffness=0.0)
    # a calibration's shear-strength factor acts on Ss alone, not on Sn or the interface
    sh = scaled(m, matrix=(1.0, 2.0, 0.25))
    assert sh.matrix.sn == 2 * m.matrix.sn and sh.matrix.ss == pytest.approx(0.5 * m.matrix.ss)
    assert sh.interface.tau_po == 2 * m.interface.tau_po
    assert sh.aggregate.ss == m.aggregate.ss
    with pytest.raises(InputError, match="stiffness, strength"):
        scaled(m, matrix=(1.0,))
    with pytest.raises(InputError, match="shear_strength multiplier"):
        scaled(m, aggregate=(1.0, 1.0, -1.0))
