"""The driver's between-chunk stop rule: peak, stop, blow-up and spalling decisions."""

import pytest

from hmadem.errors import RunError
from hmadem.lmp.settings import RunSettings
from hmadem.lmp.stoprule import StopState as _StopState

BONDS0 = (0.0, 1000.0, 0.0)
S = RunSettings()


def row(stress, *, strain=0.01, intact=1000.0, ke=0.0, work=1.0):
    return {"step": 100, "ke_j": ke, "force_top_n": stress * 0.025, "work_j": work,
            "stress_top_pa": stress, "stress_bottom_pa": stress, "strain_plate": strain,
            "bonds_1": 0.0, "bonds_2": intact, "bonds_3": 0.0}


def test_stop_after_the_peak_only_once_bonds_broke():
    st = _StopState()
    assert st.update(row(3e6), BONDS0, 2000, 2000, S) is None
    assert st.peak == 3e6
    # a drop below 70 % with no broken bond does not stop (an unloading wave, say)
    assert st.update(row(1e6), BONDS0, 2000, 2000, S) is None
    assert st.update(row(2e6, intact=990), BONDS0, 2000, 2000, S) == "peak"
    assert st.broken == 10


def test_energy_runaway_is_a_blow_up():
    with pytest.raises(RunError, match="kinetic energy runaway"):
        _StopState().update(row(1e6, ke=5.0, work=1.0), BONDS0, 2000, 2000, S)


def test_a_few_disks_spalling_off_a_failing_specimen_is_not_a_blow_up():
    st = _StopState()
    st.update(row(3e6), BONDS0, 2000, 2000, S)
    # near the peak, bonds broken, 2 of 2000 disks gone: recorded, the run goes on
    assert st.update(row(2.95e6, intact=950), BONDS0, 1998, 2000, S) is None
    assert st.spalled == 2
    # after the peak: the test ends there
    assert st.update(row(2.0e6, intact=900), BONDS0, 1997, 2000, S) == "atoms_lost_after_peak"


def test_many_lost_disks_past_the_peak_end_the_test():
    """An edge column splitting off a failing specimen: more disks than SPALL_LIMIT lost,
    bonds broken, the stress below its peak (by less than the stop fraction)."""
    st = _StopState()
    st.update(row(3e6), BONDS0, 2000, 2000, S)
    assert st.update(row(2.97e6, intact=950), BONDS0, 1950, 2000, S) == "atoms_lost_after_peak"


def test_lost_disks_without_failure_or_too_many_are_a_blow_up():
    with pytest.raises(RunError, match="left the box"):
        _StopState().update(row(1e6), BONDS0, 1999, 2000, S)  # no bond broke
    st = _StopState()
    st.update(row(3e6), BONDS0, 2000, 2000, S)
    with pytest.raises(RunError, match="50 atom"):
        st.update(row(3.1e6, intact=950), BONDS0, 1950, 2000, S)


def test_a_load_unload_cycle_does_not_stop_at_the_peak():
    st = _StopState(stop_at_peak=False)
    st.update(row(3e6), BONDS0, 2000, 2000, S)
    assert st.update(row(1e6, intact=990), BONDS0, 2000, 2000, S) is None
    assert _StopState().update(row(3e6), BONDS0, 2000, 2000, S) is None
