""":func:`synthesize`: random sequential packing of convex stones, sized by a
gradation, into a rectangle or a disk until a target aggregate fraction."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...units import MM
from .params import SyntheticSection, SynthParams

__all__ = ['synthesize']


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
    spec = _specimen(p, h, w)
    n_spec = int(np.count_nonzero(spec))
    intervals, a_min_px = _size_classes(p)
    state, pad, gap_px = _packer(p, spec, intervals, a_min_px, rng)
    polygons, sizes = _pack(state, p, intervals, p.target_fraction * n_spec, a_min_px, rng)

    occ = state.occupied[pad:pad + h, pad:pad + w] & spec
    true_fraction = int(np.count_nonzero(occ)) / n_spec
    tol = max(0.01, 1.5 * a_min_px / n_spec)
    if true_fraction < p.target_fraction - tol:
        raise InputError(
            f"synthesize(): could not pack the target aggregate fraction "
            f"{p.target_fraction:.3f}: reached {true_fraction:.3f} with {len(polygons)} stones "
            f"(sizes {p.min_size_mm:g}-{p.gradation.max_size_m / MM:g} mm, gap {gap_px / ppm:g} mm) "
            "before no more stones would fit; lower target_fraction, gap_mm or min_size_mm"
        )
    labels = np.where(spec, np.where(occ, 2, 1), 0).astype(np.uint8)
    image = _grey_image(labels, p, noise_seq)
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


def _specimen(p: SynthParams, h: int, w: int) -> np.ndarray:
    """The specimen in image coordinates (pixel centres at +0.5): the disk or all."""
    if not p.circular:
        return np.ones((h, w), bool)
    r_spec = 0.5 * p.diameter_mm * p.px_per_mm
    yy, xx = np.ogrid[0:h, 0:w]
    return ((xx + 0.5 - 0.5 * w) ** 2 + (yy + 0.5 - 0.5 * h) ** 2) <= r_spec * r_spec


def _size_classes(p: SynthParams) -> tuple[list[tuple[float, float, float]], float]:
    """The gradation's coarse size classes (lo px, hi px, area share), largest first,
    and the area of the smallest stone, px."""
    ppm = p.px_per_mm
    intervals = p.gradation.coarse_intervals(p.min_size_mm * MM)
    intervals = [(lo / MM * ppm, hi / MM * ppm, share) for lo, hi, share in intervals]  # px
    d_min_px = p.min_size_mm * ppm
    a_min_px = math.pi * d_min_px ** 2 / 4
    # the finest stones are drawn 2 % above the minimum so that, rasterised, each still
    # has at least the area of a min_size_mm disk (segmentation keeps exactly those)
    lo, hi, share = intervals[-1]
    intervals[-1] = (min(lo * 1.02, hi), hi, share)
    return intervals, a_min_px


def _packer(p: SynthParams, spec: np.ndarray, intervals, a_min_px: float,
            rng) -> tuple["_Packer", int, int]:
    """(packer, pad, gap px): the packing canvas, ``spec`` padded by ``pad`` px (room
    for stones cut by the edges) and the least gap in px."""
    h, w = spec.shape
    cut = (not p.circular) if p.cut_edges is None else bool(p.cut_edges)
    gap_px = max(1, int(math.ceil(p.gap_mm * p.px_per_mm - 1e-9)))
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
    state = _Packer(occupied=occupied, forbidden=forbidden, spec_c=spec_c, rng=rng,
                    max_attempts=int(p.max_attempts), a_min_px=a_min_px, cut=cut,
                    rect=(pad, pad, h, w) if not p.circular else None,
                    gap_kernel=_disk_kernel(gap_px), gap_px=gap_px)
    return state, pad, gap_px


def _pack(state: "_Packer", p: SynthParams, intervals, target_px: float, a_min_px: float,
          rng) -> tuple[list[np.ndarray], list[float]]:
    """Place stones class by class, largest first (a class's shortfall carried down to
    the next) until ``target_px``; the placed polygons (canvas px) and their sizes (px)."""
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
    return polygons, sizes


def _grey_image(labels: np.ndarray, p: SynthParams, noise_seq) -> np.ndarray:
    """The grey rendering of ``labels``: the phases' grey levels plus Gaussian noise."""
    img = np.where(labels == 2, p.aggregate_grey, np.where(labels == 1, p.matrix_grey, p.outside_grey))
    img = img.astype(np.float32)
    if p.noise_grey > 0:
        nrng = np.random.default_rng(noise_seq)
        img += nrng.normal(0.0, p.noise_grey, img.shape).astype(np.float32)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)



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
