"""Texture features of a section image, and the scale to read them at.

Some scans cannot be segmented by tone: a black-and-white scan of a core has black
stones with faint white streaks in a mastic of salt-and-pepper speckle, and the two
phases differ only in the *density* of white pixels. :func:`speckle_statistics`
measures, from the image's own autocorrelation, how much of its variance is
pixel-scale speckle and over how many pixels the speckle decorrelates;
:func:`feature_scale_px` turns that into the Gaussian scale at which a local mean
averages the speckle out while keeping the stones' edges; :func:`local_mean` and
:func:`local_std` are those features, normalised within the specimen so that the
surround does not bleed in. All functions take float arrays and return new ones;
lengths are in pixels.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = ["SpeckleStats", "speckle_statistics", "feature_scale_px", "local_mean", "local_std",
           "MAX_SIGMA_PX"]

#: the largest Gaussian scale (px) any feature is computed at, whatever the image
MAX_SIGMA_PX = 64.0


@dataclass(frozen=True)
class SpeckleStats:
    """What the autocorrelation of an image says about its speckle.

    ``speckle_share``: share of the variance that decorrelates within a few pixels
    (0 for a smooth scan, ~0.8 for a binary speckled one); ``length_px``: lag at
    which that fast part has fallen to 1/e; ``area_px2``: its correlation area (sum
    of the normalised fast part over the 2D lags); ``acf``: the radially averaged
    autocorrelation at lags 0, 1, 2, ... px."""

    speckle_share: float
    length_px: float
    area_px2: float
    acf: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["acf"] = [round(float(v), 4) for v in self.acf]
        return d


def speckle_statistics(x: np.ndarray, spec: np.ndarray, max_lag: int = 12,
                       crop_px: int = 512) -> SpeckleStats:
    """Autocorrelation statistics of ``x`` (float, 2D) within the boolean mask
    ``spec``, from a central crop of at most ``crop_px`` square (FFT, normalised by
    the mask's own autocorrelation). The slow part (the phases' structure) is the
    straight line fitted to the autocorrelation at lags ``max_lag/2 .. max_lag``,
    extrapolated to lag 0; the speckle share is what lies above it at lag 0."""
    h, w = x.shape
    c = int(min(h, w, crop_px))
    y0, x0 = (h - c) // 2, (w - c) // 2
    sub = x[y0:y0 + c, x0:x0 + c].astype(np.float64)
    m = spec[y0:y0 + c, x0:x0 + c]
    if m.sum() < 64:
        m = np.ones_like(m)
    v = np.where(m, sub - sub[m].mean(), 0.0)
    shape = (2 * c, 2 * c)
    a = np.fft.irfft2(np.abs(np.fft.rfft2(v, s=shape)) ** 2, s=shape)
    n = np.fft.irfft2(np.abs(np.fft.rfft2(m.astype(np.float64), s=shape)) ** 2, s=shape)
    a = a / np.maximum(n, 1.0)
    if a[0, 0] <= 0:
        return SpeckleStats(0.0, 0.0, 0.0, (1.0,))
    a = a / a[0, 0]
    max_lag = int(min(max_lag, c // 4))
    lags = np.arange(max_lag + 1)
    acf = np.array([1.0] + [0.25 * (a[k, 0] + a[0, k] + a[-k, 0] + a[0, -k]) for k in lags[1:]])
    half = max(2, max_lag // 2)
    slope, icpt = np.polyfit(lags[half:], acf[half:], 1)
    icpt = float(min(max(icpt, 0.0), 1.0))
    share = 1.0 - icpt
    if share < 1e-3:
        return SpeckleStats(0.0, 0.0, 0.0, tuple(acf.tolist()))
    fast = (acf - (icpt + slope * lags)) / share
    below = np.flatnonzero(fast < 1.0 / math.e)
    if below.size:
        k = int(below[0])
        f0, f1 = fast[k - 1], fast[k]
        length = (k - 1) + (f0 - 1.0 / math.e) / max(f0 - f1, 1e-9)
    else:
        length = float(max_lag)
    # correlation area: the fast part over the 2D lags (radial line model for the slow part)
    r = int(min(max_lag, math.ceil(4 * length) + 2))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    a2 = a[yy % shape[0], xx % shape[1]]
    rad = np.hypot(yy, xx)
    fast2 = np.clip((a2 - (icpt + slope * rad)) / share, 0.0, None)
    return SpeckleStats(float(share), float(length), float(fast2.sum()), tuple(acf.tolist()))


def feature_scale_px(stats: SpeckleStats, *, k: float = 4.0, min_px: float = 0.7,
                     max_px: float = MAX_SIGMA_PX) -> float:
    """The Gaussian scale (sigma, px) of a local mean that averages the speckle down
    to ``1/k`` of half the phases' contrast.

    With a speckle share ``S`` of the variance and correlation area ``A``, the
    speckle's variance after a Gaussian of sigma ``s`` is about ``S A / (4 pi s^2)``
    of the total, while the phases' contrast is about ``2 sqrt(1 - S)`` of the total
    standard deviation (two phases in similar shares). Solving for half the contrast
    = ``k`` speckle standard deviations gives ``s = k sqrt(S A / (4 pi (1 - S)))``,
    bounded to ``[min_px, max_px]``."""
    s_share = min(max(stats.speckle_share, 0.0), 0.999)
    if s_share <= 0:
        return float(min_px)
    s = k * math.sqrt(s_share * max(stats.area_px2, 1.0) / (4.0 * math.pi * (1.0 - s_share)))
    return float(min(max(s, min_px), max_px))


def _blur(x: np.ndarray, sigma: float) -> np.ndarray:
    import cv2

    sigma = float(min(sigma, MAX_SIGMA_PX))
    return cv2.GaussianBlur(x.astype(np.float32), (0, 0), sigma, borderType=cv2.BORDER_REFLECT)


def local_mean(x: np.ndarray, sigma: float, mask: np.ndarray | None = None) -> np.ndarray:
    """Gaussian-weighted local mean of ``x`` at scale ``sigma`` (px, at most
    :data:`MAX_SIGMA_PX`), over the pixels of ``mask`` only (normalised
    convolution; pixels outside the mask get the value their neighbourhood in the
    mask gives)."""
    if mask is None or mask.all():
        return _blur(x, sigma)
    m = mask.astype(np.float32)
    num = _blur(np.where(mask, x, 0.0), sigma)
    den = _blur(m, sigma)
    return np.where(den > 1e-3, num / np.maximum(den, 1e-3), 0.0).astype(np.float32)


def local_std(x: np.ndarray, sigma: float, mask: np.ndarray | None = None) -> np.ndarray:
    """Gaussian-weighted local standard deviation of ``x`` at scale ``sigma`` (px)."""
    mu = local_mean(x, sigma, mask)
    mu2 = local_mean(x.astype(np.float32) ** 2, sigma, mask)
    return np.sqrt(np.clip(mu2 - mu * mu, 0.0, None)).astype(np.float32)
