"""Figures of virtual tests (the paper's Figs. 6-12), as pure functions of arrays.

Every function takes SI arrays (m, Pa, N, strain as a number), draws on a new
:class:`matplotlib.figure.Figure` (or on ``ax=`` when given) and returns the figure;
axes are labelled in the paper's units (stress MPa, strain % or microstrain, force N,
lengths mm). No pyplot, no global state: matplotlib is imported inside the functions
and renders with Agg. Save with :func:`save_figure` (PNG or SVG by suffix) or get the
bytes with :func:`figure_bytes`.

==============================  ================================================
function                        figure
==============================  ================================================
:func:`stress_strain`           curves of several runs, optional lab curve (Figs. 7, 11)
:func:`force_chains`            bond/contact forces as lines, black compression,
                                red tension, width by |F| (Fig. 6)
:func:`crack_map`               broken bonds coloured by bond type over the specimen
:func:`broken_bonds`            broken bonds per type vs strain
:func:`force_histogram`         distribution of bond / contact forces
:func:`modulus_vs_fraction`     E_i vs V_i with the exponential fit (Fig. 9)
:func:`measured_vs_predicted`   with the line of equality (Figs. 10, 12)
:func:`bounds`                  predicted E* between Voigt-Reuss and Hashin-Shtrikman
                                bounds vs E*_AM (Fig. 8)
==============================  ================================================
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..correction import fit_fraction_exponent
from ..errors import InputError
from ..units import MM, MPA, STRAIN_UNITS

#: bond type -> (name, colour) of crack maps and broken-bond curves
BOND_STYLE = {1: ("aggregate", "#1f77b4"), 2: ("matrix", "#ff7f0e"), 3: ("interface", "#d62728")}
#: atom type -> light fill colour of the specimen background of crack maps
ATOM_FILL = {1: "#c9c9c9", 2: "#f1ede4", 3: "#e8dcc4", 4: "#7f7f7f", 5: "#7f7f7f"}


def _figure(ax=None, figsize=(6.4, 4.4)):
    """(fig, ax): a new Agg figure, or ``ax`` and its figure."""
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def _strain_scale(strain_unit: str) -> tuple[float, str]:
    try:
        return STRAIN_UNITS[strain_unit]
    except KeyError:
        raise InputError(f"strain_unit must be one of {', '.join(STRAIN_UNITS)}, "
                         f"got {strain_unit!r}") from None


#: the resolutions a figure may be written at (dots per inch): beyond, a PNG of a
#: 6-inch figure runs into gigabytes
DPI_RANGE = (10, 1200)


def check_dpi(dpi, what: str = "dpi") -> int:
    """``dpi`` if it is an integer in :data:`DPI_RANGE`; InputError otherwise."""
    lo, hi = DPI_RANGE
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not lo <= dpi <= hi:
        raise InputError(f"{what} must be an integer from {lo} to {hi}, got {dpi!r}")
    return dpi


def save_figure(fig, path: str | os.PathLike, *, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path``; the format is the suffix (.png, .svg, .pdf); ``dpi``
    within :data:`DPI_RANGE`."""
    check_dpi(dpi, "save_figure(): dpi")
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg", "pdf"):
        raise InputError(f"save_figure(): the file must end in .png, .svg or .pdf, got {path.name!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format=fmt, dpi=dpi)
    return path


def figure_bytes(fig, fmt: str = "png", *, dpi: int = 110) -> bytes:
    """The figure encoded as PNG (or SVG/PDF) bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi)
    return buf.getvalue()


# ----------------------------------------------------------------- stress-strain


def _as_curves(curves: Any) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Normalise curves: mapping label -> (strain, stress) or DataFrame; or a sequence
    of (label, strain, stress)."""
    out = []
    items = curves.items() if isinstance(curves, Mapping) else curves
    for item in items:
        if isinstance(curves, Mapping):
            label, c = item
        elif len(item) == 3:
            label, e, s = item
            c = (e, s)
        else:
            raise InputError("stress_strain(): curves must map label -> (strain, stress) or "
                             "be (label, strain, stress) triples")
        if hasattr(c, "columns"):
            e, s = c["strain"].to_numpy(float), c["stress_pa"].to_numpy(float)
        else:
            e, s = (np.asarray(v, float) for v in c)
        if e.shape != s.shape:
            raise InputError(f"stress_strain(): curve {label!r} has {e.size} strains and "
                             f"{s.size} stresses")
        out.append((str(label), e, s))
    return out


def stress_strain(curves: Any, *, lab: tuple[Any, Any] | None = None,
                  lab_label: str = "laboratory", strain_unit: str = "%",
                  mark_peak: bool = True, title: str | None = None, ax=None):
    """Stress-strain curves (Figs. 7, 11): stress in MPa vs strain in % or microstrain.

    curves: mapping label -> (strain, stress_pa) or DataFrame with ``strain`` and
    ``stress_pa`` columns, or a sequence of (label, strain, stress_pa); compression
    positive. lab: an optional laboratory curve (strain, stress_pa), drawn dashed.
    """
    k, unit = _strain_scale(strain_unit)
    fig, ax = _figure(ax)
    data = _as_curves(curves)
    if not data and lab is None:
        raise InputError("stress_strain(): no curves to draw")
    for label, e, s in data:
        (line,) = ax.plot(e / k, s / MPA, lw=1.6, label=label)
        if mark_peak and s.size:
            i = int(np.nanargmax(s))
            ax.plot(e[i] / k, s[i] / MPA, "o", ms=5, color=line.get_color())
    if lab is not None:
        le, ls = (np.asarray(v, float) for v in lab)
        ax.plot(le / k, ls / MPA, "k--", lw=1.6, label=lab_label)
    ax.set_xlabel(f"axial strain ({unit})")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    if len(data) + (lab is not None) > 1 or lab is not None:
        ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return fig


# -------------------------------------------------------------------- force chains


def force_chains(segments: Any, forces: Any, *, outline: Sequence[float] | None = None,
                 window: Sequence[float] | None = None,
                 max_width: float = 3.0, min_width: float = 0.15, threshold: float = 0.0,
                 compressive_color: str = "black", tensile_color: str = "red",
                 title: str | None = None, figsize=(6.4, 6.4), ax=None):
    """Force chains (Fig. 6): a line between the centres of each bonded or contacting
    pair, black in compression (F > 0), red in tension (F < 0), width ~ |F|.

    segments: (K, 2, 2) line ends in m (from :func:`hmadem.post.quantities.force_segments`);
    forces: (K,) N; outline: optional (xmin, xmax, ymin, ymax) in m drawn as a grey
    rectangle; window: optional (xmin, xmax, ymin, ymax) in m to enlarge (as Fig. 6b):
    only pairs with an end inside are drawn, and widths scale with the largest |F| in
    it; threshold: pairs with |F| < threshold x max|F| are not drawn. Drawn as
    one :class:`~matplotlib.collections.LineCollection` (fast for 1e5+ lines),
    weakest first so the strong chains lie on top.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    seg = np.asarray(segments, float)
    f = np.asarray(forces, float)
    if seg.ndim != 3 or seg.shape[1:] != (2, 2) or len(seg) != len(f):
        raise InputError(f"force_chains(): segments must be (K, 2, 2) with K forces, got "
                         f"{seg.shape} and {f.shape}")
    fig, ax = _figure(ax, figsize)
    if window is not None:
        wx0, wx1, wy0, wy1 = (float(v) for v in window)
        if not (wx1 > wx0 and wy1 > wy0):
            raise InputError(f"force_chains(): window must be (xmin, xmax, ymin, ymax) with "
                             f"max > min, got {tuple(window)!r}")
        inside = ((seg[..., 0] >= wx0) & (seg[..., 0] <= wx1) &
                  (seg[..., 1] >= wy0) & (seg[..., 1] <= wy1)).any(axis=1)
        seg, f = seg[inside], f[inside]
    a = np.abs(f)
    fmax = float(a.max()) if a.size else 0.0
    keep = a >= threshold * fmax if fmax > 0 else np.zeros(len(f), bool)
    seg, f, a = seg[keep], f[keep], a[keep]
    order = np.argsort(a, kind="stable")
    seg, f, a = seg[order] / MM, f[order], a[order]
    widths = min_width + (max_width - min_width) * (a / fmax if fmax > 0 else a)
    colors = np.where(f >= 0, compressive_color, tensile_color)
    ax.add_collection(LineCollection(seg, linewidths=widths, colors=colors,
                                     capstyle="round", rasterized=len(seg) > 20000))
    if outline is not None:
        x0, x1, y0, y1 = (v / MM for v in outline)
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.6", lw=0.8)
    if window is not None:
        ax.set_xlim(wx0 / MM, wx1 / MM)
        ax.set_ylim(wy0 / MM, wy1 / MM)
    elif len(seg):
        ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(handles=[Line2D([], [], color=compressive_color, lw=2, label="compression"),
                       Line2D([], [], color=tensile_color, lw=2, label="tension")],
              loc="upper right", fontsize="small", framealpha=0.85,
              title=f"max |F| = {fmax:.3g} N", title_fontsize="small")
    if title:
        ax.set_title(title)
    return fig


# ------------------------------------------------------------------------ cracks


def crack_map(x: Any, y: Any, bond_type: Any, *, particles: Mapping[str, Any] | None = None,
              outline: Sequence[float] | None = None, marker_size: float = 9.0,
              title: str | None = None, figsize=(6.4, 6.4), ax=None):
    """Broken bonds where they broke, coloured by bond type, over the specimen.

    x, y: break positions (m); bond_type: 1 aggregate, 2 matrix, 3 interface.
    particles: optional mapping with ``x``, ``y``, ``radius`` (m) and ``types`` of the
    disks, drawn as a pale phase map underneath (one EllipseCollection);
    outline: optional (xmin, xmax, ymin, ymax) in m.
    """
    from matplotlib.collections import EllipseCollection

    bx, by = np.asarray(x, float), np.asarray(y, float)
    bt = np.asarray(bond_type, dtype=np.int64)
    if not (bx.shape == by.shape == bt.shape):
        raise InputError(f"crack_map(): x, y and bond_type must have the same length, got "
                         f"{bx.size}, {by.size}, {bt.size}")
    fig, ax = _figure(ax, figsize)
    if particles is not None:
        px, py = np.asarray(particles["x"], float) / MM, np.asarray(particles["y"], float) / MM
        d = 2 * np.asarray(particles["radius"], float) / MM
        d = np.broadcast_to(d, px.shape)
        types = np.asarray(particles.get("types", np.full(px.shape, 2)), dtype=np.int64)
        fc = [ATOM_FILL.get(int(t), "#eeeeee") for t in types]
        ax.add_collection(EllipseCollection(d, d, np.zeros_like(d), units="xy",
                                            offsets=np.column_stack([px, py]),
                                            offset_transform=ax.transData, facecolors=fc,
                                            edgecolors="none", rasterized=px.size > 5000))
    if outline is not None:
        x0, x1, y0, y1 = (v / MM for v in outline)
        ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.35", lw=1.0)
    for t, (name, color) in BOND_STYLE.items():
        m = bt == t
        ax.scatter(bx[m] / MM, by[m] / MM, s=marker_size, c=color, marker="o",
                   linewidths=0, label=f"{name} ({int(m.sum())})")
    other = ~np.isin(bt, list(BOND_STYLE))
    if other.any():
        ax.scatter(bx[other] / MM, by[other] / MM, s=marker_size, c="0.3", marker="x",
                   label=f"unknown type ({int(other.sum())})")
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(title=f"broken bonds: {bx.size}", fontsize="small", title_fontsize="small",
              loc="upper right", framealpha=0.85)
    if title:
        ax.set_title(title)
    return fig


def broken_bonds(strain: Any, counts: Mapping[int | str, Any], *, first_crack: float | None = None,
                 strain_unit: str = "%", title: str | None = None, ax=None):
    """Cumulative broken bonds per bond type vs strain, and their total.

    strain: (-) ; counts: bond type (1, 2, 3 or a name) -> cumulative count at each
    strain; first_crack: optional strain of the first break, marked by a dotted line.
    """
    k, unit = _strain_scale(strain_unit)
    e = np.asarray(strain, float)
    fig, ax = _figure(ax)
    total = np.zeros_like(e)
    for t, c in counts.items():
        c = np.asarray(c, float)
        if c.shape != e.shape:
            raise InputError(f"broken_bonds(): counts[{t!r}] has {c.size} values for "
                             f"{e.size} strains")
        name, color = BOND_STYLE.get(int(t), (str(t), None)) if str(t).isdigit() else (str(t), None)
        ax.plot(e / k, c, lw=1.6, color=color, label=name)
        total = total + c
    if len(counts) > 1:
        ax.plot(e / k, total, "k-", lw=1.0, alpha=0.7, label="total")
    if first_crack is not None and math.isfinite(first_crack):
        ax.axvline(first_crack / k, color="0.4", ls=":", lw=1.2,
                   label=f"first crack ({first_crack / k:.3g} {unit})")
    ax.set_xlabel(f"axial strain ({unit})")
    ax.set_ylabel("broken bonds (count)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def force_histogram(forces: Mapping[str, Any], *, bins: int = 60, log: bool = True,
                    title: str | None = None, ax=None):
    """Distributions of pair forces: label (e.g. "bonds", "contacts") -> forces (N).

    Compression is positive, tension negative; counts on a log axis by default.
    """
    fig, ax = _figure(ax)
    allf = [np.asarray(v, float) for v in forces.values()]
    allf = [v[np.isfinite(v)] for v in allf]
    if not any(v.size for v in allf):
        ax.text(0.5, 0.5, "no forces", ha="center", va="center", transform=ax.transAxes)
    else:
        lo = min(v.min() for v in allf if v.size)
        hi = max(v.max() for v in allf if v.size)
        if lo == hi:
            lo, hi = lo - 0.5, hi + 0.5
        edges = np.linspace(lo, hi, bins + 1)
        for label, v in zip(forces, allf):
            ax.hist(v, bins=edges, histtype="step", lw=1.5, label=f"{label} ({v.size})", log=log)
        ax.axvline(0, color="0.5", lw=0.8)
        ax.legend(fontsize="small")
    ax.set_xlabel("pair force (N), compression > 0")
    ax.set_ylabel("pairs (count)")
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    return fig


# -------------------------------------------------------------------- many runs


def _groups(n: int, groups: Any) -> list[str]:
    if groups is None:
        return ["DEM"] * n
    g = [str(v) for v in groups]
    if len(g) != n:
        raise InputError(f"groups must have one label per point ({n}), got {len(g)}")
    return g


def modulus_vs_fraction(v_i: Any, modulus_pa: Any, *, groups: Any = None, fit: bool = True,
                        v_o: float | None = 0.59, quantity: str = "E_i*",
                        title: str | None = None, ax=None):
    """Modulus of each image's DEM model vs its aggregate fraction V_i (Fig. 9).

    v_i: aggregate area fraction of each model (-); modulus_pa: its modulus (Pa);
    groups: optional label per point (e.g. mixture and frequency). fit: draw
    E = A exp(c V_i) fitted per group by
    :func:`hmadem.correction.fit_fraction_exponent` (Eq. 18's form; the paper found
    c = 3.909) when a group has >= 2 distinct V_i. v_o: mark V_o.
    """
    v = np.asarray(v_i, float)
    e = np.asarray(modulus_pa, float)
    if v.shape != e.shape:
        raise InputError(f"modulus_vs_fraction(): v_i and modulus_pa must have the same length, "
                         f"got {v.size} and {e.size}")
    g = _groups(v.size, groups)
    fig, ax = _figure(ax)
    for name in dict.fromkeys(g):
        m = np.array([x == name for x in g])
        pts = ax.plot(v[m], e[m] / MPA, "o", ms=6, label=name)[0]
        ok = m & (e > 0) & np.isfinite(e)
        if fit and len(np.unique(v[ok])) >= 2:
            c, a, _ = fit_fraction_exponent(v[ok], e[ok])
            xx = np.linspace(v[ok].min(), v[ok].max(), 50)
            ax.plot(xx, a * np.exp(c * xx) / MPA, "-", color=pts.get_color(), lw=1,
                    label=f"{name}: exp fit, c = {c:.3g}")
    if v_o is not None:
        ax.axvline(v_o, color="0.5", ls=":", lw=1, label=f"V_o = {v_o:g}")
    ax.set_xlabel("aggregate fraction of the image V_i (-)")
    ax.set_ylabel(f"DEM modulus {quantity} (MPa)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def measured_vs_predicted(measured_pa: Any, predicted_pa: Any, *, groups: Any = None,
                          quantity: str = "E*", unit: str = "MPa", band: float | None = None,
                          title: str | None = None, ax=None):
    """Measured vs DEM-predicted values with the line of equality (Figs. 10, 12).

    measured_pa, predicted_pa: Pa (shown in ``unit``: MPa or kPa); groups: optional
    label per point; band: optional relative band (e.g. 0.2) drawn around equality.
    """
    scale = {"MPa": MPA, "kPa": 1e3, "GPa": 1e9, "Pa": 1.0}.get(unit)
    if scale is None:
        raise InputError(f"measured_vs_predicted(): unit must be Pa, kPa, MPa or GPa, got {unit!r}")
    m = np.asarray(measured_pa, float) / scale
    p = np.asarray(predicted_pa, float) / scale
    if m.shape != p.shape:
        raise InputError(f"measured_vs_predicted(): {m.size} measured and {p.size} predicted values")
    g = _groups(m.size, groups)
    fig, ax = _figure(ax, (5.6, 5.2))
    for name in dict.fromkeys(g):
        sel = np.array([x == name for x in g])
        ax.plot(m[sel], p[sel], "o", ms=6, label=name)
    finite = np.concatenate([m[np.isfinite(m)], p[np.isfinite(p)]])
    hi = float(finite.max()) * 1.1 if finite.size else 1.0
    lo = 0.0
    ax.plot([lo, hi], [lo, hi], "k-", lw=1, label="line of equality")
    if band:
        ax.plot([lo, hi], [lo, hi * (1 + band)], "k:", lw=0.8, label=f"+/-{band:.0%}")
        ax.plot([lo, hi], [lo, hi * (1 - band)], "k:", lw=0.8)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    ax.set_xlabel(f"measured {quantity} ({unit})")
    ax.set_ylabel(f"DEM predicted {quantity} ({unit})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def bounds(e_am_pa: Any, curves: Mapping[str, tuple[Any, Any]], *,
           predicted: tuple[Any, Any] | None = None, measured: tuple[Any, Any] | None = None,
           title: str | None = None, ax=None):
    """Predicted E* between theoretical bounds vs the matrix modulus E*_AM (Fig. 8).

    e_am_pa: E*_AM grid (Pa); curves: name -> (lower_pa, upper_pa) arrays on that grid
    (e.g. from :func:`hmadem.post.summary.theoretical_bounds`); predicted, measured:
    optional (e_am_pa, e_hma_pa) points. Log-scaled modulus axis.
    """
    x = np.asarray(e_am_pa, float) / MPA
    fig, ax = _figure(ax, (8.8, 4.8))
    styles = ["-", "--", "-.", ":"]
    for (name, (lo, up)), ls in zip(curves.items(), styles * 4):
        lo, up = np.asarray(lo, float) / MPA, np.asarray(up, float) / MPA
        (line,) = ax.plot(x, up, ls, lw=1.3, label=f"{name} upper")
        ax.plot(x, lo, ls, lw=1.3, color=line.get_color(), alpha=0.7, label=f"{name} lower")
        ax.fill_between(x, lo, up, color=line.get_color(), alpha=0.06)
    if predicted is not None:
        ax.plot(np.asarray(predicted[0], float) / MPA, np.asarray(predicted[1], float) / MPA,
                "o", ms=6, color="C3", label="DEM predicted")
    if measured is not None:
        ax.plot(np.asarray(measured[0], float) / MPA, np.asarray(measured[1], float) / MPA,
                "s", ms=6, mfc="none", color="k", label="measured")
    ax.set_yscale("log")
    ax.set_xlabel("E*_AM of the asphalt matrix (MPa)")
    ax.set_ylabel("E* of the mixture (MPa)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    if title:
        ax.set_title(title)
    return fig


__all__ = ["BOND_STYLE", "DPI_RANGE", "bounds", "check_dpi", "broken_bonds", "crack_map", "figure_bytes",
           "force_chains", "force_histogram", "measured_vs_predicted", "modulus_vs_fraction",
           "save_figure", "stress_strain"]
