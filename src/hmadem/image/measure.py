"""Measuring a phase map: aggregate fraction, per-aggregate shape table, gradation.

Aggregates are the 4-connected pieces of label 2 (two stones touching only at a
pixel corner are two stones). Lengths in the tables are in mm, areas in mm^2; the
dataclass's own fields are SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ImageError, InputError
from ..units import MM
from .gradation import TABLE1_SIEVES_M, Gradation
from .segment import AGGREGATE, OUTSIDE, PhaseMap

__all__ = ["Measurements", "measure", "AGGREGATE_COLUMNS"]

#: columns of :attr:`Measurements.aggregates`
AGGREGATE_COLUMNS = (
    "id", "area_mm2", "equivalent_diameter_mm", "centroid_x_mm", "centroid_y_mm",
    "perimeter_mm", "length_mm", "width_mm", "aspect_ratio", "major_axis_mm",
    "minor_axis_mm", "orientation_deg", "solidity", "convexity", "angularity_index",
    "cut_by_edge",
)


@dataclass(frozen=True, eq=False)
class Measurements:
    """What :func:`measure` finds in a phase map.

    ``aggregate_fraction`` (V_i): aggregate pixels / specimen pixels.
    ``n_aggregates``; ``specimen_area_m2``, ``aggregate_area_m2``; ``m_per_px``.
    ``aggregates``: a DataFrame, one row per aggregate, columns
    :data:`AGGREGATE_COLUMNS` (mm, mm^2, degrees): ``length_mm``/``width_mm`` are the
    sides of the minimum-area bounding rectangle and ``aspect_ratio`` their ratio
    (>= 1); ``major_axis_mm``/``minor_axis_mm``/``orientation_deg`` belong to the
    ellipse of equal second moments (orientation of the major axis, degrees
    counter-clockwise from +x as seen on the image, in (-90, 90]); ``solidity`` =
    area / convex-hull area; ``convexity`` = convex-hull perimeter / perimeter;
    ``angularity_index`` = (convex-hull perimeter / perimeter of the ellipse of equal
    area and elongation)^2, 1 for an ellipse and larger for angular outlines (in the
    spirit of Masad et al.'s index); ``cut_by_edge``: touches the image border or
    the specimen's edge (its size is then a lower bound).
    ``size_distribution``: a DataFrame with ``sieve_mm``, ``percent_passing`` (by
    area, sizes by ``size_by``), ``n_retained`` and ``area_retained_mm2`` (between
    the sieve and the next larger one), and ``gradation_percent_passing`` when a
    gradation was given (renormalised to stones above ``min_size_mm``).
    """

    aggregate_fraction: float
    n_aggregates: int
    specimen_area_m2: float
    aggregate_area_m2: float
    m_per_px: float
    aggregates: Any
    size_distribution: Any
    size_by: str = "equivalent_diameter"
    min_size_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Summary with unit-carrying keys (the per-aggregate table is left out:
        write it with ``aggregates.to_csv``)."""
        agg = self.aggregates
        mm2 = MM * MM
        out: dict[str, Any] = {
            "aggregate_fraction": self.aggregate_fraction,
            "n_aggregates": self.n_aggregates,
            "specimen_area_mm2": self.specimen_area_m2 / mm2,
            "aggregate_area_mm2": self.aggregate_area_m2 / mm2,
            "matrix_area_mm2": (self.specimen_area_m2 - self.aggregate_area_m2) / mm2,
            "mm_per_px": self.m_per_px / MM,
            "min_size_mm": None if self.min_size_m is None else self.min_size_m / MM,
            "size_by": self.size_by,
        }
        if len(agg):
            w = agg["area_mm2"].to_numpy()
            out.update({
                "mean_equivalent_diameter_mm": float(agg["equivalent_diameter_mm"].mean()),
                "area_weighted_equivalent_diameter_mm": float(
                    np.average(agg["equivalent_diameter_mm"], weights=w)),
                "max_equivalent_diameter_mm": float(agg["equivalent_diameter_mm"].max()),
                "mean_aspect_ratio": float(agg["aspect_ratio"].mean()),
                "mean_solidity": float(agg["solidity"].mean()),
                "mean_angularity_index": float(agg["angularity_index"].mean()),
                "n_cut_by_edge": int(agg["cut_by_edge"].sum()),
            })
        out["size_distribution"] = self.size_distribution.to_dict(orient="records")
        return out


def measure(
    phase_map: PhaseMap,
    sieves_m: tuple[float, ...] | None = None,
    *,
    gradation: Gradation | None = None,
    min_size_m: float | None = None,
    size_by: str = "equivalent_diameter",
) -> Measurements:
    """Measure ``phase_map``.

    ``sieves_m``: sieve openings (m) for the size distribution (default: the
    gradation's sieves, else Table 1's). ``gradation``: a gradation to compare with,
    renormalised to the stones above ``min_size_m`` (m; default the phase map's
    ``min_aggregate_size_mm``, else 2 mm). ``size_by``: ``'equivalent_diameter'``
    (diameter of the disk of equal area) or ``'width'`` (the shorter side of the
    minimum bounding rectangle, nearer to what a sieve sees).
    """
    import cv2
    import pandas as pd

    if not isinstance(phase_map, PhaseMap):
        raise ImageError(f"measure(): phase_map must be a PhaseMap, got {type(phase_map).__name__}")
    if size_by not in ("equivalent_diameter", "width"):
        raise InputError(f"measure(): size_by must be 'equivalent_diameter' or 'width', got {size_by!r}")
    if sieves_m is None:
        sieves_m = gradation.sieves_m if gradation is not None else TABLE1_SIEVES_M
    sieves = sorted((float(s) for s in sieves_m), reverse=True)
    if not sieves or any(not (s > 0) for s in sieves):
        raise InputError(f"measure(): sieves_m must be positive sizes in m, got {sieves_m!r}")
    if min_size_m is None:
        params = phase_map.params
        min_size_m = (params.min_aggregate_size_mm if params is not None else 2.0) * MM

    labels = phase_map.labels
    mpp = phase_map.m_per_px
    mm = mpp / MM  # mm per px
    spec = labels != OUTSIDE
    agg = labels == AGGREGATE
    n_spec = int(np.count_nonzero(spec))
    n_agg_px = int(np.count_nonzero(agg))
    if n_spec == 0:
        raise ImageError("measure(): the phase map has no specimen pixels")

    n, lab, stats, cents = cv2.connectedComponentsWithStats(agg.astype(np.uint8), connectivity=4)
    # which aggregates touch the image border or the outside of the specimen
    edge = np.zeros(labels.shape, bool)
    edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = True
    if not spec.all():
        edge |= cv2.dilate((~spec).astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    cut = np.zeros(n, bool)
    cut[np.unique(lab[edge & agg])] = True

    rows = []
    for i in range(1, n):
        x, y, w, h, area = (int(v) for v in stats[i])
        patch = np.pad((lab[y:y + h, x:x + w] == i).astype(np.uint8), 1)
        rows.append(_shape_row(i, patch, area, cents[i], mm, bool(cut[i])))
    table = pd.DataFrame(rows, columns=list(AGGREGATE_COLUMNS))
    table["cut_by_edge"] = table["cut_by_edge"].astype(bool)
    table["id"] = table["id"].astype(int)

    sizes = table["equivalent_diameter_mm"] if size_by == "equivalent_diameter" else table["width_mm"]
    sizes = sizes.to_numpy(dtype=float)
    areas = table["area_mm2"].to_numpy(dtype=float)
    total = areas.sum()
    coarse = gradation.coarse(min_size_m) if gradation is not None else None
    dist = []
    for k, s_m in enumerate(sieves):
        s_mm = s_m / MM
        upper = sieves[k - 1] / MM if k > 0 else math.inf
        sel = (sizes >= s_mm) & (sizes < upper)
        row = {
            "sieve_mm": s_mm,
            "percent_passing": float(100.0 * areas[sizes < s_mm].sum() / total) if total > 0 else float("nan"),
            "n_retained": int(sel.sum()),
            "area_retained_mm2": float(areas[sel].sum()),
        }
        if coarse is not None:
            row["gradation_percent_passing"] = coarse.passing_at(s_m) if s_m >= min_size_m else 0.0
        dist.append(row)
    size_distribution = pd.DataFrame(dist)

    return Measurements(
        aggregate_fraction=n_agg_px / n_spec,
        n_aggregates=n - 1,
        specimen_area_m2=n_spec * mpp * mpp,
        aggregate_area_m2=n_agg_px * mpp * mpp,
        m_per_px=mpp,
        aggregates=table,
        size_distribution=size_distribution,
        size_by=size_by,
        min_size_m=float(min_size_m),
    )


def _shape_row(i: int, patch: np.ndarray, area: int, centroid: np.ndarray,
               mm: float, cut: bool) -> list[Any]:
    """One row of the aggregate table; ``patch`` is the particle padded by 1 px."""
    import cv2

    cnts, _ = cv2.findContours(patch, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cnt = max(cnts, key=len)
    pts = cnt.reshape(-1, 2).astype(np.float32)
    # perimeter of the outline through pixel centres with the pixel staircase
    # straightened (Douglas-Peucker, 0.75 px): a digital circle gets ~2 pi r
    perim = float(cv2.arcLength(cv2.approxPolyDP(cnt, 0.75, True), True)) if len(cnt) > 2 else 0.0
    hull_c = cv2.convexHull(pts)
    hull_perim_c = float(cv2.arcLength(hull_c, True))
    # pixel-outline hull: through the pixels' corners
    corners = (pts[:, None, :] + np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]],
                                          np.float32)[None]).reshape(-1, 2)
    hull_o = cv2.convexHull(corners)
    hull_perim_o = float(cv2.arcLength(hull_o, True))
    (_, _), (rw, rh), _ = cv2.minAreaRect(corners)
    length, width = max(rw, rh), min(rw, rh)
    # convex hull in pixels (digital), so a convex particle has solidity 1
    hull_px = max(_lattice_points_in_convex(hull_c.reshape(-1, 2), patch.shape), area)
    # ellipse of equal second moments
    mom = cv2.moments(patch, binaryImage=True)
    mu20, mu02, mu11 = mom["mu20"] / area, mom["mu02"] / area, mom["mu11"] / area
    common = math.sqrt(max(((mu20 - mu02) / 2) ** 2 + mu11 ** 2, 0.0))
    lam1 = (mu20 + mu02) / 2 + common
    lam2 = max((mu20 + mu02) / 2 - common, 0.0)
    major, minor = 4 * math.sqrt(lam1), 4 * math.sqrt(lam2)
    orient = -0.5 * math.degrees(math.atan2(2 * mu11, mu20 - mu02))  # y up on screen
    if orient <= -90:
        orient += 180
    ratio = major / minor if minor > 0 else 1.0
    a = math.sqrt(area / math.pi * ratio)
    b = math.sqrt(area / math.pi / ratio)
    p_ell = math.pi * (3 * (a + b) - math.sqrt((3 * a + b) * (a + 3 * b)))  # Ramanujan
    hull_perim = 0.5 * (hull_perim_c + hull_perim_o)
    angularity = (hull_perim / p_ell) ** 2 if p_ell > 0 else 1.0
    convexity = min(hull_perim_c / perim, 1.0) if perim > 0 else 1.0
    return [
        i,
        area * mm * mm,
        math.sqrt(4 * area / math.pi) * mm,
        (centroid[0] + 0.5) * mm,
        (centroid[1] + 0.5) * mm,
        perim * mm,
        length * mm,
        width * mm,
        length / width if width > 0 else 1.0,
        major * mm,
        minor * mm,
        orient,
        area / hull_px,
        convexity,
        angularity,
        cut,
    ]


def _lattice_points_in_convex(poly: np.ndarray, shape: tuple[int, int]) -> int:
    """Number of pixel centres (integer x, y) inside or on a convex polygon."""
    poly = np.asarray(poly, dtype=np.float64)
    if len(poly) < 3:
        return len(poly)
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    pos = np.ones(shape, bool)
    neg = np.ones(shape, bool)
    for (x0, y0), (x1, y1) in zip(poly, np.roll(poly, -1, axis=0)):
        cr = (x1 - x0) * (yy - y0) - (y1 - y0) * (xx - x0)
        pos &= cr >= -1e-9
        neg &= cr <= 1e-9
    return int(np.count_nonzero(pos | neg))
