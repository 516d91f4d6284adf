"""Reading section images, resolving their scale, cropping windows, writing PNGs.

Lengths given by the user are in mm (``*_mm`` arguments); the scale returned and
carried inside hmadem is in metres per pixel. Pixel (row 0, column 0) is the top-left
corner of the image; x runs right along columns, y runs down along rows.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ImageError, InputError
from ..io import atomic_file, file_sha256  # file_sha256 re-exported: hmadem.image.file_sha256
from ..units import INCH, MM

__all__ = [
    "read_section",
    "image_header_size",
    "orient",
    "tiff_orientation",
    "opencv_orients_tiff",
    "check_pixel_size",
    "MAX_IMAGE_PIXELS",
    "MIN_M_PER_PX",
    "MAX_M_PER_PX",
    "Scale",
    "resolve_scale",
    "crop_window",
    "file_sha256",
    "write_png",
]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: default largest image read_section() decodes, in pixels (override with the
#: ``max_pixels`` argument or the HMADEM_MAX_IMAGE_PIXELS environment variable)
MAX_IMAGE_PIXELS = 150_000_000
#: bytes per pixel a segmentation works with beyond the decoded image (float32
#: channel, features, masks and labels)
_WORK_BYTES_PER_PX = 40
#: the scales a section image may have: a pixel of 1 um to 10 mm
MIN_M_PER_PX, MAX_M_PER_PX = 1e-6, 1e-2


def check_pixel_size(m_per_px: float, who: str = "image scale") -> float:
    """``m_per_px`` as a float if a pixel is 1 um - 10 mm, else :class:`ImageError`
    (every kernel hmadem derives from the scale is then bounded by the image)."""
    v = float(m_per_px)
    if not (math.isfinite(v) and MIN_M_PER_PX <= v <= MAX_M_PER_PX):
        raise ImageError(
            f"{who}: a pixel of {v / MM:.4g} mm is implausible: outside the accepted 0.001-10 mm "
            f"(m_per_px {MIN_M_PER_PX:g}-{MAX_M_PER_PX:g} m); is the scale in the right unit?"
        )
    return v


def _max_pixels(max_pixels: int | None) -> int:
    if max_pixels is None:
        env = os.environ.get("HMADEM_MAX_IMAGE_PIXELS")
        if env is None:
            return MAX_IMAGE_PIXELS
        try:
            max_pixels = int(float(env))
        except ValueError:
            raise ImageError(f"HMADEM_MAX_IMAGE_PIXELS must be a whole number of pixels, got {env!r}") from None
    if max_pixels <= 0:
        raise ImageError(f"read_section(): max_pixels must be a positive number of pixels, got {max_pixels!r}")
    return int(max_pixels)


def image_header_size(data: bytes) -> tuple[int, int, int, int] | None:
    """``(width, height, channels, bytes_per_sample)`` read from the header of a PNG,
    JPEG, BMP or TIFF file's bytes without decoding it, or None if the format or its
    header is not recognised."""
    try:
        if data.startswith(_PNG_SIGNATURE) and data[12:16] == b"IHDR":
            w, h = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
            depth, ctype = data[24], data[25]
            ch = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}.get(ctype, 4)
            return w, h, ch, 2 if depth == 16 else 1
        if data[:3] == b"\xff\xd8\xff":
            pos = 2
            while pos + 9 < len(data):
                if data[pos] != 0xFF:
                    pos += 1
                    continue
                marker = data[pos + 1]
                if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7 or marker == 0xFF:
                    pos += 1 if marker == 0xFF else 2
                    continue
                seg_len = int.from_bytes(data[pos + 2:pos + 4], "big")
                if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
                    h = int.from_bytes(data[pos + 5:pos + 7], "big")
                    w = int.from_bytes(data[pos + 7:pos + 9], "big")
                    return w, h, data[pos + 9], 1
                pos += 2 + seg_len
            return None
        if data[:2] == b"BM" and len(data) >= 30:
            w = abs(int.from_bytes(data[18:22], "little", signed=True))
            h = abs(int.from_bytes(data[22:26], "little", signed=True))
            bpp = int.from_bytes(data[28:30], "little")
            return w, h, max(1, bpp // 8), 1
        tags = _tiff_tags(data)
        if tags is not None:
            if 256 in tags and 257 in tags:
                bits = tags.get(258, 8)
                bits = bits if bits in (1, 8, 16, 32, 64) else 8
                return tags[256], tags[257], tags.get(277, 1), max(1, bits // 8)
    except (IndexError, ValueError):
        return None
    return None


def _tiff_tags(data: bytes) -> dict[int, int] | None:
    """The first IFD of a TIFF file's bytes as {tag: first value} (None if not a TIFF;
    IndexError or ValueError if its header is cut short)."""
    if data[:4] not in (b"II*\x00", b"MM\x00*"):
        return None
    order = "little" if data[:2] == b"II" else "big"
    ifd = int.from_bytes(data[4:8], order)
    n = int.from_bytes(data[ifd:ifd + 2], order)
    tags: dict[int, int] = {}
    for i in range(n):
        e = ifd + 2 + 12 * i
        tag = int.from_bytes(data[e:e + 2], order)
        typ = int.from_bytes(data[e + 2:e + 4], order)
        raw = data[e + 8:e + 12]
        tags[tag] = int.from_bytes(raw[:2] if typ == 3 else raw, order)
    return tags


#: TIFF / EXIF orientation tag
_ORIENTATION = 274


def tiff_orientation(data: bytes) -> int:
    """The orientation tag (1-8, 1 = as stored) of a TIFF file's bytes; 1 for
    another format, a damaged header or a value outside 1-8."""
    try:
        tags = _tiff_tags(data)
    except (IndexError, ValueError):
        return 1
    o = (tags or {}).get(_ORIENTATION, 1)
    return o if 1 <= o <= 8 else 1


def orient(img: np.ndarray, orientation: int) -> np.ndarray:
    """``img`` (rows, columns[, channels]) as stored, turned as the TIFF / EXIF
    orientation tag says it is to be shown: 2 mirrored, 3 turned 180 degrees, 4
    flipped, 5 transposed, 6 turned 90 degrees clockwise, 7 transversed, 8 turned 90
    degrees counter-clockwise."""
    t = lambda a: np.swapaxes(a, 0, 1)  # noqa: E731
    return {1: lambda a: a, 2: lambda a: a[:, ::-1], 3: lambda a: a[::-1, ::-1],
            4: lambda a: a[::-1], 5: t, 6: lambda a: t(a[::-1]),
            7: lambda a: t(a[::-1, ::-1]), 8: lambda a: t(a[:, ::-1])}[orientation](img)


def _probe_tiff(orientation: int) -> bytes:
    """A 2 x 1 px 8-bit grey TIFF (pixels 0, 255) with the given orientation tag."""
    entries = [(256, 3, 2), (257, 3, 1), (258, 3, 8), (259, 3, 1), (262, 3, 1),
               (273, 4, 0), (_ORIENTATION, 3, orientation), (277, 3, 1), (278, 3, 1),
               (279, 4, 2)]
    start = 8 + 2 + 12 * len(entries) + 4
    out = bytearray(b"II*\x00" + (8).to_bytes(4, "little") + len(entries).to_bytes(2, "little"))
    for tag, typ, value in entries:
        value = start if tag == 273 else value
        out += tag.to_bytes(2, "little") + typ.to_bytes(2, "little") + (1).to_bytes(4, "little")
        out += value.to_bytes(4, "little")
    return bytes(out + (0).to_bytes(4, "little") + b"\x00\xff")


@functools.lru_cache(maxsize=None)
def opencv_orients_tiff() -> bool:
    """Whether this OpenCV turns a TIFF as its orientation tag says (5.x does, with
    IMREAD_UNCHANGED too; older builds may not): decodes a mirrored 2-px probe once."""
    import cv2

    got = cv2.imdecode(np.frombuffer(_probe_tiff(2), np.uint8), cv2.IMREAD_UNCHANGED)
    return got is not None and got.reshape(-1).tolist() == [255, 0]


def _check_header_size(path: Path, data: bytes, max_pixels: int) -> None:
    size = image_header_size(data)
    if size is None:
        return
    w, h, ch, bps = size
    if w <= 0 or h <= 0:
        raise ImageError(f"read_section(): {path} declares an empty image ({w} x {h} px)")
    n = w * h
    if n > max_pixels:
        decode = n * ch * bps
        work = decode + n * _WORK_BYTES_PER_PX
        raise ImageError(
            f"read_section(): {path} is {w} x {h} px ({n / 1e6:.1f} Mpx); decoding it needs "
            f"{decode / 1e9:.2f} GB and segmenting it about {work / 1e9:.1f} GB, over the limit of "
            f"{max_pixels / 1e6:.4g} Mpx (raise it with max_pixels, --max-megapixels or "
            "HMADEM_MAX_IMAGE_PIXELS, or crop the image)"
        )


def read_section(path: str | os.PathLike, *, max_pixels: int | None = None) -> np.ndarray:
    """Read a section image (PNG, JPEG, TIFF, BMP; grey or colour; 8 or 16 bit).

    Returns the array as stored: ``(H, W)`` for grey, ``(H, W, 3)`` RGB for colour
    (OpenCV's BGR order is turned into RGB), ``(H, W, 4)`` RGBA with alpha; dtype
    ``uint8`` or ``uint16`` (or float for float TIFFs). The file is decoded with
    OpenCV (``IMREAD_UNCHANGED``) from its bytes, so paths with any characters work;
    a JPEG is turned as its EXIF orientation tag says, and a TIFF as its orientation
    tag says (what a viewer shows; OpenCV 5 does it, :func:`orient` where it does not).

    The size declared in the file's header is checked before decoding against
    ``max_pixels`` (default :data:`MAX_IMAGE_PIXELS`, or the environment variable
    HMADEM_MAX_IMAGE_PIXELS); the error states the memory the image would need.

    Raises :class:`ImageError` if the file is missing, is not an image, is too large,
    is truncated or cannot be decoded, or decodes to an empty array.
    """
    import cv2

    path = Path(path)
    if not path.exists():
        raise ImageError(f"read_section(): image file {path} does not exist")
    if not path.is_file():
        raise ImageError(f"read_section(): {path} is not a file")
    data = path.read_bytes()
    if len(data) == 0:
        raise ImageError(f"read_section(): image file {path} is empty (0 bytes)")
    _check_header_size(path, data, _max_pixels(max_pixels))
    _check_complete(path, data)
    buf = np.frombuffer(data, dtype=np.uint8)
    # IMREAD_UNCHANGED ignores a JPEG's EXIF orientation: a phone or scanner photo
    # would be modelled turned. A JPEG has no alpha and 8 bits, so ANYCOLOR|ANYDEPTH
    # reads the same pixels, turned as the EXIF tag says.
    flags = (cv2.IMREAD_ANYCOLOR | cv2.IMREAD_ANYDEPTH) if data[:3] == b"\xff\xd8\xff" \
        else cv2.IMREAD_UNCHANGED
    try:
        img = cv2.imdecode(buf, flags)
    except cv2.error as exc:  # pragma: no cover - OpenCV normally returns None
        raise ImageError(f"read_section(): OpenCV cannot decode {path}: {exc}") from None
    if img is None:
        raise ImageError(
            f"read_section(): {path} is not a readable image (OpenCV could not decode "
            f"its {len(data)} bytes; supported: PNG, JPEG, TIFF, BMP)"
        )
    if img.size == 0 or min(img.shape[:2]) == 0:
        raise ImageError(f"read_section(): {path} decodes to an empty image {img.shape}")
    orientation = tiff_orientation(data)
    if orientation != 1 and not opencv_orients_tiff():
        img = orient(img, orientation)  # this OpenCV reads a TIFF as stored
    if img.ndim == 3:
        if img.shape[2] == 1:
            img = img[:, :, 0]
        elif img.shape[2] == 3:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        elif img.shape[2] == 4:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
        else:
            raise ImageError(f"read_section(): {path} has {img.shape[2]} channels; expected 1, 3 or 4")
    return np.ascontiguousarray(img)


def _check_complete(path: Path, data: bytes) -> None:
    """Catch truncated PNG and JPEG files, which OpenCV may decode partly, with only a
    warning on stderr, into an image whose missing rows are filled with grey."""
    if data.startswith(_PNG_SIGNATURE):
        pos = len(_PNG_SIGNATURE)
        n = len(data)
        while True:
            if pos + 8 > n:
                raise ImageError(
                    f"read_section(): {path} is a truncated PNG ({n} bytes, no IEND chunk)"
                )
            length = int.from_bytes(data[pos:pos + 4], "big")
            ctype = data[pos + 4:pos + 8]
            end = pos + 12 + length
            if end > n:
                raise ImageError(
                    f"read_section(): {path} is a truncated PNG: chunk {ctype!r} at byte "
                    f"{pos} needs {length} bytes but the file ends at {n}"
                )
            if ctype == b"IEND":
                return
            pos = end
    if data[:3] == b"\xff\xd8\xff":
        # entropy-coded data byte-stuffs 0xFF, so FF D9 only occurs as the EOI marker
        if data.rfind(b"\xff\xd9") < 2:
            raise ImageError(
                f"read_section(): {path} is a truncated JPEG ({len(data)} bytes, no end-of-image "
                "marker)"
            )


@dataclass(frozen=True)
class Scale:
    """An image scale: ``m_per_px`` (metres per pixel, square pixels) and where it came
    from (``source`` one of ``'mm_per_px'``, ``'dpi'``, ``'size'``)."""

    m_per_px: float
    source: str

    @property
    def mm_per_px(self) -> float:
        return self.m_per_px / MM

    @property
    def px_per_mm(self) -> float:
        return MM / self.m_per_px

    def to_dict(self) -> dict[str, Any]:
        return {"mm_per_px": self.mm_per_px, "px_per_mm": self.px_per_mm,
                "dpi": INCH / self.m_per_px, "source": self.source}

    @classmethod
    def resolve(
        cls,
        shape: tuple[int, ...],
        mm_per_px: float | None = None,
        dpi: float | None = None,
        width_mm: float | None = None,
        height_mm: float | None = None,
    ) -> "Scale":
        """The scale from exactly one of: ``mm_per_px``; ``dpi`` (dots per inch); the
        physical size of the whole image, ``width_mm`` and/or ``height_mm`` (both given
        must agree within 1 %, since pixels are square). ``shape`` is the image's
        array shape ``(H, W[, C])``."""
        given = {k: v for k, v in (("mm_per_px", mm_per_px), ("dpi", dpi)) if v is not None}
        size_given = {k: v for k, v in (("width_mm", width_mm), ("height_mm", height_mm))
                      if v is not None}
        for key, value in {**given, **size_given}.items():
            try:
                ok = math.isfinite(float(value)) and float(value) > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ImageError(f"image scale: {key} must be a positive number, got {value!r}")
        kinds = list(given) + (["width_mm/height_mm"] if size_given else [])
        if not kinds:
            raise ImageError(
                "image scale missing: give exactly one of mm_per_px, dpi, or the physical "
                "image size width_mm/height_mm"
            )
        if len(kinds) > 1:
            vals = ", ".join(f"{k}={v!r}" for k, v in {**given, **size_given}.items())
            raise ImageError(
                f"conflicting image scale: give exactly one of mm_per_px, dpi or "
                f"width_mm/height_mm, got {vals}"
            )
        if mm_per_px is not None:
            return cls(check_pixel_size(float(mm_per_px) * MM, "image scale"), "mm_per_px")
        if dpi is not None:
            return cls(check_pixel_size(INCH / float(dpi), "image scale"), "dpi")
        if len(shape) < 2 or shape[0] <= 0 or shape[1] <= 0:
            raise ImageError(f"image scale: cannot use a physical size for an image of shape {shape}")
        h_px, w_px = int(shape[0]), int(shape[1])
        estimates = {}
        if width_mm is not None:
            estimates["width_mm"] = float(width_mm) * MM / w_px
        if height_mm is not None:
            estimates["height_mm"] = float(height_mm) * MM / h_px
        vals = list(estimates.values())
        if len(vals) == 2 and abs(vals[0] - vals[1]) > 0.01 * max(vals):
            raise ImageError(
                f"conflicting image scale: width_mm={width_mm} over {w_px} px gives "
                f"{vals[0] / MM:.5g} mm/px but height_mm={height_mm} over {h_px} px gives "
                f"{vals[1] / MM:.5g} mm/px (pixels are square; they must agree within 1 %)"
            )
        return cls(check_pixel_size(float(np.mean(vals)), "image scale"), "size")


def resolve_scale(
    shape: tuple[int, ...],
    mm_per_px: float | None = None,
    dpi: float | None = None,
    width_mm: float | None = None,
    height_mm: float | None = None,
) -> float:
    """Metres per pixel from exactly one of ``mm_per_px``, ``dpi`` or the physical
    image size ``width_mm``/``height_mm`` (see :meth:`Scale.resolve`)."""
    return Scale.resolve(shape, mm_per_px, dpi, width_mm, height_mm).m_per_px


def crop_window(
    image: np.ndarray,
    m_per_px: float,
    x_mm: float,
    y_mm: float,
    width_mm: float,
    height_mm: float,
) -> np.ndarray:
    """A copy of the window ``x_mm, y_mm, width_mm, height_mm`` (mm) of ``image``,
    origin at the image's top-left corner, x right, y down. The window edges are
    rounded to whole pixels (up to half a pixel of tolerance at the image edges).

    Raises :class:`ImageError` naming the numbers if the window is empty or not inside
    the image."""
    image = np.asarray(image)
    if image.ndim < 2 or image.size == 0:
        raise ImageError(f"crop_window(): image must be a non-empty 2D/3D array, got shape {image.shape}")
    if not (m_per_px and math.isfinite(m_per_px) and m_per_px > 0):
        raise ImageError(f"crop_window(): m_per_px must be a positive number, got {m_per_px!r}")
    mm_per_px = m_per_px / MM
    h_px, w_px = image.shape[:2]
    img_w_mm, img_h_mm = w_px * mm_per_px, h_px * mm_per_px
    desc = (f"window x={x_mm:g} y={y_mm:g} width={width_mm:g} height={height_mm:g} mm")
    for name, v in (("x_mm", x_mm), ("y_mm", y_mm), ("width_mm", width_mm), ("height_mm", height_mm)):
        if not math.isfinite(float(v)):
            raise ImageError(f"crop_window(): {name} must be a finite number, got {v!r}")
    if width_mm <= 0 or height_mm <= 0:
        raise ImageError(f"crop_window(): {desc}: width and height must be > 0")
    x0 = int(round(x_mm / mm_per_px))
    y0 = int(round(y_mm / mm_per_px))
    x1 = int(round((x_mm + width_mm) / mm_per_px))
    y1 = int(round((y_mm + height_mm) / mm_per_px))
    if x0 < 0 or y0 < 0 or x1 > w_px or y1 > h_px:
        raise ImageError(
            f"crop_window(): {desc} is outside the image, which is {img_w_mm:.4g} x "
            f"{img_h_mm:.4g} mm ({w_px} x {h_px} px at {mm_per_px:.5g} mm/px)"
        )
    if x1 - x0 < 1 or y1 - y0 < 1:
        raise ImageError(f"crop_window(): {desc} is smaller than one pixel ({mm_per_px:.5g} mm/px)")
    return image[y0:y1, x0:x1].copy()


def write_png(path: str | os.PathLike, array: np.ndarray) -> None:
    """Write a grey ``(H, W)``, RGB ``(H, W, 3)`` or RGBA array (uint8/uint16) as PNG,
    atomically."""
    import cv2

    arr = np.asarray(array)
    if arr.dtype == bool:
        arr = arr.astype(np.uint8) * 255
    if arr.dtype not in (np.uint8, np.uint16):
        raise ImageError(f"write_png(): array must be uint8 or uint16, got {arr.dtype}")
    if arr.ndim == 3 and arr.shape[2] == 3:
        arr = cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)
    elif arr.ndim == 3 and arr.shape[2] == 4:
        arr = cv2.cvtColor(arr, cv2.COLOR_RGBA2BGRA)
    elif arr.ndim != 2:
        raise ImageError(f"write_png(): cannot write an array of shape {arr.shape} as PNG")
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(arr))
    if not ok:  # pragma: no cover
        raise ImageError(f"write_png(): OpenCV could not encode {path}")
    with atomic_file(path, "wb") as fh:
        fh.write(buf.tobytes())
