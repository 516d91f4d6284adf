"""Finding the specimen (the section's outline) in an image: :func:`detect_specimen`."""

from __future__ import annotations

import math

import numpy as np

from ...errors import ImageError
from ...units import MM
from .params import _SPECIMEN_MODES
from .pixels import _channel, _check_image, _check_scale, _disk, _otsu, _poly_terms, _remove_small

__all__ = ['detect_specimen']


def detect_specimen(image: np.ndarray, m_per_px: float, mode: str = "auto") -> np.ndarray:
    """Boolean mask of the specimen in a scan (True inside).

    ``mode='auto'`` looks for a uniform background (dark or light) touching the image
    border and clearly outside the specimen's grey levels; if there is none the whole
    image is the specimen. The specimen is then the convex outline of everything that
    differs from the background, replaced by a fitted circle when it is round.
    ``'circle'`` and ``'hull'`` force that shape; ``'none'`` returns all True.
    """
    if mode not in _SPECIMEN_MODES:
        raise ImageError(f"detect_specimen(): mode must be one of {', '.join(_SPECIMEN_MODES)}, got {mode!r}")
    m_per_px = _check_scale(m_per_px, "detect_specimen()")
    image = _check_image(image, "detect_specimen()")
    return _specimen(image, _channel(image, "gray"), m_per_px, mode)



def _specimen(image: np.ndarray, gray: np.ndarray, m_per_px: float, mode: str) -> np.ndarray:
    """See detect_specimen().

    The background is modelled from the image border: a smooth (quadratic) level
    fitted robustly to the border ring, so vignetting over a light scanner lid is
    allowed. Everything that differs from that level by more than a margin (4 % of
    the image's range, or 5x the border noise) is content; the specimen is the convex
    hull of the content, or a circle fitted to it when it is round. In ``'auto'`` mode
    a background is accepted only if the border is mostly background-like, the hull
    leaves some of the image out but covers at least a fifth of it, hardly anything inside the hull looks like the
    background, and the matrix just inside the specimen's rim is clearly darker or
    lighter than the background there (a window cut inside a section has matrix,
    not background, along its border).
    """
    import cv2

    h, w = gray.shape
    full = np.ones((h, w), bool)
    if mode == "none":
        return full
    if image.ndim == 3 and image.shape[2] == 4 and mode == "auto":
        alpha = image[..., 3]
        if alpha.min() == 0 and alpha.max() > 0:
            return alpha > 0
    px_per_mm = MM / m_per_px
    s = cv2.medianBlur(gray.astype(np.float32), 3)
    s = _blur_large(s, max(1.0, 0.1 * px_per_mm))
    s2 = _blur_large(s, max(1.5, 0.5 * px_per_mm))
    p1, p99 = np.percentile(s[:: max(1, h // 512), :: max(1, w // 512)], [1, 99])
    rng = float(p99 - p1)
    if rng <= 1e-6:
        return full
    # --- background level model from the border ring
    b = max(2, int(round(0.01 * min(h, w))))
    ring = np.zeros((h, w), bool)
    ring[:b] = ring[-b:] = True
    ring[:, :b] = ring[:, -b:] = True
    ry, rx = np.nonzero(ring)
    sub = slice(None, None, max(1, len(ry) // 20000))
    ry, rx = ry[sub], rx[sub]
    half = 0.5 * max(h, w)
    design = np.column_stack([np.ones(len(ry))] + _poly_terms((rx - 0.5 * w) / half, (ry - 0.5 * h) / half, 2))
    val = s2[ry, rx].astype(np.float64)
    keep = np.ones(len(val), bool)
    for _ in range(4):
        coef, *_ = np.linalg.lstsq(design[keep], val[keep], rcond=None)
        resid = val - design @ coef
        sig = 1.4826 * np.median(np.abs(resid[keep] - np.median(resid[keep]))) + 1e-6
        new_keep = np.abs(resid) < 2.5 * sig
        if new_keep.sum() < 0.3 * len(val):
            break
        keep = new_keep
    noise = s[ry, rx] - s2[ry, rx]
    spread = float(1.4826 * np.median(np.abs(resid))) + float(1.4826 * np.median(np.abs(noise)))
    margin = max(0.04 * rng, 5.0 * spread)
    bg_like_border = float(np.mean(np.abs(resid) < margin))
    if mode == "auto" and (bg_like_border < 0.6 or spread > 0.05 * rng):
        return full
    uu = (np.arange(w, dtype=np.float64) + 0.5 - 0.5 * w) / half
    vv = (np.arange(h, dtype=np.float64) + 0.5 - 0.5 * h) / half
    ref = (coef[0] + coef[1] * uu[None, :] + coef[2] * vv[:, None] + coef[3] * uu[None, :] ** 2
           + coef[4] * np.outer(vv, uu) + coef[5] * vv[:, None] ** 2).astype(np.float32)
    min_px = max(4.0, 0.25 * px_per_mm ** 2)  # specks of dust below 0.25 mm^2 are ignored
    hull = _content_hull(np.abs(s - ref) > margin, min_px)
    if hull is None:
        return full
    hull_mask = np.zeros((h, w), np.uint8)
    cv2.fillPoly(hull_mask, [hull], 1)
    r_cap = max(3, min(h, w) // 8)  # kernels never outgrow the image
    r1 = min(max(1, int(round(0.3 * px_per_mm))), r_cap)
    r2 = min(max(r1 + 2, int(round(3.0 * px_per_mm))), r_cap + 2)
    annulus = cv2.erode(hull_mask, _disk(r1)).astype(bool) & ~cv2.erode(hull_mask, _disk(r2)).astype(bool)
    if annulus.sum() < 50:
        return full if mode == "auto" else hull_mask.astype(bool)
    if mode == "auto":
        # a scanned specimen fills much of the frame (not 99.5 %: then it is all specimen)
        if not 0.2 <= hull_mask.mean() <= 0.995:
            return full
        # inside a real specimen next to nothing looks like the background; a
        # "background" that is also found between the stones is the matrix
        inner = cv2.erode(hull_mask, _disk(r1)).astype(bool)
        if np.mean(np.abs(s[inner] - ref[inner]) <= margin) > 0.1:
            return full
    # the matrix level just inside the rim (the mode: stones there vary, binder not)
    hist, edges = np.histogram(s[annulus], bins=64, range=(float(p1), float(p99)))
    k = int(np.argmax(hist))
    ref_rim = float(np.mean(ref[annulus]))
    rim_step = 0.5 * (edges[k] + edges[k + 1]) - ref_rim
    rim_dark = float(np.percentile(s[annulus], 20)) - ref_rim
    if mode == "auto" and min(abs(rim_step), abs(rim_dark)) < max(6.0 * spread, 0.03 * rng):
        return full  # "background" as dark as the matrix just inside: it is matrix
    # place the outline where the edge is half-way from background to matrix
    if abs(rim_step) > 3.0 * spread:
        better = _content_hull((np.abs(s - ref) > 0.5 * abs(rim_step)) & hull_mask.astype(bool), min_px)
        if better is not None:
            hull = better
            hull_mask = np.zeros((h, w), np.uint8)
            cv2.fillPoly(hull_mask, [hull], 1)
    return _hull_or_circle(hull, h, w, mode)



def _hull_or_circle(hull: np.ndarray, h: int, w: int, mode: str) -> np.ndarray:
    """The specimen mask from its convex outline ``hull`` (``(N, 2)`` x, y): a circle
    fitted to the outline when ``mode`` is ``'circle'``, or ``'auto'`` and the circle
    matches the outline (IoU > 0.97), else the outline's inside."""
    import cv2

    hull_mask = np.zeros((h, w), np.uint8)
    cv2.fillPoly(hull_mask, [hull.astype(np.int32)], 1)
    # fillPoly includes the outline's own pixels: take the outline one pixel in
    hull_mask = cv2.erode(hull_mask, np.ones((3, 3), np.uint8)).astype(bool)
    hv = hull.astype(np.float64)
    seg = np.roll(hv, -1, axis=0) - hv
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    n_s = np.maximum(1, np.ceil(lengths / 2.0)).astype(int)
    samp = np.concatenate([hv[i] + np.outer(np.arange(n_s[i]) / n_s[i], seg[i]) for i in range(len(hv))])
    cx, cy, r = _fit_circle(samp[:, 0], samp[:, 1])
    yy, xx = np.ogrid[0:h, 0:w]
    circle = ((xx - cx) ** 2 + (yy - cy) ** 2) <= r * r
    inter = np.count_nonzero(circle & hull_mask)
    union = np.count_nonzero(circle | hull_mask)
    iou = inter / union if union else 0.0
    if mode == "circle" or (mode == "auto" and iou > 0.97):
        return circle
    return hull_mask



def _rim_circle(pieces: np.ndarray, approx: np.ndarray, h: int, w: int) -> np.ndarray | None:
    """A circle fitted to the outer edge of ``pieces`` (the matrix network) where it
    runs along the rim: points of its outer contour are kept only while within 1.5 px
    outside / 3 px inside the current fit (dips around stones cut by the rim drop
    out), three times; used only when ``approx`` (the first outline) is a circle.
    Fits the mean of the noisy edge, not its outermost excursions."""
    import cv2

    a = approx.astype(np.uint8)
    cnts, _ = cv2.findContours(a, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cnts:
        return None
    big = max(cnts, key=cv2.contourArea).reshape(-1, 2).astype(np.float64)
    cx0, cy0, r0 = _fit_circle(big[:, 0], big[:, 1])
    if r0 <= 0 or abs(math.pi * r0 * r0 - float(a.sum())) > 0.05 * float(a.sum()):
        return None  # the first outline is not round
    filled = cv2.morphologyEx(pieces.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8))
    cnts, _ = cv2.findContours(filled, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    pts = np.concatenate([c.reshape(-1, 2) for c in cnts]).astype(np.float64)
    cx, cy, r = cx0, cy0, r0
    for _ in range(3):
        d = np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r
        keep = (d > -3.0) & (d < 1.5 + 0.02 * r)
        if keep.sum() < 50:
            return None
        cx, cy, r = _fit_circle(pts[keep, 0], pts[keep, 1])
    yy, xx = np.ogrid[0:h, 0:w]
    return ((xx - cx) ** 2 + (yy - cy) ** 2) <= (r + 0.5) ** 2



def _specimen_texture(f0: np.ndarray, m_per_px: float, mode: str, min_area_px: float) -> np.ndarray:
    """The specimen in a texture feature image ``f0`` (local mean), where the surround
    may have the tone of one phase (black stones on a black surround).

    A surround exists when at least 90 % of a border ring (1 % of the image) lies
    within a tenth of the feature's range of the ring's median. Its phase is the
    class (Otsu split of ``f0``) of that level; the specimen is the convex outline
    of the other phase's coarse pieces (the matrix network reaches the rim all
    round), or, when that is round, the circle fitted to the network's outer edge
    along the rim (see :func:`_rim_circle`)."""
    h, w = f0.shape
    full = np.ones((h, w), bool)
    if mode == "none":
        return full
    b = max(2, int(round(0.01 * min(h, w))))
    ring = np.zeros((h, w), bool)
    ring[:b] = ring[-b:] = True
    ring[:, :b] = ring[:, -b:] = True
    p1, p99 = np.percentile(f0[:: max(1, h // 512), :: max(1, w // 512)], [1, 99])
    level = float(np.median(f0[ring]))
    uniform = float(np.mean(np.abs(f0[ring] - level) < 0.1 * max(p99 - p1, 1e-6)))
    if mode == "auto" and uniform < 0.9:
        return full
    sub = f0[:: max(1, h // 512), :: max(1, w // 512)]
    lo, hi = float(sub.min()), float(sub.max())
    t = lo + (hi - lo) * _otsu((sub - lo) / max(hi - lo, 1e-9))
    other = (f0 > t) if level <= t else (f0 <= t)
    pieces = _remove_small(other, min_area_px)
    hull = _content_hull(pieces, min_area_px)
    if hull is None:
        return full
    spec = _hull_or_circle(hull, h, w, mode)
    if mode in ("auto", "circle") and spec is not None:
        circle = _rim_circle(pieces, spec, h, w)
        if circle is not None:
            spec = circle
    if mode == "auto" and not 0.2 <= spec.mean() <= 0.995:
        return full
    return spec



def _content_hull(content: np.ndarray, min_px: float) -> np.ndarray | None:
    """Convex hull ``(N, 2)`` int32 of the pieces of ``content`` of at least
    ``min_px`` pixels, or None."""
    import cv2

    n, lab, stats, _ = cv2.connectedComponentsWithStats(content.astype(np.uint8), connectivity=8)
    keep = stats[:, cv2.CC_STAT_AREA] >= min_px
    keep[0] = False
    if not keep.any():
        return None
    pts = []
    for i in np.flatnonzero(keep):
        x, y, bw, bh = stats[i, :4]
        piece = (lab[y:y + bh, x:x + bw] == i).astype(np.uint8)
        cnts, _ = cv2.findContours(piece, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        pts.extend(c.reshape(-1, 2) + (x, y) for c in cnts)
    return cv2.convexHull(np.concatenate(pts).astype(np.int32)).reshape(-1, 2)



def _blur_large(x: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur; large sigmas on a downsampled copy (same result to the eye)."""
    import cv2

    h, w = x.shape
    if sigma <= 6:
        return cv2.GaussianBlur(x, (0, 0), sigma)
    sigma = min(sigma, 0.5 * max(h, w))  # beyond the image's size a blur is its mean
    f = sigma / 3.0
    small = cv2.resize(x, (max(2, int(w / f)), max(2, int(h / f))), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), 3.0)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)



def _fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Algebraic (Kasa) least-squares circle through points."""
    a = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    (c0, c1, c2), *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = c0 / 2.0, c1 / 2.0
    r = math.sqrt(max(c2 + cx * cx + cy * cy, 0.0))
    return float(cx), float(cy), float(r)
