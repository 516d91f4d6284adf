"""What a synthetic section is made from (:class:`SynthParams`) and what it is
(:class:`SyntheticSection`: labels, grey image, the stones, the true fraction)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ...errors import InputError
from ...units import MM
from ..gradation import TABLE1_HMA, Gradation
from ..segment import VOID, PhaseMap  # VOID: the label of air voids (3)

__all__ = ['VOID', 'MAX_FRACTION', 'SynthParams', 'SyntheticSection']



#: highest target aggregate fraction accepted: random sequential packing of
#: convex stones of a dense gradation jams around 0.6-0.7 in 2D.
MAX_FRACTION = 0.75



@dataclass(frozen=True)
class SynthParams:
    """A synthetic section (lengths in mm).

    Shape: a ``width_mm`` x ``height_mm`` rectangle (default 25 x 50 mm, the paper's
    window), or a disk of ``diameter_mm`` (then leave width/height unset) drawn on a
    square image with a ``margin_mm`` of background (default 3 % of the diameter).

    ``target_fraction``: aggregate area / specimen area to reach (0 < f <= 0.75).
    ``gradation``: sieve table sizing the stones (default Table 1 HMA);
    ``min_size_mm``: smallest stone (equivalent diameter; default 2.0, finer
    aggregate belongs to the matrix). ``vertices``: (min, max) polygon vertex count;
    ``aspect``: (min, max) elongation of the ellipse the vertices are drawn on;
    ``roughness``: radial jitter of the vertices (0-0.6). ``gap_mm``: smallest gap
    kept between stones (default 0.2 mm, never less than 1 px), so that touching
    stones never merge. ``cut_edges``: stones may cross the specimen edge and are cut
    by it, as in a window cut from a larger section (default: True for rectangles,
    False for disks, whose stones lie against the mould wall). ``px_per_mm``: image
    resolution. ``matrix_grey``/``aggregate_grey``/``outside_grey``: grey levels of
    the plain rendering, ``noise_grey``: std of Gaussian noise added to it.
    ``seed``: the only source of randomness. ``max_attempts``: placement trials per
    stone before it is shrunk or given up.
    """

    width_mm: float | None = None
    height_mm: float | None = None
    diameter_mm: float | None = None
    target_fraction: float = 0.5
    gradation: Gradation = TABLE1_HMA
    min_size_mm: float = 2.0
    vertices: tuple[int, int] = (5, 10)
    aspect: tuple[float, float] = (1.0, 2.0)
    roughness: float = 0.25
    gap_mm: float = 0.2
    cut_edges: bool | None = None
    margin_mm: float | None = None
    px_per_mm: float = 10.0
    matrix_grey: int = 60
    aggregate_grey: int = 200
    outside_grey: int = 0
    noise_grey: float = 0.0
    seed: int = 0
    max_attempts: int = 400

    def __post_init__(self) -> None:
        def bad(name: str, rule: str) -> InputError:
            return InputError(f"SynthParams(): {name} must be {rule}, got {getattr(self, name)!r}")

        object.__setattr__(self, "vertices", tuple(int(v) for v in self.vertices))
        object.__setattr__(self, "aspect", tuple(float(v) for v in self.aspect))
        if self.diameter_mm is not None:
            if self.width_mm is not None or self.height_mm is not None:
                raise InputError(
                    "SynthParams(): give either diameter_mm (a disk) or width_mm/height_mm "
                    f"(a rectangle), not both; got diameter_mm={self.diameter_mm}, "
                    f"width_mm={self.width_mm}, height_mm={self.height_mm}"
                )
            if not _pos(self.diameter_mm):
                raise bad("diameter_mm", "a positive number (mm)")
        else:
            if self.width_mm is None:
                object.__setattr__(self, "width_mm", 25.0)
            if self.height_mm is None:
                object.__setattr__(self, "height_mm", 50.0)
            for name in ("width_mm", "height_mm"):
                if not _pos(getattr(self, name)):
                    raise bad(name, "a positive number (mm)")
        if not isinstance(self.gradation, Gradation):
            raise bad("gradation", "a Gradation")
        f = self.target_fraction
        if not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise bad("target_fraction", "a number in (0, 0.75]")
        if f > MAX_FRACTION:
            raise InputError(
                f"SynthParams(): target_fraction {f:g} is not reachable: random packings of "
                f"stones jam below about {MAX_FRACTION:g} (choose 0 < target_fraction <= "
                f"{MAX_FRACTION:g})"
            )
        if not _pos(self.min_size_mm):
            raise bad("min_size_mm", "a positive number (mm)")
        if self.min_size_mm * MM >= self.gradation.max_size_m:
            raise InputError(
                f"SynthParams(): min_size_mm {self.min_size_mm:g} is not below the top sieve "
                f"{self.gradation.max_size_m / MM:g} mm of the gradation"
            )
        if len(self.vertices) != 2 or not 3 <= self.vertices[0] <= self.vertices[1] <= 64:
            raise bad("vertices", "(min, max) with 3 <= min <= max <= 64")
        if len(self.aspect) != 2 or not 1.0 <= self.aspect[0] <= self.aspect[1] <= 6.0:
            raise bad("aspect", "(min, max) with 1 <= min <= max <= 6")
        if not (0 <= self.roughness <= 0.6):
            raise bad("roughness", "within 0-0.6")
        if not (math.isfinite(self.gap_mm) and self.gap_mm >= 0):
            raise bad("gap_mm", "a number >= 0 (mm)")
        if self.margin_mm is not None and not (math.isfinite(self.margin_mm) and self.margin_mm >= 0):
            raise bad("margin_mm", "None or a number >= 0 (mm)")
        if not _pos(self.px_per_mm):
            raise bad("px_per_mm", "a positive number")
        for name in ("matrix_grey", "aggregate_grey", "outside_grey"):
            if not 0 <= getattr(self, name) <= 255:
                raise bad(name, "within 0-255")
        if not (math.isfinite(self.noise_grey) and self.noise_grey >= 0):
            raise bad("noise_grey", "a number >= 0")
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise bad("seed", "an integer >= 0")
        if not isinstance(self.max_attempts, (int, np.integer)) or self.max_attempts < 1:
            raise bad("max_attempts", "an integer >= 1")
        n_px = self.image_shape[0] * self.image_shape[1]
        if n_px > 60_000_000:
            raise InputError(
                f"SynthParams(): the image would have {n_px:,} pixels; lower px_per_mm or the size"
            )
        if min(self.image_shape) < 16:
            raise InputError(
                f"SynthParams(): the image would be only {self.image_shape[1]} x "
                f"{self.image_shape[0]} px; raise px_per_mm or the size"
            )

    @property
    def circular(self) -> bool:
        return self.diameter_mm is not None

    @property
    def m_per_px(self) -> float:
        return MM / self.px_per_mm

    @property
    def margin_px(self) -> int:
        if not self.circular:
            return 0
        margin = 0.03 * self.diameter_mm if self.margin_mm is None else self.margin_mm
        return int(round(margin * self.px_per_mm))

    @property
    def image_shape(self) -> tuple[int, int]:
        """(height, width) in pixels."""
        if self.circular:
            n = int(round(self.diameter_mm * self.px_per_mm)) + 2 * self.margin_px
            return n, n
        return int(round(self.height_mm * self.px_per_mm)), int(round(self.width_mm * self.px_per_mm))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["gradation"] = self.gradation.to_dict()
        d["vertices"] = list(self.vertices)
        d["aspect"] = list(self.aspect)
        return d



def _pos(v: Any) -> bool:
    try:
        return math.isfinite(float(v)) and float(v) > 0
    except (TypeError, ValueError):
        return False



@dataclass(frozen=True, eq=False)
class SyntheticSection:
    """A synthesised section. ``labels`` (uint8; 0 outside, 1 matrix, 2 aggregate, 3 air
    void after :func:`add_voids`),
    ``image`` (uint8 grey rendering: light stones on a dark matrix), ``true_fraction``
    (aggregate pixels / specimen pixels, exact), ``polygons`` (each stone's vertices
    as an ``(N, 2)`` array of x, y in metres from the image's top-left corner; stones
    cut by the edge are given whole), ``sizes_m`` (each stone's equivalent diameter
    before cutting, m), ``m_per_px`` and the ``params``; ``void_fraction`` (void
    pixels / specimen pixels, exact). Arrays are read-only."""

    labels: np.ndarray
    image: np.ndarray
    true_fraction: float
    polygons: tuple[np.ndarray, ...]
    sizes_m: np.ndarray
    m_per_px: float
    params: SynthParams
    void_fraction: float = 0.0

    @property
    def n_stones(self) -> int:
        return len(self.polygons)

    @property
    def mm_per_px(self) -> float:
        return self.m_per_px / MM

    def phase_map(self):
        """The truth as a :class:`~hmadem.image.segment.PhaseMap`."""
        return PhaseMap(self.labels, self.m_per_px, source="synthetic")

    def to_dict(self, *, polygons: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "true_aggregate_fraction": self.true_fraction,
            "true_void_fraction": self.void_fraction,
            "target_aggregate_fraction": self.params.target_fraction,
            "n_aggregates": self.n_stones,
            "mm_per_px": self.mm_per_px,
            "width_px": int(self.labels.shape[1]),
            "height_px": int(self.labels.shape[0]),
            "specimen_area_mm2": float(np.count_nonzero(self.labels)) * self.mm_per_px ** 2,
            "seed": self.params.seed,
            "params": self.params.to_dict(),
        }
        if polygons:
            out["stones"] = [
                {"equivalent_diameter_mm": float(d / MM), "vertices_mm": (p / MM).round(4).tolist()}
                for p, d in zip(self.polygons, self.sizes_m)
            ]
        return out
