
import dataclasses

import numpy as np
import pytest

from hmadem.assembly.build import (IDT_STRIP_WIDTH, assemble, default_density, find_bonds,
                                   rect_size_for_count, resolve_density, single_phase,
                                   single_phase_by_count, single_phase_disk)
from hmadem.assembly.model import (AGGREGATE, BOND_AGGREGATE, BOND_INTERFACE, BOND_MATRIX,
                                   INTERFACE, MATRIX, PLATE_BOTTOM, PLATE_TOP)
from hmadem.errors import InputError

from datafiles import BLOCK_6X10
MM = 1e-3


@pytest.fixture(scope="module")
def block():
    labels = np.loadtxt(BLOCK_6X10, dtype=np.uint8)
    assert labels.shape == (10, 6)
    return assemble(labels, 1 * MM, radius=0.5 * MM)


def _degree(asm):
    return np.bincount(asm.bonds.ravel(), minlength=asm.n_atoms)


def test_block_counts_by_hand(block):
    c = block.counts()
    # aggregate: centres over pixels rows 4-5, cols 2-3 (x in [2, 4) mm, y in (4, 6] mm):
    # rows at y = 4.134, 5.0, 5.866 mm with 2 disks each
    assert c["atoms_aggregate"] == 6
    # matrix disks touching them: 3 below, 2 + 2 + 2 beside, 3 above
    assert c["atoms_interface"] == 12
    assert c["atoms_matrix"] == 61 - 6 - 12
    assert c["atoms_plate_bottom"] == c["atoms_plate_top"] == 8  # 6 mm + 2 x 0.6 mm margin
    # bonds: 150 in the 61-disk lattice; 9 inside the aggregate (3 along rows + 6
    # diagonals), 6 x 6 - 2 x 9 = 18 aggregate-interface, the rest matrix
    assert c["bonds_aggregate"] == 9
    assert c["bonds_interface"] == 18
    assert c["bonds_matrix"] == 150 - 9 - 18
    assert block.meta["aggregate_fraction"] == pytest.approx(6 / 61)
    assert block.meta["pixel_aggregate_fraction"] == pytest.approx(4 / 60)


def test_block_bonds_per_disk(block):
    deg = _degree(block)
    p, t = block.positions, block.types
    spec = t <= INTERFACE
    assert np.all(deg[~spec] == 0)  # plates are not bonded
    x, y = p[:, 0], p[:, 1]
    ys = np.unique(np.round(y[spec], 9))
    interior = spec & (x > 1.2 * MM) & (x < 4.8 * MM) & (y > ys[0] + 1e-6) & (y < ys[-1] - 1e-6)
    assert interior.sum() > 20 and np.all(deg[interior] == 6)
    at = {(round(a / MM, 3), round(b / MM, 3)): i for i, (a, b) in enumerate(p) if spec[i]}
    y0, y1, y2 = (round(v / MM, 3) for v in ys[:3])
    assert deg[at[(0.5, y0)]] == 2 and deg[at[(5.5, y0)]] == 2  # bottom corners
    assert deg[at[(1.0, y1)]] == 5 and deg[at[(5.0, y1)]] == 5  # ends of an odd row
    assert deg[at[(0.5, y2)]] == 3  # end of an even row
    assert sorted(round(v / MM, 3) for v in p[t == AGGREGATE, 0]) == [2.0, 2.5, 2.5, 3.0, 3.5, 3.5]


def test_bond_types_follow_disk_types(block):
    ta, tb = block.types[block.bonds[:, 0]], block.types[block.bonds[:, 1]]
    agg_a, agg_b = ta == AGGREGATE, tb == AGGREGATE
    assert np.all(block.bond_types[agg_a & agg_b] == BOND_AGGREGATE)
    assert np.all(block.bond_types[agg_a != agg_b] == BOND_INTERFACE)
    assert np.all(block.bond_types[~agg_a & ~agg_b] == BOND_MATRIX)
    mixed = block.bonds[agg_a != agg_b]
    other = np.where(block.types[mixed[:, 0]] == AGGREGATE, mixed[:, 1], mixed[:, 0])
    assert np.all(block.types[other] == INTERFACE)
    # every interface disk has an aggregate neighbour, no matrix disk has one
    assert set(other.tolist()) == set(np.flatnonzero(block.types == INTERFACE).tolist())
    assert np.all(block.bonds[:, 0] < block.bonds[:, 1])
    d = np.linalg.norm(block.positions[block.bonds[:, 0]] - block.positions[block.bonds[:, 1]], axis=1)
    np.testing.assert_allclose(d, 1 * MM, rtol=1e-9)


def test_plates_touch_but_are_not_bonded(block):
    spec = block.types <= INTERFACE
    ys = block.positions[spec, 1]
    bottom = block.positions[block.types == PLATE_BOTTOM]
    top = block.positions[block.types == PLATE_TOP]
    assert np.allclose(bottom[:, 1], ys.min() - 1 * MM) and np.allclose(top[:, 1], ys.max() + 1 * MM)
    # each plate disk over the specimen sits straight above/below a specimen disk
    top_row = block.positions[spec & np.isclose(block.positions[:, 1], ys.max())]
    over = top[(top[:, 0] > 0) & (top[:, 0] < 6 * MM)]
    assert np.allclose(np.sort(over[:, 0]), np.sort(top_row[:, 0]))
    assert block.meta["plate_margin_m"] == pytest.approx(0.6 * MM)
    xlo, xhi, ylo, yhi = block.box
    assert xlo < block.positions[:, 0].min() - 0.5 * MM and yhi > top[:, 1].max() + 0.5 * MM


def test_image_rows_map_to_model_y():
    labels = np.ones((20, 10), np.uint8)
    labels[:4] = 2  # top rows of the image
    asm = assemble(labels, 1 * MM, radius=0.5 * MM, plates=False)
    ya = asm.positions[asm.types == AGGREGATE, 1]
    assert ya.min() > 16 * MM - 1e-9  # the image's top is the model's top


def test_outside_pixels_and_islands_are_dropped():
    labels = np.ones((20, 12), np.uint8)
    labels[:, 8] = 0  # a column of outside pixels cuts off x > 9 mm
    labels[5:10, 2:5] = 2
    asm = assemble(labels, 1 * MM, radius=0.5 * MM, plates=False)
    assert asm.meta["dropped_outside"] > 0
    assert asm.meta["dropped_islands"] > 0
    assert asm.positions[:, 0].max() < 8 * MM
    strict = assemble(labels, 1 * MM, radius=0.5 * MM, plates=False, keep_largest_cluster=False)
    assert strict.n_atoms == asm.n_atoms + asm.meta["dropped_islands"]


def test_window_selects_region():
    labels = np.ones((40, 40), np.uint8)
    labels[:, 20:] = 2  # right half aggregate
    left = assemble(labels, 0.5 * MM, radius=0.25 * MM, window=(2 * MM, 2 * MM, 6 * MM, 12 * MM),
                    require_two_phases=False)
    assert left.counts()["atoms_aggregate"] == 0
    assert left.meta["width_m"] == pytest.approx(6 * MM)
    mid = assemble(labels, 0.5 * MM, radius=0.25 * MM, window=(7 * MM, 0, 6 * MM, 10 * MM))
    xa = mid.positions[mid.types == AGGREGATE, 0]
    assert xa.min() >= 3 * MM - 1e-12  # image x = 10 mm is model x = 3 mm


def test_disk_specimen_with_idt_strips():
    labels = np.ones((200, 200), np.uint8)
    labels[80:120, 80:120] = 2
    asm = assemble(labels, 0.2 * MM, radius=0.2 * MM, shape="disk")
    d = 40 * MM
    assert asm.meta["diameter_m"] == pytest.approx(d)
    assert asm.meta["strip_width_m"] == pytest.approx(IDT_STRIP_WIDTH * d / 0.150)
    spec = asm.types <= INTERFACE
    c = np.array([d / 2, d / 2])
    assert np.hypot(*(asm.positions[spec] - c).T).max() <= d / 2 - 0.2 * MM + 1e-12
    top = asm.positions[asm.types == PLATE_TOP]
    assert np.ptp(top[:, 0]) <= asm.meta["strip_width_m"]
    assert np.allclose(top[:, 1], asm.positions[spec, 1].max() + 0.4 * MM)
    # a top strip disk touches the top disk(s) of the specimen
    gap = np.min(np.linalg.norm(top[:, None, :] - asm.positions[spec][None], axis=2))
    assert gap == pytest.approx(0.4 * MM, rel=1e-9)


def test_errors():
    labels = np.ones((10, 10), np.uint8)
    labels[4:6, 4:6] = 2
    with pytest.raises(InputError, match="too large"):
        assemble(labels, 1 * MM, radius=2 * MM)
    with pytest.raises(InputError, match="outside the image"):
        assemble(labels, 1 * MM, radius=0.5 * MM, window=(5 * MM, 0, 8 * MM, 8 * MM))
    with pytest.raises(InputError, match="no aggregate"):
        assemble(np.ones((10, 10), np.uint8), 1 * MM, radius=0.5 * MM)
    with pytest.raises(InputError, match="no matrix"):
        assemble(np.full((10, 10), 2, np.uint8), 1 * MM, radius=0.5 * MM)
    with pytest.raises(InputError, match="labels"):
        assemble(np.full((10, 10), 4, np.uint8), 1 * MM, radius=0.5 * MM)
    with pytest.raises(InputError, match="shape"):
        assemble(labels, 1 * MM, radius=0.5 * MM, shape="square")
    with pytest.raises(InputError, match="max_disks"):
        assemble(labels, 1 * MM, radius=1e-6)
    with pytest.raises(InputError, match="no disk lies over"):
        assemble(np.zeros((10, 10), np.uint8), 1 * MM, radius=0.5 * MM)
    ok = assemble(np.ones((10, 10), np.uint8), 1 * MM, radius=0.5 * MM, require_two_phases=False)
    assert ok.counts()["atoms_matrix"] > 0


def test_single_phase_specimens():
    agg = single_phase_by_count()
    c = agg.counts()
    assert abs(c["atoms_aggregate"] - 5000) <= 50 and c["atoms_matrix"] == 0
    assert c["bonds_aggregate"] == c["bonds_total"] and c["bonds_total"] > 14_000
    assert agg.meta["height_m"] / agg.meta["width_m"] == pytest.approx(2.0, rel=0.03)
    assert agg.radii[0] == pytest.approx(0.25 * MM)
    w, h, n = rect_size_for_count(5000, 0.25 * MM, 2.0)
    assert n == c["atoms_aggregate"]
    mat = single_phase("matrix", 5 * MM, 10 * MM, 0.25 * MM, plates=False)
    assert set(np.unique(mat.types)) == {MATRIX} and set(np.unique(mat.bond_types)) == {BOND_MATRIX}
    idt = single_phase_disk("matrix", 30 * MM, 0.25 * MM)
    assert idt.meta["strip_width_m"] == pytest.approx(19 * MM * 30 / 150)
    with pytest.raises(InputError, match="kind"):
        single_phase("binder", 5 * MM, 10 * MM, 0.25 * MM)


def test_density_defaults_and_overrides(block):
    d = default_density()
    assert d[AGGREGATE] == 2700 and d[MATRIX] == 2250 and d[INTERFACE] == 2250
    assert d[PLATE_BOTTOM] == d[PLATE_TOP] == 2700
    assert dict(block.density) == d
    r = resolve_density({"aggregate": 2650, "matrix": 2300})
    assert r == {1: 2650, 2: 2300, 3: 2300, 4: 2650, 5: 2650}
    assert resolve_density({3: 2000, "plates": 7800})[3] == 2000
    with pytest.raises(InputError, match="density"):
        resolve_density({"binder": 1000})
    with pytest.raises(InputError, match="positive"):
        resolve_density({"matrix": -1})


def test_find_bonds_polydisperse():
    p = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 1.5], [10.0, 0.0]])
    r = np.array([1.0, 2.0, 0.5, 1.0])
    assert find_bonds(p, r).tolist() == [[0, 1], [0, 2]]


def test_synthetic_section_fraction():
    synth = pytest.importorskip("hmadem.image.synth")
    sec = synth.synthesize(synth.SynthParams(width_mm=12, height_mm=24, target_fraction=0.4,
                                             seed=2, px_per_mm=10))
    asm = assemble(sec.labels, sec.m_per_px, radius=0.127 * MM)
    assert asm.meta["aggregate_fraction"] == pytest.approx(sec.true_fraction, abs=0.02)


def test_options_object_equals_keywords(block):
    from hmadem.assembly.build import AssembleOptions

    labels = np.loadtxt(BLOCK_6X10, dtype=np.uint8)
    opts = AssembleOptions(radius=0.5 * MM, plates=False, thickness=0.02)
    a = assemble(labels, 1 * MM, opts)
    b = assemble(labels, 1 * MM, radius=0.5 * MM, plates=False, thickness=0.02)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.bonds, b.bonds)
    assert a.thickness == 0.02 and a.counts() == b.counts()
    # keyword overrides replace the options' fields; the options are left as they were
    c = assemble(labels, 1 * MM, opts, plates=True)
    assert c.counts()["atoms_plate_top"] > 0 and opts.plates is False
    d = opts.to_dict()
    assert d["radius_m"] == 0.5 * MM and d["window_m"] is None and d["plates"] is False
    with pytest.raises(InputError, match="unknown option.*colour"):
        assemble(labels, 1 * MM, opts, colour="red")
    with pytest.raises(InputError, match="must be an AssembleOptions"):
        assemble(labels, 1 * MM, {"radius": 0.5 * MM})
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.radius = 1.0


def test_columns_lattice_specimens_with_their_plates():
    """orientation="columns": the same phase map on the lattice turned by 90 degrees;
    the plates cap every column (each plate disk straight over or under a specimen
    disk, the plate disks touching), the meta says which lattice it is."""
    labels = np.ones((100, 60), np.uint8)
    labels[30:70, 20:40] = 2
    asm = assemble(labels, 0.1 * MM, radius=0.25 * MM, orientation="columns")
    assert asm.meta["lattice_orientation"] == "columns"
    assert asm.meta["lattice"] == "hexagonal, columns along y"
    spec = asm.positions[asm.types <= INTERFACE]
    xs = np.unique(np.round(spec[:, 0], 12))
    np.testing.assert_allclose(np.diff(xs), np.sqrt(3) * 0.25 * MM, atol=1e-11)
    for plate in (PLATE_TOP, PLATE_BOTTOM):
        sel = asm.types == plate
        p, rp = asm.positions[sel], asm.radii[sel]
        assert p[:, 0].min() < 0 and p[:, 0].max() > 6 * MM  # the plate margin
        gap = np.min(np.linalg.norm(p[:, None, :] - spec[None], axis=2), axis=1) - rp - 0.25 * MM
        over = (p[:, 0] > xs[0] - 1e-9) & (p[:, 0] < xs[-1] + 1e-9)
        np.testing.assert_allclose(gap[over], 0, atol=1e-12)  # one over every column
    np.testing.assert_array_equal(np.bincount(asm.types)[1:4] > 0, [True, True, True])
    one = single_phase("matrix", 6 * MM, 10 * MM, 0.5 * MM, orientation="columns")
    assert one.meta["lattice_orientation"] == "columns"
    disk = single_phase_disk("matrix", 20 * MM, 0.5 * MM, orientation="columns")
    top = disk.positions[disk.types == PLATE_TOP]
    gap = np.min(np.linalg.norm(top[:, None, :] - disk.positions[disk.types <= INTERFACE][None], axis=2))
    assert gap == pytest.approx(1.0 * MM, rel=1e-9)
    assert single_phase("matrix", 6 * MM, 10 * MM, 0.5 * MM).meta["lattice_orientation"] == "rows"
    with pytest.raises(InputError, match="lattice must be"):
        single_phase("matrix", 6 * MM, 10 * MM, 0.5 * MM, orientation="hex")


def test_square_lattice_specimens_with_their_plates():
    """orientation="square": the pixel grid, four bonds per interior disk, a flat plate
    disk straight over (under) every column, an IDT disk with strips; the meta says so."""
    labels = np.ones((100, 60), np.uint8)
    labels[30:70, 20:40] = 2
    r = 0.25 * MM
    asm = assemble(labels, 0.1 * MM, radius=r, orientation="square")
    assert asm.meta["lattice_orientation"] == "square"
    assert asm.meta["lattice"] == "square, rows along x"
    spec = asm.positions[asm.types <= INTERFACE]
    assert len(spec) == 12 * 20
    deg = np.bincount(asm.bonds.ravel(), minlength=len(asm.positions))
    assert deg[asm.types <= INTERFACE].max() == 4
    np.testing.assert_array_equal(np.bincount(asm.bond_types)[1:4] > 0, [True, True, True])
    for plate, sign in ((PLATE_TOP, 1), (PLATE_BOTTOM, -1)):
        p = asm.positions[asm.types == plate]
        end = spec[:, 1].max() if sign > 0 else spec[:, 1].min()
        np.testing.assert_allclose(p[:, 1], end + sign * 2 * r, atol=1e-12)
        over = p[(p[:, 0] > 0) & (p[:, 0] < 6 * MM)]
        np.testing.assert_allclose(np.sort(over[:, 0]), np.unique(np.round(spec[:, 0], 12)), atol=1e-11)
    disk = single_phase_disk("matrix", 20 * MM, 0.5 * MM, orientation="square")
    assert disk.meta["lattice_orientation"] == "square" and (disk.types == PLATE_TOP).any()

