"""Section images in, phase maps and measurements out: read and scale a scan
(:mod:`~hmadem.image.io`), segment it into outside / matrix / aggregate / air void
(:mod:`~hmadem.image.segment`, by tone or by texture: :mod:`~hmadem.image.texture`),
measure aggregate fraction, shapes and gradation
(:mod:`~hmadem.image.measure`, :mod:`~hmadem.image.gradation`), synthesise sections
with known truth (:mod:`~hmadem.image.synth`) and draw them (:mod:`~hmadem.image.figures`).

``import hmadem.image`` loads numpy but not OpenCV, pandas or matplotlib (they are
imported inside the functions that need them). On the package, ``segment`` and
``measure`` are the functions; reach their modules' other names with
``from hmadem.image.segment import ...``.
"""

from __future__ import annotations

# the submodules are imported here, before the functions of the same name are
# bound, so that the package attributes stay the functions whatever is imported later
from . import figures, gradation, io, measure, segment, synth, texture  # noqa: F401
from .figures import PHASE_COLOURS, phase_map_rgb, plot_phase_map
from .gradation import TABLE1_AM, TABLE1_HMA, TABLE1_SIEVES_M, Gradation
from .io import Scale, crop_window, file_sha256, read_section, resolve_scale, write_png
from .measure import Measurements, measure
from .segment import (
    AGGREGATE,
    MATRIX,
    METHODS,
    OUTSIDE,
    VOID,
    PhaseMap,
    SegmentParams,
    detect_specimen,
    phase_map_from_mask,
    segment,
    split_touching,
)
from .synth import (SCAN_KINDS, SynthParams, SyntheticSection, add_voids, make_scan_like,
                    synthesize, synthetic_scan)

__all__ = [
    "read_section", "Scale", "resolve_scale", "crop_window", "file_sha256", "write_png",
    "SegmentParams", "PhaseMap", "segment", "phase_map_from_mask", "detect_specimen",
    "split_touching", "OUTSIDE", "MATRIX", "AGGREGATE", "VOID", "METHODS",
    "Measurements", "measure",
    "Gradation", "TABLE1_HMA", "TABLE1_AM", "TABLE1_SIEVES_M",
    "SynthParams", "SyntheticSection", "synthesize", "make_scan_like", "synthetic_scan",
    "add_voids", "SCAN_KINDS",
    "phase_map_rgb", "plot_phase_map", "PHASE_COLOURS",
]
