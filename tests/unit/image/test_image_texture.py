"""Texture features, geometric polarity, outlines, confidence, voids and the bounds
on scale, kernels and image size (issues 12 and 15 items 12-13)."""

from __future__ import annotations

import json
import time

import cv2
import numpy as np
import pytest

from hmadem.cli import main
from hmadem.errors import ImageError
from hmadem.image.io import Scale, image_header_size, read_section, write_png
from hmadem.image.segment import (AGGREGATE, LOW_CONFIDENCE, METHODS, VOID, SegmentParams,
                                  segment)
from hmadem.image.synth import synthetic_scan
from hmadem.image.texture import feature_scale_px, local_mean, speckle_statistics
from hmadem.units import MM


@pytest.fixture(scope="module")
def binary_scan():
    return synthetic_scan("binary_speckle", 5)


@pytest.fixture(scope="module")
def void_scan():
    return synthetic_scan("grey_voids", 3)


# ---------------------------------------------------------------- texture features
def test_speckle_statistics_tell_speckle_from_smooth_tone():
    rng = np.random.default_rng(0)
    white = (rng.random((200, 200)) < 0.5).astype(np.float32)  # i.i.d. pixels: all speckle
    st = speckle_statistics(white, np.ones(white.shape, bool))
    assert st.speckle_share > 0.9 and st.length_px < 1.0
    smooth = cv2.GaussianBlur(rng.standard_normal((200, 200)).astype(np.float32), (0, 0), 6)
    st2 = speckle_statistics(smooth, np.ones(smooth.shape, bool))
    assert st2.speckle_share < 0.1
    # the scale grows with the speckle and is bounded
    assert feature_scale_px(st, max_px=50) > feature_scale_px(st2, max_px=50)
    assert feature_scale_px(st, max_px=2.0) == 2.0


def test_local_mean_ignores_pixels_outside_the_mask():
    x = np.zeros((60, 60), np.float32)
    x[:, :30] = 1.0
    mask = np.zeros(x.shape, bool)
    mask[:, :30] = True
    m = local_mean(x, 5.0, mask)
    np.testing.assert_allclose(m[mask], 1.0, atol=1e-5)
    assert local_mean(x, 5.0)[:, 28].max() < 0.9  # without the mask the edge bleeds


def test_binary_scan_reads_as_texture_with_the_scale_reported(binary_scan):
    img, truth = binary_scan
    assert set(np.unique(img)) == {0, 255}
    pm = segment(img, truth.m_per_px)
    assert pm.method == "texture" and pm.polarity == "darker"
    assert pm.scale["speckle_share"] > 0.5
    assert 0.1 < pm.scale["feature_scale_mm"] < 0.5  # a few px at 16 px/mm
    assert abs(pm.aggregate_fraction - truth.true_fraction) < 0.03
    # tone alone cannot do it (the 0.97): forcing it is far off
    tone = segment(img, truth.m_per_px, SegmentParams(method="tone", polarity="darker"))
    assert abs(tone.aggregate_fraction - truth.true_fraction) > 0.1
    assert set(METHODS) >= {"tone", "texture"}


def test_outline_found_when_surround_has_the_stones_tone(binary_scan):
    img, truth = binary_scan
    pm = segment(img, truth.m_per_px)
    spec_true = truth.labels > 0
    assert np.count_nonzero(pm.specimen != spec_true) / spec_true.sum() < 0.01
    assert pm.labels[0, 0] == 0 and pm.labels[-1, -1] == 0


def test_texture_inputs_8_bit_16_bit_float_and_colour_agree(binary_scan):
    img, truth = binary_scan
    base = segment(img, truth.m_per_px).aggregate_fraction
    for variant in (img > 0, img.astype(np.uint16) * 257, img.astype(np.float64) / 255.0,
                    np.repeat(img[..., None], 3, axis=2)):
        assert segment(variant, truth.m_per_px).aggregate_fraction == pytest.approx(base, abs=2e-3)


# ---------------------------------------------------------------- polarity
def test_polarity_from_geometry_both_ways(rect_section):
    s = rect_section
    for img, expected in ((s.image, "lighter"), (255 - s.image, "darker")):
        pm = segment(img, s.m_per_px)
        ev = pm.polarity_evidence
        assert pm.polarity == expected and ev["aggregate_phase"] == expected
        assert ev["decided_by"] == "geometry" and ev["margin"] > 0.3
        matrix = "darker" if expected == "lighter" else "lighter"
        assert ev[matrix]["largest_piece_share"] > 0.9
        assert ev[expected]["solidity"] > ev[matrix]["solidity"]
        assert abs(pm.aggregate_fraction - s.true_fraction) < 0.01


def test_given_polarity_against_the_geometry_is_warned(rect_section):
    s = rect_section
    pm = segment(s.image, s.m_per_px, SegmentParams(polarity="darker"))
    assert pm.polarity == "darker" and pm.polarity_evidence["decided_by"] == "given"
    assert any("geometry says the aggregate is the lighter" in w for w in pm.warnings)


# ---------------------------------------------------------------- confidence
def test_structureless_images_get_a_low_confidence_warning():
    rng = np.random.default_rng(0)
    n = cv2.GaussianBlur(rng.standard_normal((300, 300)).astype(np.float32), (0, 0), 6)
    img = ((n - n.min()) / (n.max() - n.min()) * 255).astype(np.uint8)
    pm = segment(img, 0.1 * MM)
    assert pm.confidence["figure"] < LOW_CONFIDENCE
    assert any(w.startswith("low confidence") for w in pm.warnings)


def test_clean_image_is_confident(rect_section):
    pm = segment(rect_section.image, rect_section.m_per_px)
    c = pm.confidence
    assert c["figure"] > 0.8 and not pm.warnings
    assert len(c["vi_perturbed"]) == 4 and c["vi_spread"] < 0.01


# ---------------------------------------------------------------- voids
def test_three_phases_find_the_voids(void_scan):
    img, truth = void_scan
    assert img.ndim == 2 and 0.04 <= truth.void_fraction <= 0.07
    two = segment(img, truth.m_per_px)
    assert two.void_fraction == 0.0
    pm = segment(img, truth.m_per_px, SegmentParams(phases=3))
    assert pm.void_fraction == pytest.approx(truth.void_fraction, abs=0.005)
    true_void = truth.labels == VOID
    found = pm.labels == VOID
    assert np.count_nonzero(found & true_void) / true_void.sum() > 0.85
    assert abs(pm.aggregate_fraction - truth.true_fraction) < 0.02
    assert pm.to_dict()["void_fraction"] == pm.void_fraction


def test_three_phases_need_the_tone_method(binary_scan):
    img, truth = binary_scan
    with pytest.raises(ImageError, match="phases=3 .* needs the tone method"):
        segment(img, truth.m_per_px, SegmentParams(phases=3))


def test_model_builder_leaves_void_pixels_empty(void_scan):
    from hmadem.assembly.build import assemble

    _, truth = void_scan
    r = 0.25 * MM
    asm = assemble(truth.labels, truth.m_per_px, radius=r)
    assert asm.meta["dropped_void"] > 0
    # no disk centre over a void pixel
    s = truth.m_per_px
    x0, y0, _, h = asm.meta["window_m"]
    pos = asm.positions
    col = np.floor((x0 + pos[:, 0]) / s).astype(int)
    row = np.floor((y0 + h - pos[:, 1]) / s).astype(int)
    ok = (row >= 0) & (row < truth.labels.shape[0]) & (col >= 0) & (col < truth.labels.shape[1])
    assert not np.any(truth.labels[row[ok], col[ok]] == VOID)


# ---------------------------------------------------------------- bounds (issue 15, 12-13)
@pytest.mark.parametrize("m_per_px", [1e-300, 1e-7, 0.02, 1.0])
def test_scale_outside_1um_to_1cm_is_refused_at_once(m_per_px):
    img = np.zeros((64, 64), np.uint8)
    img[20:40, 20:40] = 200
    t0 = time.perf_counter()
    with pytest.raises(ImageError, match="implausible"):
        segment(img, m_per_px)
    with pytest.raises(ImageError, match="implausible"):
        Scale.resolve(img.shape, mm_per_px=m_per_px / MM)
    assert time.perf_counter() - t0 < 1.0


def test_scale_limits_themselves_are_accepted(rect_section):
    img = rect_section.image
    for m_per_px in (1e-6, 1e-2):
        segment(img, m_per_px, SegmentParams(min_aggregate_size_mm=0.0, specimen_mask="none"))


@pytest.mark.parametrize("name", ["open_mm", "close_mm"])
def test_kernels_larger_than_the_image_are_refused(rect_section, name):
    s = rect_section
    with pytest.raises(ImageError, match=f"{name}=1000 mm is .* larger than half the image"):
        segment(s.image, s.m_per_px, SegmentParams(**{name: 1000.0}))


def _png_claiming(path, width, height):
    ok, buf = cv2.imencode(".png", np.zeros((4, 4), np.uint8))
    data = bytearray(buf.tobytes())
    data[16:20] = width.to_bytes(4, "big")
    data[20:24] = height.to_bytes(4, "big")
    path.write_bytes(bytes(data))


def test_huge_image_refused_from_its_header_with_the_memory_needed(tmp_path):
    p = tmp_path / "huge.png"
    _png_claiming(p, 20000, 20000)
    t0 = time.perf_counter()
    with pytest.raises(ImageError, match=r"20000 x 20000 px \(400\.0 Mpx\); decoding it needs 0\.40 GB"
                                         r" and segmenting it about 16\.4 GB, over the limit of 150 Mpx"):
        read_section(p)
    assert time.perf_counter() - t0 < 0.5


def test_image_size_limit_is_configurable(tmp_path, monkeypatch):
    img = np.zeros((48, 64, 3), np.uint8)
    for ext in ("png", "jpg", "bmp", "tif"):
        p = tmp_path / f"a.{ext}"
        ok, buf = cv2.imencode(f".{ext}", img)
        p.write_bytes(buf.tobytes())
        assert image_header_size(p.read_bytes())[:3] == (64, 48, 3)
        with pytest.raises(ImageError, match="64 x 48 px"):
            read_section(p, max_pixels=1000)
        assert read_section(p, max_pixels=64 * 48).shape == (48, 64, 3)
    monkeypatch.setenv("HMADEM_MAX_IMAGE_PIXELS", "1000")
    with pytest.raises(ImageError, match=r"limit of 0\.001 Mpx"):
        read_section(tmp_path / "a.png")


# ---------------------------------------------------------------- the command
def test_cli_segment_json_reports_method_scale_evidence_confidence(tmp_path, capsys, binary_scan):
    img, truth = binary_scan
    write_png(tmp_path / "scan.png", img)
    out = tmp_path / "seg"
    rc = main(["segment", str(tmp_path / "scan.png"), "--mm-per-px", f"{truth.mm_per_px}",
               "-o", str(out), "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["method"] == "texture" and d["polarity"] == "darker"
    assert abs(d["aggregate_fraction"] - truth.true_fraction) < 0.03
    assert d["feature_scale_mm"] == pytest.approx(d["scale"]["feature_scale_mm"])
    assert d["polarity_evidence"]["aggregate_phase"] == "darker"
    assert 0 <= d["confidence"] <= 1 and "vi_spread" in d["confidence_details"]
    rec = json.loads((out / "measurements.json").read_text())
    assert rec["segmentation"]["method"] == "texture"
    labels = read_section(out / "labels.png")
    assert np.mean(labels == AGGREGATE) > 0.2
    assert read_section(out / "overlay.png").ndim == 3


def test_cli_segment_refuses_tiny_scale_and_huge_image(tmp_path, capsys, binary_scan):
    img, _ = binary_scan
    write_png(tmp_path / "scan.png", img)
    rc = main(["segment", str(tmp_path / "scan.png"), "--mm-per-px", "1e-300", "-o", str(tmp_path / "a")])
    assert rc == 1 and "implausible" in capsys.readouterr().err
    rc = main(["segment", str(tmp_path / "scan.png"), "--mm-per-px", "0.0625", "--max-megapixels",
               "0.1", "-o", str(tmp_path / "b")])
    err = capsys.readouterr().err
    assert rc == 1 and "over the limit of 0.1 Mpx" in err and "GB" in err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_cli_synth_kinds(tmp_path, capsys):
    rc = main(["synth", "--width-mm", "20", "--height-mm", "20", "--scan-like", "--kind", "grey_voids",
               "-o", str(tmp_path / "s"), "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["true_void_fraction"] > 0.03
    labels = read_section(tmp_path / "s" / "labels.png")
    assert np.mean(labels == VOID) == pytest.approx(d["true_void_fraction"])
    assert read_section(tmp_path / "s" / "scan.png").ndim == 2
