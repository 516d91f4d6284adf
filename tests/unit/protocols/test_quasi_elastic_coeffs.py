"""Quasi-elastic coefficients keep a calibrated model calibrated at every frequency."""

import json

import numpy as np
import pytest

from hmadem.assembly.build import assemble
from hmadem.lmp.folder import write_model
from hmadem.materials import load_library
from hmadem.micro import MicroOptions, mixture_micro, scaled
from hmadem.protocols.quasi_elastic import model_scales, write_frequency_coefficients

R = 0.5e-3


def _coeff_lines(path):
    return [ln.split() for ln in open(path) if ln.startswith(("bond_coeff", "pair_coeff"))]


@pytest.fixture
def calibrated_model(tmp_path):
    labels = np.ones((40, 20), dtype=np.uint8)  # 1: matrix
    labels[10:25, 5:15] = 2  # one stone
    mix = load_library().mixture("ac5_neat")
    factors = {"aggregate": (0.7, 1.0, 1.0), "matrix": (0.73, 1.56, 1.0)}
    micro = scaled(mixture_micro(mix, MicroOptions(radius=R)), **factors)
    asm = assemble(labels, 0.5e-3, radius=R, shape="rect")
    write_model(tmp_path / "m", asm, micro, {"calibration": factors}, mixture=mix,
                figure=False)
    return tmp_path / "m", factors


def test_same_modulus_reproduces_the_models_own_coefficients(calibrated_model, tmp_path):
    model, factors = calibrated_model
    side = json.loads((model / "model.json").read_text())
    assert model_scales(side) == factors
    out = tmp_path / "c.in"
    write_frequency_coefficients(model, out, 391e6)  # Table 2's 1 Hz value: nothing changes
    assert _coeff_lines(out) == _coeff_lines(model / "coeffs.in")
    # without the scales (explicitly none) the matrix bonds are Eq. 11's again: stiffer
    raw = tmp_path / "raw.in"
    write_frequency_coefficients(model, raw, 391e6, scales={})
    kr = {ln[1]: float(ln[2]) for ln in _coeff_lines(out) if ln[0] == "bond_coeff"}
    kr_raw = {ln[1]: float(ln[2]) for ln in _coeff_lines(raw) if ln[0] == "bond_coeff"}
    assert kr["2"] == pytest.approx(0.73 * kr_raw["2"])


def test_a_higher_matrix_modulus_scales_the_calibrated_matrix_bonds(calibrated_model, tmp_path):
    model, _ = calibrated_model
    out = tmp_path / "c25.in"
    write_frequency_coefficients(model, out, 2 * 391e6)
    kr = {ln[1]: float(ln[2]) for ln in _coeff_lines(out) if ln[0] == "bond_coeff"}
    own = {ln[1]: float(ln[2]) for ln in _coeff_lines(model / "coeffs.in") if ln[0] == "bond_coeff"}
    assert kr["2"] == pytest.approx(2 * own["2"])  # Eq. 11: kn = 2 E t, times the same 0.73
    assert kr["1"] == pytest.approx(own["1"])  # the aggregate is untouched
