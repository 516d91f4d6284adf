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

The package, one module per part: ``params`` (SegmentParams, PhaseMap, labels),
``api`` (segment, phase_map_from_mask), ``registry`` (METHODS), ``by_tone`` and
``by_texture`` (the methods), ``evidence`` (clean-up, polarity, confidence),
``pixels`` (pixel-level helpers), ``specimen`` (the outline), ``split`` (touching
stones). A new method is a function decorated with :func:`register_method` in a
module imported here.
"""

from . import by_texture, by_tone  # noqa: F401  (they register the methods)
from .api import phase_map_from_mask, segment
from .params import (AGGREGATE, LOW_CONFIDENCE, MATRIX, OUTSIDE, TEXTURE_SPECKLE_SHARE, VOID,
                     PhaseMap, SegmentParams)
from .registry import METHODS, register_method
from .specimen import detect_specimen
from .split import split_touching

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
    "TEXTURE_SPECKLE_SHARE",
    "OUTSIDE",
    "MATRIX",
    "AGGREGATE",
    "VOID",
]
