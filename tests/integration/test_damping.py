"""Low-mode damping (RunSettings.low_mode_damping, deck variable mass_damping_per_s):
steady loading feels nothing, the fundamental mode rings down, on real LAMMPS runs."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import vt_models  # noqa: E402

from hmadem.errors import InputError  # noqa: E402
from hmadem.lmp.runfolder import read_instant, read_run_record  # noqa: E402

pytestmark = pytest.mark.lammps


@pytest.fixture(scope="module")
def lattice(tmp_path_factory):
    return vt_models.lattice_model(tmp_path_factory.mktemp("m") / "lattice", 0.010, 0.005,
                                   strength=1e6)


def test_damping_leaves_the_modulus_and_sets_the_fundamental_ratio(lattice, tmp_path):
    """The 150-microstrain cycle with zeta = 0.3: the modulus within 0.2 % of the
    undamped run and within 1 % of the static solve (the force acts on the motion
    relative to the plates' affine field, which steady loading follows); the deck got
    g = 4 pi zeta / T1 with T1 from the static solve."""
    from hmadem.protocols import modulus

    free = modulus(lattice, tmp_path / "free", progress=False)
    damped = modulus(lattice, tmp_path / "damped", progress=False, low_mode_damping=0.3)
    assert damped.modulus_pa == pytest.approx(free.modulus_pa, rel=2e-3)
    assert abs(damped.static_difference_percent) < 1.0
    assert damped.quasi_static and damped.broken_bonds["total"] == 0
    rec = read_run_record(tmp_path / "damped")
    t1 = rec["settings"]["fundamental_period_s"]
    assert t1 == pytest.approx(damped.extra["static"]["fundamental_period_s"], rel=1e-12)
    assert float(rec["deck_variables"]["mass_damping_per_s"]) == pytest.approx(4 * math.pi * 0.3 / t1, rel=1e-12)


def test_damping_rings_down_the_start(lattice, tmp_path):
    """An abrupt start (velocity step) rings the specimen; with zeta = 0.3 of the
    fundamental mode the plate-force imbalance of the second half of the run is a small
    fraction of the undamped run's, and the stress reached is the same."""
    from hmadem.protocols import uniaxial

    kw = dict(progress=False, rate_m_s=0.02, ramp_strain=1e-8, max_strain=4e-4)
    runs = {z: uniaxial(lattice, tmp_path / f"z{z}", low_mode_damping=z, **kw) for z in (0.0, 0.3)}
    late = {}
    for z, r in runs.items():
        inst = read_instant(tmp_path / f"z{z}")
        t = inst["time_s"].to_numpy()
        late[z] = float(np.median(inst["imbalance"].to_numpy()[t > 0.5 * t.max()]))
    assert late[0.0] > 0.01  # the undamped start does ring
    assert late[0.3] < 0.2 * late[0.0]
    s = {z: r.peak_stress_pa for z, r in runs.items()}
    assert s[0.3] == pytest.approx(s[0.0], rel=0.02)


def test_damping_needs_the_fundamental_period(tmp_path_factory, tmp_path):
    """IDT makes no static solve: a damping without fundamental_period_s is refused
    in one line before anything is written."""
    from hmadem.protocols import idt

    disk = vt_models.disk_model(tmp_path_factory.mktemp("d") / "disk", 0.010)
    with pytest.raises(InputError, match="needs fundamental_period_s"):
        idt(disk, tmp_path / "run", progress=False, low_mode_damping=0.1)
    assert not (tmp_path / "run").exists()


def test_cli_takes_the_damping(lattice, tmp_path):
    """`hmadem run --low-mode-damping` reaches the run (run.json's settings and deck
    variable); a ratio outside [0, 1] is one line on stderr, exit 1, nothing written."""
    import json
    import subprocess

    out = tmp_path / "cli"
    cmd = [sys.executable, "-m", "hmadem.cli", "run", "modulus", str(lattice), "-o", str(out),
           "--no-progress", "--json"]
    proc = subprocess.run(cmd + ["--low-mode-damping", "0.25"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    rec = json.loads((out / "run.json").read_text())
    assert rec["settings"]["low_mode_damping"] == 0.25
    assert float(rec["deck_variables"]["mass_damping_per_s"]) == pytest.approx(
        4 * math.pi * 0.25 / rec["settings"]["fundamental_period_s"], rel=1e-12)
    bad = subprocess.run(cmd[:7] + [str(tmp_path / "bad"), "--low-mode-damping", "-1"],
                         capture_output=True, text=True, timeout=600)
    assert bad.returncode != 0
    assert "low_mode_damping must be a damping ratio" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "bad").exists()
