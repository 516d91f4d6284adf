"""hmadem.image.measure: fractions, shape descriptors, size distribution."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from hmadem.image.gradation import TABLE1_HMA
from hmadem.image.measure import AGGREGATE_COLUMNS, measure
from hmadem.image.segment import phase_map_from_mask
from hmadem.units import MM


@pytest.fixture(scope="module")
def shapes():
    """A disk, a square, an elongated ellipse and a triangle at 0.1 mm/px, plus a
    square cut by the image's right edge."""
    m = np.zeros((200, 300), np.uint8)
    cv2.circle(m, (50, 50), 20, 1, -1)
    m[100:130, 100:130] = 1
    cv2.ellipse(m, (220, 60), (40, 10), 30, 0, 360, 1, -1)
    cv2.fillPoly(m, [np.array([[150, 150], [250, 190], [160, 195]])], 1)
    m[20:40, 285:300] = 1
    return m


def test_fraction_areas_and_count(shapes):
    pm = phase_map_from_mask(shapes, 0.1 * MM)
    r = measure(pm)
    assert r.n_aggregates == 5
    assert r.aggregate_fraction == pytest.approx(shapes.sum() / shapes.size)
    assert r.specimen_area_m2 == pytest.approx(300 * 200 * (0.1 * MM) ** 2)
    assert r.aggregates["area_mm2"].sum() == pytest.approx(shapes.sum() * 0.01)
    assert list(r.aggregates.columns) == list(AGGREGATE_COLUMNS)


def test_shape_descriptors(shapes):
    t = measure(phase_map_from_mask(shapes, 0.1 * MM)).aggregates
    by_area = {round(a, 2): row for a, row in zip(t["area_mm2"], t.itertuples())}
    square = by_area[9.0]
    assert square.equivalent_diameter_mm == pytest.approx(2 * math.sqrt(9 / math.pi))
    assert square.aspect_ratio == pytest.approx(1.0)
    assert square.length_mm == pytest.approx(3.0) and square.width_mm == pytest.approx(3.0)
    assert square.solidity == pytest.approx(1.0)
    assert square.centroid_x_mm == pytest.approx(11.5) and square.centroid_y_mm == pytest.approx(11.5)
    assert square.angularity_index == pytest.approx(4 / math.pi, rel=0.05)  # (4s / 2 pi r)^2
    disk = t.iloc[(t["centroid_x_mm"] - 5.05).abs().argmin()]
    assert disk["aspect_ratio"] == pytest.approx(1.0, abs=0.03)
    assert disk["solidity"] == pytest.approx(1.0, abs=0.005)
    assert disk["angularity_index"] == pytest.approx(1.0, abs=0.05)
    assert disk["perimeter_mm"] == pytest.approx(2 * math.pi * 2.0, rel=0.03)
    ell = t.iloc[(t["centroid_x_mm"] - 22.05).abs().argmin()]
    assert ell["aspect_ratio"] == pytest.approx(4.0, rel=0.1)
    assert ell["major_axis_mm"] == pytest.approx(8.0, rel=0.03)
    assert ell["orientation_deg"] == pytest.approx(-30, abs=1)  # OpenCV's 30 deg is clockwise
    tri = t.iloc[(t["centroid_y_mm"] - 17.9).abs().argmin()]
    assert tri["angularity_index"] > 1.4 > ell["angularity_index"]
    assert t["cut_by_edge"].sum() == 1
    assert bool(t.iloc[(t["centroid_x_mm"] - 29.25).abs().argmin()]["cut_by_edge"])


def test_size_distribution_on_table1_sieves(shapes):
    r = measure(phase_map_from_mask(shapes, 0.1 * MM), gradation=TABLE1_HMA)
    sd = r.size_distribution
    assert list(sd["sieve_mm"]) == pytest.approx([19, 12.5, 9.5, 4.75, 2.0, 0.425, 0.18, 0.075])
    d = r.aggregates["equivalent_diameter_mm"].to_numpy()
    a = r.aggregates["area_mm2"].to_numpy()
    expected_475 = 100 * a[d < 4.75].sum() / a.sum()
    assert sd.loc[sd["sieve_mm"] == 4.75, "percent_passing"].item() == pytest.approx(expected_475)
    assert sd["n_retained"].sum() == r.n_aggregates
    assert sd["area_retained_mm2"].sum() == pytest.approx(a.sum())
    # Table 1 renormalised to the stones coarser than 2 mm
    assert sd.loc[sd["sieve_mm"] == 4.75, "gradation_percent_passing"].item() == pytest.approx(21 / 59 * 100)


def test_synthetic_gradation_is_recovered(disk_section):
    r = measure(disk_section.phase_map(), gradation=TABLE1_HMA)
    sd = r.size_distribution.set_index("sieve_mm")
    assert r.aggregate_fraction == pytest.approx(disk_section.true_fraction)
    assert r.n_aggregates == disk_section.n_stones
    # a 60 mm slice holds few coarse stones: agreement within ~15 % passing
    for sieve in (9.5, 4.75):
        assert abs(sd.loc[sieve, "percent_passing"] - sd.loc[sieve, "gradation_percent_passing"]) < 15
    assert sd.loc[2.0, "percent_passing"] == 0.0  # nothing finer than the coarse limit


def test_to_dict_keys_carry_units(shapes):
    d = measure(phase_map_from_mask(shapes, 0.1 * MM)).to_dict()
    for key in ("aggregate_fraction", "n_aggregates", "specimen_area_mm2", "aggregate_area_mm2",
                "matrix_area_mm2", "mm_per_px", "mean_equivalent_diameter_mm", "size_distribution"):
        assert key in d
    assert d["mm_per_px"] == pytest.approx(0.1)
    assert d["specimen_area_mm2"] == pytest.approx(600.0)
    assert d["size_distribution"][0]["sieve_mm"] == 19.0


def test_outside_is_not_specimen():
    labels = np.zeros((50, 50), np.uint8)
    labels[10:40, 10:40] = 1
    labels[15:35, 15:35] = 2
    r = measure(phase_map_from_mask(labels, MM))
    assert r.aggregate_fraction == pytest.approx(400 / 900)
    assert r.aggregates["cut_by_edge"].sum() == 0
