"""hmadem.image.synth: packing, truth, reproducibility, speed, errors."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from hmadem.errors import InputError
from hmadem.image.gradation import Gradation
from hmadem.image.synth import SynthParams, make_scan_like, synthesize
from hmadem.units import MM


def _components(labels):
    return cv2.connectedComponentsWithStats((labels == 2).astype(np.uint8), connectivity=4)


def test_rectangle_truth(rect_section):
    s = rect_section
    assert s.labels.shape == (500, 250) and s.image.shape == (500, 250)
    assert s.mm_per_px == pytest.approx(0.1)
    assert (s.labels > 0).all()  # a window: all specimen
    assert s.true_fraction == pytest.approx(np.mean(s.labels == 2))
    assert abs(s.true_fraction - 0.5) < 0.005
    # grey rendering: light stones, dark matrix
    assert set(np.unique(s.image[s.labels == 2])) == {200}
    assert set(np.unique(s.image[s.labels == 1])) == {60}


def test_stones_are_separate_and_coarse(rect_section):
    s = rect_section
    n, _, stats, _ = _components(s.labels)
    assert n - 1 == s.n_stones == len(s.sizes_m)
    min_area_px = np.pi * (2.0 * 10 / 2) ** 2  # a 2 mm disk at 10 px/mm
    assert stats[1:, cv2.CC_STAT_AREA].min() >= min_area_px
    assert (s.sizes_m >= 2.0 * MM).all() and (s.sizes_m <= 19.0 * MM).all()
    for poly in s.polygons:
        assert poly.shape[1] == 2 and len(poly) >= 3


def test_disk_truth(disk_section):
    s = disk_section
    h, w = s.labels.shape
    assert h == w == 600 + 2 * 18  # 60 mm + 3 % margins at 10 px/mm
    spec = s.labels > 0
    assert spec.sum() == pytest.approx(np.pi * 300 ** 2, rel=0.002)
    assert s.labels[0, 0] == 0 and s.image[0, 0] == 0
    assert abs(s.true_fraction - 0.5) < 0.005
    assert s.true_fraction == pytest.approx((s.labels == 2).sum() / spec.sum())


def test_same_seed_same_arrays_other_seed_differs():
    p = SynthParams(width_mm=20, height_mm=30, seed=42, noise_grey=5)
    a, b = synthesize(p), synthesize(p)
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.image, b.image)
    assert a.true_fraction == b.true_fraction
    c = synthesize(SynthParams(width_mm=20, height_mm=30, seed=43, noise_grey=5))
    assert not np.array_equal(a.labels, c.labels)
    scan1, scan2 = make_scan_like(a, seed=1), make_scan_like(a, seed=1)
    np.testing.assert_array_equal(scan1, scan2)
    assert not np.array_equal(scan1, make_scan_like(a, seed=2))


def test_scan_like_rendering(disk_section, disk_scan):
    assert disk_scan.shape == disk_section.labels.shape + (3,) and disk_scan.dtype == np.uint8
    grey = disk_scan.mean(axis=2)
    lab = disk_section.labels
    assert grey[lab == 0].mean() < grey[lab == 1].mean() < grey[lab == 2].mean()
    assert grey[lab == 1].std() > 5  # speckled, noisy matrix, not a flat colour


def test_paper_window_is_fast():
    t0 = time.perf_counter()
    s = synthesize(SynthParams(width_mm=25, height_mm=50, px_per_mm=10, seed=1))
    assert time.perf_counter() - t0 < 1.0
    assert abs(s.true_fraction - 0.5) < 0.005


def test_user_gradation_and_gap():
    g = Gradation((9.5 * MM, 4.75 * MM, 2.0 * MM), (100, 40, 0), name="narrow")
    s = synthesize(SynthParams(width_mm=30, height_mm=30, gradation=g, gap_mm=0.5, seed=3,
                               target_fraction=0.4))
    assert (s.sizes_m <= 9.5 * MM).all()
    # a gap of 0.5 mm = 5 px: pixel centres of different stones are >= 6 px apart
    n, lab, _, _ = _components(s.labels)
    closest = np.inf
    for i in range(1, n):
        dist = cv2.distanceTransform((lab != i).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        closest = min(closest, float(dist[(lab > 0) & (lab != i)].min()))
    assert 6.0 <= closest < 8.0


def test_unreachable_fraction():
    with pytest.raises(InputError, match=r"target_fraction 0\.8 is not reachable"):
        SynthParams(target_fraction=0.8)


def test_cannot_pack_names_fraction_reached():
    with pytest.raises(InputError, match=r"could not pack .* 0\.600: reached 0\.\d{3}"):
        synthesize(SynthParams(width_mm=25, height_mm=25, target_fraction=0.6, gap_mm=2.0))


@pytest.mark.parametrize("bad,match", [
    (dict(diameter_mm=100, width_mm=20), "either diameter_mm"),
    (dict(target_fraction=0), "target_fraction"),
    (dict(min_size_mm=25), "not below the top sieve"),
    (dict(aspect=(2, 1)), "aspect"),
    (dict(vertices=(2, 5)), "vertices"),
    (dict(px_per_mm=0), "px_per_mm"),
    (dict(width_mm=1, px_per_mm=5), "only 5 x"),
])
def test_bad_params(bad, match):
    with pytest.raises(InputError, match=match):
        SynthParams(**bad)


def test_to_dict_is_plain(rect_section):
    import json

    d = rect_section.to_dict(polygons=True)
    json.dumps(d)
    assert d["true_aggregate_fraction"] == rect_section.true_fraction
    assert d["mm_per_px"] == pytest.approx(0.1)
    assert len(d["stones"]) == rect_section.n_stones
    assert d["params"]["gradation"]["sieve_mm"][0] == 19.0
