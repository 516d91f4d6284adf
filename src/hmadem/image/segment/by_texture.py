"""The ``'texture'`` method: threshold a local mean at the image's own speckle scale
(black-and-white scans whose phases differ in the density of white pixels)."""

from __future__ import annotations

import numpy as np

from ...errors import ImageError
from ...units import MM
from ..texture import MAX_SIGMA_PX, feature_scale_px, local_mean
from .evidence import (_cleanup, _confidence, _decide_polarity, _fraction, _polarity_evidence,
                       _probe_window, _separation, _spread, _two_modes)
from .params import TEXTURE_SPECKLE_SHARE, SegmentParams
from .pixels import _denoise, _disk_area_px, _otsu
from .registry import _Classified, register_method
from .specimen import _specimen_texture

__all__: list[str] = []


@register_method("texture")
def _segment_texture(image: np.ndarray, chan: np.ndarray, m_per_px: float, params: SegmentParams,
                     spec_given: np.ndarray | None, stats) -> _Classified:
    """Threshold a Gaussian local mean at the scale the speckle asks for (see
    :mod:`hmadem.image.texture`) at the mid-point of its two modes."""
    h, w = chan.shape
    px_per_mm = MM / m_per_px
    min_d_px = params.min_aggregate_size_mm * px_per_mm
    sigma_max = float(max(0.7, min(MAX_SIGMA_PX, 0.25 * max(min_d_px, 4.0), min(h, w) / 8.0)))
    if params.scale_mm is not None:
        sigma = params.scale_mm * px_per_mm
        if not 0.3 <= sigma <= sigma_max:
            raise ImageError(
                f"segment(): scale_mm={params.scale_mm:g} is {sigma:.3g} px; the texture scale must "
                f"be 0.3-{sigma_max:.3g} px here (a quarter of the finest stone, an eighth of the image)"
            )
        chosen_by = "params"
    else:
        sigma = feature_scale_px(stats, max_px=sigma_max)
        chosen_by = "speckle correlation area"
    x = chan
    if params.median_px > 1 and stats.speckle_share < TEXTURE_SPECKLE_SHARE:
        x = _denoise(x, params)
    f0 = local_mean(x, sigma)
    min_area = _disk_area_px(params.min_aggregate_size_mm, m_per_px)
    spec = spec_given if spec_given is not None else _specimen_texture(f0, m_per_px, params.specimen_mask,
                                                                       min_area)
    if not spec.any():  # pragma: no cover - _specimen falls back to the whole image
        raise ImageError("segment(): the specimen mask is empty; nothing to segment")
    f = local_mean(x, sigma, spec)
    vals = f[spec]
    lo, hi = _spread(vals, f"the local mean at {sigma:.2g} px is uniform within the specimen "
                     "({lo:.4f}-{hi:.4f})")
    mu_lo, mu_hi = _two_modes(vals)
    gap = mu_hi - mu_lo
    if params.threshold == "auto":
        t = 0.5 * (mu_lo + mu_hi)
    elif params.threshold == "otsu":
        t = lo + (hi - lo) * _otsu((vals - lo) / max(hi - lo, 1e-9))
    else:
        t = lo + (hi - lo) * float(params.threshold)
    evidence = _polarity_evidence((f > t) & spec, spec, min_area)
    polarity, warnings = _decide_polarity(params.polarity, evidence)

    def classify(feat: np.ndarray, thr: float, sp: np.ndarray = spec) -> np.ndarray:
        raw = (feat > thr) if polarity == "lighter" else (feat <= thr)
        return _cleanup(raw & sp, sp, params, m_per_px, size_slack_px=sigma)

    agg = classify(f, t)
    if gap < 0.02:  # one tone at this scale: no phases to tell apart
        agg = np.zeros_like(agg)
    # the perturbed runs, on a central window of at most _PROBE_PX pixels
    win = _probe_window(spec)
    xw, sw, fw = x[win], spec[win], f[win]
    vi = _fraction(agg[win], sw)
    alts = [classify(local_mean(xw, min(sigma * fac, MAX_SIGMA_PX), sw), t, sw) for fac in (0.7, 1.4)]
    alts += [classify(fw, t - 0.05 * gap, sw), classify(fw, t + 0.05 * gap, sw)]
    if gap < 0.02:
        alts = [np.zeros_like(a) for a in alts]
    mat = spec & ~agg
    sep = _separation(f[agg][:: max(1, agg.sum() // 200000)], f[mat][:: max(1, mat.sum() // 200000)])
    near = float(np.mean(np.abs(vals - t) < 0.25 * abs(gap)))
    conf = _confidence(vi, [_fraction(a, sw) for a in alts], sep, near)
    t_report = float(np.clip((t - lo) / max(hi - lo, 1e-9), 0.0, 1.0))
    scale = {"feature": "local mean", "feature_scale_px": sigma,
             "feature_scale_mm": sigma / px_per_mm, "scale_chosen_by": chosen_by,
             "feature_modes": [float(mu_lo), float(mu_hi)]}
    return _Classified(spec=spec, agg=agg, threshold=t_report, polarity=polarity, evidence=evidence,
                       confidence=conf, scale=scale, warnings=tuple(warnings))
