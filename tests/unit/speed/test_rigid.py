"""Rigid aggregates: fix hmadem/orient2d against closed form, the body split of an
assembly, the molecule IDs of the data file and the time-step reduction of bodies."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hmadem.assembly.model import Assembly
from hmadem.assembly.rigid import aggregate_bodies, body_extents, check_mode, rigid_assembly
from hmadem.errors import InputError
from hmadem.lmp import timestep as ts
from hmadem.lmp.datafile import read_data_file, write_data
from hmadem.lmp.engine import Engine

R = 0.5e-3


def hex_xy(nx: int, ny: int, r: float = R) -> np.ndarray:
    return np.array([(2 * r * i + (r if j % 2 else 0.0), math.sqrt(3) * r * j)
                     for j in range(ny) for i in range(nx)])


def touching(xy: np.ndarray, r: float = R) -> np.ndarray:
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(np.abs(d - 2 * r) < 1e-9 * r))
    return np.column_stack([i, j])


def two_stones() -> Assembly:
    """A 6 x 4 lattice: columns 0-1 aggregate (body A), column 5 aggregate (body B),
    the rest matrix/interface; bonds typed as hmadem.assembly.build does."""
    xy = hex_xy(6, 4)
    col = np.tile(np.arange(6), 4)
    types = np.where((col <= 1) | (col == 5), 1, 2)
    b = touching(xy)
    ta, tb = types[b[:, 0]], types[b[:, 1]]
    bt = np.where((ta == 1) & (tb == 1), 1, np.where((ta == 1) | (tb == 1), 3, 2))
    types = types.copy()
    types[np.unique(b[bt == 3].ravel())] = np.where(types[np.unique(b[bt == 3].ravel())] == 1, 1, 3)
    return Assembly(xy + 0.01, np.full(len(xy), R), types, b, bt, (0.0, 0.03, 0.0, 0.03),
                    density={1: 2700.0, 2: 2250.0, 3: 2250.0})


# ------------------------------------------------------------------ assembly and data file
def test_bodies_are_the_triangulated_aggregate_regions():
    """Columns 0-1 form a triangulated stone (one body); column 5 is a one-disk-wide
    zigzag chain (bonds in no triangle: a hinge chain, no body by default, one body
    under rule="connected")."""
    asm = two_stones()
    col = np.tile(np.arange(6), 4)
    conn = aggregate_bodies(asm, "connected")
    assert set(np.unique(conn[col <= 1])) == {1} and set(np.unique(conn[col == 5])) == {2}
    bodies = aggregate_bodies(asm)
    assert set(np.unique(bodies[col <= 1])) == {1} and np.all(bodies[col >= 2] == 0)
    with pytest.raises(InputError, match="rule must be"):
        aggregate_bodies(asm, "blobs")
    out, b2 = rigid_assembly(asm, "connected")
    bodies = conn
    assert np.array_equal(b2, bodies)
    n_inside = int(np.sum((bodies[asm.bonds[:, 0]] > 0) & (bodies[asm.bonds[:, 0]] == bodies[asm.bonds[:, 1]])))
    assert n_inside == int(np.sum(asm.bond_types == 1)) > 0
    assert out.n_bonds == asm.n_bonds - n_inside and not np.any(out.bond_types == 1)
    assert out.meta["rigid_bodies"] == 2 and out.meta["rigid_bonds_removed"] == n_inside
    # extent bound: at least the true farthest-edge distance from the centre of mass
    sel = bodies == 1
    c = asm.positions[sel].mean(axis=0)
    true = np.max(np.hypot(*(asm.positions[sel] - c).T)) + R
    assert body_extents(asm, bodies)[0] >= true - 1e-15


def test_data_file_molecules_and_timestep_reader(tmp_path):
    asm, bodies = rigid_assembly(two_stones(), "connected")
    write_data(asm, tmp_path / "m.data", bodies=bodies)
    arrays = read_data_file(tmp_path / "m.data")
    assert np.array_equal(arrays.bodies, bodies)
    rows = (tmp_path / "m.data").read_text().split("Atoms # bpm/sphere")[1].split("Bonds")[0].split("\n")
    mols = sorted({int(r.split()[1]) for r in rows if r.strip()})
    assert mols == [1, 4, 5]
    with pytest.raises(InputError, match="bodies must be"):
        write_data(asm, tmp_path / "x.data", bodies=bodies[:-1])
    with pytest.raises(InputError, match="aggregate must be one of"):
        check_mode("soft")


# ------------------------------------------------------------------ time step of bodies
def test_body_frequency_closed_form():
    """A 2-disk body held by one normal spring k to a fixed plate disk: the highest
    mode is the body's axial translation, omega^2 = k / M (the shear spring tiny)."""
    xy = np.array([[0.0, 0.0], [2 * R, 0.0], [4 * R, 0.0]])
    m = np.array([1.0e-3, 2.0e-3, 3.0e-3])
    arrays = ts.ModelArrays(xy, np.full(3, R), m, np.array([4, 1, 1]), np.arange(1, 4),
                            np.array([[0, 1], [1, 2]]), np.array([3, 1]), np.array([0, 1, 1]))
    k = 1.0e6
    springs = ts.Springs(bond={3: {"kr": k, "ks": 1e-9 * k, "kb": 0.0},
                               1: {"kr": 1e3 * k, "ks": 1e3 * k, "kb": 1e3 * k}})
    K = ts.stiffness_matrix(arrays, springs)
    lam, _, _ = ts._lam_max(arrays, K, m)
    assert lam == pytest.approx(k / (m[1] + m[2]), rel=1e-6)
    # the same model without the body: the stiff internal bond sets a far higher omega
    free = ts.ModelArrays(xy, np.full(3, R), m, np.array([4, 1, 1]), np.arange(1, 4),
                          arrays.bonds, arrays.bond_types)
    lam_free, _, _ = ts._lam_max(free, ts.stiffness_matrix(free, springs), m)
    assert lam_free > 100 * lam


# ------------------------------------------------------------------ rigid fixes and quat
# bond_style hmadem/pfc and bpm/rotational read each disk's rotation from atom->quat.
# fix rigid (the decks' default) and fix rigid/small of this LAMMPS (22 Jul 2025) set the
# quat of bpm/sphere atoms from the body's orientation every step; this test guards that
# (a body's disks that looked unrotated would strain their interface bonds spuriously).
def _spin(tmp_path: Path, omega: float, steps: int, dt: float, style: str = "rigid/small"):
    xy = hex_xy(3, 3) + 0.01
    asm = Assembly(xy, np.full(len(xy), R), np.ones(len(xy), dtype=np.int64),
                   np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64),
                   (0.0, 0.03, 0.0, 0.03), density={1: 2700.0})
    write_data(asm, tmp_path / "spin.data", bodies=np.ones(len(xy), dtype=np.int64))
    c = [float(v) for v in xy.mean(axis=0)]
    e = Engine()
    e.commands(["units si", "dimension 2", "boundary f f p",
                "atom_style bpm/sphere", "newton on off", f"read_data {tmp_path / 'spin.data'}",
                "pair_style zero 0.002", "pair_coeff * *", "comm_modify vel yes cutoff 0.01",
                f"variable vx atom {-omega!r}*(y-{c[1]!r})", f"variable vy atom {omega!r}*(x-{c[0]!r})",
                "velocity all set v_vx v_vy 0.0", f"set group all omega 0 0 {omega!r}",
                f"fix body all {style} molecule", "fix plane all enforce2d",
                # one body of all atoms: the thermo temperature would have < 0 dof
                "compute_modify thermo_temp extra/dof -30",
                f"timestep {dt!r}", f"run {steps // 2}", f"run {steps - steps // 2} pre no post no"])
    ids = e.lmp.numpy.extract_atom("id")
    o = np.argsort(ids)
    q = e.lmp.numpy.extract_atom("quat")[o].copy()
    x = e.lmp.numpy.extract_atom("x")[o][:, :2].copy()
    e.close()
    return q, x, xy, np.asarray(c)


@pytest.mark.parametrize("style", ["rigid", "rigid/small"])
def test_rigid_fix_turns_the_disks_quat_theta_equals_omega_t(tmp_path, style):
    omega, dt, steps = 50.0, 1e-5, 1000            # 0.5 rad
    q, x, x0, c = _spin(tmp_path, omega, steps, dt, style)
    theta = 2 * np.arctan2(q[:, 3], q[:, 0])
    assert np.allclose(theta, omega * steps * dt, atol=1e-7)
    assert np.allclose(q[:, 1:3], 0.0, atol=1e-12)
    # and the positions turned by the same angle
    d0, d1 = x0 - c, x - x.mean(axis=0)
    far = np.argmax(np.hypot(*d0.T))
    ang = np.arctan2(d1[far, 1], d1[far, 0]) - np.arctan2(d0[far, 1], d0[far, 0])
    assert math.remainder(ang - omega * steps * dt, 2 * math.pi) == pytest.approx(0.0, abs=1e-6)


# ------------------------------------------------------------------ modal damped step
def test_modal_damped_limit_closed_form():
    """Two disks, each held by its own normal spring and dashpot to a fixed plate disk
    (two uncoupled oscillators): the stable step is the smaller of their own damped
    limits, while the conservative pairing puts the stiff spring with the strong
    dashpot and gives less."""
    xy = np.array([[0.0, 0.0], [2 * R, 0.0], [0.0, 0.01], [2 * R, 0.01]])
    m = np.full(4, 1.0e-3)
    arrays = ts.ModelArrays(xy, np.full(4, R), m, np.array([4, 2, 4, 2]), np.arange(1, 5),
                            np.array([[0, 1], [2, 3]]), np.array([1, 2]))
    ka, kb, ca, cb = 4.0e6, 2.5e5, 0.2, 60.0        # N/m, N s/m
    springs = ts.Springs(bond={1: {"kr": ka, "ks": 1e-12, "kb": 0.0, "gamma_n": ca},
                               2: {"kr": kb, "ks": 1e-12, "kb": 0.0, "gamma_n": cb}})
    wa, wb, ba, bb = math.sqrt(ka / m[1]), math.sqrt(kb / m[3]), ca / m[1], cb / m[3]
    expect = min(ts._damped_limit(wa, ba), ts._damped_limit(wb, bb))
    conservative = ts._damped_limit(wa, bb)
    assert conservative < 0.8 * expect
    rep = ts.critical_timestep(arrays, springs, modal=True)
    assert rep.dt_critical_s == pytest.approx(expect, rel=1e-6)
    assert rep.dt_conservative_s == pytest.approx(conservative, rel=1e-6)
    # default: modal only for models with rigid bodies (none here)
    assert ts.critical_timestep(arrays, springs).dt_critical_s == pytest.approx(conservative, rel=1e-6)
