"""Segmenting a section image into outside / asphalt matrix / aggregate.

:func:`segment` turns a scan (grey or colour array) and its scale into a
:class:`PhaseMap`; :func:`phase_map_from_mask` wraps a mask segmented elsewhere.

Labels follow one convention everywhere in hmadem (also :mod:`hmadem.image.synth`):
``0`` outside the specimen, ``1`` asphalt matrix (AM), ``2`` aggregate, and with
``phases=3`` ``3`` air void.

Segmentation methods live in a registry looked up by name (:data:`METHODS`):
``'tone'`` thresholds intensity (sawn faces, colour photographs, grey scans),
``'texture'`` thresholds a local mean at a scale read off the image's own speckle
(black-and-white scans whose phases differ in the density of white pixels), and
``'auto'`` picks between them from the speckle share of the image's variance. Every
result says which method and scale it used, why it took the phase it took for the
aggregate (``polarity_evidence``, from the geometry: stones are compact blobs, the
matrix is the connected network around them) and how sure it is (``confidence``).

The matrix of the paper (AM) is binder plus the fine aggregate passing the 2.0 mm
(No. 10) sieve, so by default every light particle whose equivalent diameter is below
2.0 mm is matrix: :attr:`SegmentParams.min_aggregate_size_mm` is 2.0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np

from ..errors import ImageError
from ..io import plain as _plain
from ..units import MM

__all__ = [
    "SegmentParams",
    "PhaseMap",
    "segment",
    "phase_map_from_mask",
    "detect_specimen",
    "split_touching",
    "METHODS",
    "register_method",
    "LOW_CONFIDENCE",
    "OUTSIDE",
    "MATRIX",
    "AGGREGATE",
    "VOID",
]

OUTSIDE, MATRIX, AGGREGATE, VOID = 0, 1, 2, 3

#: below this confidence figure a segmentation carries a warning
LOW_CONFIDENCE = 0.5
#: the speckle share of the variance above which ``method='auto'`` reads texture
TEXTURE_SPECKLE_SHARE = 0.3

_CHANNELS = ("gray", "L", "V", "R", "G", "B", "S")
_SPECIMEN_MODES = ("auto", "none", "circle", "hull")
_METHOD_NAMES = ("auto", "tone", "texture")


@dataclass(frozen=True)
class SegmentParams:
    """How to segment a section image (lengths in mm, kernel sizes in pixels).

    channel
        Which intensity to threshold: ``'gray'`` (luma), ``'L'`` (CIE Lab lightness),
        ``'V'`` (HSV value), ``'R'``, ``'G'``, ``'B'`` or ``'S'`` (HSV saturation).
        Grey images ignore the choice (except ``'S'``, which needs colour).
    median_px
        Median filter aperture, px (odd; 0 or 1 = off). Removes scanner noise and
        pixel speckle before thresholding.
    gaussian_sigma_px, bilateral_px
        Optional Gaussian blur (sigma, px) and edge-preserving bilateral filter
        (diameter, px); 0 = off.
    flatten, flatten_degree
        Correct uneven illumination (scanner vignetting, lighting gradients): a
        smooth multiplicative gain ``exp(polynomial(x, y))`` of total degree
        ``flatten_degree`` is fitted to the local level of the matrix (the binder
        is the one phase of uniform tone; stones differ from one another) on tiles of
        about 2.5 mm, with robust trimming, and divided out; alternated with the
        detection three times. Unlike subtracting a blurred copy of the image it is
        not biased by where the stones lie.
    threshold
        ``'auto'`` (default): the matrix level ``m`` and its noise ``s`` are read off
        the histogram (the dark side of the matrix peak); particles are detected at
        ``m + 4 s`` (so that dark stones are found), and each particle's outline is
        then moved to the level half-way between the matrix and that particle's own
        median tone, where a blurred edge between the two really lies.
        ``'otsu'``: one global Otsu threshold within the specimen. A number in
        (0, 1): a fraction of the specimen's dynamic range (its 0.5-99.5 percentile
        span after filtering and flattening). The threshold reported on the
        :class:`PhaseMap` is on that same 0-1 scale (for ``'auto'``, the detection
        level).
    method
        ``'auto'`` (default): ``'texture'`` when more than 30 % of the image's variance
        is pixel-scale speckle (its autocorrelation drops within a few pixels), else
        ``'tone'``. ``'tone'``: threshold the intensity (below). ``'texture'``: a
        Gaussian local mean at the scale ``scale_mm`` (None = chosen from the
        speckle's correlation area, see :mod:`hmadem.image.texture`), split at the
        mid-point of its two modes (a two-component Gaussian mixture fitted by EM), then the same
        size-aware clean-up (keeping particles down to one feature scale below
        ``min_aggregate_size_mm``, which the local mean's rounding of corners shrank).
    scale_mm
        Feature scale of the texture method (Gaussian sigma, mm); None = from the image.
    polarity
        ``'auto'`` (default): decided from the geometry (the phase whose pieces are
        compact blobs is the aggregate, the connected network is the matrix);
        ``'lighter'`` (aggregate lighter than the matrix, the usual sawn face) or
        ``'darker'`` force it.
    phases, min_void_size_mm
        ``2`` (default) or ``3``: also find air voids (label 3), the darkest compact
        phase within the matrix, of at least ``min_void_size_mm`` equivalent diameter
        (tone method, stones lighter than the matrix).
    open_mm, close_mm
        Radii (mm) of a morphological opening / closing of the aggregate mask
        (0 = off): opening removes thin bridges and burrs, closing seals cracks.
    fill_holes, max_hole_mm
        Fill matrix-coloured holes enclosed by a single aggregate (dark mineral
        grains, pits) smaller than ``max_hole_mm`` equivalent diameter (None = the
        same as ``min_aggregate_size_mm``; larger pockets, e.g. binder enclosed by
        touching stones, stay matrix).
    min_aggregate_size_mm
        Light particles with an equivalent diameter (diameter of the disk of the same
        area) below this are matrix. Default 2.0 mm: the paper's AM is binder plus the
        fines passing the 2.0 mm sieve.
    split_touching, split_neck_ratio
        Separate touching stones by a distance-transform watershed (off by default);
        the split lines (one pixel wide) become matrix. Two lobes are split where the
        neck between them is narrower than ``split_neck_ratio`` times the smaller
        lobe's inscribed radius (see :func:`split_touching`).
    specimen_mask
        ``'auto'`` (default): find a background around the specimen (dark or light,
        uniform, touching the image border) and exclude it as label 0, fitting a
        circle when the specimen is circular; ``'circle'`` / ``'hull'``: always fit a
        circle / convex outline to the specimen; ``'none'``: the whole image is
        specimen (a window cut inside the section).
    """

    channel: str = "gray"
    median_px: int = 3
    gaussian_sigma_px: float = 0.0
    bilateral_px: int = 0
    flatten: bool = True
    flatten_degree: int = 2
    threshold: str | float = "auto"
    polarity: str = "auto"
    method: str = "auto"
    scale_mm: float | None = None
    phases: int = 2
    min_void_size_mm: float = 0.5
    open_mm: float = 0.0
    close_mm: float = 0.0
    fill_holes: bool = True
    max_hole_mm: float | None = None
    min_aggregate_size_mm: float = 2.0
    split_touching: bool = False
    split_neck_ratio: float = 0.7
    specimen_mask: str = "auto"

    def __post_init__(self) -> None:
        def bad(name: str, rule: str) -> ImageError:
            return ImageError(f"SegmentParams(): {name} must be {rule}, got {getattr(self, name)!r}")

        if self.channel not in _CHANNELS:
            raise bad("channel", f"one of {', '.join(_CHANNELS)}")
        if not isinstance(self.median_px, (int, np.integer)) or self.median_px < 0 or (
            self.median_px > 1 and self.median_px % 2 == 0
        ):
            raise bad("median_px", "0, 1 or an odd number of pixels")
        if not _nonneg(self.gaussian_sigma_px):
            raise bad("gaussian_sigma_px", "a number >= 0")
        if not isinstance(self.bilateral_px, (int, np.integer)) or self.bilateral_px < 0:
            raise bad("bilateral_px", "an integer >= 0")
        if not isinstance(self.flatten_degree, (int, np.integer)) or not 1 <= self.flatten_degree <= 6:
            raise bad("flatten_degree", "an integer 1-6")
        if isinstance(self.threshold, str):
            if self.threshold not in ("auto", "otsu"):
                raise bad("threshold", "'auto', 'otsu' or a number in (0, 1)")
        elif not (isinstance(self.threshold, (int, float)) and 0 < float(self.threshold) < 1):
            raise bad("threshold", "'auto', 'otsu' or a number in (0, 1)")
        if self.polarity not in ("lighter", "darker", "auto"):
            raise bad("polarity", "'lighter', 'darker' or 'auto'")
        if self.method not in _METHOD_NAMES:
            raise bad("method", f"one of {', '.join(_METHOD_NAMES)}")
        if self.scale_mm is not None and not (_nonneg(self.scale_mm) and self.scale_mm > 0):
            raise bad("scale_mm", "None or a number > 0 (mm)")
        if self.phases not in (2, 3) or isinstance(self.phases, bool):
            raise bad("phases", "2 (matrix, aggregate) or 3 (and air voids)")
        if not _nonneg(self.min_void_size_mm):
            raise bad("min_void_size_mm", "a number >= 0 (mm)")
        for name in ("open_mm", "close_mm", "min_aggregate_size_mm"):
            if not _nonneg(getattr(self, name)):
                raise bad(name, "a number >= 0 (mm)")
        if self.max_hole_mm is not None and not _nonneg(self.max_hole_mm):
            raise bad("max_hole_mm", "None or a number >= 0 (mm)")
        if not (_nonneg(self.split_neck_ratio) and 0 < self.split_neck_ratio <= 1):
            raise bad("split_neck_ratio", "a number in (0, 1]")
        if self.specimen_mask not in _SPECIMEN_MODES:
            raise bad("specimen_mask", f"one of {', '.join(_SPECIMEN_MODES)}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _nonneg(v: Any) -> bool:
    try:
        return math.isfinite(float(v)) and float(v) >= 0
    except (TypeError, ValueError):
        return False


@dataclass(frozen=True, eq=False)
class PhaseMap:
    """A segmented section: ``labels`` (uint8, read-only; 0 outside the specimen, 1
    matrix, 2 aggregate, 3 air void), the scale ``m_per_px`` (m), and how it was made:
    ``params`` (None for masks made elsewhere), the ``threshold`` used (fraction of
    the dynamic range of the feature thresholded) and ``polarity``
    (``'lighter'``/``'darker'``), ``source`` (``'segment'``, ``'mask'`` or
    ``'synthetic'``), the ``method`` (``'tone'``/``'texture'``), ``scale`` (the
    feature scale and speckle statistics, lengths in mm and px), the
    ``polarity_evidence`` and the ``confidence`` (a dict whose ``figure`` is in 0-1,
    see :func:`segment`), and ``warnings`` (plain sentences)."""

    labels: np.ndarray
    m_per_px: float
    params: SegmentParams | None = None
    threshold: float | None = None
    polarity: str | None = None
    source: str = "segment"
    method: str | None = None
    scale: dict | None = None
    polarity_evidence: dict | None = None
    confidence: dict | None = None
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        labels = np.array(self.labels, dtype=np.uint8, copy=True)
        if labels.ndim != 2 or labels.size == 0:
            raise ImageError(f"PhaseMap(): labels must be a non-empty 2D array, got shape {labels.shape}")
        if labels.max() > VOID:
            raise ImageError(f"PhaseMap(): labels must be 0, 1, 2 or 3, found {int(labels.max())}")
        if not (math.isfinite(self.m_per_px) and self.m_per_px > 0):
            raise ImageError(f"PhaseMap(): m_per_px must be > 0, got {self.m_per_px!r}")
        labels.setflags(write=False)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "m_per_px", float(self.m_per_px))
        object.__setattr__(self, "warnings", tuple(self.warnings))

    @property
    def shape(self) -> tuple[int, int]:
        return self.labels.shape  # type: ignore[return-value]

    @property
    def mm_per_px(self) -> float:
        return self.m_per_px / MM

    @property
    def specimen(self) -> np.ndarray:
        """Boolean mask of the specimen (matrix or aggregate)."""
        return self.labels > OUTSIDE

    @property
    def aggregate(self) -> np.ndarray:
        return self.labels == AGGREGATE

    @property
    def aggregate_fraction(self) -> float:
        """Aggregate pixels / specimen pixels, voids included in the specimen (the
        image's V_i)."""
        n_spec = int(np.count_nonzero(self.labels))
        return float(np.count_nonzero(self.labels == AGGREGATE)) / n_spec if n_spec else 0.0

    @property
    def void_fraction(self) -> float:
        """Air-void pixels / specimen pixels (0 for a two-phase map)."""
        n_spec = int(np.count_nonzero(self.labels))
        return float(np.count_nonzero(self.labels == VOID)) / n_spec if n_spec else 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "width_px": int(self.shape[1]),
            "height_px": int(self.shape[0]),
            "mm_per_px": self.mm_per_px,
            "aggregate_fraction": self.aggregate_fraction,
            "void_fraction": self.void_fraction,
            "method": self.method,
            "scale": self.scale,
            "threshold": self.threshold,
            "polarity": self.polarity,
            "polarity_evidence": self.polarity_evidence,
            "confidence": self.confidence,
            "warnings": list(self.warnings),
            "params": self.params.to_dict() if self.params is not None else None,
        }


# ---------------------------------------------------------------------- public API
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
    chan = _channel(image, params.channel)
    h, w = chan.shape
    for name in ("open_mm", "close_mm"):
        _kernel_radius_px(getattr(params, name), m_per_px, (h, w), name)

    spec_given = None
    if specimen_mask is not None:
        spec_given = np.asarray(specimen_mask)
        if spec_given.shape != (h, w):
            raise ImageError(
                f"segment(): specimen_mask has shape {spec_given.shape}, the image is {(h, w)}"
            )
        spec_given = spec_given.astype(bool)
        if not spec_given.any():
            raise ImageError("segment(): the specimen mask is empty; nothing to segment")

    from .texture import speckle_statistics

    stats = speckle_statistics(chan, spec_given if spec_given is not None else np.ones((h, w), bool))
    method = params.method
    if method == "auto":
        method = "texture" if stats.speckle_share >= TEXTURE_SPECKLE_SHARE else "tone"
    if params.phases == 3 and method != "tone":
        raise ImageError(
            f"segment(): phases=3 (air voids) needs the tone method; this image reads as "
            f"{method} (speckle share {stats.speckle_share:.2f})"
        )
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


@dataclass(frozen=True, eq=False)
class _Classified:
    """What a segmentation method returns to :func:`segment`."""

    spec: np.ndarray
    agg: np.ndarray
    threshold: float
    polarity: str
    evidence: dict
    confidence: dict
    scale: dict
    voids: np.ndarray | None = None
    warnings: tuple[str, ...] = ()


#: segmentation methods by name: ``f(image, channel, m_per_px, params, specimen_mask
#: or None, speckle_stats) -> _Classified``
METHODS: dict[str, Callable[..., _Classified]] = {}


def register_method(name: str):
    """Decorator: register a segmentation method under ``name`` in :data:`METHODS`."""

    def deco(fn):
        METHODS[name] = fn
        return fn

    return deco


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
    lo, hi = np.percentile(vals, [0.5, 99.5])
    if hi - lo < 2.0 / 255.0:
        raise ImageError(
            f"segment(): the image is uniform within the specimen (channel {params.channel!r} "
            f"spans {lo:.4f}-{hi:.4f} of full scale); there is nothing to segment"
        )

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


@register_method("texture")
def _segment_texture(image: np.ndarray, chan: np.ndarray, m_per_px: float, params: SegmentParams,
                     spec_given: np.ndarray | None, stats) -> _Classified:
    """Threshold a Gaussian local mean at the scale the speckle asks for (see
    :mod:`hmadem.image.texture`) at the mid-point of its two modes."""
    from .texture import MAX_SIGMA_PX, feature_scale_px, local_mean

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
    lo, hi = np.percentile(vals, [0.5, 99.5])
    if hi - lo < 2.0 / 255.0:
        raise ImageError(
            f"segment(): the local mean at {sigma:.2g} px is uniform within the specimen "
            f"({lo:.4f}-{hi:.4f}); there is nothing to segment"
        )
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


def split_touching(agg: np.ndarray, min_radius_px: float = 2.0, neck_ratio: float = 0.7) -> np.ndarray:
    """Split touching particles of a boolean mask; returns a new mask in which
    one-pixel split lines are cleared.

    Every maximum of the distance map at least ``min_radius_px`` deep starts a lobe.
    Lowering a level through the distance map, two lobes meet at the neck between
    them (the highest level at which they connect is the neck's half-width); they
    are merged unless that neck is narrower than ``neck_ratio`` times the smaller of
    their two inscribed radii (a marker-controlled watershed with the "dynamics"
    criterion). The pixels are then shared among the lobes by a power diagram of
    their maxima (distance squared minus depth squared), which puts the cut between
    two overlapping disks exactly on their common chord. Two disks that overlap a
    little are split; an elongated stone, whose distance ridge has no narrow neck,
    is not.
    """
    import cv2

    agg = np.asarray(agg, dtype=bool)
    a8 = agg.astype(np.uint8)
    dist = cv2.distanceTransform(a8, cv2.DIST_L2, 5)
    dil = cv2.dilate(dist, np.ones((3, 3), np.uint8))
    peaks = agg & (dist >= dil - 1e-6) & (dist >= min_radius_px)
    out = agg.copy()
    n_c, comp, stats, _ = cv2.connectedComponentsWithStats(a8, connectivity=4)
    n_pk, pk_lab = cv2.connectedComponents(peaks.astype(np.uint8), connectivity=8)
    if n_pk <= 2:
        return out
    # particles with two or more separate maxima are the only candidates
    seen: dict[int, set[int]] = {}
    for c, pk in zip(comp[peaks].tolist(), pk_lab[peaks].tolist()):
        seen.setdefault(c, set()).add(pk)
    for c, pks in seen.items():
        if len(pks) < 2:
            continue
        x, y, w, h, _ = stats[c]
        mask = comp[y:y + h, x:x + w] == c
        d = np.where(mask, dist[y:y + h, x:x + w], 0.0)
        pl = np.where(mask, pk_lab[y:y + h, x:x + w], 0)
        groups = _merge_lobes(d, pl, sorted(pks), neck_ratio)
        if len(set(groups.values())) < 2:
            continue
        lobe = _power_partition(d, pl, groups, mask)
        cut = np.zeros_like(mask)
        cut[:, :-1] |= mask[:, :-1] & mask[:, 1:] & (lobe[:, :-1] != lobe[:, 1:])
        cut[:-1, :] |= mask[:-1, :] & mask[1:, :] & (lobe[:-1, :] != lobe[1:, :])
        # crumbs left between cut lines join the line
        kept = (mask & ~cut).astype(np.uint8)
        n_k, lab_k, st_k, _ = cv2.connectedComponentsWithStats(kept, connectivity=4)
        crumbs = st_k[:, cv2.CC_STAT_AREA] < max(4.0, math.pi * min_radius_px ** 2)
        crumbs[0] = False
        if crumbs.any():
            cut |= crumbs[lab_k]
        out[y:y + h, x:x + w] &= ~cut
    return out


def _merge_lobes(d: np.ndarray, pl: np.ndarray, pks: list[int], neck_ratio: float) -> dict[int, int]:
    """Group the maxima ``pks`` (ids in ``pl``) of one particle's distance map ``d``:
    sweep the level down and merge two groups when they first connect at a level of
    at least ``neck_ratio`` times the shallower group's depth. Returns id -> group."""
    import cv2

    depth = {}
    where = {}
    for pk in pks:
        ys, xs = np.nonzero(pl == pk)
        depth[pk] = float(d[ys, xs].max())
        where[pk] = (int(ys[0]), int(xs[0]))
    parent = {pk: pk for pk in pks}
    gdepth = dict(depth)
    apart: set[tuple[int, int]] = set()

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    top = max(depth.values())
    levels = np.arange(np.floor(top * 2) / 2, 0.49, -0.5)
    for lev in levels:
        active = [pk for pk in pks if depth[pk] >= lev]
        if len(active) < 2:
            continue
        _, lab = cv2.connectedComponents((d >= lev).astype(np.uint8), connectivity=4)
        by_comp: dict[int, list[int]] = {}
        for pk in active:
            by_comp.setdefault(int(lab[where[pk]]), []).append(pk)
        for members in by_comp.values():
            roots = sorted({find(pk) for pk in members}, key=lambda r: -gdepth[r])
            for r in roots[1:]:
                a, b = find(roots[0]), find(r)
                if a == b or (min(a, b), max(a, b)) in apart:
                    continue
                if lev >= neck_ratio * min(gdepth[a], gdepth[b]):
                    parent[b] = a
                    gdepth[a] = max(gdepth[a], gdepth[b])
                else:
                    apart.add((min(a, b), max(a, b)))
        if len({find(pk) for pk in pks}) == 1:
            break
    return {pk: find(pk) for pk in pks}


def _power_partition(d: np.ndarray, pl: np.ndarray, groups: dict[int, int], mask: np.ndarray) -> np.ndarray:
    """Label each pixel of ``mask`` with the group whose maxima minimise
    ``|x - p|^2 - depth(p)^2`` (a power diagram)."""
    h, w = mask.shape
    yy, xx = np.mgrid[0:h, 0:w]
    best = np.full((h, w), np.inf)
    lobe = np.zeros((h, w), np.int64)
    for pk, g in groups.items():
        ys, xs = np.nonzero(pl == pk)
        if len(ys) > 16:  # a ridge plateau: a few of its pixels suffice
            sel = np.linspace(0, len(ys) - 1, 16).astype(int)
            ys, xs = ys[sel], xs[sel]
        for py, px in zip(ys.tolist(), xs.tolist()):
            pw = (yy - py) ** 2 + (xx - px) ** 2 - float(d[py, px]) ** 2
            better = pw < best
            best[better] = pw[better]
            lobe[better] = g
    return np.where(mask, lobe, 0)


# ---------------------------------------------------------------------- helpers
def _check_scale(m_per_px: Any, who: str) -> float:
    try:
        v = float(m_per_px)
    except (TypeError, ValueError):
        raise ImageError(f"{who}: m_per_px must be a positive number, got {m_per_px!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ImageError(f"{who}: m_per_px must be a positive number, got {m_per_px!r}")
    from .io import check_pixel_size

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

    from .texture import local_mean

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
