"""hmadem.lmp.timestep: stable step from the linearised model (no LAMMPS)."""

import math

import numpy as np
import pytest

from hmadem.errors import InputError
from hmadem.lmp import timestep as ts
from hmadem.lmp.datafile import read_data_file
from hmadem.lmp.springs import parse_coefficients

KR, KS = 4.0e8, 4.0e8 / 3
R = 0.25e-3
RHO = 2250.0
MASS = RHO * math.pi * R * R  # disk of unit thickness

COEFFS = f"""
# a comment
pair_coeff * * hooke {KR!r} 0.729 tangential linear_history {KS!r} 1.0 0.5 damping coeff_restitution limit_damping
bond_coeff 1 {KR!r} {KS!r} 0.1 0.1 200 400 1e9 1e9 0 0 0 0
"""


def arrays(pos, types, bonds, masses=None):
    pos = np.asarray(pos, dtype=float)
    n = len(pos)
    m = np.full(n, MASS) if masses is None else np.asarray(masses, dtype=float)
    b = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    return ts.ModelArrays(pos, np.full(n, R), m, np.asarray(types), np.arange(1, n + 1), b,
                          np.ones(len(b), dtype=np.int64))


def test_parse_coefficients_reads_springs_and_damping():
    s = parse_coefficients(COEFFS)
    assert s.bond[1]["kr"] == KR and s.bond[1]["ks"] == KS and s.bond[1]["kb"] == 0.1
    assert s.bond[1]["fcr"] == 200 and s.bond[1]["tcb"] == 1e9
    assert s.pair[(1, 1)]["kn"] == KR and s.pair[(2, 5)]["kt"] == KS
    assert s.pair[(3, 4)]["damping_model"] == "coeff_restitution"
    assert s.pair[(3, 4)]["x_gamma_t"] == 1.0


@pytest.mark.parametrize("bad", [
    "bond_coeff 1 -4e8 1e8 0 0 1 1 1 1 0 0 0 0",   # negative normal stiffness
    "bond_coeff 1 4e8 0 0 0 1 1 1 1 0 0 0 0",      # zero shear stiffness
    "bond_coeff 1 4e8 1e8 0 -1 1 1 1 1 0 0 0 0",   # negative bending stiffness
    "bond_coeff 1 4e8 1e8 0 0 -5 1 1 1 0 0 0 0",   # negative strength
])
def test_impossible_bond_parameters_are_refused(bad):
    with pytest.raises(InputError):
        parse_coefficients(bad).check()


def test_single_disk_between_two_fixed_plates_matches_the_oscillator():
    # plate disk / mobile disk / plate disk on a vertical line: k = 2 kn, no bonds
    m = arrays([[0, 0], [0, 2 * R], [0, 4 * R]], [4, 1, 5], [])
    springs = parse_coefficients(f"pair_coeff * * hooke {KR!r} 0.0 tangential linear_history "
                                    f"{KS!r} 0.0 0.0 damping velocity\n")
    rep = ts.critical_timestep(m, springs)
    omega = math.sqrt(2 * KR / MASS)
    assert rep.dt_undamped_s == pytest.approx(2 / omega, rel=1e-9)
    assert rep.dt_critical_s == pytest.approx(2 / omega, rel=1e-9)  # no damping
    assert rep.dt_s == pytest.approx(ts.DEFAULT_SAFETY * 2 / omega, rel=1e-9)


def test_damping_shortens_the_step_as_for_lagged_velocity_verlet():
    # same oscillator with a dashpot of damping rate beta = eta / m
    eta = 0.3 * 2 * math.sqrt(2 * KR * MASS)  # 30 % of critical for k = 2 kn
    m = arrays([[0, 0], [0, 2 * R], [0, 4 * R]], [4, 1, 5], [])
    springs = parse_coefficients(f"pair_coeff * * hooke {KR!r} {eta / 2!r} tangential "
                                    f"linear_history {KS!r} 0.0 0.0 damping velocity\n")
    rep = ts.critical_timestep(m, springs)
    w, beta = math.sqrt(2 * KR / MASS), eta / MASS
    expected = (-beta + math.sqrt(beta ** 2 + 4 * w ** 2)) / w ** 2
    assert rep.dt_critical_s == pytest.approx(expected, rel=1e-6)
    assert rep.dt_critical_s < rep.dt_undamped_s


def hex_patch(n=6):
    pos = [[2 * R * i + R * (j % 2), math.sqrt(3) * R * j] for j in range(n) for i in range(n)]
    pos = np.array(pos)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    i, j = np.nonzero(np.triu(np.abs(d - 2 * R) < 1e-9 * R))
    return pos, np.column_stack([i, j])


def test_lanczos_agrees_with_dense_eigenvalues_and_gershgorin_bounds_it():
    pos, bonds = hex_patch(7)
    m = arrays(pos, np.ones(len(pos), dtype=int), bonds)
    springs = parse_coefficients(COEFFS)
    s = ts.spring_list(m, springs)
    K = ts.stiffness_matrix(m, s).toarray()
    inertia = 0.5 * MASS * R * R
    minv = np.tile([1 / MASS, 1 / MASS, 1 / inertia], len(pos))
    lam = np.linalg.eigvalsh(np.sqrt(minv)[:, None] * K * np.sqrt(minv)[None, :]).max()
    rep = ts.critical_timestep(m, springs)
    assert rep.method == "lanczos"
    assert rep.dt_undamped_s == pytest.approx(2 / math.sqrt(lam), rel=1e-6)
    assert rep.dt_gershgorin_s <= rep.dt_critical_s * (1 + 1e-12)
    # the PFC-style local estimate is below 2 / omega_max on a lattice
    assert rep.dt_local_s < rep.dt_undamped_s


def test_stiffness_matrix_is_symmetric_and_has_rigid_modes():
    pos, bonds = hex_patch(4)
    m = arrays(pos, np.ones(len(pos), dtype=int), bonds)
    K = ts.stiffness_matrix(m, parse_coefficients(COEFFS)).toarray()
    assert np.allclose(K, K.T)
    tx = np.tile([1.0, 0.0, 0.0], len(pos))
    ty = np.tile([0.0, 1.0, 0.0], len(pos))
    # rigid rotation: u = theta (-y, x), disk rotation theta
    rot = np.column_stack([-pos[:, 1], pos[:, 0], np.ones(len(pos))]).ravel()
    for mode in (tx, ty, rot):
        assert np.abs(K @ mode).max() < 1e-6 * KR * R


def test_check_timestep_refuses_steps_above_the_stable_one():
    pos, bonds = hex_patch(4)
    rep = ts.critical_timestep(arrays(pos, np.ones(len(pos), dtype=int), bonds),
                               parse_coefficients(COEFFS))
    assert ts.check_timestep(0.5 * rep.dt_critical_s, rep) == 0.5 * rep.dt_critical_s
    with pytest.raises(InputError, match="above the stable time step"):
        ts.check_timestep(1.5 * rep.dt_critical_s, rep)
    assert ts.check_timestep(100 * rep.dt_critical_s, rep, allow_unstable=True) > 0
    for bad in (0.0, -1e-9, float("nan")):
        with pytest.raises(InputError):
            ts.check_timestep(bad, rep)
    with pytest.raises(InputError, match="safety"):
        ts.critical_timestep(arrays(pos, np.ones(len(pos), dtype=int), bonds),
                             parse_coefficients(COEFFS), safety=1.5)


def test_density_scaling_lifts_the_stiff_disks_to_the_soft_ones():
    pos, bonds = hex_patch(6)
    n = len(pos)
    types = np.where(pos[:, 0] < 5 * R, 1, 2)  # left part "aggregate", right part "matrix"
    b_types = np.where((types[bonds[:, 0]] == 1) & (types[bonds[:, 1]] == 1), 1, 2)
    m = ts.ModelArrays(pos, np.full(n, R), np.full(n, MASS), types, np.arange(1, n + 1),
                       bonds, b_types)
    soft = (f"bond_coeff 2 {KR / 100!r} {KS / 100!r} 0 0 2 4 1e9 1e9 0 0 0 0\n"
            f"pair_coeff 1 2 hooke {KR / 100!r} 0.729 tangential linear_history {KS / 100!r} 1 0.5 "
            "damping coeff_restitution\n"
            f"pair_coeff 2 2 hooke {KR / 100!r} 0.729 tangential linear_history {KS / 100!r} 1 0.5 "
            "damping coeff_restitution\n")
    springs = parse_coefficients(COEFFS + soft)
    plain = ts.critical_timestep(m, springs)
    scaled = ts.critical_timestep(m, springs, density_scaling=True)
    f = scaled.mass_factors
    assert np.all(f >= 1.0)
    # the soft phase is left (almost) alone: only its best-connected disks, faster than
    # the median, are lifted to it
    assert f[types == 1].max() > 10 and f[types == 2].max() <= 1.5
    assert scaled.dt_critical_s > 3 * plain.dt_critical_s
    capped = ts.critical_timestep(m, springs, density_scaling=True, max_factor=4.0)
    assert capped.mass_factors.max() == pytest.approx(4.0)


def test_read_data_file_round_trips_hmadem_data_files(tmp_path):
    from hmadem.assembly import single_phase
    from hmadem.lmp.datafile import write_data

    asm = single_phase("matrix", 0.003, 0.003, R, thickness=0.5)
    write_data(asm, tmp_path / "m.data")
    m = read_data_file(tmp_path / "m.data")
    assert m.n_atoms == asm.n_atoms and len(m.bonds) == asm.n_bonds
    rho = np.array([asm.density[int(t)] for t in asm.types])
    assert np.allclose(m.masses, rho * math.pi * asm.radii ** 2 * 0.5, rtol=1e-12)
    assert np.allclose(m.positions, asm.positions)
    assert set(map(tuple, np.sort(m.bonds, axis=1))) == set(map(tuple, np.sort(asm.bonds, axis=1)))


def test_mass_factor_file_is_a_lammps_atomfile(tmp_path):
    pos, bonds = hex_patch(3)
    m = arrays(pos, np.ones(len(pos), dtype=int), bonds)
    ts.write_mass_factors(tmp_path / "f.txt", m, np.linspace(1, 2, len(pos)))
    lines = [ln for ln in (tmp_path / "f.txt").read_text().splitlines() if not ln.startswith("#")]
    assert int(lines[0]) == len(pos)
    assert lines[1].split() == ["1", "1"] and float(lines[-1].split()[1]) == 2.0
