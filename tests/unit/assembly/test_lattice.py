import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from hmadem.assembly.lattice import (SQRT3, estimate_count, fill_disk, fill_rect, hex_disk,
                                     hex_lattice_moduli, hex_rect, hex_row, square_disk,
                                     square_lattice_moduli, square_rect)
from hmadem.errors import InputError

R = 0.127e-3


def _neighbours(p, r):
    tree = cKDTree(p)
    pairs = tree.query_pairs(2 * r * (1 + 1e-9), output_type="ndarray")
    deg = np.bincount(pairs.ravel(), minlength=len(p))
    return pairs, deg


def test_rect_6x10_by_hand():
    p = hex_rect(6e-3, 10e-3, 0.5e-3)
    # 6 even rows of 6 disks and 5 odd rows of 5 (shifted by R)
    assert len(p) == 61
    ys = np.unique(np.round(p[:, 1], 12))
    assert len(ys) == 11
    np.testing.assert_allclose(np.diff(ys), SQRT3 * 0.5e-3, rtol=1e-9)
    row0 = np.sort(p[np.isclose(p[:, 1], ys[0]), 0])
    np.testing.assert_allclose(row0, [0.5e-3, 1.5e-3, 2.5e-3, 3.5e-3, 4.5e-3, 5.5e-3], atol=1e-15)
    row1 = np.sort(p[np.isclose(p[:, 1], ys[1]), 0])
    np.testing.assert_allclose(row1, [1e-3, 2e-3, 3e-3, 4e-3, 5e-3], atol=1e-15)
    # the vertical slack is split evenly: lattice centred in the rectangle
    assert math.isclose(ys[0] - 0.5e-3, 10e-3 - 0.5e-3 - ys[-1], abs_tol=1e-15)
    pairs, deg = _neighbours(p, 0.5e-3)
    assert len(pairs) == 150  # 50 along rows + 10 row pairs x 10 diagonals
    assert deg.max() == 6


def test_rect_disks_inside_touching_and_interior_six():
    w, h = 25e-3, 50e-3
    p = hex_rect(w, h, R)
    assert 21_000 < len(p) < 23_000  # the paper's "up to 20,000 disks" window
    assert p[:, 0].min() >= R - 1e-15 and p[:, 0].max() <= w - R + 1e-15
    assert p[:, 1].min() >= R - 1e-15 and p[:, 1].max() <= h - R + 1e-15
    d, _ = cKDTree(p).query(p, k=2)
    np.testing.assert_allclose(d[:, 1], 2 * R, rtol=1e-9)
    _, deg = _neighbours(p, R)
    interior = ((p[:, 0] > 3 * R) & (p[:, 0] < w - 3 * R) & (p[:, 1] > 3 * R) & (p[:, 1] < h - 3 * R))
    assert np.all(deg[interior] == 6)
    assert abs(len(p) - estimate_count(w * h, R)) / len(p) < 0.03


def test_disk_symmetric_with_centre_disk():
    d = 20e-3
    p = hex_disk(d, R, centre=(0.01, 0.01))
    assert np.any(np.all(np.isclose(p, [0.01, 0.01], rtol=0, atol=1e-15), axis=1))
    rho = np.hypot(p[:, 0] - 0.01, p[:, 1] - 0.01)
    assert rho.max() <= d / 2 - R + 1e-12
    # mirror images about both axes are lattice sites too
    key = {tuple(np.round((q - 0.01) / R, 6)) for q in p}
    assert all((-a, b) in key and (a, -b) in key for a, b in key)
    _, deg = _neighbours(p, R)
    assert np.all(deg[rho < d / 2 - 3 * R] == 6)


def test_paper_size_disk_count():
    p = hex_disk(150e-3, R)
    assert abs(len(p) - estimate_count(math.pi * 0.075 ** 2, R)) / len(p) < 0.01
    assert 300_000 < len(p) < 330_000


def test_row_alignment():
    row = hex_row(-1e-3, 5e-3, 2.0, 0.5e-3, x_ref=0.5e-3)
    np.testing.assert_allclose(row[:, 0], np.arange(-0.5e-3, 5.01e-3, 1e-3))
    assert np.all(row[:, 1] == 2.0)


def test_errors():
    with pytest.raises(InputError, match="does not fit"):
        hex_rect(1e-3, 1e-3, 1e-3)
    with pytest.raises(InputError, match="radius"):
        hex_rect(1e-3, 1e-3, -1.0)
    with pytest.raises(InputError, match="does not fit"):
        hex_disk(1e-3, 1e-3)


def test_lattice_moduli_limits():
    kn = 3.0e8
    central = hex_lattice_moduli(kn, 0.0, 1.0)
    assert math.isclose(central["youngs_modulus_pa"], 2 * kn / SQRT3)
    assert math.isclose(central["poisson_ratio"], 1 / 3)
    equal = hex_lattice_moduli(kn, kn, 2.0)
    assert math.isclose(equal["poisson_ratio"], 0.0, abs_tol=1e-15)
    assert math.isclose(equal["youngs_modulus_pa"], SQRT3 * kn / 2.0)
    # E = 4 mu (lambda + mu) / (lambda + 2 mu) and nu = lambda / (lambda + 2 mu) (2D)
    m = hex_lattice_moduli(kn, 0.4 * kn, 1.0)
    lam, mu = m["lame_lambda_pa"], m["shear_modulus_pa"]
    assert math.isclose(m["youngs_modulus_pa"], 4 * mu * (lam + mu) / (lam + 2 * mu))
    assert math.isclose(m["poisson_ratio"], lam / (lam + 2 * mu))


# ----------------------------------------------------------------------------- "columns"
def test_columns_is_the_rows_lattice_turned_by_90_degrees():
    """The "columns" lattice of W x H is the "rows" lattice of H x W with x and y
    swapped: same disks, columns sqrt3 R apart along x, bonds at 90 and +-30 degrees."""
    r = 0.5e-3
    rows = hex_rect(10e-3, 6e-3, r)
    cols = hex_rect(6e-3, 10e-3, r, orientation="columns", origin=(1e-3, 2e-3))
    np.testing.assert_allclose(cols - [1e-3, 2e-3], rows[:, ::-1], atol=1e-15)
    assert cols[:, 0].min() >= 1e-3 + r - 1e-12 and cols[:, 0].max() <= 7e-3 - r + 1e-12
    assert cols[:, 1].min() >= 2e-3 + r - 1e-12 and cols[:, 1].max() <= 12e-3 - r + 1e-12
    xs = np.unique(np.round(cols[:, 0], 12))
    np.testing.assert_allclose(np.diff(xs), SQRT3 * r, rtol=1e-9)
    pairs, deg = _neighbours(cols, r)
    d = cols[pairs[:, 1]] - cols[pairs[:, 0]]
    angles = np.unique(np.round(np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 180, 6))
    np.testing.assert_allclose(angles, [30.0, 90.0, 150.0])
    assert deg.max() == 6
    # a disk turned about its centre disk
    dk = hex_disk(8e-3, r, centre=(4e-3, 4e-3), orientation="columns")
    np.testing.assert_allclose(np.sort(dk[:, 0]), np.sort(hex_disk(8e-3, r, centre=(4e-3, 4e-3))[:, 1]))


def test_column_caps_load_every_column_along_vertical_normals_only():
    from hmadem.assembly.lattice import CAP_SHORT_RADIUS, column_caps

    r = 0.5e-3
    full = hex_rect(6e-3, 10e-3, r, orientation="columns")
    for side, sign in (("top", 1), ("bottom", -1)):
        caps = column_caps(full, r, -1e-3, 7e-3, side=side)
        assert caps[:, 0].min() >= -1e-3 - 1e-12 and caps[:, 0].max() <= 7e-3 + 1e-12
        np.testing.assert_allclose(np.diff(caps[:, 0]), SQRT3 * r, rtol=1e-9)
        np.testing.assert_allclose(np.sort(np.unique(caps[:, 2])), [CAP_SHORT_RADIUS * r, r])
        # every lattice column's end disk touches the plate disk straight over (under)
        # it, and no other: vertical contact normals only
        gap = np.linalg.norm(caps[:, None, :2] - full[None], axis=2) - caps[:, 2:3] - r
        touch = np.argwhere(gap <= 1e-9 * r)
        cols = np.unique(np.round(full[:, 0], 9))
        assert len(touch) == len(cols)
        np.testing.assert_allclose(caps[touch[:, 0], 0], full[touch[:, 1], 0], atol=1e-15)
        assert np.sort(gap, axis=1)[:, 1].min() > 0.05 * r  # the next nearest is clear
        # and the plate disks do not overlap each other
        assert np.all(np.hypot(*np.diff(caps[:, :2], axis=0).T) > caps[1:, 2] + caps[:-1, 2])
    with pytest.raises(InputError, match="side"):
        column_caps(full, r, 0, 1e-3, side="left")


def test_orientation_must_be_a_known_lattice():
    with pytest.raises(InputError, match="lattice must be 'rows', 'columns' or 'square'"):
        hex_rect(6e-3, 10e-3, 0.5e-3, orientation="diagonal")
    with pytest.raises(InputError, match="lattice must be"):
        hex_disk(6e-3, 0.5e-3, orientation=None)


def test_square_lattice_is_the_papers_pixel_grid():
    """One disk per pixel: the paper's 25 x 50 mm at R = 0.127 mm (a 100 dpi pixel is
    2 R = 0.254 mm) holds 98 x 196 = 19,208 disks, "up to 20,000" (Sect. 4.3); every
    interior disk touches four neighbours, along x and y, and the lattice is centred."""
    p = square_rect(25e-3, 50e-3, R)
    assert len(p) == 98 * 196 == len(fill_rect(25e-3, 50e-3, R, orientation="square"))
    pairs, deg = _neighbours(p, R)
    assert deg.max() == 4 and np.count_nonzero(deg == 4) == 96 * 194
    d = p[pairs[:, 1]] - p[pairs[:, 0]]
    assert np.all(np.isclose(d[:, 0], 0, atol=1e-12) | np.isclose(d[:, 1], 0, atol=1e-12))
    assert p[:, 0].min() - R == pytest.approx(25e-3 - (p[:, 0].max() + R), abs=1e-12)
    assert p[:, 1].min() - R == pytest.approx(50e-3 - (p[:, 1].max() + R), abs=1e-12)
    q = square_rect(6e-3, 10e-3, 0.5e-3, origin=(1.0, 2.0))
    assert len(q) == 60 and q[:, 0].min() == pytest.approx(1.0005) and q[:, 1].max() == pytest.approx(2.0095)
    with pytest.raises(InputError, match="does not fit"):
        square_rect(0.5e-3, 10e-3, 0.5e-3)


def test_square_disk_is_symmetric_with_a_centre_disk():
    p = square_disk(10e-3, 0.5e-3, centre=(1.0, 1.0))
    np.testing.assert_allclose(np.sort(np.round(p - 1.0, 12), axis=0),
                               np.sort(np.round(1.0 - p, 12), axis=0), atol=1e-12)
    assert np.min(np.hypot(*(p - 1.0).T)) == 0.0
    assert np.max(np.hypot(*(p - 1.0).T)) <= 4.5e-3 + 1e-12
    assert len(p) == len(fill_disk(10e-3, 0.5e-3, centre=(1.0, 1.0), orientation="square"))
    _, deg = _neighbours(p, 0.5e-3)
    assert deg.max() == 4


def test_square_lattice_moduli_along_its_axes():
    m = square_lattice_moduli(391e6, 130e6, 1.0)
    assert m == {"youngs_modulus_pa": 391e6, "poisson_ratio": 0.0}
    assert square_lattice_moduli(391e6, 0.0, 0.5)["youngs_modulus_pa"] == 782e6
    with pytest.raises(InputError, match="kn must be > 0"):
        square_lattice_moduli(0.0, 1.0, 1.0)


def test_hex_functions_refuse_the_square_lattice():
    with pytest.raises(InputError, match="square_rect"):
        hex_rect(6e-3, 10e-3, 0.5e-3, orientation="square")
    with pytest.raises(InputError, match="square_rect"):
        hex_disk(6e-3, 0.5e-3, orientation="square")
