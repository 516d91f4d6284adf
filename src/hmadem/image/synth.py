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
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..units import MM
from .gradation import TABLE1_HMA, Gradation

__all__ = ["SynthParams", "SyntheticSection", "synthesize", "make_scan_like", "MAX_FRACTION",
           "add_voids", "render_binary_speckle", "render_kind", "synthetic_scan", "SCAN_KINDS",
           "VOID"]

#: label of air voids (the optional third phase; 0 outside, 1 matrix, 2 aggregate)
VOID = 3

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
        from .segment import PhaseMap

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


# ---------------------------------------------------------------------- synthesis
def synthesize(params: SynthParams | None = None) -> SyntheticSection:
    """Pack random stones into a section until ``params.target_fraction``.

    Stones are drawn largest size class first; within a class, sizes are uniform
    between its sieves and stones are added until the class's share of the target
    area is filled (a shortfall is carried down to the next class). Each stone is
    placed at random where it overlaps no earlier stone nor comes closer than
    ``gap_mm``. Identical ``params`` (seed included) give identical arrays.

    Raises :class:`InputError` when the target cannot be packed, naming the fraction
    reached.
    """
    p = params or SynthParams()
    if not isinstance(p, SynthParams):
        raise InputError(f"synthesize(): params must be a SynthParams, got {type(p).__name__}")
    geom_seq, noise_seq = np.random.SeedSequence(int(p.seed)).spawn(2)
    rng = np.random.default_rng(geom_seq)
    ppm = p.px_per_mm
    h, w = p.image_shape
    cut = (not p.circular) if p.cut_edges is None else bool(p.cut_edges)

    # specimen in image coordinates (pixel centres at +0.5)
    if p.circular:
        r_spec = 0.5 * p.diameter_mm * ppm
        yy, xx = np.ogrid[0:h, 0:w]
        spec = ((xx + 0.5 - 0.5 * w) ** 2 + (yy + 0.5 - 0.5 * h) ** 2) <= r_spec * r_spec
    else:
        spec = np.ones((h, w), bool)
    n_spec = int(np.count_nonzero(spec))
    target_px = p.target_fraction * n_spec

    intervals = p.gradation.coarse_intervals(p.min_size_mm * MM)
    intervals = [(lo / MM * ppm, hi / MM * ppm, share) for lo, hi, share in intervals]  # px
    d_min_px = p.min_size_mm * ppm
    a_min_px = math.pi * d_min_px ** 2 / 4
    # the finest stones are drawn 2 % above the minimum so that, rasterised, each still
    # has at least the area of a min_size_mm disk (segmentation keeps exactly those)
    lo, hi, share = intervals[-1]
    intervals[-1] = (min(lo * 1.02, hi), hi, share)
    gap_px = max(1, int(math.ceil(p.gap_mm * ppm - 1e-9)))
    # largest circumradius a stone can have (area-equivalent radius x elongation x jitter)
    d_top = intervals[0][1]
    r_circ_max = 0.5 * d_top * math.sqrt(p.aspect[1]) * (1 + p.roughness) * 1.6 + 2
    pad = int(math.ceil(r_circ_max)) + gap_px + 2 if cut else gap_px + 2
    ch, cw = h + 2 * pad, w + 2 * pad
    spec_c = np.zeros((ch, cw), bool)
    spec_c[pad:pad + h, pad:pad + w] = spec
    occupied = np.zeros((ch, cw), bool)
    forbidden = np.zeros((ch, cw), bool)
    if not cut:
        forbidden |= ~spec_c
    else:
        forbidden[:1] = forbidden[-1:] = True
        forbidden[:, :1] = forbidden[:, -1:] = True
    gap_kernel = _disk_kernel(gap_px)

    state = _Packer(occupied=occupied, forbidden=forbidden, spec_c=spec_c, rng=rng,
                    max_attempts=int(p.max_attempts), a_min_px=a_min_px, cut=cut,
                    rect=(pad, pad, h, w) if not p.circular else None,
                    gap_kernel=gap_kernel, gap_px=gap_px)

    polygons: list[np.ndarray] = []
    sizes: list[float] = []
    placed_px = 0.0
    carry = 0.0
    for k, (lo, hi, share) in enumerate(intervals):
        quota = share * target_px + carry
        last = k == len(intervals) - 1
        while True:
            remaining = target_px - placed_px if last else quota
            if remaining < a_min_px * 0.5 or remaining < (math.pi * lo * lo / 4) * (0.5 if last else 1.0):
                break
            d_cap = min(hi, math.sqrt(4 * remaining / math.pi))
            if d_cap < lo:
                d_cap = lo
            d = float(rng.uniform(lo, d_cap)) if d_cap > lo else lo
            result = None
            while d >= lo * 0.999:
                shape = _random_polygon(rng, p.vertices, p.aspect, p.roughness)
                result = state.place(shape, d)
                if result is not None:
                    break
                d *= 0.85
            if result is None:
                break  # this size class is full: carry its quota down
            verts_c, inside_px = result
            placed_px += inside_px
            quota -= inside_px
            polygons.append(verts_c)
            sizes.append(d)
        carry = max(quota, 0.0) if not last else 0.0

    occ = state.occupied[pad:pad + h, pad:pad + w] & spec
    n_agg = int(np.count_nonzero(occ))
    true_fraction = n_agg / n_spec
    tol = max(0.01, 1.5 * a_min_px / n_spec)
    if true_fraction < p.target_fraction - tol:
        raise InputError(
            f"synthesize(): could not pack the target aggregate fraction "
            f"{p.target_fraction:.3f}: reached {true_fraction:.3f} with {len(polygons)} stones "
            f"(sizes {p.min_size_mm:g}-{p.gradation.max_size_m / MM:g} mm, gap {gap_px / ppm:g} mm) "
            "before no more stones would fit; lower target_fraction, gap_mm or min_size_mm"
        )
    labels = np.where(spec, np.where(occ, 2, 1), 0).astype(np.uint8)

    img = np.where(labels == 2, p.aggregate_grey, np.where(labels == 1, p.matrix_grey, p.outside_grey))
    img = img.astype(np.float32)
    if p.noise_grey > 0:
        nrng = np.random.default_rng(noise_seq)
        img += nrng.normal(0.0, p.noise_grey, img.shape).astype(np.float32)
    image = np.clip(np.round(img), 0, 255).astype(np.uint8)

    m = p.m_per_px
    polys = []
    for v in polygons:
        arr = ((v - pad) * m).astype(np.float64)
        arr.setflags(write=False)
        polys.append(arr)
    sizes_m = np.asarray(sizes, dtype=np.float64) / ppm * MM
    for arr in (labels, image, sizes_m):
        arr.setflags(write=False)
    return SyntheticSection(labels=labels, image=image, true_fraction=float(true_fraction),
                            polygons=tuple(polys), sizes_m=sizes_m, m_per_px=m, params=p)


def _disk_kernel(r: int) -> np.ndarray:
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    return ((xx * xx + yy * yy) <= (r + 0.5) ** 2).astype(np.uint8)


def _random_polygon(rng: np.random.Generator, vertices: tuple[int, int], aspect: tuple[float, float],
                    roughness: float) -> np.ndarray:
    """A random convex polygon of unit area-equivalent size (area pi/4), centroid at
    the origin, random orientation: ``(N, 2)`` float array."""
    n = int(rng.integers(vertices[0], vertices[1] + 1))
    step = 2 * math.pi / n
    ang = np.arange(n) * step + rng.uniform(-0.4, 0.4, n) * step + rng.uniform(0, 2 * math.pi)
    rad = 1.0 + roughness * rng.uniform(-1.0, 1.0, n)
    a = float(rng.uniform(aspect[0], aspect[1]))
    pts = np.column_stack([math.sqrt(a) * rad * np.cos(ang), rad * np.sin(ang) / math.sqrt(a)])
    pts = _convex_hull(pts)
    theta = rng.uniform(0, 2 * math.pi)
    c, s = math.cos(theta), math.sin(theta)
    pts = pts @ np.array([[c, s], [-s, c]])
    area, cen = _area_centroid(pts)
    pts = (pts - cen) * math.sqrt((math.pi / 4) / area)
    return pts


def _convex_hull(pts: np.ndarray) -> np.ndarray:
    """Andrew's monotone chain, counter-clockwise, no repeated end point."""
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    p = pts[order]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[np.ndarray] = []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    upper: list[np.ndarray] = []
    for q in p[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


def _area_centroid(pts: np.ndarray) -> tuple[float, np.ndarray]:
    x, y = pts[:, 0], pts[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    a = 0.5 * cr.sum()
    cx = ((x + xn) * cr).sum() / (6 * a)
    cy = ((y + yn) * cr).sum() / (6 * a)
    return abs(a), np.array([cx, cy])


def _inradius(pts: np.ndarray) -> float:
    """Distance from the origin (the centroid) to the nearest edge line."""
    a = pts
    b = np.roll(pts, -1, axis=0)
    e = b - a
    num = np.abs(a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0])
    return float((num / np.hypot(e[:, 0], e[:, 1])).min())


@dataclass
class _Packer:
    """Mutable placement state private to one synthesize() call."""

    occupied: np.ndarray
    forbidden: np.ndarray
    spec_c: np.ndarray
    rng: np.random.Generator
    max_attempts: int
    a_min_px: float
    cut: bool
    rect: tuple[int, int, int, int] | None
    gap_kernel: np.ndarray
    gap_px: int
    edt: np.ndarray | None = None
    stale: int = 10**9
    _spec_idx: np.ndarray | None = field(default=None, repr=False)

    def _refresh(self) -> None:
        import cv2

        free = (~self.forbidden).astype(np.uint8)
        self.edt = cv2.distanceTransform(free, cv2.DIST_L2, 5)
        self.stale = 0

    def _centres(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        if self.rect is not None:
            y0, x0, h, w = self.rect
            return (self.rng.integers(y0, y0 + h, n), self.rng.integers(x0, x0 + w, n))
        if self._spec_idx is None:
            self._spec_idx = np.flatnonzero(self.spec_c)
        pick = self._spec_idx[self.rng.integers(0, len(self._spec_idx), n)]
        return np.divmod(pick, self.spec_c.shape[1])

    def place(self, unit_shape: np.ndarray, d_px: float):
        """Try to place ``unit_shape`` scaled to equivalent diameter ``d_px``; return
        (vertices in canvas px, pixels inside the specimen) or None."""
        import cv2

        verts = unit_shape * d_px
        r_in = max(0.0, _inradius(verts) - 1.0)
        frac = self.rng.uniform(0.0, 1.0, 2)
        v = verts + frac  # centre pixel's top-left corner is the origin
        x0, y0 = np.floor(v.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(v.max(axis=0)).astype(int) + 1
        pw, ph = x1 - x0 + 1, y1 - y0 + 1
        patch = np.zeros((ph, pw), np.uint8)
        # cv2 samples pixel centres at integer coordinates: shift by -0.5
        pts = np.round((v - (x0, y0) - 0.5) * 256).astype(np.int32)
        cv2.fillPoly(patch, [pts], 1, lineType=cv2.LINE_8, shift=8)
        pmask = patch.astype(bool)
        if pmask.sum() < 1:
            return None
        g = self.gap_px
        grown = cv2.dilate(np.pad(patch, g), self.gap_kernel).astype(bool)
        ch, cw = self.forbidden.shape
        if self.edt is None or self.stale > 15:
            self._refresh()
        tried = 0
        fresh_fail = False
        while tried < self.max_attempts:
            cy, cx = self._centres(512)
            ok = self.edt[cy, cx] >= r_in
            cy, cx = cy[ok], cx[ok]
            if len(cy) == 0:
                if self.stale == 0:
                    if fresh_fail:
                        return None
                    # random centres miss the few free spots: draw from them directly
                    cand = np.flatnonzero((self.edt >= max(r_in, 0.5)).ravel() & self.spec_c.ravel())
                    if len(cand) == 0:
                        return None
                    pick = cand[self.rng.integers(0, len(cand), 256)]
                    cy, cx = np.divmod(pick, cw)
                    fresh_fail = True
                else:
                    self._refresh()
                    tried += 1
                    continue
            for yy, xx in zip(cy.tolist(), cx.tolist()):
                tried += 1
                if tried > self.max_attempts:
                    break
                ty, tx = yy + y0, xx + x0
                if ty < 0 or tx < 0 or ty + ph > ch or tx + pw > cw:
                    continue
                win = self.forbidden[ty:ty + ph, tx:tx + pw]
                if (win & pmask).any():
                    continue
                inside = int(np.count_nonzero(self.spec_c[ty:ty + ph, tx:tx + pw] & pmask))
                if inside < self.a_min_px:
                    continue  # a sliver cut by the edge would be finer than the matrix limit
                self.occupied[ty:ty + ph, tx:tx + pw] |= pmask
                gy, gx = ty - g, tx - g
                self.forbidden[gy:gy + ph + 2 * g, gx:gx + pw + 2 * g] |= grown
                self.stale += 1
                return v + (xx, yy), inside
            if self.stale > 0:
                self._refresh()
        return None


# ---------------------------------------------------------------------- scan-like rendering
def make_scan_like(
    section: SyntheticSection,
    seed: int = 0,
    *,
    vignetting: float = 0.3,
    background: str = "dark",
    speckle: float = 0.12,
    stone_tone: tuple[float, float] = (0.42, 0.85),
    texture: float = 0.08,
    noise_grey: float = 6.0,
    blur_px: float = 0.8,
    jpeg_quality: int | None = 80,
    lighting: float = 0.04,
    grey: bool = False,
) -> np.ndarray:
    """Render ``section`` as a realistic colour scan: an ``(H, W, 3)`` uint8 RGB array.

    The matrix is dark brown-grey and mottled, speckled with light fine-aggregate
    grains below the coarse size (``speckle``: area share); each stone gets its own
    tone (uniform in ``stone_tone``, fractions of white) and tint, mineral texture
    (``texture``: relative amplitude) and dark grains; the background (label 0) is
    ``'dark'`` (a scanner with the lid open) or ``'light'``. Then a radial
    ``vignetting`` (relative fall-off of brightness at the corners) with an off-centre
    optical axis, pixel noise (``noise_grey``, std in 8-bit levels), Gaussian blur
    (``blur_px``) and a JPEG round trip (``jpeg_quality``; None = off). ``lighting``:
    the largest slope of a linear lighting gradient (relative change of brightness
    across the image, in each direction; e.g. 0.6 for a photograph lit from one
    side). Air voids (label 3, see :func:`add_voids`) are near black. ``grey=True``
    returns an ``(H, W)`` grey scan instead. Reproducible from ``seed``; the section
    is not modified.
    """
    import cv2

    if not isinstance(section, SyntheticSection):
        raise InputError(f"make_scan_like(): section must be a SyntheticSection, got {type(section).__name__}")
    if background not in ("dark", "light"):
        raise InputError(f"make_scan_like(): background must be 'dark' or 'light', got {background!r}")
    if not 0 <= vignetting < 0.9:
        raise InputError(f"make_scan_like(): vignetting must be within 0-0.9, got {vignetting!r}")
    if not 0 <= speckle < 0.5:
        raise InputError(f"make_scan_like(): speckle must be within 0-0.5, got {speckle!r}")
    if not 0 < stone_tone[0] <= stone_tone[1] <= 1:
        raise InputError(f"make_scan_like(): stone_tone must be (lo, hi) within (0, 1], got {stone_tone!r}")
    if not (math.isfinite(lighting) and 0 <= lighting <= 0.9):
        raise InputError(f"make_scan_like(): lighting must be within 0-0.9, got {lighting!r}")
    if jpeg_quality is not None and not 5 <= int(jpeg_quality) <= 100:
        raise InputError(f"make_scan_like(): jpeg_quality must be 5-100 or None, got {jpeg_quality!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7331]))
    labels = section.labels
    h, w = labels.shape
    ppm = MM / section.m_per_px  # px per mm

    def smooth_noise(sigma_mm: float) -> np.ndarray:
        n = rng.standard_normal((h, w)).astype(np.float32)
        sig = max(0.5, sigma_mm * ppm)
        if sig > 6:  # blur a downsampled field and upsample: same look, much faster
            f = sig / 3.0
            small = cv2.resize(n, (max(2, int(w / f)), max(2, int(h / f))), interpolation=cv2.INTER_AREA)
            small = cv2.GaussianBlur(small, (0, 0), 3.0)
            n = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
        else:
            n = cv2.GaussianBlur(n, (0, 0), sig)
        s = float(n.std())
        return n / s if s > 0 else n

    img = np.zeros((h, w, 3), np.float32)
    mat = labels == 1
    agg = labels == 2
    out = labels == 0

    # matrix: dark brown-grey, mottled, with fine-aggregate speckle and a few air voids
    base = np.array([0.23, 0.21, 0.19], np.float32)
    mott = 1.0 + 0.08 * smooth_noise(1.5)
    img[mat] = base * mott[mat, None]
    if speckle > 0:
        grains = np.zeros((h, w), bool)
        for sig_mm, share in ((0.08, 0.5), (0.2, 0.35), (0.35, 0.15)):
            f = smooth_noise(sig_mm)
            grains |= f > np.quantile(f, 1 - speckle * share)
        tone = np.clip(0.40 + 0.12 * smooth_noise(0.3), 0.25, 0.7)
        sel = grains & mat
        img[sel] = (tone[sel, None] * np.array([1.0, 0.96, 0.9], np.float32))
    voids = (smooth_noise(0.25) > 3.1) & mat
    img[voids] *= 0.35

    # stones: one tone and tint each, texture and dark mineral grains
    n_lab, comp = cv2.connectedComponents(agg.astype(np.uint8), connectivity=4)
    tones = rng.uniform(stone_tone[0], stone_tone[1], n_lab).astype(np.float32)
    tints = np.array([[1.0, 1.0, 1.0], [1.0, 0.93, 0.82], [1.0, 0.86, 0.78], [0.9, 0.95, 1.0],
                      [0.95, 0.95, 0.9]], np.float32)
    tint = tints[rng.integers(0, len(tints), n_lab)]
    tex = 1.0 + texture * (0.6 * smooth_noise(0.15) + 0.4 * smooth_noise(0.6))
    stone_rgb = tones[comp][..., None] * tint[comp] * tex[..., None]
    dark_grains = smooth_noise(0.12) > 2.2
    stone_rgb[dark_grains] *= 0.6
    img[agg] = stone_rgb[agg]

    # air voids: near black pits
    holes = labels == VOID
    if holes.any():
        img[holes] = 0.05 * (1.0 + 0.15 * smooth_noise(0.2)[holes, None])

    # background
    if out.any():
        level = 0.07 if background == "dark" else 0.92
        img[out] = level * (1.0 + 0.03 * smooth_noise(3.0)[out, None])

    # vignetting with an off-centre optical axis, and a weak lighting gradient
    if vignetting > 0:
        cx = w * (0.5 + rng.uniform(-0.08, 0.08))
        cy = h * (0.5 + rng.uniform(-0.08, 0.08))
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        rr2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / (0.25 * (w * w + h * h))
        gx, gy = rng.uniform(-lighting, lighting, 2)
        gain = (1.0 - vignetting * np.clip(rr2, 0, 1.5)) * (1 + gx * (xx / w - 0.5) + gy * (yy / h - 0.5))
        img *= gain[..., None]

    img = img * 255.0
    if noise_grey > 0:
        img += rng.normal(0.0, noise_grey, img.shape).astype(np.float32)
    if blur_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), float(blur_px))
    out8 = np.clip(np.round(img), 0, 255).astype(np.uint8)
    if grey:
        out8 = cv2.cvtColor(out8, cv2.COLOR_RGB2GRAY)
    if jpeg_quality is not None:
        enc = out8 if grey else cv2.cvtColor(out8, cv2.COLOR_RGB2BGR)
        ok, buf = cv2.imencode(".jpg", enc, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        if ok:
            dec = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
            out8 = dec if grey else cv2.cvtColor(dec, cv2.COLOR_BGR2RGB)
    return out8


# ---------------------------------------------------------------------- air voids
def add_voids(
    section: SyntheticSection,
    fraction: float = 0.05,
    seed: int = 0,
    *,
    size_mm: tuple[float, float] = (0.8, 2.5),
) -> SyntheticSection:
    """A copy of ``section`` with air voids (label :data:`VOID`) cut into its matrix.

    Voids are ellipses (aspect 1-1.6, random orientation) of equivalent diameter
    uniform in ``size_mm`` (mm), placed at random wholly inside the matrix and at
    least 1 px from any stone, other void or the outside, until ``fraction`` of the
    specimen (Table 1 mixes have 0.04-0.07) is void. ``true_fraction`` (aggregate /
    specimen) is unchanged; ``void_fraction`` is the exact void share.

    Raises :class:`InputError` for a fraction outside (0, 0.3] or when the matrix has
    no room left, naming the fraction reached.
    """
    import cv2

    if not isinstance(section, SyntheticSection):
        raise InputError(f"add_voids(): section must be a SyntheticSection, got {type(section).__name__}")
    if not (isinstance(fraction, (int, float)) and 0 < fraction <= 0.3):
        raise InputError(f"add_voids(): fraction must be in (0, 0.3], got {fraction!r}")
    lo, hi = (float(v) for v in size_mm)
    if not (0 < lo <= hi):
        raise InputError(f"add_voids(): size_mm must be (lo, hi) with 0 < lo <= hi, got {size_mm!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 4242]))
    ppm = MM / section.m_per_px
    labels = section.labels.copy()
    n_spec = int(np.count_nonzero(labels))
    target = fraction * n_spec
    placed = 0
    free = (labels == 1).astype(np.uint8)
    misses = 0
    while placed < target and misses < 200:
        d_px = rng.uniform(lo, hi) * ppm
        aspect = rng.uniform(1.0, 1.6)
        a, b = 0.5 * d_px * math.sqrt(aspect), 0.5 * d_px / math.sqrt(aspect)
        edt = cv2.distanceTransform(free, cv2.DIST_L2, 5)
        cand = np.flatnonzero(edt.ravel() >= a + 1.5)
        if len(cand) == 0:
            misses += 1
            continue
        cy, cx = np.divmod(int(cand[rng.integers(0, len(cand))]), labels.shape[1])
        blob = np.zeros(labels.shape, np.uint8)
        cv2.ellipse(blob, ((float(cx), float(cy)), (2 * a, 2 * b), float(rng.uniform(0, 180))), 1, -1)
        blob = blob.astype(bool) & (labels == 1)
        labels[blob] = VOID
        placed += int(np.count_nonzero(blob))
        free[cv2.dilate(blob.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)] = 0
    if placed < 0.9 * target:
        raise InputError(
            f"add_voids(): could fit only a void fraction {placed / n_spec:.3f} of the requested "
            f"{fraction:g} into the matrix; lower fraction or size_mm"
        )
    labels.setflags(write=False)
    return SyntheticSection(labels=labels, image=section.image, true_fraction=section.true_fraction,
                            polygons=section.polygons, sizes_m=section.sizes_m,
                            m_per_px=section.m_per_px, params=section.params,
                            void_fraction=placed / n_spec)


# ---------------------------------------------------------------------- binary speckle scans
def render_binary_speckle(
    section: SyntheticSection,
    seed: int = 0,
    *,
    mastic_white: float = 0.49,
    stone_white: float = 0.07,
    fines: float = 0.05,
    speckle_px: float = 0.7,
) -> np.ndarray:
    """Render ``section`` as a black-and-white scan (``(H, W)`` uint8, 0 and 255 only),
    the kind thresholded scans of sawn cores come as: black stones with faint white
    streaks (``stone_white``: share of their pixels), a mastic of salt-and-pepper
    speckle (``mastic_white`` of its pixels white, correlated over ``speckle_px``)
    holding black fines below the coarse size (``fines``: share of the mastic, truth
    says matrix), on a black surround. Reproducible from ``seed``."""
    import cv2

    if not isinstance(section, SyntheticSection):
        raise InputError(
            f"render_binary_speckle(): section must be a SyntheticSection, got {type(section).__name__}")
    for name, v, top in (("mastic_white", mastic_white, 1.0), ("stone_white", stone_white, 1.0),
                         ("fines", fines, 0.5)):
        if not (isinstance(v, (int, float)) and 0 <= v < top):
            raise InputError(f"render_binary_speckle(): {name} must be within 0-{top:g}, got {v!r}")
    if not (isinstance(speckle_px, (int, float)) and 0 < speckle_px <= 5):
        raise InputError(f"render_binary_speckle(): speckle_px must be in (0, 5], got {speckle_px!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 9001]))
    labels = section.labels
    h, w = labels.shape
    ppm = MM / section.m_per_px
    mastic = labels == 1
    stone = labels == 2

    def field(sx: float, sy: float) -> np.ndarray:
        n = rng.standard_normal((h, w)).astype(np.float32)
        return cv2.GaussianBlur(n, (0, 0), sigmaX=sx, sigmaY=sy)

    def top_share(f: np.ndarray, where: np.ndarray, share: float) -> np.ndarray:
        if share <= 0 or not where.any():
            return np.zeros((h, w), bool)
        return (f > np.quantile(f[where], 1.0 - share)) & where

    white = top_share(field(speckle_px, speckle_px), mastic, mastic_white)
    # black fines (fine aggregate below the coarse size) in the mastic
    grains = top_share(field(0.2 * ppm, 0.2 * ppm), mastic, fines)
    white &= ~grains
    # faint streaks in the stones (elongated along a random direction per image)
    angle = float(rng.uniform(0, 180))
    f = field(2.5, 0.6)
    rot = cv2.getRotationMatrix2D((w / 2, h / 2), angle, 1.0)
    f = cv2.warpAffine(f, rot, (w, h), borderMode=cv2.BORDER_REFLECT)
    white |= top_share(f, stone | grains, stone_white)
    return np.where(white, 255, 0).astype(np.uint8)


# ---------------------------------------------------------------------- test kinds
#: the kinds of synthetic scan :func:`synthetic_scan` makes, each with a known truth
SCAN_KINDS = {
    "scan": "grey-brown colour scan of a sawn face: speckled matrix, stones of varied "
            "tone, vignetting, dark surround (a 40 mm disk at 10 px/mm)",
    "binary_speckle": "black-and-white scan of a drilled core: black stones with faint "
                      "white streaks, salt-and-pepper mastic, black surround (a 30 mm disk "
                      "at 16 px/mm, stones cut by the core's edge)",
    "colour_uneven": "colour photograph of a sawn face lit from one side: a lighting "
                     "gradient of up to 0.6 across, strong vignetting (a 25 x 25 mm window "
                     "at 10 px/mm)",
    "grey_voids": "grey scan of a sawn face with 4-7 % air voids, the darkest phase (a "
                  "25 x 25 mm window at 10 px/mm)",
}


def synthetic_scan(kind: str, seed: int = 0, *, fraction: float | None = None,
                   px_per_mm: float | None = None) -> tuple[np.ndarray, SyntheticSection]:
    """A synthetic scan of one of the :data:`SCAN_KINDS` and its truth: returns
    ``(image, section)``, ``section.labels`` being the truth (with label 3 for voids
    in ``'grey_voids'``). ``fraction``: target aggregate fraction (default drawn from
    0.40-0.55 with the seed); ``px_per_mm`` overrides the kind's resolution. The same
    ``kind`` and ``seed`` give the same arrays."""
    if kind not in SCAN_KINDS:
        raise InputError(f"synthetic_scan(): kind must be one of {', '.join(SCAN_KINDS)}, got {kind!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 77]))
    f = float(rng.uniform(0.40, 0.55)) if fraction is None else fraction
    if kind == "scan":
        sec = synthesize(SynthParams(diameter_mm=40, target_fraction=f, seed=seed,
                                     px_per_mm=px_per_mm or 10.0))
    elif kind == "binary_speckle":
        sec = synthesize(SynthParams(diameter_mm=30, target_fraction=f, seed=seed, cut_edges=True,
                                     margin_mm=2.0, px_per_mm=px_per_mm or 16.0))
    else:
        sec = synthesize(SynthParams(width_mm=25, height_mm=25, target_fraction=f, seed=seed,
                                     px_per_mm=px_per_mm or 10.0))
    return render_kind(sec, kind, seed)


def render_kind(section: SyntheticSection, kind: str, seed: int = 0) -> tuple[np.ndarray, SyntheticSection]:
    """Render ``section`` as a scan of one of the :data:`SCAN_KINDS`; returns
    ``(image, truth)``, the truth being ``section`` itself except for
    ``'grey_voids'``, which first cuts 4-7 % air voids into the matrix."""
    if kind not in SCAN_KINDS:
        raise InputError(f"render_kind(): kind must be one of {', '.join(SCAN_KINDS)}, got {kind!r}")
    if kind == "scan":
        return make_scan_like(section, seed=seed), section
    if kind == "binary_speckle":
        return render_binary_speckle(section, seed=seed), section
    if kind == "colour_uneven":
        return make_scan_like(section, seed=seed, vignetting=0.4, lighting=0.6), section
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 78]))
    sec = add_voids(section, fraction=float(rng.uniform(0.04, 0.07)), seed=seed)
    return make_scan_like(sec, seed=seed, grey=True), sec
