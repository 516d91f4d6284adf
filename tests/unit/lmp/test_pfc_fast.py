"""bond_style hmadem/pfc: the fast path of compute() (the inlined intact contact bond,
with and without dashpots) gives bit for bit the forces of the general code.

`bond_style hmadem/pfc ... fast no` sends every bond through the general code
(evaluate() / intact_law()); the same small lattice run with the fast path and without
must end in the same positions, velocities, spins, forces and torques to the last bit,
and break the same bonds at the same steps: the fast path is the general code's
equations, not an approximation of them.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from hmadem.lmp import plugin as pfc

sys.path.insert(0, str(Path(__file__).parent))    # the deck helpers of test_pfc_bond
from test_pfc_bond import CONTACT, PARALLEL, _dump, _lattice_data, _run_lmp  # noqa: E402

pytestmark = pytest.mark.lammps

BREAK_COLS = ["step", "type", "id1", "id2", "mode", "x_m", "y_m", "Fn_N", "Fs_N", "M_Nm"]


@pytest.fixture(scope="module")
def so() -> Path:
    return pfc.ensure_plugin()


def deck(so: Path, data: Path, out: Path, *, fast: bool, damped: bool, steps: int = 600) -> str:
    g = dict(gamma_n=0.5, gamma_s=0.4, gamma_r=2e-8) if damped else {}
    coeffs = [pfc.bond_coeff_line(1, dict(CONTACT, sn=0.3, ss=0.3, **g)),
              pfc.bond_coeff_line(2, dict(PARALLEL, kpn=1e9, kps=4e8, sigma_pt=2e3, tau_po=2e3,
                                          **({"gamma_n": 0.5} if damped else {})))]
    return "\n".join([
        f"plugin load {so}", "units si", "dimension 2", "boundary f f p", "atom_style bpm/sphere",
        "newton on off", "special_bonds lj 0 1 1 coul 1 1 1", f"read_data {data}",
        f"bond_style hmadem/pfc thickness 1.0 breaks {out}/breaks.txt fast {'yes' if fast else 'no'}",
        *coeffs, "velocity all set 0 0 0",
        "variable vy atom 2.0*(y-0.004)/0.004", "velocity all set NULL v_vy NULL",
        "variable vx atom 0.5*sin(x*3000)", "velocity all set v_vx NULL NULL sum yes",
        # spins, so that the rotational dashpot acts from the first step
        "variable wz atom 40.0*cos(y*2000)", "set group all omega 0 0 v_wz", "comm_modify vel yes",
        "pair_style granular", "pair_coeff * * hooke 1e6 0.5 tangential linear_history 4e5 1 0.5",
        "neighbor 1e-4 bin", "fix nve all nve/bpm/sphere disc", "fix plane all enforce2d",
        "timestep 1e-7", "compute brk all hmadem/pfc/breaks",
        "thermo_style custom step pe ke c_brk[1] c_brk[2]", "thermo_modify format float %.17g",
        "thermo 100", f"run {steps}",
        f"write_dump all custom {out}/final.dump id x y vx vy omegaz fx fy tqz "
        "modify sort id format float %.17g"]) + "\n"


@pytest.mark.parametrize("damped", [True, False], ids=["damped", "undamped"])
def test_fast_path_equals_general_code_bit_for_bit(tmp_path, so, damped):
    data = _lattice_data(tmp_path)
    res = {}
    for fast in (True, False):
        out = tmp_path / f"fast{int(fast)}"
        out.mkdir()
        (out / "in.lat").write_text(deck(so, data, out, fast=fast, damped=damped))
        log = _run_lmp(out / "in.lat", 1, out)
        res[fast] = (_dump(out / "final.dump"), pfc.read_breaks(out / "breaks.txt"), log)
    a, b = res[True][0], res[False][0]
    assert a.shape == b.shape and np.array_equal(a, b), np.abs(a - b).max(axis=0)
    ba, bb = res[True][1], res[False][1]
    assert len(ba) > 0, "the test should break bonds"
    assert ba[BREAK_COLS].equals(bb[BREAK_COLS])
    assert _thermo(res[True][2]) == _thermo(res[False][2])    # pe, ke, bonds every 100 steps


def _thermo(log: str) -> list[str]:
    rows = []
    for ln in log.splitlines():
        w = ln.split()
        try:
            if len(w) == 5 and [float(x) for x in w]:
                rows.append(ln)
        except ValueError:
            pass
    assert len(rows) >= 6
    return rows
