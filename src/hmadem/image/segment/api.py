""":func:`segment` (image + scale -> :class:`PhaseMap`) and :func:`phase_map_from_mask`."""

from __future__ import annotations

import numpy as np

from ...errors import ImageError
from ...io import plain as _plain
from ...units import MM
from ..texture import speckle_statistics
from .params import (AGGREGATE, LOW_CONFIDENCE, MATRIX, OUTSIDE, TEXTURE_SPECKLE_SHARE, VOID,
                     PhaseMap, SegmentParams)
from .pixels import _channel, _check_image, _check_scale, _kernel_radius_px
from .registry import METHODS

__all__ = ['MAX_SEGMENT_PIXELS', 'segment', 'phase_map_from_mask']

#: the largest image segment() works on (pixels; HMADEM_MAX_SEGMENT_PIXELS sets
#: another): segmentation holds about :data:`SEGMENT_BYTES_PER_PX` bytes a pixel
#: (a 144 Mpx scan took 11 GB and minutes), so a bigger one is refused up front
MAX_SEGMENT_PIXELS = 40_000_000
SEGMENT_BYTES_PER_PX = 80


def _check_work_size(h: int, w: int, params: SegmentParams) -> None:
    """Refuse an image too large to segment in bounded memory, and a median aperture
    larger than the image (OpenCV pads the image by the aperture: a 100001 px median
    of a 100 x 200 px image ran for minutes)."""
    import os

    limit = MAX_SEGMENT_PIXELS
    env = os.environ.get("HMADEM_MAX_SEGMENT_PIXELS")
    if env:
        try:
            limit = int(float(env))
        except ValueError:
            raise ImageError(f"HMADEM_MAX_SEGMENT_PIXELS must be a whole number of pixels, "
                             f"got {env!r}") from None
    if h * w > limit:
        raise ImageError(
            f"segment(): the image has {h} x {w} = {h * w / 1e6:.4g} Mpx; segmenting it needs "
            f"about {h * w * SEGMENT_BYTES_PER_PX / 1e9:.3g} GB of memory, over the limit of "
            f"{limit / 1e6:.4g} Mpx: crop it (--window), scan or downsample it coarser, or "
            "raise HMADEM_MAX_SEGMENT_PIXELS")
    if params.median_px > min(h, w):
        raise ImageError(f"segment(): median_px = {params.median_px} is larger than the image "
                         f"({h} x {w} px); the median aperture must be at most {min(h, w)} px "
                         "(the default, 3, suits a scan)")


def segment(
    image: np.ndarray,
    m_per_px: float,
    params: SegmentParams | None = None,
    specimen_mask: np.ndarray | None = None,
) -> PhaseMap:
    """Segment a section image into outside (0), matrix (1), aggregate (2) and, with
    ``params.phases == 3``, air voids (3).

    ``image`` is a grey ``(H, W)`` or RGB(A) ``(H, W, 3|4)`` array (binary, uint8,
    uint16 or float in 0-1), ``m_per_px`` its scale in metres per pixel (1 um - 10
    mm). ``specimen_mask``, a boolean ``(H, W)`` array, overrides
    ``params.specimen_mask``. The input is not modified.

    The method is looked up by name in :data:`METHODS` (``params.method``; ``'auto'``
    reads the image's speckle share, see :class:`SegmentParams`). The result carries
    the ``confidence``: ``figure`` in 0-1 is ``1 - spread / 0.05`` (clipped), where
    ``spread`` is the largest change of V_i when the method's scale and threshold
    are perturbed (texture: scale x0.7 and x1.4, threshold +-5 % of the gap between
    the modes; tone: detection level 3-5.5 noise widths, edge level 0.4-0.6 of the
    way to each stone's tone; both on a central window of at most 1.5 Mpx), times
    ``min(1, (D - 1) / 2)`` for the separation ``D``
    (Ashman's D) of the two phases' features. Below :data:`LOW_CONFIDENCE` the map
    has a warning.

    Raises :class:`ImageError` for an image that is not a 2D/3D numeric array, is
    uniform within the specimen, or segments to no aggregate or no matrix (the
    message names the threshold and the fraction found), for a scale outside 1 um -
    10 mm per pixel, and for a morphology radius larger than the image.
    """
    params = params or SegmentParams()
    if not isinstance(params, SegmentParams):
        raise ImageError(f"segment(): params must be a SegmentParams, got {type(params).__name__}")
    m_per_px = _check_scale(m_per_px, "segment()")
    image = _check_image(image, "segment()")
    _check_work_size(*image.shape[:2], params)
    chan = _channel(image, params.channel)
    h, w = chan.shape
    for name in ("open_mm", "close_mm"):
        _kernel_radius_px(getattr(params, name), m_per_px, (h, w), name)

    spec_given = _given_specimen(specimen_mask, (h, w))
    stats = speckle_statistics(chan, spec_given if spec_given is not None else np.ones((h, w), bool))
    method = _choose_method(params, stats)
    res = METHODS[method](image, chan, m_per_px, params, spec_given, stats)
    spec, agg = res.spec, res.agg

    n_spec = int(np.count_nonzero(spec))
    n_agg = int(np.count_nonzero(agg))
    frac = n_agg / n_spec
    how = (f"threshold {res.threshold:.3f} of the dynamic range ({params.threshold}), "
           f"method {method}, polarity {res.polarity}, channel {params.channel!r}, "
           f"min_aggregate_size_mm {params.min_aggregate_size_mm:g}")
    if n_agg == 0:
        raise ImageError(
            f"segment(): no aggregate found: {how} gives aggregate fraction {frac:.3f}; "
            "try another threshold, polarity or channel, or a smaller min_aggregate_size_mm"
        )
    if n_agg == n_spec:
        raise ImageError(
            f"segment(): no matrix found: {how} gives aggregate fraction {frac:.3f}; "
            "try another threshold, polarity or channel"
        )
    labels = np.where(spec, np.where(agg, AGGREGATE, MATRIX), OUTSIDE).astype(np.uint8)
    if res.voids is not None:
        labels[res.voids & spec & ~agg] = VOID

    warnings = list(res.warnings)
    conf = res.confidence
    if conf["figure"] < LOW_CONFIDENCE:
        warnings.append(
            f"low confidence {conf['figure']:.2f}: V_i moves by up to {conf['vi_spread']:.3f} "
            f"under small changes of the scale and threshold (phase separation D = "
            f"{conf['separation_d']:.2f}); check overlay.png"
        )
    scale = {"method_chosen_by": "params" if params.method != "auto" else "speckle share",
             "speckle_share": stats.speckle_share,
             "speckle_length_px": stats.length_px,
             "speckle_length_mm": stats.length_px * m_per_px / MM,
             **res.scale}
    return PhaseMap(labels, m_per_px, params=params, threshold=res.threshold, polarity=res.polarity,
                    source="segment", method=method, scale=_plain(scale),
                    polarity_evidence=_plain(res.evidence), confidence=_plain(conf),
                    warnings=tuple(warnings))


def _given_specimen(specimen_mask: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray | None:
    """The caller's specimen mask as a boolean array of the image's ``shape``, or None."""
    if specimen_mask is None:
        return None
    spec = np.asarray(specimen_mask)
    if spec.shape != shape:
        raise ImageError(f"segment(): specimen_mask has shape {spec.shape}, the image is {shape}")
    spec = spec.astype(bool)
    if not spec.any():
        raise ImageError("segment(): the specimen mask is empty; nothing to segment")
    return spec


def _choose_method(params: SegmentParams, stats) -> str:
    """``params.method``, or for ``'auto'`` the method the image's speckle share asks for."""
    method = params.method
    if method == "auto":
        method = "texture" if stats.speckle_share >= TEXTURE_SPECKLE_SHARE else "tone"
    if params.phases == 3 and method != "tone":
        raise ImageError(
            f"segment(): phases=3 (air voids) needs the tone method; this image reads as "
            f"{method} (speckle share {stats.speckle_share:.2f})"
        )
    return method


def phase_map_from_mask(
    mask: np.ndarray,
    m_per_px: float,
    aggregate_value: int | float | None = None,
    outside_value: int | float | None = None,
) -> PhaseMap:
    """A :class:`PhaseMap` from a mask segmented elsewhere (the input is not modified).

    Without ``aggregate_value`` the mask is read as: boolean (True = aggregate);
    binary 0/1 (1 = aggregate) or 0/255 (255 = aggregate); or hmadem labels with
    values among 0/1/2 and some 2 (0 outside, 1 matrix, 2 aggregate). Any other mask
    (e.g. labelled particles, or black stones) needs ``aggregate_value``: pixels equal
    to it are aggregate, pixels equal to ``outside_value`` (if given) are outside,
    all others matrix. A colour mask must have equal channels.

    Raises :class:`ImageError` if the mask is ambiguous, empty, or has no aggregate or
    no matrix.
    """
    m_per_px = _check_scale(m_per_px, "phase_map_from_mask()")
    mask = np.asarray(mask)
    if mask.ndim == 3:
        if mask.shape[2] in (3, 4) and np.array_equal(mask[..., 0], mask[..., 1]) and np.array_equal(
            mask[..., 0], mask[..., 2]
        ):
            mask = mask[..., 0]
        elif mask.shape[2] == 1:
            mask = mask[..., 0]
        else:
            raise ImageError(
                "phase_map_from_mask(): a colour mask must be grey (equal R, G, B channels)"
            )
    if mask.ndim != 2 or mask.size == 0:
        raise ImageError(f"phase_map_from_mask(): mask must be a non-empty 2D array, got shape {mask.shape}")
    if outside_value is not None and aggregate_value is None:
        raise ImageError("phase_map_from_mask(): outside_value needs aggregate_value too")
    if aggregate_value is not None:
        agg = mask == aggregate_value
        out = mask == outside_value if outside_value is not None else np.zeros(mask.shape, bool)
        labels = np.where(out, OUTSIDE, np.where(agg, AGGREGATE, MATRIX))
    elif mask.dtype == bool:
        labels = np.where(mask, AGGREGATE, MATRIX)
    else:
        values = np.unique(mask)
        vset = set(values.tolist())
        if vset <= {0, 1}:
            labels = np.where(mask == 1, AGGREGATE, MATRIX)
        elif vset <= {0, 255}:
            labels = np.where(mask == 255, AGGREGATE, MATRIX)
        elif vset <= {0, 1, 2}:
            labels = mask
        else:
            shown = ", ".join(f"{v:g}" for v in values[:8]) + (" ..." if len(values) > 8 else "")
            raise ImageError(
                f"phase_map_from_mask(): cannot tell which pixels are aggregate in a mask with "
                f"{len(values)} values ({shown}); pass aggregate_value (and outside_value)"
            )
    labels = np.asarray(labels, dtype=np.uint8)
    n_spec = int(np.count_nonzero(labels))
    n_agg = int(np.count_nonzero(labels == AGGREGATE))
    if n_agg == 0:
        raise ImageError("phase_map_from_mask(): the mask has no aggregate pixels (aggregate fraction 0)")
    if n_agg == n_spec:
        raise ImageError("phase_map_from_mask(): the mask has no matrix pixels (aggregate fraction 1)")
    return PhaseMap(labels, m_per_px, params=None, source="mask")
