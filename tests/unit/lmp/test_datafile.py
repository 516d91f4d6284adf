import io
import math

import numpy as np
import pytest

from hmadem.assembly.build import assemble
from hmadem.assembly.model import Assembly
from hmadem.errors import InputError, UnsafeStringError
from hmadem.lmp.datafile import (MDANALYSIS_ATOM_STYLE, disk_mass, equivalent_sphere_density,
                                 write_data)
from hmadem.lmp.engine import Engine

from datafiles import BLOCK_6X10
MM = 1e-3

READ = """
units si
dimension 2
boundary f f p
atom_style bpm/sphere
newton on off
comm_modify vel yes
special_bonds lj 0 1 1 coul 1 1 1
read_data {path}
"""


@pytest.fixture(scope="module")
def block():
    labels = np.loadtxt(BLOCK_6X10, dtype=np.uint8)
    return assemble(labels, 1 * MM, radius=0.5 * MM, thickness=0.02)


def _read_back(path):
    with Engine() as e:
        e.commands(READ.format(path=path))
        lmp = e.lmp
        ids = lmp.numpy.extract_atom("id").copy()
        order = np.argsort(ids)
        out = {
            "natoms": lmp.get_natoms(),
            "nbonds": lmp.extract_global("nbonds"),
            "ntypes": lmp.extract_setting("ntypes"),
            "nbondtypes": lmp.extract_setting("nbondtypes"),
            "id": ids[order],
            "x": lmp.numpy.extract_atom("x")[order].copy(),
            "radius": lmp.numpy.extract_atom("radius")[order].copy(),
            "rmass": lmp.numpy.extract_atom("rmass")[order].copy(),
            "type": lmp.numpy.extract_atom("type")[order].copy(),
            "molecule": lmp.numpy.extract_atom("molecule")[order].copy(),
        }
        nb, flat = lmp.gather_bonds()
        out["bonds"] = np.asarray(flat, dtype=np.int64).reshape(-1, 3)
    return out


@pytest.mark.lammps
def test_lammps_round_trip(block, tmp_path):
    path = tmp_path / "block.data"
    summary = write_data(block, path)
    got = _read_back(path)
    counts = block.counts()
    assert got["natoms"] == summary["atoms"] == counts["atoms_total"] == 77
    assert got["nbonds"] == summary["bonds"] == counts["bonds_total"] == 150
    assert got["ntypes"] == 5 and got["nbondtypes"] == 3
    np.testing.assert_array_equal(got["id"], np.arange(1, 78))
    np.testing.assert_array_equal(got["x"][:, :2], block.positions)  # .17g: exact
    assert np.all(got["x"][:, 2] == 0)
    np.testing.assert_array_equal(got["radius"], block.radii)
    np.testing.assert_array_equal(got["type"], block.types)
    rho = np.array([block.density[t] for t in block.types])
    np.testing.assert_allclose(got["rmass"], rho * math.pi * block.radii ** 2 * 0.02, rtol=1e-14)
    np.testing.assert_array_equal(np.unique(got["molecule"][block.types == 4]), [2])
    np.testing.assert_array_equal(np.unique(got["molecule"][block.types == 5]), [3])
    # bonds: same pairs and types (LAMMPS gives type, atom1, atom2 with 1-based IDs)
    mine = {(int(a) + 1, int(b) + 1, int(t)) for (a, b), t in zip(block.bonds, block.bond_types)}
    theirs = {(min(a, b), max(a, b), t) for t, a, b in got["bonds"]}
    assert mine == theirs


@pytest.mark.lammps
def test_read_data_gives_sphere_mass_in_2d(tmp_path):
    """The LAMMPS fact behind the density column: plain density -> 4/3 pi r^3 rho."""
    asm = Assembly(np.array([[0.0, 0.0], [2e-3, 0.0]]), np.full(2, 1e-3), np.array([1, 2]),
                   np.zeros((0, 2), np.int64), np.zeros(0, np.int64), (-0.01, 0.01, -0.01, 0.01),
                   1.0, {1: 2700.0, 2: 2250.0})
    text = io.StringIO()
    write_data(asm, text)
    rho_eq = equivalent_sphere_density(1e-3, 2700.0, 1.0)
    assert f" {rho_eq:.17g} " in text.getvalue()
    plain = text.getvalue().replace(f" {rho_eq:.17g} ", " 2700 ")
    (tmp_path / "plain.data").write_text(plain)
    got = _read_back(tmp_path / "plain.data")
    assert got["rmass"][0] == pytest.approx(2700 * 4 / 3 * math.pi * 1e-9, rel=1e-14)  # a sphere
    (tmp_path / "ours.data").write_text(text.getvalue())
    got = _read_back(tmp_path / "ours.data")
    np.testing.assert_allclose(got["rmass"], disk_mass(1e-3, [2700.0, 2250.0], 1.0), rtol=1e-14)


@pytest.mark.filterwarnings("ignore:Unknown masses:PendingDeprecationWarning")
def test_mdanalysis_reads_it(block, tmp_path):
    mda = pytest.importorskip("MDAnalysis")
    path = tmp_path / "block.data"
    write_data(block, path)
    u = mda.Universe(str(path), format="DATA", atom_style=MDANALYSIS_ATOM_STYLE)
    counts = block.counts()
    assert u.atoms.n_atoms == counts["atoms_total"]
    assert len(u.bonds) == counts["bonds_total"]
    types, n = np.unique(u.atoms.types.astype(int), return_counts=True)
    assert dict(zip(types.tolist(), n.tolist())) == {1: 6, 2: 43, 3: 12, 4: 8, 5: 8}
    # MDAnalysis stores float32 coordinates
    np.testing.assert_allclose(u.atoms.positions[:, :2], block.positions, rtol=1e-6, atol=1e-9)
    assert set(u.atoms.resids.tolist()) == {1, 2, 3}  # molecule IDs


def test_numbers_round_trip_exactly_and_file_object(block, tmp_path):
    path = tmp_path / "a.data"
    write_data(block, path)
    buf = io.StringIO()
    write_data(block, buf)
    assert path.read_text() == buf.getvalue()
    lines = path.read_text().splitlines()
    start = lines.index("Atoms # bpm/sphere") + 2
    rows = np.array([ln.split() for ln in lines[start:start + block.n_atoms]], dtype=float)
    np.testing.assert_array_equal(rows[:, 5:7], block.positions)
    np.testing.assert_array_equal(rows[:, 3], 2 * block.radii)
    assert "5 atom types" in lines and "3 bond types" in lines


@pytest.mark.parametrize("bad", ["a b.data", "x;shell.data", "m$x.data", "q'.data"])
def test_unsafe_paths_refused(block, tmp_path, bad):
    with pytest.raises(UnsafeStringError):
        write_data(block, tmp_path / bad)
    assert not list(tmp_path.iterdir())


def test_bad_assemblies(block):
    no_density = Assembly(block.positions, block.radii, block.types, block.bonds,
                          block.bond_types, block.box, 1.0, {1: 2700.0})
    with pytest.raises(InputError, match="density"):
        write_data(no_density, io.StringIO())
    small_box = Assembly(block.positions, block.radii, block.types, block.bonds,
                         block.bond_types, (0.0, 1e-3, 0.0, 1e-3), 1.0, block.density)
    with pytest.raises(InputError, match="outside the box"):
        write_data(small_box, io.StringIO())
    with pytest.raises(InputError, match="title"):
        write_data(block, io.StringIO(), title="two\nlines")
