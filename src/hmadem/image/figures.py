"""Pictures of phase maps: a colour-coded label image and an overlay on the scan.

matplotlib is imported inside the functions, with the non-interactive Agg backend.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ImageError
from ..io import atomic_file
from .segment import AGGREGATE, LOW_CONFIDENCE, MATRIX, VOID, PhaseMap

__all__ = ["phase_map_rgb", "plot_phase_map", "PHASE_COLOURS"]

#: RGB colours of the labels in :func:`phase_map_rgb`: outside, matrix, aggregate, void
PHASE_COLOURS = np.array([[0, 0, 0], [70, 70, 78], [235, 200, 120], [60, 170, 255]], np.uint8)


def phase_map_rgb(phase_map: PhaseMap) -> np.ndarray:
    """An ``(H, W, 3)`` uint8 RGB picture of the labels (black outside, dark grey
    matrix, sand-coloured aggregate, blue air voids), one pixel per pixel."""
    if not isinstance(phase_map, PhaseMap):
        raise ImageError(f"phase_map_rgb(): expected a PhaseMap, got {type(phase_map).__name__}")
    return PHASE_COLOURS[phase_map.labels]


def plot_phase_map(
    image: np.ndarray | None,
    phase_map: PhaseMap,
    path: str | os.PathLike,
    *,
    title: str | None = None,
    alpha: float = 0.45,
    dpi: int = 150,
) -> None:
    """Write a PNG: the scan (``image``, grey or RGB, same size as the phase map; None
    for the labels alone) with the aggregate tinted and outlined in orange, air voids
    outlined in blue, the specimen's outline in green and the outside shaded, beside
    the phase map itself; the title gives the method, its scale, the phase taken for
    the aggregate and the confidence (red when low), and warnings are printed below. Axes in mm from the image's top-left corner.
    Written atomically."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import cv2
    import matplotlib.pyplot as plt

    if not isinstance(phase_map, PhaseMap):
        raise ImageError(f"plot_phase_map(): expected a PhaseMap, got {type(phase_map).__name__}")
    labels = phase_map.labels
    h, w = labels.shape
    if image is not None:
        image = np.asarray(image)
        if image.shape[:2] != (h, w):
            raise ImageError(
                f"plot_phase_map(): image is {image.shape[1]} x {image.shape[0]} px but the "
                f"phase map is {w} x {h} px"
            )
        base = _to_rgb8(image)
    else:
        base = phase_map_rgb(phase_map)
    over = _overlay(base, labels, alpha)
    voids = labels == VOID

    mm = phase_map.mm_per_px
    extent = (0.0, w * mm, h * mm, 0.0)
    aspect_wide = w >= 1.3 * h
    fig, axes = plt.subplots(2 if aspect_wide else 1, 1 if aspect_wide else 2,
                             figsize=(8, 2 * 7.4 * h / w + 1.6) if aspect_wide else (10, 4.6 * h / w + 1.3),
                             constrained_layout=True)
    axes[0].imshow(over, extent=extent, interpolation="nearest")
    axes[0].set_title("aggregate outlined on the scan" if image is not None else "aggregate")
    axes[1].imshow(phase_map_rgb(phase_map), extent=extent, interpolation="nearest")
    frac = phase_map.aggregate_fraction
    head = f"phase map: aggregate fraction {frac:.3f}"
    if voids.any():
        head += f", voids {phase_map.void_fraction:.3f}"
    axes[1].set_title(head)
    for ax in axes:
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
    lines = _caption(phase_map, title)
    conf = phase_map.confidence or {}
    low = bool(conf) and conf["figure"] < LOW_CONFIDENCE
    if lines:
        fig.suptitle("\n".join(lines), color="firebrick" if low else "black", fontsize=10)
    if phase_map.warnings:
        fig.text(0.01, 0.005, "warning: " + " | ".join(phase_map.warnings), color="firebrick",
                 fontsize=7, wrap=True)
    from matplotlib.patches import Patch

    handles = [Patch(color=PHASE_COLOURS[MATRIX] / 255, label="matrix"),
               Patch(color=PHASE_COLOURS[AGGREGATE] / 255, label="aggregate")]
    if voids.any():
        handles.append(Patch(color=PHASE_COLOURS[VOID] / 255, label="air void"))
    axes[1].legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.8)
    try:
        with atomic_file(path, "wb") as fh:
            fig.savefig(fh, format="png", dpi=dpi)
    finally:
        plt.close(fig)


def _overlay(base: np.ndarray, labels: np.ndarray, alpha: float) -> np.ndarray:
    """``base`` (uint8 RGB) with the aggregate tinted and outlined in orange, the outside
    shaded, the specimen's outline in green and air voids outlined in blue."""
    import cv2

    agg = labels == AGGREGATE
    over = base.astype(np.float32)
    tint = np.array([255, 140, 0], np.float32)
    over[agg] = (1 - alpha) * over[agg] + alpha * tint
    over[labels == 0] *= 0.35
    edges = cv2.morphologyEx(agg.astype(np.uint8), cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)).astype(bool)
    over[edges & agg] = (255, 60, 0)
    spec = labels > 0
    if not spec.all():  # the specimen's outline as found, in green
        sedge = cv2.morphologyEx(spec.astype(np.uint8), cv2.MORPH_GRADIENT,
                                 np.ones((3, 3), np.uint8)).astype(bool)
        over[sedge & spec] = (40, 220, 90)
    voids = labels == VOID
    if voids.any():
        vedge = cv2.morphologyEx(voids.astype(np.uint8), cv2.MORPH_GRADIENT,
                                 np.ones((3, 3), np.uint8)).astype(bool)
        over[vedge & voids] = (0, 200, 255)
    over = np.clip(over, 0, 255).astype(np.uint8)
    return over


def _caption(phase_map: PhaseMap, title: str | None) -> list[str]:
    """The title lines: ``title`` and how the map was made (method, scale, polarity,
    confidence)."""
    lines = [title] if title else []
    conf = phase_map.confidence or {}
    if phase_map.method:
        how = f"method {phase_map.method}"
        sc = (phase_map.scale or {}).get("feature_scale_mm")
        if sc is not None:
            how += f" at {sc:.3g} mm"
        how += f", aggregate = {phase_map.polarity} phase"
        if conf:
            how += f", confidence {conf['figure']:.2f} (V_i spread {conf['vi_spread']:.3f})"
        lines.append(how)
    return lines


def _to_rgb8(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[..., :3]
    if img.dtype == np.uint16:
        img = (img / 257.0).round().astype(np.uint8)
    elif img.dtype != np.uint8:
        f = img.astype(np.float64)
        lo, hi = float(np.nanmin(f)), float(np.nanmax(f))
        img = ((f - lo) / (hi - lo) * 255 if hi > lo else np.zeros_like(f)).round().astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    return img
