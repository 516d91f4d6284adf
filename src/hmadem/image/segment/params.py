"""The segmentation's parameters (:class:`SegmentParams`), its result (:class:`PhaseMap`) and the label values."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ...errors import ImageError
from ...units import MM

__all__ = ['OUTSIDE', 'MATRIX', 'AGGREGATE', 'VOID', 'LOW_CONFIDENCE', 'TEXTURE_SPECKLE_SHARE', 'SegmentParams', 'PhaseMap']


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
