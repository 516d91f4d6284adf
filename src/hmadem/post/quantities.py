"""Quantities of a virtual test, as pure functions of arrays and DataFrames (SI).

Nothing here reads a file or knows the run-folder layout (that is
:mod:`hmadem.post.run`). Stress-strain functions take ``strain`` (-) and ``stress``
(Pa) with compression positive, in loading order; the *loading branch* is everything
up to the peak stress. A run's own results (the IDT's Eqs. 1-3, the plate-force
imbalance) are its protocol's analysis (:mod:`hmadem.protocols`, results.json), not
recomputed here.

==================================  ========================================================
function                            what
==================================  ========================================================
:func:`secant_modulus`              sigma(eps_a) / eps_a on the loading branch, eps_a = 150 ue
:func:`tangent_modulus`             least-squares slope over a strain window, with R^2
:func:`peak`                        peak stress, strain at peak
:func:`softening`                   post-peak slope, stress drop, residual stress
:func:`corrected_modulus`           E_c = CF E_i (Eqs. 19-20, via :mod:`hmadem.correction`)
:func:`corrected_strength`          S_c = (V_o/V_i)^0.655 S_i (Eq. 22)
:func:`broken_counts`               cumulative broken bonds per type on a strain grid
:func:`first_crack_strain`          strain at which the n-th bond breaks
:func:`find_contacts`               overlapping disk pairs from positions (no pair dump)
:func:`coordination_number`         2 (bonds + contacts) / particles
:func:`force_segments`              line segments and forces of a force-chain plot
:func:`force_statistics`            summary of a bond or contact force distribution
:func:`quasi_static_checks`         pass/fail of the quasi-static figures a run reported
==================================  ========================================================
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from ..errors import InputError
from ..protocols.results import MAX_IMBALANCE

#: strain of the paper's elastic load-unload (Sect. 5.1: "loaded until 150 um-strain")
SECANT_STRAIN = 150e-6
#: bond types (as :mod:`hmadem.assembly.model`): 1 aggregate, 2 matrix, 3 interface
BOND_TYPE_NAMES = {1: "aggregate", 2: "matrix", 3: "interface"}
V_O = 0.59  #: the real mixture's aggregate volume fraction (the paper's V_o)


# ------------------------------------------------------------------- helpers


def _curve(func: str, strain: Any, stress: Any) -> tuple[np.ndarray, np.ndarray]:
    e = np.asarray(strain, dtype=float).ravel()
    s = np.asarray(stress, dtype=float).ravel()
    if e.shape != s.shape:
        raise InputError(f"{func}(): strain and stress must have the same length, got "
                         f"{e.size} and {s.size}")
    if e.size < 2:
        raise InputError(f"{func}(): need at least 2 points, got {e.size}")
    ok = np.isfinite(e) & np.isfinite(s)
    if not ok.all():
        e, s = e[ok], s[ok]
        if e.size < 2:
            raise InputError(f"{func}(): fewer than 2 finite points")
    return e, s


def compression_positive(values: Any) -> np.ndarray:
    """``values`` with the sign flipped when its largest-magnitude entry is negative.

    Plate stresses and strains come with whatever sign the deck used; the curves of
    the paper (Figs. 7, 11) plot compression as positive.
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0 or not np.isfinite(v).any():
        return v
    k = int(np.nanargmax(np.abs(v)))
    return -v if v.flat[k] < 0 else v


def loading_branch(strain: Any, stress: Any) -> tuple[np.ndarray, np.ndarray]:
    """The points up to and including the peak stress."""
    e, s = _curve("loading_branch", strain, stress)
    k = int(np.argmax(s))
    return e[: k + 1], s[: k + 1]


def _crossing(func: str, e: np.ndarray, s: np.ndarray, at: float) -> float:
    """Stress where the strain first reaches ``at`` (linear between samples)."""
    hit = np.flatnonzero(e >= at)
    if not len(hit):
        raise InputError(f"{func}(): the loading branch ends at strain {e.max():.6g}, "
                         f"before the requested strain {at:.6g}")
    i = int(hit[0])
    if i == 0 or e[i] == at:
        return float(s[i])
    w = (at - e[i - 1]) / (e[i] - e[i - 1])
    return float(s[i - 1] + w * (s[i] - s[i - 1]))


# --------------------------------------------------------------- stiffness


def secant_modulus(strain: Any, stress: Any, at: float = SECANT_STRAIN) -> float:
    """Secant modulus sigma(at) / at, Pa, from the origin, on the loading branch.

    strain: axial strain (-, compression positive); stress: Pa; at: strain of the
    secant (default 150e-6, the paper's elastic load-unload). The stress at ``at`` is
    interpolated linearly where the strain first reaches it.
    """
    func = "secant_modulus"
    if not at > 0:
        raise InputError(f"{func}(): at must be a positive strain, got {at!r}")
    e, s = loading_branch(strain, stress)
    return _crossing(func, e, s, at) / at


class LinearFit(NamedTuple):
    """A least-squares line over a strain window (slope in Pa for a modulus)."""

    slope: float
    intercept: float
    r2: float
    n_points: int
    strain_lo: float
    strain_hi: float


def _fit(func: str, x: np.ndarray, y: np.ndarray, lo: float, hi: float) -> LinearFit:
    if x.size < 3:
        raise InputError(f"{func}(): {x.size} point(s) in the strain window "
                         f"[{lo:.6g}, {hi:.6g}]; need at least 3")
    A = np.column_stack([x, np.ones_like(x)])
    (m, c), *_ = np.linalg.lstsq(A, y, rcond=None)
    ss_res = float(np.sum((y - (m * x + c)) ** 2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)
    return LinearFit(float(m), float(c), r2, int(x.size), float(lo), float(hi))


def tangent_modulus(strain: Any, stress: Any,
                    window: tuple[float, float] = (0.0, SECANT_STRAIN)) -> LinearFit:
    """Tangent modulus: least-squares slope (Pa) of stress on strain over ``window``.

    window: (lo, hi) strains (-), inclusive, on the loading branch; at least 3 points
    must fall in it. Returns slope (the modulus, Pa), intercept (Pa), R^2, the number
    of points and the window.
    """
    func = "tangent_modulus"
    lo, hi = (float(w) for w in window)
    if not hi > lo:
        raise InputError(f"{func}(): window must be (lo, hi) with hi > lo, got {window!r}")
    e, s = loading_branch(strain, stress)
    m = (e >= lo) & (e <= hi)
    return _fit(func, e[m], s[m], lo, hi)


# ------------------------------------------------------------- strength, softening


class Peak(NamedTuple):
    stress_pa: float
    strain: float
    index: int


def peak(strain: Any, stress: Any) -> Peak:
    """Peak stress (Pa), the strain at it (-) and its index (first maximum)."""
    e, s = _curve("peak", strain, stress)
    k = int(np.argmax(s))
    return Peak(float(s[k]), float(e[k]), k)


@dataclass(frozen=True)
class Softening:
    """Post-peak behaviour of a stress-strain curve (SI).

    slope_pa: least-squares slope of the post-peak branch (Pa per unit strain,
    negative when the specimen softens), from the peak to the first point at or below
    ``until`` x peak (or the end); r2 its R^2; stress_drop_pa = peak - final stress;
    relative_drop = stress_drop_pa / peak; residual_stress_pa: the final stress;
    strain_end: last strain of the fit. NaN slope when fewer than 3 post-peak points.
    """

    slope_pa: float
    r2: float
    stress_drop_pa: float
    relative_drop: float
    residual_stress_pa: float
    strain_end: float
    n_points: int

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def softening(strain: Any, stress: Any, *, until: float = 0.5) -> Softening:
    """Post-peak softening of a curve (see :class:`Softening`); ``until`` in (0, 1)."""
    func = "softening"
    if not 0 < until < 1:
        raise InputError(f"{func}(): until must be in (0, 1), got {until!r}")
    e, s = _curve(func, strain, stress)
    k = int(np.argmax(s))
    post_e, post_s = e[k:], s[k:]
    below = np.flatnonzero(post_s <= until * s[k])
    stop = int(below[0]) + 1 if len(below) else len(post_s)
    fe, fs = post_e[:stop], post_s[:stop]
    if fe.size >= 3 and np.ptp(fe) > 0:
        fit = _fit(func, fe, fs, float(fe[0]), float(fe[-1]))
        slope, r2 = fit.slope, fit.r2
    else:
        slope, r2 = math.nan, math.nan
    drop = float(s[k] - s[-1])
    return Softening(slope, r2, drop, drop / s[k] if s[k] != 0 else math.nan, float(s[-1]),
                     float(fe[-1]), int(fe.size))


# ------------------------------------------------------- aggregate-volume correction


def corrected_modulus(e_i: Any, v_i: Any, v_o: float = V_O) -> float | np.ndarray:
    """E_c = exp(3.909 (V_o - V_i)) E_i, Eqs. 19-20 (Pa in, Pa out)."""
    from .. import correction

    return correction.corrected_modulus(e_i, v_i, v_o=v_o)


def corrected_strength(s_i: Any, v_i: Any, v_o: float = V_O) -> float | np.ndarray:
    """S_c = (V_o / V_i)^0.655 S_i, Eq. 22 (Pa in, Pa out)."""
    from .. import correction

    return correction.corrected_strength(s_i, v_i, v_o=v_o)


# --------------------------------------------------------------------- cracking


def bond_types_for(id1: Any, id2: Any, model_bonds: "pd.DataFrame") -> np.ndarray:  # noqa: F821
    """Bond type of each (id1, id2) pair from a bond table (columns id1, id2, type).

    The pair order does not matter; pairs not in the table get type 0.
    """
    a = np.asarray(id1, dtype=np.int64)
    b = np.asarray(id2, dtype=np.int64)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    ma = model_bonds["id1"].to_numpy(np.int64)
    mb = model_bonds["id2"].to_numpy(np.int64)
    mlo, mhi = np.minimum(ma, mb), np.maximum(ma, mb)
    big = int(max(hi.max(initial=0), mhi.max(initial=0))) + 1
    keys = mlo * big + mhi
    order = np.argsort(keys)
    skeys = keys[order]
    q = lo * big + hi
    pos = np.clip(np.searchsorted(skeys, q), 0, max(len(skeys) - 1, 0))
    out = np.zeros(len(q), dtype=np.int64)
    if len(skeys):
        found = skeys[pos] == q
        out[found] = model_bonds["type"].to_numpy(np.int64)[order][pos[found]]
    return out


def broken_counts(break_strain: Any, break_type: Any, strain_grid: Any,
                  types: Sequence[int] = (1, 2, 3)) -> "pd.DataFrame":  # noqa: F821
    """Cumulative number of broken bonds of each type at each strain of ``strain_grid``.

    break_strain: the strain at which each bond broke; break_type: its bond type.
    Returns a DataFrame with ``strain`` and one ``broken_<type>`` column per type and
    ``broken_total``; a bond counts as broken at strains >= its break strain.
    """
    import pandas as pd

    bs = np.asarray(break_strain, dtype=float)
    bt = np.asarray(break_type, dtype=np.int64)
    if bs.shape != bt.shape:
        raise InputError("broken_counts(): break_strain and break_type must have the same "
                         f"length, got {bs.size} and {bt.size}")
    grid = np.asarray(strain_grid, dtype=float)
    out = {"strain": grid}
    total = np.zeros(grid.shape, dtype=np.int64)
    for t in types:
        v = np.sort(bs[bt == t])
        c = np.searchsorted(v, grid, side="right")
        out[f"broken_{t}"] = c
        total = total + c
    out["broken_total"] = total + np.searchsorted(np.sort(bs[~np.isin(bt, list(types))]),
                                                  grid, side="right")
    return pd.DataFrame(out)


def first_crack_strain(strain: Any, broken: Any, n: int = 1) -> float:
    """First strain at which the cumulative broken-bond count reaches ``n`` (NaN: never).

    strain, broken: the strain (-) and cumulative broken bonds (any types summed) of a
    time series.
    """
    e = np.asarray(strain, dtype=float)
    b = np.asarray(broken, dtype=float)
    if e.shape != b.shape:
        raise InputError(f"first_crack_strain(): strain and broken must have the same length, "
                         f"got {e.size} and {b.size}")
    if n < 1:
        raise InputError(f"first_crack_strain(): n must be >= 1, got {n!r}")
    hit = np.flatnonzero(b >= n)
    return float(e[hit[0]]) if len(hit) else math.nan


# --------------------------------------------------------------- contacts, forces


def in_contact(dist_m: Any, r1_m: Any, r2_m: Any, *, tol: float = 0.0) -> np.ndarray:
    """Whether two disks overlap: dist < r1 + r2 - tol (all in m)."""
    return np.asarray(dist_m, float) < np.asarray(r1_m, float) + np.asarray(r2_m, float) - tol


def find_contacts(ids: Any, x: Any, y: Any, radius: Any, *, exclude: tuple[Any, Any] | None = None,
                  tol: float = 0.0) -> "pd.DataFrame":  # noqa: F821
    """Overlapping disk pairs from positions (when no pair/local dump was written).

    ids, x, y, radius: the disks (m); exclude: optional (id1, id2) arrays of pairs not
    to report (the bonds: a bonded pair is a bond, not a contact); tol: a pair is in
    contact when dist < r1 + r2 - tol. Returns a DataFrame id1 < id2, dist_m, overlap_m.
    """
    import pandas as pd
    from scipy.spatial import cKDTree

    ids = np.asarray(ids)
    xy = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    r = np.broadcast_to(np.asarray(radius, float), (len(ids),))
    if len(ids) < 2:
        return pd.DataFrame({"id1": [], "id2": [], "dist_m": [], "overlap_m": []})
    pairs = cKDTree(xy).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.hypot(*(xy[i] - xy[j]).T)
    overlap = r[i] + r[j] - d
    keep = overlap > tol
    a, b = ids[i[keep]], ids[j[keep]]
    out = pd.DataFrame({"id1": np.minimum(a, b), "id2": np.maximum(a, b), "dist_m": d[keep],
                        "overlap_m": overlap[keep]})
    if exclude is not None and len(out):
        bonded = pd.DataFrame({"id1": np.asarray(exclude[0]), "id2": np.asarray(exclude[1]),
                               "type": 1})
        out = out[bond_types_for(out["id1"].to_numpy(), out["id2"].to_numpy(), bonded) == 0]
    return out.sort_values(["id1", "id2"], ignore_index=True)


def coordination_number(n_particles: int, n_bonds: int, n_contacts: int = 0) -> float:
    """Mean coordination number Z = 2 (bonds + contacts) / particles.

    Each bond or contact joins two particles. Count bonds and contacts among the same
    particles as ``n_particles`` (hmadem: the specimen, types 1-3, without the plates),
    and a bonded pair once (as a bond, not again as a contact).
    """
    if n_particles <= 0:
        raise InputError(f"coordination_number(): n_particles must be positive, got {n_particles!r}")
    if n_bonds < 0 or n_contacts < 0:
        raise InputError("coordination_number(): counts must be >= 0, got "
                         f"n_bonds={n_bonds!r}, n_contacts={n_contacts!r}")
    return 2.0 * (n_bonds + n_contacts) / n_particles


def pair_index(ids: Any, id1: Any, id2: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row indices (i, j) into ``ids`` (sorted ascending) of pairs, and a found mask."""
    ids = np.asarray(ids)
    a = np.asarray(id1, dtype=ids.dtype if ids.dtype.kind in "iu" else np.int64)
    b = np.asarray(id2, dtype=a.dtype)
    i = np.clip(np.searchsorted(ids, a), 0, len(ids) - 1)
    j = np.clip(np.searchsorted(ids, b), 0, len(ids) - 1)
    ok = (ids[i] == a) & (ids[j] == b) if len(ids) else np.zeros(len(a), bool)
    return i, j, ok


def force_segments(ids: Any, x: Any, y: Any, id1: Any, id2: Any,
                   force: Any) -> tuple[np.ndarray, np.ndarray]:
    """Segments between the centres of paired particles, and the pair forces.

    ids: atom ids sorted ascending (as :class:`~hmadem.post.run.Frame`), x, y: centres
    (m); id1, id2, force: the pairs (bonds or contacts) and their force (N, compression
    positive). Pairs naming an id absent from ``ids`` are dropped. Returns
    (segments (K, 2, 2) in m, force (K,) in N).
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    f = np.asarray(force, float)
    i, j, ok = pair_index(ids, id1, id2)
    i, j, f = i[ok], j[ok], f[ok]
    seg = np.empty((len(i), 2, 2))
    seg[:, 0, 0], seg[:, 0, 1] = x[i], y[i]
    seg[:, 1, 0], seg[:, 1, 1] = x[j], y[j]
    return seg, f


def force_statistics(force: Any) -> dict[str, float]:
    """Summary of a force distribution (N; compression > 0, tension < 0).

    Keys: n, n_compressive, n_tensile, mean_abs_n, std_n, max_compressive_n,
    max_tensile_n (the most negative force, as a positive magnitude), p50/p90/p99 of
    |F| (``abs_p50_n``...).
    """
    f = np.asarray(force, float).ravel()
    f = f[np.isfinite(f)]
    if not f.size:
        return {"n": 0}
    a = np.abs(f)
    return {
        "n": int(f.size),
        "n_compressive": int(np.sum(f > 0)),
        "n_tensile": int(np.sum(f < 0)),
        "mean_abs_n": float(a.mean()),
        "std_n": float(f.std()),
        "max_compressive_n": float(max(f.max(), 0.0)),
        "max_tensile_n": float(max(-f.min(), 0.0)),
        "abs_p50_n": float(np.percentile(a, 50)),
        "abs_p90_n": float(np.percentile(a, 90)),
        "abs_p99_n": float(np.percentile(a, 99)),
    }


# ----------------------------------------------------------------- quasi-static checks


@dataclass(frozen=True)
class Check:
    """A pass/fail check: ``value`` against ``limit`` (``value <= limit`` passes)."""

    name: str
    value: float
    limit: float
    passed: bool
    what: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


#: default quasi-static limits (value <= limit passes); the imbalance limit is the
#: protocols' own (hmadem.protocols.results.MAX_IMBALANCE)
QUASI_STATIC_LIMITS = {
    "imbalance_at_peak": (MAX_IMBALANCE, "top vs bottom plate stress mismatch at peak, |dS|/S"),
    "ke_ratio_at_peak": (0.01, "kinetic / strain energy ratio at the peak"),
}


def quasi_static_checks(values: Mapping[str, Any],
                        limits: Mapping[str, tuple[float, str]] | None = None) -> list[Check]:
    """Pass/fail of the quasi-static indicators found in ``values``.

    values: e.g. a run's results (``imbalance_at_peak``, ``ke_ratio_max``); indicators
    missing from ``values`` are not checked. limits: name -> (limit, description),
    default :data:`QUASI_STATIC_LIMITS`.
    """
    lim = QUASI_STATIC_LIMITS if limits is None else limits
    out = []
    for name, (limit, what) in lim.items():
        v = values.get(name)
        if v is None:
            continue
        v = float(v)
        out.append(Check(name, v, float(limit), bool(np.isfinite(v) and v <= limit), what))
    return out


__all__ = [
    "BOND_TYPE_NAMES", "Check", "LinearFit", "Peak", "QUASI_STATIC_LIMITS", "SECANT_STRAIN",
    "Softening", "V_O", "bond_types_for", "broken_counts", "compression_positive",
    "coordination_number", "corrected_modulus", "corrected_strength", "find_contacts",
    "first_crack_strain",
    "force_segments", "force_statistics", "in_contact",
    "loading_branch", "pair_index", "peak", "quasi_static_checks", "secant_modulus",
    "softening", "tangent_modulus",
]
