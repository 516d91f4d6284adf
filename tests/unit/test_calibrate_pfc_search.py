"""The pfc calibration's sigma_c search and the lattice-orientation bookkeeping of the
calibrations (pure functions; the runs themselves: tests/integration)."""

import dataclasses

import pytest

from hmadem.calibrate_pfc import PfcCalibrationOptions, _next_shear_scale
from hmadem.calibration import calibrated_scales, load_calibrations
from hmadem.errors import InputError
from hmadem.materials import load_library


def test_next_shear_scale_interpolates_inside_a_bracket():
    # the 1.5 % CNF matrix on the columns lattice: sigma_c(b) has a plateau where broken
    # bonds carry load by friction; inside the bracket (0.069, 0.191) interpolate
    runs = [(0.3667, 6.633e6), (0.2488, 5.263e6), (0.1913, 5.513e6), (0.0693, 1.940e6)]
    b = _next_shear_scale(runs, 4.5e6)
    assert b == pytest.approx(0.0693 + (0.1913 - 0.0693) * (4.5 - 1.940) / (5.513 - 1.940))
    assert 0.0693 < b < 0.1913
    # no bracket: the secant of the last two, slope clamped (here 1 from one run)
    assert _next_shear_scale(runs[:1], 4.5e6) == pytest.approx(0.3667 * 4.5 / 6.633)
    assert _next_shear_scale([(1.0, 1e6)], 1e9) == 20.0  # clamped


def test_orientation_is_an_option_whose_default_keeps_the_old_keys():
    assert "orientation" not in PfcCalibrationOptions().to_dict()
    assert PfcCalibrationOptions(orientation="columns").to_dict()["orientation"] == "columns"
    with pytest.raises(InputError, match="lattice must be 'rows', 'columns' or 'square'"):
        PfcCalibrationOptions(orientation="diagonal")


def test_a_calibration_of_the_other_lattice_is_refused():
    lib = load_library()
    mix = lib.mixture("ac5_neat")
    rows = load_calibrations("bundled", bond_model="pfc")
    assert {c.orientation for c in rows.values()} == {"rows"}
    cols = {n: dataclasses.replace(c, options={**c.options, "orientation": "columns"})
            for n, c in rows.items()}
    assert calibrated_scales(cols, mix, bond_model="pfc", orientation="columns")
    with pytest.raises(InputError, match="calibrated on the 'columns' lattice, the model uses 'rows'"):
        calibrated_scales(cols, mix, bond_model="pfc", orientation="rows")
    # even the aggregate's stiffness-only one (its static edge correction differs)
    mixed = {**cols, mix.aggregate.name: rows[mix.aggregate.name]}
    with pytest.raises(InputError, match="aggregate 'limestone' was calibrated on the 'rows'"):
        calibrated_scales(mixed, mix, bond_model="pfc", orientation="columns")
    with pytest.raises(InputError, match="no bundled calibrations for bond model 'bpm' on the 'columns'"):
        load_calibrations("bundled", bond_model="bpm", orientation="columns")


def test_first_shear_scale_from_the_static_first_break(monkeypatch):
    """Ss factor that puts the static first break at sigma_c when shear breaks first;
    1 when tension breaks first; no division by zero when no bond is in tension."""
    from types import SimpleNamespace

    import hmadem.calibrate_pfc as cp

    said = []
    runner = SimpleNamespace(say=said.append)
    m = SimpleNamespace(name="x", compressive_strength=3.1e6)
    for by, want in (({"normal": 0.0, "shear": 0.02}, 0.02 / 6e4 * 3.1e6),
                     ({"normal": 0.01, "shear": 0.02}, 0.02 / 6e4 * 3.1e6),
                     ({"normal": 0.1, "shear": 0.02}, 1.0)):
        monkeypatch.setattr(cp, "_static", lambda *a, by=by: {"max_break_index_by_check": by,
                                                                "stress_pa": 6e4})
        assert cp._first_shear_scale(m, runner, None, None, None) == pytest.approx(want)
    assert "no bond in tension" in said[0] and "0.6 MPa in tension" in said[2]
