"""Rendering a synthetic section as a scan: :func:`make_scan_like` (noisy colour),
:func:`render_binary_speckle` (black-and-white speckle), :func:`add_voids` (air voids)."""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from ...errors import InputError
from ...units import MM
from .params import VOID, SyntheticSection

__all__ = ['make_scan_like', 'add_voids', 'render_binary_speckle']


def make_scan_like(
    section: SyntheticSection,
    seed: int = 0,
    *,
    vignetting: float = 0.3,
    background: str = "dark",
    speckle: float = 0.12,
    stone_tone: tuple[float, float] = (0.42, 0.85),
    texture: float = 0.08,
    noise_grey: float = 6.0,
    blur_px: float = 0.8,
    jpeg_quality: int | None = 80,
    lighting: float = 0.04,
    grey: bool = False,
) -> np.ndarray:
    """Render ``section`` as a realistic colour scan: an ``(H, W, 3)`` uint8 RGB array.

    The matrix is dark brown-grey and mottled, speckled with light fine-aggregate
    grains below the coarse size (``speckle``: area share); each stone gets its own
    tone (uniform in ``stone_tone``, fractions of white) and tint, mineral texture
    (``texture``: relative amplitude) and dark grains; the background (label 0) is
    ``'dark'`` (a scanner with the lid open) or ``'light'``. Then a radial
    ``vignetting`` (relative fall-off of brightness at the corners) with an off-centre
    optical axis, pixel noise (``noise_grey``, std in 8-bit levels), Gaussian blur
    (``blur_px``) and a JPEG round trip (``jpeg_quality``; None = off). ``lighting``:
    the largest slope of a linear lighting gradient (relative change of brightness
    across the image, in each direction; e.g. 0.6 for a photograph lit from one
    side). Air voids (label 3, see :func:`add_voids`) are near black. ``grey=True``
    returns an ``(H, W)`` grey scan instead. Reproducible from ``seed``; the section
    is not modified.
    """
    _check_scan_options(section, background, vignetting, speckle, stone_tone, lighting,
                        jpeg_quality)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7331]))
    labels = section.labels
    h, w = labels.shape
    noise = partial(_smooth_noise, rng, (h, w), MM / section.m_per_px)

    img = np.zeros((h, w, 3), np.float32)
    _paint_matrix(img, labels == 1, noise, speckle)
    _paint_stones(img, labels == 2, noise, rng, stone_tone, texture)
    holes = labels == VOID  # air voids: near black pits
    if holes.any():
        img[holes] = 0.05 * (1.0 + 0.15 * noise(0.2)[holes, None])
    out = labels == 0
    if out.any():
        level = 0.07 if background == "dark" else 0.92
        img[out] = level * (1.0 + 0.03 * noise(3.0)[out, None])
    if vignetting > 0:
        img *= _lighting_gain(rng, h, w, vignetting, lighting)[..., None]
    return _camera(img * 255.0, rng, noise_grey, blur_px, grey, jpeg_quality)


def _check_scan_options(section, background, vignetting, speckle, stone_tone, lighting,
                        jpeg_quality) -> None:
    """InputError naming the first option of :func:`make_scan_like` out of range."""
    if not isinstance(section, SyntheticSection):
        raise InputError(f"make_scan_like(): section must be a SyntheticSection, got {type(section).__name__}")
    if background not in ("dark", "light"):
        raise InputError(f"make_scan_like(): background must be 'dark' or 'light', got {background!r}")
    if not 0 <= vignetting < 0.9:
        raise InputError(f"make_scan_like(): vignetting must be within 0-0.9, got {vignetting!r}")
    if not 0 <= speckle < 0.5:
        raise InputError(f"make_scan_like(): speckle must be within 0-0.5, got {speckle!r}")
    if not 0 < stone_tone[0] <= stone_tone[1] <= 1:
        raise InputError(f"make_scan_like(): stone_tone must be (lo, hi) within (0, 1], got {stone_tone!r}")
    if not (math.isfinite(lighting) and 0 <= lighting <= 0.9):
        raise InputError(f"make_scan_like(): lighting must be within 0-0.9, got {lighting!r}")
    if jpeg_quality is not None and not 5 <= int(jpeg_quality) <= 100:
        raise InputError(f"make_scan_like(): jpeg_quality must be 5-100 or None, got {jpeg_quality!r}")


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], ppm: float,
                  sigma_mm: float) -> np.ndarray:
    """A Gaussian-smoothed unit-variance noise field of correlation length ``sigma_mm``
    (mm) on an image of ``shape`` at ``ppm`` px per mm."""
    import cv2

    h, w = shape
    n = rng.standard_normal((h, w)).astype(np.float32)
    sig = max(0.5, sigma_mm * ppm)
    if sig > 6:  # blur a downsampled field and upsample: same look, much faster
        f = sig / 3.0
        small = cv2.resize(n, (max(2, int(w / f)), max(2, int(h / f))), interpolation=cv2.INTER_AREA)
        small = cv2.GaussianBlur(small, (0, 0), 3.0)
        n = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    else:
        n = cv2.GaussianBlur(n, (0, 0), sig)
    s = float(n.std())
    return n / s if s > 0 else n


def _paint_matrix(img: np.ndarray, mat: np.ndarray, noise, speckle: float) -> None:
    """The matrix, in place: dark brown-grey, mottled, with fine-aggregate speckle and a
    few air voids."""
    base = np.array([0.23, 0.21, 0.19], np.float32)
    mott = 1.0 + 0.08 * noise(1.5)
    img[mat] = base * mott[mat, None]
    if speckle > 0:
        grains = np.zeros(mat.shape, bool)
        for sig_mm, share in ((0.08, 0.5), (0.2, 0.35), (0.35, 0.15)):
            f = noise(sig_mm)
            grains |= f > np.quantile(f, 1 - speckle * share)
        tone = np.clip(0.40 + 0.12 * noise(0.3), 0.25, 0.7)
        sel = grains & mat
        img[sel] = (tone[sel, None] * np.array([1.0, 0.96, 0.9], np.float32))
    voids = (noise(0.25) > 3.1) & mat
    img[voids] *= 0.35


def _paint_stones(img: np.ndarray, agg: np.ndarray, noise, rng: np.random.Generator,
                  stone_tone: tuple[float, float], texture: float) -> None:
    """The stones, in place: one tone and tint each, texture and dark mineral grains."""
    import cv2

    n_lab, comp = cv2.connectedComponents(agg.astype(np.uint8), connectivity=4)
    tones = rng.uniform(stone_tone[0], stone_tone[1], n_lab).astype(np.float32)
    tints = np.array([[1.0, 1.0, 1.0], [1.0, 0.93, 0.82], [1.0, 0.86, 0.78], [0.9, 0.95, 1.0],
                      [0.95, 0.95, 0.9]], np.float32)
    tint = tints[rng.integers(0, len(tints), n_lab)]
    tex = 1.0 + texture * (0.6 * noise(0.15) + 0.4 * noise(0.6))
    stone_rgb = tones[comp][..., None] * tint[comp] * tex[..., None]
    dark_grains = noise(0.12) > 2.2
    stone_rgb[dark_grains] *= 0.6
    img[agg] = stone_rgb[agg]


def _lighting_gain(rng: np.random.Generator, h: int, w: int, vignetting: float,
                   lighting: float) -> np.ndarray:
    """(H, W) brightness gain: vignetting with an off-centre optical axis, and a weak
    linear lighting gradient."""
    cx = w * (0.5 + rng.uniform(-0.08, 0.08))
    cy = h * (0.5 + rng.uniform(-0.08, 0.08))
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    rr2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / (0.25 * (w * w + h * h))
    gx, gy = rng.uniform(-lighting, lighting, 2)
    return (1.0 - vignetting * np.clip(rr2, 0, 1.5)) * (1 + gx * (xx / w - 0.5) + gy * (yy / h - 0.5))


def _camera(img: np.ndarray, rng: np.random.Generator, noise_grey: float, blur_px: float,
            grey: bool, jpeg_quality: int | None) -> np.ndarray:
    """8-bit levels ``img`` through the camera: pixel noise, blur, grey conversion and
    a JPEG round trip; uint8 RGB (or grey) out."""
    import cv2

    if noise_grey > 0:
        img += rng.normal(0.0, noise_grey, img.shape).astype(np.float32)
    if blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), float(blur_px))
    out8 = np.clip(np.round(img), 0, 255).astype(np.uint8)
    if grey:
        out8 = cv2.cvtColor(out8, cv2.COLOR_RGB2GRAY)
    if jpeg_quality is not None:
        enc = out8 if grey else cv2.cvtColor(out8, cv2.COLOR_RGB2BGR)
        ok, buf = cv2.imencode(".jpg", enc, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        if ok:
            dec = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
            out8 = dec if grey else cv2.cvtColor(dec, cv2.COLOR_BGR2RGB)
    return out8



def add_voids(
    section: SyntheticSection,
    fraction: float = 0.05,
    seed: int = 0,
    *,
    size_mm: tuple[float, float] = (0.8, 2.5),
) -> SyntheticSection:
    """A copy of ``section`` with air voids (label :data:`VOID`) cut into its matrix.

    Voids are ellipses (aspect 1-1.6, random orientation) of equivalent diameter
    uniform in ``size_mm`` (mm), placed at random wholly inside the matrix and at
    least 1 px from any stone, other void or the outside, until ``fraction`` of the
    specimen (Table 1 mixes have 0.04-0.07) is void. ``true_fraction`` (aggregate /
    specimen) is unchanged; ``void_fraction`` is the exact void share.

    Raises :class:`InputError` for a fraction outside (0, 0.3] or when the matrix has
    no room left, naming the fraction reached.
    """
    import cv2

    if not isinstance(section, SyntheticSection):
        raise InputError(f"add_voids(): section must be a SyntheticSection, got {type(section).__name__}")
    if not (isinstance(fraction, (int, float)) and 0 < fraction <= 0.3):
        raise InputError(f"add_voids(): fraction must be in (0, 0.3], got {fraction!r}")
    lo, hi = (float(v) for v in size_mm)
    if not (0 < lo <= hi):
        raise InputError(f"add_voids(): size_mm must be (lo, hi) with 0 < lo <= hi, got {size_mm!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 4242]))
    ppm = MM / section.m_per_px
    labels = section.labels.copy()
    n_spec = int(np.count_nonzero(labels))
    target = fraction * n_spec
    placed = 0
    free = (labels == 1).astype(np.uint8)
    misses = 0
    while placed < target and misses < 200:
        d_px = rng.uniform(lo, hi) * ppm
        aspect = rng.uniform(1.0, 1.6)
        a, b = 0.5 * d_px * math.sqrt(aspect), 0.5 * d_px / math.sqrt(aspect)
        edt = cv2.distanceTransform(free, cv2.DIST_L2, 5)
        cand = np.flatnonzero(edt.ravel() >= a + 1.5)
        if len(cand) == 0:
            misses += 1
            continue
        cy, cx = np.divmod(int(cand[rng.integers(0, len(cand))]), labels.shape[1])
        blob = np.zeros(labels.shape, np.uint8)
        cv2.ellipse(blob, ((float(cx), float(cy)), (2 * a, 2 * b), float(rng.uniform(0, 180))), 1, -1)
        blob = blob.astype(bool) & (labels == 1)
        labels[blob] = VOID
        placed += int(np.count_nonzero(blob))
        free[cv2.dilate(blob.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)] = 0
    if placed < 0.9 * target:
        raise InputError(
            f"add_voids(): could fit only a void fraction {placed / n_spec:.3f} of the requested "
            f"{fraction:g} into the matrix; lower fraction or size_mm"
        )
    labels.setflags(write=False)
    return SyntheticSection(labels=labels, image=section.image, true_fraction=section.true_fraction,
                            polygons=section.polygons, sizes_m=section.sizes_m,
                            m_per_px=section.m_per_px, params=section.params,
                            void_fraction=placed / n_spec)



def render_binary_speckle(
    section: SyntheticSection,
    seed: int = 0,
    *,
    mastic_white: float = 0.49,
    stone_white: float = 0.07,
    fines: float = 0.05,
    speckle_px: float = 0.7,
) -> np.ndarray:
    """Render ``section`` as a black-and-white scan (``(H, W)`` uint8, 0 and 255 only),
    the kind thresholded scans of sawn cores come as: black stones with faint white
    streaks (``stone_white``: share of their pixels), a mastic of salt-and-pepper
    speckle (``mastic_white`` of its pixels white, correlated over ``speckle_px``)
    holding black fines below the coarse size (``fines``: share of the mastic, truth
    says matrix), on a black surround. Reproducible from ``seed``."""
    import cv2

    if not isinstance(section, SyntheticSection):
        raise InputError(
            f"render_binary_speckle(): section must be a SyntheticSection, got {type(section).__name__}")
    for name, v, top in (("mastic_white", mastic_white, 1.0), ("stone_white", stone_white, 1.0),
                         ("fines", fines, 0.5)):
        if not (isinstance(v, (int, float)) and 0 <= v < top):
            raise InputError(f"render_binary_speckle(): {name} must be within 0-{top:g}, got {v!r}")
    if not (isinstance(speckle_px, (int, float)) and 0 < speckle_px <= 5):
        raise InputError(f"render_binary_speckle(): speckle_px must be in (0, 5], got {speckle_px!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 9001]))
    labels = section.labels
    h, w = labels.shape
    ppm = MM / section.m_per_px
    mastic = labels == 1
    stone = labels == 2

    def field(sx: float, sy: float) -> np.ndarray:
        n = rng.standard_normal((h, w)).astype(np.float32)
        return cv2.GaussianBlur(n, (0, 0), sigmaX=sx, sigmaY=sy)

    def top_share(f: np.ndarray, where: np.ndarray, share: float) -> np.ndarray:
        if share <= 0 or not where.any():
            return np.zeros((h, w), bool)
        return (f > np.quantile(f[where], 1.0 - share)) & where

    white = top_share(field(speckle_px, speckle_px), mastic, mastic_white)
    # black fines (fine aggregate below the coarse size) in the mastic
    grains = top_share(field(0.2 * ppm, 0.2 * ppm), mastic, fines)
    white &= ~grains
    # faint streaks in the stones (elongated along a random direction per image)
    angle = float(rng.uniform(0, 180))
    f = field(2.5, 0.6)
    rot = cv2.getRotationMatrix2D((w / 2, h / 2), angle, 1.0)
    f = cv2.warpAffine(f, rot, (w, h), borderMode=cv2.BORDER_REFLECT)
    white |= top_share(f, stone | grains, stone_white)
    return np.where(white, 255, 0).astype(np.uint8)
