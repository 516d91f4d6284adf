"""The static (linear, exact quasi-static) plate test against lattice theory (no LAMMPS)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "integration"))

import vt_models  # noqa: E402

from hmadem.assembly.lattice import hex_lattice_moduli  # noqa: E402
from hmadem.protocols.static import static_plate_test  # noqa: E402

KR, KS = 391e6, 391e6 / 3


@pytest.mark.parametrize("columns, tol", [(20, 0.03), (100, 0.006)])
def test_static_plate_modulus_approaches_lattice_theory(tmp_path, columns, tol):
    """E of a finite lattice between frictionless plates is below the infinite
    lattice's by about 0.53 / columns (free lateral edges), measured with the deck's
    gauges and area-equivalent width."""
    model = vt_models.lattice_model(tmp_path / "m", columns * 0.5e-3, 0.01, strength=1e6)
    th = hex_lattice_moduli(KR, KS, 1.0)
    r = static_plate_test(model)
    assert r["modulus_pa"] == pytest.approx(th["youngs_modulus_pa"] * (1 - 0.53 / columns), rel=0.004)
    assert r["modulus_pa"] == pytest.approx(th["youngs_modulus_pa"], rel=tol)
    assert r["poisson_ratio"] == pytest.approx(th["poisson_ratio"], rel=0.05)
    assert r["force_top_n"] == pytest.approx(r["force_bottom_n"], rel=1e-9)
    assert r["n_pins"] >= 2
