"""hmadem.image.io: reading images, scales, windows, hashes."""

from __future__ import annotations

import hashlib

import cv2
import numpy as np
import pytest

from hmadem.errors import ImageError, InputError
from hmadem.image.io import Scale, crop_window, file_sha256, read_section, resolve_scale, write_png
from hmadem.units import INCH, MM


def _rgb_test_image() -> np.ndarray:
    img = np.zeros((20, 30, 3), np.uint8)
    img[..., 0] = 200  # red
    img[..., 1] = np.arange(30, dtype=np.uint8)[None, :]  # green ramp
    img[..., 2] = 10  # blue
    return img


def test_read_colour_png_is_rgb(tmp_path):
    rgb = _rgb_test_image()
    cv2.imwrite(str(tmp_path / "c.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    out = read_section(tmp_path / "c.png")
    assert out.shape == (20, 30, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out, rgb)


@pytest.mark.parametrize("ext", ["png", "tif"])
def test_read_grey_16_bit(tmp_path, ext):
    img = (np.arange(40 * 50, dtype=np.uint32).reshape(40, 50) * 29).astype(np.uint16)
    path = tmp_path / f"g16.{ext}"
    assert cv2.imwrite(str(path), img)
    out = read_section(path)
    assert out.dtype == np.uint16 and out.shape == (40, 50)
    np.testing.assert_array_equal(out, img)


def test_read_jpeg_and_unicode_path(tmp_path):
    img = np.full((32, 48), 120, np.uint8)
    path = tmp_path / "coupe_é_1.jpg"
    ok, buf = cv2.imencode(".jpg", img)
    path.write_bytes(buf.tobytes())
    out = read_section(path)
    assert out.shape == (32, 48)
    assert abs(int(out.mean()) - 120) <= 1


def test_read_tiny_hand_made_section(tiny_path):
    out = read_section(tiny_path)
    assert out.shape == (48, 64) and out.dtype == np.uint8
    assert set(np.unique(out).tolist()) == {50, 200}


def test_missing_file(tmp_path):
    with pytest.raises(ImageError, match="does not exist"):
        read_section(tmp_path / "nope.png")


def test_not_an_image(tmp_path):
    path = tmp_path / "notes.png"
    path.write_text("this is not a picture\n")
    with pytest.raises(ImageError, match="not a readable image"):
        read_section(path)


def test_empty_file(tmp_path):
    path = tmp_path / "empty.png"
    path.write_bytes(b"")
    with pytest.raises(ImageError, match="empty"):
        read_section(path)


def test_truncated_png(tmp_path):
    img = np.random.default_rng(0).integers(0, 255, (64, 64), dtype=np.uint8)
    ok, buf = cv2.imencode(".png", img)
    data = buf.tobytes()
    path = tmp_path / "cut.png"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ImageError, match="truncated PNG"):
        read_section(path)


def test_truncated_jpeg(tmp_path):
    img = np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8)
    ok, buf = cv2.imencode(".jpg", img)
    data = buf.tobytes()
    path = tmp_path / "cut.jpg"
    path.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(ImageError, match="truncated JPEG"):
        read_section(path)


def test_image_error_is_an_input_error():
    assert issubclass(ImageError, InputError) and issubclass(ImageError, ValueError)


# ---------------------------------------------------------------------- scale
def test_scale_from_each_source():
    shape = (500, 250)
    assert resolve_scale(shape, mm_per_px=0.1) == pytest.approx(0.1 * MM)
    assert resolve_scale(shape, dpi=254) == pytest.approx(INCH / 254)
    assert resolve_scale(shape, dpi=254) == pytest.approx(0.1 * MM)
    assert resolve_scale(shape, width_mm=25) == pytest.approx(0.1 * MM)
    assert resolve_scale(shape, height_mm=50) == pytest.approx(0.1 * MM)
    assert resolve_scale(shape, width_mm=25, height_mm=50.2) == pytest.approx(0.1002 * MM, rel=1e-3)
    s = Scale.resolve(shape, dpi=600)
    assert s.source == "dpi" and s.to_dict()["dpi"] == pytest.approx(600)
    assert s.to_dict()["mm_per_px"] == pytest.approx(25.4 / 600)


def test_scale_missing():
    with pytest.raises(ImageError, match="scale missing"):
        resolve_scale((10, 10))


@pytest.mark.parametrize("kw", [dict(mm_per_px=0.1, dpi=300), dict(dpi=300, width_mm=25),
                                dict(mm_per_px=0.1, height_mm=3)])
def test_scale_conflicting_sources(kw):
    with pytest.raises(ImageError, match="conflicting"):
        resolve_scale((500, 250), **kw)


def test_scale_width_and_height_disagree():
    with pytest.raises(ImageError, match=r"conflicting.*0\.1 mm/px.*0\.2 mm/px"):
        resolve_scale((500, 250), width_mm=25, height_mm=100)


@pytest.mark.parametrize("kw", [dict(mm_per_px=0), dict(dpi=-300), dict(width_mm=float("nan"))])
def test_scale_not_positive(kw):
    with pytest.raises(ImageError, match="positive"):
        resolve_scale((500, 250), **kw)


# ---------------------------------------------------------------------- window
def test_crop_window_pixels_and_copy():
    img = np.arange(100 * 80, dtype=np.int32).reshape(100, 80)
    win = crop_window(img, 0.5 * MM, x_mm=5, y_mm=10, width_mm=10, height_mm=15)
    assert win.shape == (30, 20)
    np.testing.assert_array_equal(win, img[20:50, 10:30])
    win[...] = -1
    assert img.min() == 0  # a copy, not a view


def test_crop_window_whole_image_edges():
    img = np.zeros((100, 80), np.uint8)
    assert crop_window(img, 0.5 * MM, 0, 0, 40, 50).shape == (100, 80)


@pytest.mark.parametrize("window", [(30, 0, 20, 10), (0, 0, 10, 60), (-1, 0, 5, 5)])
def test_crop_window_outside(window):
    img = np.zeros((100, 80), np.uint8)  # 40 x 50 mm at 0.5 mm/px
    with pytest.raises(ImageError, match=r"outside the image, which is 40 x 50 mm"):
        crop_window(img, 0.5 * MM, *window)


def test_crop_window_empty():
    with pytest.raises(ImageError, match="must be > 0"):
        crop_window(np.zeros((10, 10)), MM, 0, 0, 0, 5)


# ---------------------------------------------------------------------- files
def test_file_sha256(tmp_path):
    path = tmp_path / "x.bin"
    path.write_bytes(b"hmadem" * 1000)
    assert file_sha256(path) == hashlib.sha256(b"hmadem" * 1000).hexdigest()


def test_write_png_round_trip(tmp_path):
    rgb = _rgb_test_image()
    write_png(tmp_path / "a.png", rgb)
    np.testing.assert_array_equal(read_section(tmp_path / "a.png"), rgb)
    labels = np.array([[0, 1, 2]], np.uint8).repeat(3, axis=0)
    write_png(tmp_path / "l.png", labels)
    np.testing.assert_array_equal(read_section(tmp_path / "l.png"), labels)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "l.png"]
