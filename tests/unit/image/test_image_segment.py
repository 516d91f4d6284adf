"""hmadem.image.segment: exact fractions, truth recovery, robustness, errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hmadem.errors import ImageError
from hmadem.image.io import read_section
from hmadem.image.measure import measure
from hmadem.image.segment import (
    AGGREGATE,
    MATRIX,
    OUTSIDE,
    PhaseMap,
    SegmentParams,
    detect_specimen,
    phase_map_from_mask,
    segment,
    split_touching,
)
from hmadem.image.synth import make_scan_like
from hmadem.units import MM

TINY_MPP = 0.25 * MM
from datafiles import TINY_SECTION_FRACTION as TINY_FRACTION


# ---------------------------------------------------------------------- exact cases
@pytest.mark.parametrize("threshold", ["auto", "otsu", 0.5])
def test_tiny_hand_made_image_exact(tiny_path, threshold):
    img = read_section(tiny_path)
    pm = segment(img, TINY_MPP, SegmentParams(median_px=0, threshold=threshold))
    assert pm.aggregate_fraction == pytest.approx(TINY_FRACTION, abs=1e-12)
    # the 2 x 2 dark grain in stone A is filled; the 2 x 2 light speck is matrix
    assert pm.labels[9, 12] == AGGREGATE and pm.labels[20, 50] == MATRIX
    assert (pm.labels > 0).all()  # no background in this image
    m = measure(pm)
    assert m.n_aggregates == 3
    assert sorted(m.aggregates["area_mm2"]) == pytest.approx([6.0, 6.25, 12.0])


def test_tiny_default_params_close(tiny_path):
    # the default 3 px median takes one pixel off each square corner: 12 of 388 px
    pm = segment(read_section(tiny_path), TINY_MPP)
    assert pm.aggregate_fraction == pytest.approx((388 - 12) / 3072, abs=1e-12)


def test_clean_synthetic_section_within_0_01(rect_section):
    s = rect_section
    pm = segment(s.image, s.m_per_px)
    m = measure(pm)
    assert abs(m.aggregate_fraction - s.true_fraction) < 0.01
    assert np.mean(pm.labels == s.labels) > 0.995
    assert m.n_aggregates == s.n_stones


def test_scan_like_default_params_within_0_03(disk_section, disk_scan):
    s = disk_section
    pm = segment(disk_scan, s.m_per_px)  # DEFAULT parameters
    err = pm.aggregate_fraction - s.true_fraction
    assert abs(err) < 0.03, f"fraction {pm.aggregate_fraction:.4f} vs truth {s.true_fraction:.4f}"
    # the dark background around the circular edge is excluded from both phases
    assert np.mean((pm.labels > 0) == (s.labels > 0)) > 0.997
    assert np.mean(pm.labels == s.labels) > 0.97
    assert pm.labels[0, 0] == OUTSIDE


def test_scan_like_rectangle_light_background_and_strong_vignetting(rect_section):
    s = rect_section
    scan = make_scan_like(s, seed=8, vignetting=0.45, noise_grey=10, jpeg_quality=60)
    pm = segment(scan, s.m_per_px)
    assert (pm.labels > 0).all()  # a window inside the section has no background
    assert abs(pm.aggregate_fraction - s.true_fraction) < 0.03


def test_light_background_disk(disk_section):
    s = disk_section
    scan = make_scan_like(s, seed=4, background="light")
    spec = detect_specimen(scan, s.m_per_px)
    assert np.mean(spec == (s.labels > 0)) > 0.997
    assert abs(segment(scan, s.m_per_px).aggregate_fraction - s.true_fraction) < 0.03


def test_polarity_darker_and_auto(rect_section):
    s = rect_section
    inverted = 255 - s.image
    for pol in ("darker", "auto"):
        pm = segment(inverted, s.m_per_px, SegmentParams(polarity=pol))
        assert pm.polarity == "darker"
        assert abs(pm.aggregate_fraction - s.true_fraction) < 0.01
    assert segment(s.image, s.m_per_px, SegmentParams(polarity="auto")).polarity == "lighter"


@pytest.mark.parametrize("channel", ["gray", "L", "V", "R", "G", "B"])
def test_channels(disk_section, disk_scan, channel):
    pm = segment(disk_scan, disk_section.m_per_px, SegmentParams(channel=channel))
    assert abs(pm.aggregate_fraction - disk_section.true_fraction) < 0.04


def test_16_bit_and_float_inputs_agree(rect_section):
    s = rect_section
    scan = make_scan_like(s, seed=2)
    ref = segment(scan, s.m_per_px).labels
    np.testing.assert_array_equal(segment(scan.astype(np.uint16) * 257, s.m_per_px).labels, ref)
    np.testing.assert_array_equal(segment(scan.astype(np.float32) / 255, s.m_per_px).labels, ref)


def test_inputs_not_mutated_and_labels_read_only(disk_section, disk_scan):
    before = disk_scan.copy()
    pm = segment(disk_scan, disk_section.m_per_px)
    np.testing.assert_array_equal(disk_scan, before)
    with pytest.raises(ValueError):
        pm.labels[0, 0] = 2
    assert pm.to_dict()["mm_per_px"] == pytest.approx(0.1)
    assert pm.params == SegmentParams()


def test_min_aggregate_size_removes_specks():
    img = np.full((100, 100), 40, np.uint8)
    img[10:40, 10:40] = 220  # 3 x 3 mm stone at 0.1 mm/px
    for k in range(5):  # 1 x 1 mm specks of fines: matrix by default
        img[60:70, 5 + 18 * k:15 + 18 * k] = 220
    pm = segment(img, 0.1 * MM, SegmentParams(median_px=0))
    assert np.count_nonzero(pm.labels == AGGREGATE) == 900
    pm = segment(img, 0.1 * MM, SegmentParams(median_px=0, min_aggregate_size_mm=0.5))
    assert np.count_nonzero(pm.labels == AGGREGATE) == 900 + 5 * 100


def test_split_touching():
    m = np.zeros((100, 200), np.uint8)
    cv2.circle(m, (50, 50), 25, 1, -1)
    cv2.circle(m, (95, 50), 25, 1, -1)  # overlaps the first: a narrow neck
    cv2.ellipse(m, (160, 50), (35, 10), 0, 0, 360, 1, -1)  # elongated: must stay whole
    out = split_touching(m.astype(bool), min_radius_px=3)
    n, _ = cv2.connectedComponents(out.astype(np.uint8), connectivity=4)
    assert n - 1 == 3
    assert 0 < m.sum() - out.sum() < 30  # a one-pixel line across the neck
    img = np.where(m > 0, 220, 40).astype(np.uint8)
    pm = segment(img, 0.1 * MM, SegmentParams(median_px=0, split_touching=True))
    assert measure(pm).n_aggregates == 3


# ---------------------------------------------------------------------- masks
def test_phase_map_from_masks():
    binary = np.zeros((20, 30), np.uint8)
    binary[5:10, 5:15] = 1
    for mask in (binary, binary * 255, binary.astype(bool), np.dstack([binary * 255] * 3)):
        pm = phase_map_from_mask(mask, 0.1 * MM)
        assert pm.aggregate_fraction == pytest.approx(50 / 600)
        assert pm.source == "mask"
    labels = np.ones((20, 30), np.uint8)
    labels[:, :10] = 0
    labels[5:10, 12:17] = 2
    assert phase_map_from_mask(labels, MM).aggregate_fraction == pytest.approx(25 / 400)
    black_stones = np.where(binary > 0, 0, 255).astype(np.uint8)
    pm = phase_map_from_mask(black_stones, MM, aggregate_value=0)
    assert pm.aggregate_fraction == pytest.approx(50 / 600)
    inst = np.zeros((20, 30), np.uint16)
    inst[1:4, 1:4], inst[10:15, 10:20] = 7, 9
    with pytest.raises(ImageError, match="cannot tell which pixels are aggregate.*aggregate_value"):
        phase_map_from_mask(inst, MM)


def test_phase_map_from_mask_without_a_phase():
    with pytest.raises(ImageError, match="no aggregate"):
        phase_map_from_mask(np.zeros((10, 10), np.uint8), MM)
    with pytest.raises(ImageError, match="no matrix"):
        phase_map_from_mask(np.ones((10, 10), bool), MM)


# ---------------------------------------------------------------------- errors
def test_uniform_image():
    with pytest.raises(ImageError, match="uniform"):
        segment(np.full((50, 50), 128, np.uint8), 0.1 * MM)


def test_no_aggregate_names_threshold_and_fraction():
    img = np.full((80, 80), 40, np.uint8)
    img[::10, ::10] = 200  # single-pixel specks only: all finer than 2 mm
    with pytest.raises(ImageError, match=r"no aggregate found: threshold 0\.\d+ .*fraction 0\.000"):
        segment(img, 0.1 * MM, SegmentParams(median_px=0))


def test_no_matrix():
    img = np.full((80, 80), 200, np.uint8)
    img[35:45, 35:45] = 40  # a 1 x 1 mm dark pit inside one big stone: a hole, filled
    with pytest.raises(ImageError, match=r"no matrix found: .*fraction 1\.000"):
        segment(img, 0.1 * MM, SegmentParams(median_px=0))


@pytest.mark.parametrize("bad", [dict(channel="H"), dict(median_px=4), dict(threshold=1.5),
                                 dict(threshold="triangle"), dict(polarity="up"), dict(open_mm=-1),
                                 dict(specimen_mask="square"), dict(split_neck_ratio=0)])
def test_bad_params(bad):
    name = next(iter(bad))
    with pytest.raises(ImageError, match=f"SegmentParams\\(\\): {name} must be"):
        SegmentParams(**bad)


def test_bad_inputs():
    with pytest.raises(ImageError, match="numpy array"):
        segment([[1, 2], [3, 4]], MM)
    with pytest.raises(ImageError, match="too small"):
        segment(np.zeros((4, 4), np.uint8), MM)
    with pytest.raises(ImageError, match="m_per_px"):
        segment(np.zeros((20, 20), np.uint8), 0)
    with pytest.raises(ImageError, match="implausible"):
        segment(np.zeros((20, 20), np.uint8), 0.5)  # mm given as m
    with pytest.raises(ImageError, match="needs a colour image"):
        segment(np.tile(np.arange(20, dtype=np.uint8), (20, 1)) * 10, MM, SegmentParams(channel="S"))
    with pytest.raises(ImageError, match="labels must be 0, 1, 2 or 3"):
        PhaseMap(np.full((5, 5), 4, np.uint8), MM)


def test_explicit_specimen_mask_and_forced_modes(disk_section, disk_scan):
    s = disk_section
    truth_spec = s.labels > 0
    pm = segment(disk_scan, s.m_per_px, specimen_mask=truth_spec)
    np.testing.assert_array_equal(pm.labels > 0, truth_spec)
    assert abs(pm.aggregate_fraction - s.true_fraction) < 0.03
    circle = detect_specimen(disk_scan, s.m_per_px, mode="circle")
    assert np.mean(circle == truth_spec) > 0.997
    assert detect_specimen(disk_scan, s.m_per_px, mode="none").all()
    with pytest.raises(ImageError, match="specimen_mask has shape"):
        segment(disk_scan, s.m_per_px, specimen_mask=truth_spec[:-1])
