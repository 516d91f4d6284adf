"""Synthetic sections with a known aggregate fraction: ground truth for segmentation.

:func:`synthesize` packs random convex polygons ("stones"), sized by a gradation, into
a rectangle or a disk without overlap until a target aggregate area fraction is
reached, and rasterises them. :func:`make_scan_like` renders such a section as a
noisy colour scan (speckled matrix, textured stones of varied tone, vignetting, dark
background, blur and JPEG artefacts) to test segmentation against the truth.

Stone sizes are equivalent diameters (diameter of the disk of equal area), the same
measure that :mod:`hmadem.image.segment` and :mod:`hmadem.image.measure` use; the
area retained between two sieves is the gradation's percent retained there, among the
stones coarser than ``min_size_mm`` (finer aggregate is part of the matrix).

The package: ``params`` (SynthParams, SyntheticSection), ``pack`` (synthesize),
``render`` (scan-like renderings, voids) and ``kinds`` (named kinds of scan).
"""

from .kinds import SCAN_KINDS, render_kind, synthetic_scan
from .pack import synthesize
from .params import MAX_FRACTION, VOID, SyntheticSection, SynthParams
from .render import add_voids, make_scan_like, render_binary_speckle

__all__ = ["SynthParams", "SyntheticSection", "synthesize", "make_scan_like", "MAX_FRACTION",
           "add_voids", "render_binary_speckle", "render_kind", "synthetic_scan", "SCAN_KINDS",
           "VOID"]
