"""Pixel-level helpers of the segmentation: checks, channels, denoising, thresholds,
illumination flattening, detection and refinement, morphology."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...errors import ImageError
from ...units import MM
from ..io import check_pixel_size
from ..texture import local_mean
from .params import SegmentParams

__all__: list[str] = []


def _check_scale(m_per_px: Any, who: str) -> float:
    try:
        v = float(m_per_px)
    except (TypeError, ValueError):
        raise ImageError(f"{who}: m_per_px must be a positive number, got {m_per_px!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ImageError(f"{who}: m_per_px must be a positive number, got {m_per_px!r}")
    return check_pixel_size(v, who)



def _kernel_radius_px(r_mm: float, m_per_px: float, shape: tuple[int, int], name: str) -> int:
    """A morphology radius in mm as whole pixels, refused when larger than half the
    image's smaller side (the kernel would be bigger than the image)."""
    r = _mm_to_px(r_mm, m_per_px)
    limit = max(1, min(shape[:2]) // 2)
    if r > limit:
        raise ImageError(
            f"segment(): {name}={r_mm:g} mm is {r} px at {m_per_px / MM:.4g} mm/px, larger than half "
            f"the image ({limit} px); give a radius below {limit * m_per_px / MM:.4g} mm"
        )
    return r



def _check_image(image: Any, who: str) -> np.ndarray:
    if not isinstance(image, np.ndarray):
        raise ImageError(f"{who}: image must be a numpy array, got {type(image).__name__}")
    if image.size == 0:
        raise ImageError(f"{who}: image is empty (shape {image.shape})")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[..., 0]
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (3, 4))):
        raise ImageError(f"{who}: image must be (H, W) grey or (H, W, 3|4) colour, got shape {image.shape}")
    if min(image.shape[:2]) < 8:
        raise ImageError(f"{who}: image of {image.shape[1]} x {image.shape[0]} px is too small to segment")
    if image.dtype == bool:  # a binary scan given as a boolean array: white = True
        return image.astype(np.uint8) * np.uint8(255)
    if not np.issubdtype(image.dtype, np.number):
        raise ImageError(f"{who}: image must be numeric (bool, uint8, uint16 or float), got {image.dtype}")
    return image



def _to_unit_float(image: np.ndarray) -> np.ndarray:
    if image.dtype == np.uint8:
        return image.astype(np.float32) / 255.0
    if image.dtype == np.uint16:
        return image.astype(np.float32) / 65535.0
    if np.issubdtype(image.dtype, np.integer):
        info = np.iinfo(image.dtype)
        return ((image.astype(np.float64) - info.min) / (info.max - info.min)).astype(np.float32)
    out = image.astype(np.float32)
    if not np.isfinite(out).all():
        raise ImageError("image has NaN or infinite pixels")
    if out.min() < 0 or out.max() > 1:
        lo, hi = float(out.min()), float(out.max())
        out = (out - lo) / (hi - lo) if hi > lo else np.zeros_like(out)
    return out



def _channel(image: np.ndarray, channel: str) -> np.ndarray:
    """One intensity channel as float32 in 0-1."""
    import cv2

    f = _to_unit_float(image)
    if f.ndim == 2:
        if channel == "S":
            raise ImageError("segment(): channel 'S' (saturation) needs a colour image; this one is grey")
        return np.ascontiguousarray(f)
    rgb = np.ascontiguousarray(f[..., :3])
    if channel == "gray":
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    if channel in "RGB":
        return np.ascontiguousarray(rgb[..., "RGB".index(channel)])
    if channel == "L":
        return np.ascontiguousarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab)[..., 0] / 100.0)
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    return np.ascontiguousarray(hsv[..., 2] if channel == "V" else hsv[..., 1])



def _denoise(x: np.ndarray, params: SegmentParams) -> np.ndarray:
    import cv2

    if params.median_px > 1:
        k = int(params.median_px)
        if k <= 5:
            x = cv2.medianBlur(x.astype(np.float32), k)
        else:  # OpenCV needs 8-bit input for larger apertures
            x = cv2.medianBlur(np.round(x * 255).astype(np.uint8), k).astype(np.float32) / 255.0
    if params.gaussian_sigma_px > 0:
        x = cv2.GaussianBlur(x, (0, 0), float(params.gaussian_sigma_px))
    if params.bilateral_px > 0:
        d = int(params.bilateral_px)
        x = cv2.bilateralFilter(x.astype(np.float32), d, 0.1, max(d / 2.0, 1.0))
    return x.astype(np.float32)



def _otsu(values: np.ndarray, bins: int = 256) -> float:
    """Otsu's threshold of values in 0-1 (between-class variance maximum)."""
    hist, edges = np.histogram(values, bins=bins, range=(0.0, 1.0))
    hist = hist.astype(np.float64)
    centres = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(hist)
    w1 = w0[-1] - w0
    m0 = np.cumsum(hist * centres)
    mt = m0[-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        mu0 = m0 / w0
        mu1 = (mt - m0) / w1
        between = w0 * w1 * (mu0 - mu1) ** 2
    between[~np.isfinite(between)] = -1
    i = int(np.argmax(between))
    # the maximum can be a plateau: take its middle
    top = np.flatnonzero(between >= between[i] * (1 - 1e-12))
    i_mid = top[len(top) // 2] if len(top) and top[-1] - top[0] == len(top) - 1 else i
    return float(edges[i_mid + 1])



def _poly_terms(u: np.ndarray, v: np.ndarray, degree: int) -> list[np.ndarray]:
    terms = []
    for total in range(1, degree + 1):
        for j in range(total + 1):
            terms.append(u ** (total - j) * v ** j)
    return terms



def _flatten(x: np.ndarray, spec: np.ndarray, degree: int, *, matrix_of, matrix_dark: bool,
             m_per_px: float) -> np.ndarray:
    """Divide out a smooth multiplicative illumination field fitted to the matrix.

    The binder-rich matrix is the one phase of uniform tone (stones differ from one
    another), so the field is fitted to it alone. The image is cut into tiles of
    about 2.5 mm; each tile gives a robust local matrix level, and ``log(level)`` is
    fitted by a polynomial of total degree ``degree`` in x, y, trimming outlying
    tiles (asymmetrically: a tile covered by a stone reads too light). The first
    pass needs no segmentation: the matrix being the darker phase, a tile's 20th
    percentile is its matrix level if it holds matrix at all. Two more passes use
    ``matrix_of(corrected image)`` (pixels away from detected aggregate) and the
    40th percentile of those (light speckle of fines lies above it).
    """
    h, w = x.shape
    tile = int(np.clip(round(2.5 * MM / m_per_px), 8, max(8, max(h, w) // 6)))
    ny, nx = max(1, h // tile), max(1, w // tile)
    if ny * nx < 6:
        return x
    half = 0.5 * max(h, w)
    ty = (np.arange(ny) * tile + 0.5 * tile - 0.5 * h) / half
    tx = (np.arange(nx) * tile + 0.5 * tile - 0.5 * w) / half
    vv, uu = np.meshgrid(ty, tx, indexing="ij")
    design_all = np.column_stack([np.ones(ny * nx)] + _poly_terms(uu.ravel(), vv.ravel(), degree))
    n_terms = design_all.shape[1]
    floor = 1e-3
    sign = 1.0 if matrix_dark else -1.0  # + residual = "reads like a stone"
    field = np.ones_like(x)
    for it in range(3):
        xc = x / field
        if it == 0:
            is_mat = spec
            pct = 20.0 if matrix_dark else 80.0
        else:
            is_mat = matrix_of(xc) & spec
            pct = 40.0 if matrix_dark else 60.0
        if matrix_dark:
            # air voids and pits (far darker than any lighting makes the matrix) are not
            # the matrix's level
            is_mat = is_mat & (xc > 0.45 * float(np.percentile(xc[spec], 25)))
        is_mat = is_mat[: ny * tile, : nx * tile]
        blocks = np.where(is_mat, xc[: ny * tile, : nx * tile], np.nan)
        blocks = blocks.reshape(ny, tile, nx, tile).transpose(0, 2, 1, 3).reshape(ny * nx, tile * tile)
        count = np.count_nonzero(is_mat.reshape(ny, tile, nx, tile), axis=(1, 3)).ravel()
        good = count >= 0.15 * tile * tile
        if good.sum() < 2 * n_terms:
            break
        level = _row_percentile(blocks[good], count[good], pct)
        logl = np.zeros(ny * nx)
        logl[good] = np.log(np.maximum(level, 0) + floor)
        keep = good.copy()
        sol, *_ = np.linalg.lstsq(design_all[keep], logl[keep], rcond=None)
        for _trim in range(6):
            resid = sign * (logl - design_all @ sol)
            r = resid[keep]
            sig = 1.4826 * np.median(np.abs(r - np.median(r))) + 1e-6
            new_keep = good & (resid < 2.0 * sig) & (resid > -3.0 * sig)
            if new_keep.sum() < 2 * n_terms or np.array_equal(new_keep, keep):
                break
            keep = new_keep
            sol, *_ = np.linalg.lstsq(design_all[keep], logl[keep], rcond=None)
        coef = sol.copy()
        coef[0] = 0.0
        field = _eval_field(coef, degree, h, w, half, h, w).astype(np.float32)
    return (x / field).astype(np.float32)



def _eval_field(coef: np.ndarray, degree: int, rows: int, cols: int, half: float,
                h: int, w: int) -> np.ndarray:
    """exp(polynomial) on a grid of ``rows`` x ``cols`` pixel centres of an h x w image."""
    uu = (np.arange(cols, dtype=np.float64) + 0.5 - 0.5 * w) / half
    vv = (np.arange(rows, dtype=np.float64) + 0.5 - 0.5 * h) / half
    field = np.zeros((rows, cols), np.float64)
    k = 1
    for total in range(1, degree + 1):
        for j in range(total + 1):
            field += coef[k] * np.outer(vv ** j, uu ** (total - j))
            k += 1
    return np.exp(field)



def _detect(x: np.ndarray, spec: np.ndarray, min_area_px: float,
            max_hole_px: float, k_sigma: float = 4.0) -> tuple[np.ndarray, float, float, float]:
    """Matrix-anchored detection of particles (``x`` normalised, aggregate lighter).

    The matrix level ``m`` is the mode of the pixels below Otsu's threshold and its
    spread ``s`` is read off the dark side of that mode's peak, from its half-height
    width (speckle of fines and stones only lie above it). Particles are detected at ``m + 4 s`` (no higher than
    Otsu's threshold and at least 0.05 above ``m``), so that dark stones are found
    too; holes are filled and specks below the minimum area dropped. Returns the
    mask, the detection threshold and ``m``.
    """
    vals = x[spec]
    t_otsu = _otsu(vals)
    if np.mean(vals <= t_otsu) < 0.15:
        # a small dark class (air voids, pits) split off: the matrix lies above it
        t_otsu = _otsu(np.clip((vals[vals > t_otsu] - t_otsu) / max(1.0 - t_otsu, 1e-6), 0, 1)) \
            * max(1.0 - t_otsu, 1e-6) + t_otsu
    low = vals[vals <= t_otsu]
    if low.size < 100:
        return (x > t_otsu) & spec, t_otsu, float(np.median(low)) if low.size else 0.0, 0.0
    hist, edges = np.histogram(low, bins=128, range=(0.0, max(t_otsu, 1e-3)))
    hist = np.convolve(hist, np.ones(5) / 5.0, mode="same")
    k = int(np.argmax(hist))
    m = float(0.5 * (edges[k] + edges[k + 1]))
    # spread from the half-height width on the dark side of the peak (robust to a
    # few very dark pixels, e.g. background left inside the specimen mask)
    left = np.flatnonzero(hist[: k + 1] < 0.5 * hist[k])
    if left.size:
        j = int(left[-1])
        frac = (0.5 * hist[k] - hist[j]) / max(hist[j + 1] - hist[j], 1e-12)
        hwhm = (k - (j + frac)) * (edges[1] - edges[0])
    else:
        hwhm = m - float(edges[0])
    s = max(float(hwhm) / 1.1774, 0.0)
    t_det = float(min(t_otsu, max(m + k_sigma * s, m + 0.05)))
    det = (x > t_det) & spec
    if max_hole_px > 0:
        det = _fill_holes(det, spec, max_hole_px)
    det = _remove_small(det, min_area_px)
    return det, t_det, m, s



def _refine(det: np.ndarray, x: np.ndarray, m: float, t_det: float, edge: float = 0.5,
            tone_px: float | None = None,
            tone_map: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Move each detected particle's boundary to the level ``edge`` of the way (half-way
    by default) from the matrix ``m`` to the particle's own tone, where a blurred edge
    between the two lies (a global threshold puts light stones' edges outside and
    dark stones' edges inside their true outline).

    The tone is the particle's median; with ``tone_px`` it is the local mean of the
    particle's interior (its pixels 2 px from its edge) within a Gaussian of that
    many pixels, so that a dark stone touching a light one in the detection keeps
    its own level (the median of the pair would erase it). ``tone_map`` (as returned
    by an earlier call) skips computing it. Returns the mask and the tone map."""
    import cv2

    if tone_map is not None:
        return det & (x > np.maximum(m + edge * (tone_map - m), t_det)), tone_map
    n, lab = cv2.connectedComponents(det.astype(np.uint8), connectivity=4)
    if n <= 1:
        return det, np.full(det.shape, np.inf, np.float32)
    core = cv2.erode(det.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    tone_core, n_core = _grouped_median(x[core], lab[core], n)
    tone_all, _ = _grouped_median(x[det], lab[det], n)
    tone = np.where(n_core >= 20, tone_core, tone_all)
    tone_map = tone[lab]
    known = det
    if tone_px is not None and core.any():
        near = local_mean(core.astype(np.float32), tone_px) > 0.05
        tone_map = np.where(near, local_mean(x, tone_px, core), tone_map)
        known = det | near
    tone_map = np.where(known, tone_map, np.inf).astype(np.float32)
    t_map = np.maximum(m + edge * (tone_map - m), t_det)
    return det & (x > t_map), tone_map



def _row_percentile(rows: np.ndarray, counts: np.ndarray, pct: float) -> np.ndarray:
    """Percentile of each row of ``rows`` ignoring NaNs (``counts`` non-NaN per row),
    nearest-rank; much faster than ``np.nanpercentile`` along an axis."""
    srt = np.sort(rows, axis=1)  # NaNs sort last
    k = np.clip(np.round(pct / 100.0 * (counts - 1)).astype(int), 0, rows.shape[1] - 1)
    return np.take_along_axis(srt, k[:, None], axis=1)[:, 0]



def _grouped_median(values: np.ndarray, labels: np.ndarray, n: int,
                    bins: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """Median of ``values`` (in 0-1) per label 0..n-1, to 1/``bins``, and the count
    per label (median 0 where the count is 0)."""
    q = np.clip((values * bins).astype(np.int64), 0, bins - 1)
    hist = np.bincount(labels.astype(np.int64) * bins + q, minlength=n * bins).reshape(n, bins)
    count = hist.sum(axis=1)
    cum = np.cumsum(hist, axis=1)
    k = np.argmax(cum >= (0.5 * count)[:, None], axis=1)
    return (k + 0.5) / bins, count



def _mm_to_px(r_mm: float, m_per_px: float) -> int:
    return int(round(r_mm * MM / m_per_px))



def _disk_area_px(d_mm: float, m_per_px: float) -> float:
    r_px = 0.5 * d_mm * MM / m_per_px
    return math.pi * r_px * r_px



def _disk(r: int) -> np.ndarray:
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    return ((xx * xx + yy * yy) <= (r + 0.5) ** 2).astype(np.uint8)



def _fill_holes(agg: np.ndarray, spec: np.ndarray, max_area_px: float) -> np.ndarray:
    """Fill non-aggregate pockets of the specimen that touch neither the image border
    nor the outside, are enclosed by a single aggregate, and are smaller than
    ``max_area_px``."""
    import cv2

    holes_cand = (~agg) & spec
    # aggregates are 4-connected, so the pockets between them are 8-connected
    n, lab, stats, _ = cv2.connectedComponentsWithStats(holes_cand.astype(np.uint8), connectivity=8)
    if n <= 1:
        return agg.copy()
    fill = np.ones(n, bool)
    fill[0] = False
    border = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
    fill[np.unique(border)] = False
    if not spec.all():
        near_out = cv2.dilate((~spec).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        fill[np.unique(lab[near_out])] = False
    fill &= stats[:, cv2.CC_STAT_AREA] < max_area_px
    if not fill.any():
        return agg.copy()
    # a hole must be enclosed by one aggregate: its 8-neighbour ring has one label
    _, alab = cv2.connectedComponents(agg.astype(np.uint8), connectivity=4)
    cand_ids = np.flatnonzero(fill)
    for hid in cand_ids:
        x, y, bw, bh = stats[hid, :4]
        y0, y1, x0, x1 = max(y - 1, 0), y + bh + 1, max(x - 1, 0), x + bw + 1
        hole = lab[y0:y1, x0:x1] == hid
        grown = cv2.dilate(hole.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & ~hole
        around = np.unique(alab[y0:y1, x0:x1][grown])
        around = around[around > 0]
        if len(around) != 1:
            fill[hid] = False
    return agg | fill[lab]



def _remove_small(agg: np.ndarray, min_area_px: float) -> np.ndarray:
    import cv2

    if min_area_px <= 1:
        return agg.copy()
    n, lab, stats, _ = cv2.connectedComponentsWithStats(agg.astype(np.uint8), connectivity=4)
    keep = stats[:, cv2.CC_STAT_AREA] >= min_area_px
    keep[0] = False
    return keep[lab]
