"""RunSettings: the low-mode damping's checks and its deck value, rate_attempts (no LAMMPS)."""

import math

import pytest

from hmadem.errors import InputError
from hmadem.lmp.settings import RunSettings


def test_low_mode_damping_gives_four_pi_zeta_over_the_period():
    s = RunSettings(low_mode_damping=0.2, fundamental_period_s=1e-4)
    assert s.mass_damping_per_s() == pytest.approx(4 * math.pi * 0.2 / 1e-4, rel=1e-15)
    # zeta w1 with w1 = 2 pi / T1: the fundamental mode's damping ratio is zeta
    assert s.mass_damping_per_s() / (2 * (2 * math.pi / 1e-4)) == pytest.approx(0.2)
    assert RunSettings().mass_damping_per_s() == 0.0


@pytest.mark.parametrize("bad", [-0.1, 1.5, True, "0.2", float("nan")])
def test_low_mode_damping_must_be_a_damping_ratio(bad):
    with pytest.raises(InputError, match="low_mode_damping must be a damping ratio"):
        RunSettings(low_mode_damping=bad)


def test_low_mode_damping_without_a_period_is_refused():
    s = RunSettings(low_mode_damping=0.1)
    with pytest.raises(InputError, match="needs fundamental_period_s"):
        s.mass_damping_per_s()
    with pytest.raises(InputError, match="fundamental_period_s"):
        RunSettings(fundamental_period_s=-1.0)


@pytest.mark.parametrize("bad", [0, -1, 2.0, True, "3"])
def test_rate_attempts_must_be_a_positive_integer(bad):
    assert RunSettings(rate_attempts=3).rate_attempts == 3 and RunSettings().rate_attempts is None
    with pytest.raises(InputError, match="rate_attempts must be a positive integer"):
        RunSettings(rate_attempts=bad)
