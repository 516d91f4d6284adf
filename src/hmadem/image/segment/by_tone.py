"""The ``'tone'`` method: threshold the intensity (sawn faces, colour photographs, grey scans)."""

from __future__ import annotations

import numpy as np

from ...errors import ImageError
from ...units import MM
from .evidence import (_cleanup, _confidence, _decide_polarity, _fraction, _max_hole_px,
                       _polarity_evidence, _probe_window, _separation, _spread)
from .params import SegmentParams
from .pixels import _denoise, _detect, _disk_area_px, _flatten, _otsu, _refine, _remove_small
from .registry import _Classified, register_method
from .specimen import _specimen

__all__: list[str] = []


@register_method("tone")
def _segment_tone(image: np.ndarray, chan: np.ndarray, m_per_px: float, params: SegmentParams,
                  spec_given: np.ndarray | None, stats) -> _Classified:
    """Threshold the intensity: matrix-anchored detection, per-stone edge refinement,
    illumination flattening (see :class:`SegmentParams`)."""
    import cv2

    h, w = chan.shape
    spec = spec_given if spec_given is not None else _specimen(image, chan, m_per_px, params.specimen_mask)
    if not spec.any():
        raise ImageError("segment(): the specimen mask is empty; nothing to segment")
    vals = chan[spec]
    _spread(vals, f"the image is uniform within the specimen (channel {params.channel!r} "
            "spans {lo:.4f}-{hi:.4f} of full scale)")

    # --- filter (outside pixels set to the specimen median so they do not bleed in);
    # intensities stay on the full 0-1 scale so that illumination is multiplicative
    x = chan.copy()
    if not spec.all():
        x[~spec] = float(np.median(vals))
    x = _denoise(x, params)
    min_area = _disk_area_px(params.min_aggregate_size_mm, m_per_px)

    def norm(v: np.ndarray, pol: str) -> np.ndarray:
        """Normalise to the specimen's 0.5-99.5 % range, aggregate lighter."""
        a, b = np.percentile(v[spec], [0.5, 99.5])
        out = np.clip((v - a) / max(b - a, 1e-9), 0.0, 1.0)
        return 1.0 - out if pol == "darker" else out

    # --- polarity from the geometry of the two tones (raw image, Otsu split)
    xn = norm(x, "lighter")
    evidence = _polarity_evidence((xn > _otsu(xn[spec])) & spec, spec, min_area)
    polarity, warnings = _decide_polarity(params.polarity, evidence)
    max_hole_px = _max_hole_px(params, m_per_px)
    fixed = None if isinstance(params.threshold, str) else float(params.threshold)
    if fixed is not None and polarity == "darker":
        fixed = 1.0 - fixed  # the given level is on the original (non-inverted) scale

    def detect(xn: np.ndarray, sp: np.ndarray = spec, k_sigma: float = 4.0, shift: float = 0.0):
        if params.threshold == "auto":
            return _detect(xn, sp, min_area, max_hole_px, k_sigma=k_sigma)
        t = (_otsu(xn[sp]) if fixed is None else fixed) + shift
        return (xn > t) & sp, t, None, None

    # --- illumination: divide out a smooth gain fitted to the matrix
    if params.flatten:
        ring = np.ones((5, 5), np.uint8)

        def matrix_of(xc: np.ndarray) -> np.ndarray:
            det = detect(norm(xc, polarity))[0]
            return spec & ~cv2.dilate(det.astype(np.uint8), ring).astype(bool)

        x = _flatten(x, spec, params.flatten_degree, matrix_of=matrix_of,
                     matrix_dark=(polarity == "lighter"), m_per_px=m_per_px)
    if np.percentile(x[spec], 99.5) - np.percentile(x[spec], 0.5) < 1e-6:  # pragma: no cover
        raise ImageError("segment(): the image is uniform after filtering; nothing to segment")
    x = norm(x, polarity)

    tones: dict[str, np.ndarray] = {}  # the main run's tone map, reused by the perturbed runs

    def classify(k_sigma: float = 4.0, edge: float = 0.5, shift: float = 0.0, win=None):
        xs, sp = (x, spec) if win is None else (x[win], spec[win])
        det, t, m_level, s_level = detect(xs, sp, k_sigma, shift)
        if params.threshold == "auto":
            known = tones.get("main")
            det, tone_map = _refine(det, xs, m_level, t, edge=edge, tone_px=max(2.0, 0.5 * MM / m_per_px),
                                    tone_map=None if known is None else known[win])
            tones.setdefault("main", tone_map)
        return _cleanup(det, sp, params, m_per_px), t, m_level, s_level

    agg, t, m_level, s_level = classify()
    t_report = float(t if polarity == "lighter" else 1.0 - t)
    # the perturbed runs, on a central window of at most _PROBE_PX pixels
    win = _probe_window(spec)
    sw = spec[win]
    vi = _fraction(agg[win], sw)
    if params.threshold == "auto":
        alts = [classify(3.0, win=win)[0], classify(5.5, win=win)[0],
                classify(edge=0.4, win=win)[0], classify(edge=0.6, win=win)[0]]
    else:
        alts = [classify(shift=-0.03, win=win)[0], classify(shift=0.03, win=win)[0]]
    mat = spec & ~agg
    sep = _separation(x[agg][:: max(1, agg.sum() // 200000)], x[mat][:: max(1, mat.sum() // 200000)])
    near = float(np.mean(np.abs(x[spec] - t) < 0.05))
    conf = _confidence(vi, [_fraction(a, sw) for a in alts], sep, near)

    voids = None
    if params.phases == 3:
        if polarity != "lighter":
            raise ImageError("segment(): phases=3 (air voids) needs stones lighter than the matrix "
                             "(polarity 'lighter'); this image reads 'darker'")
        voids = _find_voids(x, spec & ~agg, m_level if m_level is not None else float(np.median(x[mat])),
                            s_level, params, m_per_px)
    scale = {"feature": "intensity", "median_px": params.median_px}
    return _Classified(spec=spec, agg=agg, threshold=t_report, polarity=polarity, evidence=evidence,
                       confidence=conf, scale=scale, voids=voids, warnings=tuple(warnings))



def _find_voids(x: np.ndarray, matrix: np.ndarray, m: float, s: float | None,
                params: SegmentParams, m_per_px: float) -> np.ndarray:
    """Air voids: compact pieces of the matrix darker than the level half-way between
    the matrix ``m`` and the void tone (the median of the pixels more than 4 noise
    widths ``s`` below ``m``), of at least ``min_void_size_mm``."""
    import cv2

    vals = x[matrix]
    s = float(s) if s else float(1.4826 * np.median(np.abs(vals - np.median(vals))))
    dark = vals[vals < m - 4.0 * s]
    if dark.size < 10:
        return np.zeros(x.shape, bool)
    t = min(0.5 * (m + float(np.median(dark))), m - 3.0 * s)
    cand = (x < t) & matrix
    cand = cv2.morphologyEx(cand.astype(np.uint8), cv2.MORPH_OPEN, np.ones((2, 2), np.uint8)).astype(bool)
    return _remove_small(cand, _disk_area_px(params.min_void_size_mm, m_per_px))
