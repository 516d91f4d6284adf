"""What every segmentation method shares: the size-aware clean-up, the polarity
evidence from the phases' geometry, the confidence record and the probe window."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...errors import ImageError

from ...units import MM
from .params import SegmentParams
from .pixels import _disk, _disk_area_px, _fill_holes, _kernel_radius_px, _remove_small
from .split import split_touching

__all__: list[str] = []


def _cleanup(agg: np.ndarray, spec: np.ndarray, params: SegmentParams, m_per_px: float,
             size_slack_px: float = 0.0) -> np.ndarray:
    """The size-aware clean-up every method ends with: opening and closing
    (``open_mm``, ``close_mm``), filling small holes enclosed by one stone, dropping
    particles finer than ``min_aggregate_size_mm`` (less ``size_slack_px`` of
    equivalent diameter: a method whose outlines are rounded at a scale keeps the
    stones that rounding shrank below the limit), splitting touching stones."""
    import cv2

    d_min_px = params.min_aggregate_size_mm * MM / m_per_px
    d_keep = max(d_min_px - size_slack_px, 0.5 * d_min_px)
    min_area = math.pi * d_keep * d_keep / 4.0
    r_open = _kernel_radius_px(params.open_mm, m_per_px, agg.shape, "open_mm")
    r_close = _kernel_radius_px(params.close_mm, m_per_px, agg.shape, "close_mm")
    if r_open > 0:
        agg = cv2.morphologyEx(agg.astype(np.uint8), cv2.MORPH_OPEN, _disk(r_open)).astype(bool)
    if r_close > 0:
        agg = cv2.morphologyEx(agg.astype(np.uint8), cv2.MORPH_CLOSE, _disk(r_close)).astype(bool)
    agg = agg & spec
    if params.fill_holes:
        agg = _fill_holes(agg, spec, _max_hole_px(params, m_per_px))
    agg = _remove_small(agg, min_area)
    if params.split_touching:
        agg = split_touching(agg, min_radius_px=0.8 * math.sqrt(max(min_area, 1.0) / math.pi),
                             neck_ratio=params.split_neck_ratio)
    return agg



def _max_hole_px(params: SegmentParams, m_per_px: float) -> float:
    if not params.fill_holes:
        return 0.0
    d = params.min_aggregate_size_mm if params.max_hole_mm is None else params.max_hole_mm
    return _disk_area_px(d, m_per_px)



def _separation(a: np.ndarray, b: np.ndarray) -> float:
    """Ashman's D between two samples: |mean difference| / rms of their stds."""
    if a.size < 2 or b.size < 2:
        return 0.0
    sd = math.sqrt(0.5 * (float(a.var()) + float(b.var())))
    return abs(float(a.mean()) - float(b.mean())) / sd if sd > 0 else float("inf")



def _confidence(vi: float, vi_perturbed: list[float], sep_d: float, near_fraction: float) -> dict:
    """The confidence record (see :func:`segment`)."""
    spread = max((abs(v - vi) for v in vi_perturbed), default=0.0)
    stability = float(np.clip(1.0 - spread / 0.05, 0.0, 1.0))
    d = sep_d if math.isfinite(sep_d) else 10.0
    separation = float(np.clip((d - 1.0) / 2.0, 0.0, 1.0))
    return {"figure": stability * separation, "vi_spread": spread,
            "vi_perturbed": [float(v) for v in vi_perturbed], "separation_d": d,
            "near_boundary_fraction": near_fraction, "stability": stability}



def _fraction(agg: np.ndarray, spec: np.ndarray) -> float:
    return float(np.count_nonzero(agg & spec)) / max(int(np.count_nonzero(spec)), 1)



def _polarity_evidence(light: np.ndarray, spec: np.ndarray, min_area_px: float) -> dict:
    """Which of two phases is the aggregate, from their geometry alone.

    For each phase (pieces finer than the coarse limit dropped), ``largest_piece_share``
    (share of its area in its largest 8-connected piece: ~1 for the matrix network)
    and ``solidity`` (area-weighted mean of piece area / convex hull area: ~0.9 for
    compact stones, low for a network). The matrix is the phase with the larger
    ``largest_piece_share - solidity``; ``margin`` is the difference of the two scores.
    """
    import cv2

    out: dict[str, Any] = {}
    score = {}
    for name, mask in (("lighter", light & spec), ("darker", spec & ~light)):
        m = _remove_small(mask, min_area_px).astype(np.uint8)
        n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        areas = stats[1:, cv2.CC_STAT_AREA].astype(np.float64)
        if areas.size == 0:
            out[name] = {"n_pieces": 0, "largest_piece_share": 0.0, "solidity": 1.0}
            score[name] = -1.0
            continue
        cnts, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        hull_area = np.zeros(n)
        for c in cnts:
            x0, y0 = c[0, 0]
            i = lab[y0, x0]
            hull_area[i] += max(cv2.contourArea(cv2.convexHull(c)), 1.0)
        solid = np.clip(areas / np.maximum(hull_area[1:], areas), 0.0, 1.0)
        largest = float(areas.max() / areas.sum())
        solidity = float((solid * areas).sum() / areas.sum())
        out[name] = {"n_pieces": int(areas.size), "largest_piece_share": largest,
                     "solidity": solidity}
        score[name] = largest - solidity
    matrix = "lighter" if score["lighter"] > score["darker"] else "darker"
    out["aggregate_phase"] = "darker" if matrix == "lighter" else "lighter"
    out["margin"] = abs(score["lighter"] - score["darker"])
    out["rule"] = "matrix = phase with the larger largest_piece_share - solidity"
    return out



def _decide_polarity(given: str, evidence: dict) -> tuple[str, list[str]]:
    geo = evidence["aggregate_phase"]
    if given == "auto":
        if min(evidence["lighter"]["n_pieces"], evidence["darker"]["n_pieces"]) == 0:
            # one phase has no coarse piece: the geometry cannot tell; a sawn face's stones
            # are the lighter phase
            evidence["decided_by"] = "default (one phase has no coarse piece): lighter"
            evidence["aggregate_phase"] = "lighter"
            return "lighter", []
        evidence["decided_by"] = "geometry"
        return geo, []
    evidence["decided_by"] = "given"
    warn = []
    if given != geo and evidence["margin"] > 0.2:
        warn.append(f"polarity {given!r} was given, but the geometry says the aggregate is the "
                    f"{geo} phase (margin {evidence['margin']:.2f}); check overlay.png")
    return given, warn


#: largest window (pixels) the confidence's perturbed runs are made on
_PROBE_PX = 1_500_000



def _probe_window(spec: np.ndarray) -> tuple[slice, slice]:
    """The central window, of at most :data:`_PROBE_PX` pixels, of the specimen's
    bounding box (the whole box when it is smaller)."""
    ys, xs = np.nonzero(spec.any(axis=1))[0], np.nonzero(spec.any(axis=0))[0]
    y0, y1, x0, x1 = int(ys[0]), int(ys[-1]) + 1, int(xs[0]), int(xs[-1]) + 1
    h, w = y1 - y0, x1 - x0
    f = min(1.0, math.sqrt(_PROBE_PX / max(h * w, 1)))
    hh, ww = max(8, int(h * f)), max(8, int(w * f))
    cy, cx = y0 + (h - hh) // 2, x0 + (w - ww) // 2
    return slice(cy, cy + hh), slice(cx, cx + ww)



def _two_modes(vals: np.ndarray, bins: int = 512, iters: int = 200) -> tuple[float, float]:
    """The two modes of ``vals``: a two-component Gaussian mixture is fitted by EM to
    their histogram (``bins`` bins over their range; fast on millions of pixels),
    started from the two sides of the median, and each mode is the median of the
    values where that component dominates. Low first."""
    v = np.asarray(vals, dtype=np.float64).ravel()
    lo, hi = float(v.min()), float(v.max())
    if hi - lo < 1e-12:
        return lo, hi
    hist, edges = np.histogram(v, bins=bins, range=(lo, hi))
    c = 0.5 * (edges[:-1] + edges[1:])
    n = hist.astype(np.float64)
    med = float(np.median(v))
    lowside = c <= med
    mu = np.array([np.average(c[lowside], weights=n[lowside] + 1e-12),
                   np.average(c[~lowside], weights=n[~lowside] + 1e-12)])
    var = np.full(2, max(float(v.var()) / 4.0, (edges[1] - edges[0]) ** 2))
    wgt = np.array([0.5, 0.5])
    floor = (edges[1] - edges[0]) ** 2 / 4.0
    for _ in range(iters):
        lik = wgt / np.sqrt(2 * np.pi * var) * np.exp(-0.5 * (c[:, None] - mu) ** 2 / var)
        resp = lik / np.maximum(lik.sum(axis=1, keepdims=True), 1e-300)
        rn = resp * n[:, None]
        tot = np.maximum(rn.sum(axis=0), 1e-12)
        new_mu = (rn * c[:, None]).sum(axis=0) / tot
        var = np.maximum((rn * (c[:, None] - new_mu) ** 2).sum(axis=0) / tot, floor)
        wgt = tot / tot.sum()
        done = np.allclose(new_mu, mu, atol=1e-7)
        mu = new_mu
        if done:
            break
    # the median of the values where each component dominates: robust to the skewed,
    # long-tailed shapes of real phases (edge pixels, fines, clustered streaks)
    order = np.argsort(mu)
    levels = []
    for j in order:
        own = resp[:, j] > 0.5
        if not own.any() or n[own].sum() <= 0:
            levels.append(float(mu[j]))
            continue
        cum = np.cumsum(n[own])
        levels.append(float(c[own][np.searchsorted(cum, 0.5 * cum[-1])]))
    return levels[0], levels[1]


def _spread(vals: np.ndarray, what: str) -> tuple[float, float]:
    """(lo, hi): the 0.5th and 99.5th percentiles of ``vals``; ImageError when they are
    closer than 2 grey levels (``what`` says what is uniform, with {lo} and {hi})."""
    lo, hi = (float(v) for v in np.percentile(vals, [0.5, 99.5]))
    if hi - lo < 2.0 / 255.0:
        raise ImageError(f"segment(): {what.format(lo=lo, hi=hi)}; there is nothing to segment")
    return lo, hi
