"""Quantities of a virtual test, as pure functions of arrays and DataFrames (SI).

Nothing here reads a file or knows the run-folder layout (that is
:mod:`hmadem.post.run`). Stress-strain functions take ``strain`` (-) and ``stress``
(Pa) with compression positive, in loading order; the *loading branch* is everything
up to the peak stress.

==================================  ========================================================
function                            what
==================================  ========================================================
:func:`secant_modulus`              sigma(eps_a) / eps_a on the loading branch, eps_a = 150 ue
:func:`tangent_modulus`             least-squares slope over a strain window, with R^2
:func:`peak`                        peak stress, strain at peak
:func:`softening`                   post-peak slope, stress drop, residual stress
:func:`idt_strengths`               ITS, ICS (Eqs. 2-3, via :mod:`hmadem.lab`)
:func:`idt_modulus`                 E* of an IDT (Eq. 1, via :mod:`hmadem.lab`)
:func:`idt_modulus_fit`             E* (Eq. 1) and nu of a ramp record by least squares
:func:`corrected_modulus`           E_c = CF E_i (Eqs. 19-20, via :mod:`hmadem.correction`)
:func:`corrected_strength`          S_c = (V_o/V_i)^0.655 S_i (Eq. 22)
:func:`broken_counts`               cumulative broken bonds per type on a strain grid
:func:`first_crack_strain`          strain at which the n-th bond breaks
:func:`find_contacts`               overlapping disk pairs from positions (no pair dump)
:func:`coordination_number`         2 (bonds + contacts) / particles
:func:`force_segments`              line segments and forces of a force-chain plot
:func:`force_statistics`            summary of a bond or contact force distribution
:func:`stress_imbalance`            top/bottom plate stress mismatch (quasi-static check)
==================================  ========================================================
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

from ..errors import InputError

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


# ------------------------------------------------------------------ IDT, Eqs. 1-3


def idt_strengths(peak_load_n: float, diameter_m: float, thickness_m: float) -> dict[str, float]:
    """ITS = 2P/(pi D t) and ICS = 6P/(pi D t) (Eqs. 2-3), Pa.

    peak_load_n: load at failure P, N (for a 2D model: the plate force for the model's
    thickness t); diameter_m: D, m; thickness_m: t, m. Uses :mod:`hmadem.lab`.
    """
    from .. import lab

    return {"its_pa": float(lab.indirect_tensile_strength(peak_load_n, diameter_m, thickness_m)),
            "ics_pa": float(lab.indirect_compressive_strength(peak_load_n, diameter_m, thickness_m))}


def idt_modulus(load_n: float, dv_m: float, dh_m: float, thickness_m: float, *,
                strip_width_m: float | None = None, coeffs: Any = None) -> float:
    """E* of an indirect-tension test, Eq. 1 (Kim et al.), Pa, via :mod:`hmadem.lab`.

    load_n: load amplitude P, N; dv_m, dh_m: vertical and horizontal deformation
    magnitudes over the gauge, m; thickness_m: d, m; coeffs: an
    :class:`hmadem.lab.IDTCoefficients` (default the 150 mm / 19 mm / 50.8 mm set);
    strip_width_m: a, m (default that of ``coeffs``).
    """
    from .. import lab

    c = lab.KIM_150MM if coeffs is None else coeffs
    a = c.strip_width_m if strip_width_m is None else strip_width_m
    return float(lab.idt_dynamic_modulus(load_n, a, thickness_m, dv_m, dh_m, c, signs="magnitude"))


@dataclass(frozen=True)
class IDTModulusFit:
    """E (Eq. 1) from a ramp record: P fitted on gamma2 D_V - beta2 D_H (SI)."""

    modulus_pa: float
    poisson_ratio: float
    r2: float
    n_points: int
    load_lo_n: float
    load_hi_n: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def idt_modulus_fit(load_n: Any, dv_m: Any, dh_m: Any, thickness_m: float, coeffs: Any, *,
                    window: tuple[float, float] = (0.1, 0.4)) -> IDTModulusFit:
    """E* of an IDT ramp (Eq. 1) as a least-squares slope, with nu (Kim et al.).

    load_n: load P (N) in loading order; dv_m, dh_m: vertical and horizontal gauge
    length changes (m) with the elastic solution's signs (D_V < 0 shortening, D_H > 0
    extending: the runner's gauge_v_m, gauge_h_m); thickness_m: t (m); coeffs: an
    :class:`hmadem.lab.IDTCoefficients` for the specimen's strip width, diameter and
    gauge (``hmadem.lab.idt_coefficients``). Eq. 1 is linear in P: over the points of
    the loading branch with window[0] <= P/P_max <= window[1],
    E = 2/(pi a t) (beta1 gamma2 - beta2 gamma1) dP/dX with X = gamma2 D_V - beta2 D_H;
    nu from the mean of Kim's ratio over the same points.
    """
    func = "idt_modulus_fit"
    p = np.asarray(load_n, float)
    dv = np.asarray(dv_m, float)
    dh = np.asarray(dh_m, float)
    if not (p.shape == dv.shape == dh.shape):
        raise InputError(f"{func}(): load_n, dv_m, dh_m must have the same length, got "
                         f"{p.size}, {dv.size}, {dh.size}")
    lo, hi = window
    if not 0 <= lo < hi <= 1:
        raise InputError(f"{func}(): window must be 0 <= lo < hi <= 1 (fractions of the peak "
                         f"load), got {window!r}")
    k = int(np.nanargmax(p))
    pm = p[k]
    if not pm > 0:
        raise InputError(f"{func}(): the load never becomes positive")
    sel = np.zeros(p.size, bool)
    sel[: k + 1] = (p[: k + 1] >= lo * pm) & (p[: k + 1] <= hi * pm)
    c = coeffs
    x = c.gamma2 * dv[sel] - c.beta2 * dh[sel]
    fit = _fit(func, x, p[sel], lo * pm, hi * pm)
    e = 2.0 / (math.pi * c.strip_width_m * thickness_m) * c.determinant * fit.slope
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = (c.beta1 * dh[sel] - c.gamma1 * dv[sel]) / x
    return IDTModulusFit(float(e), float(np.nanmean(nu)), fit.r2, fit.n_points,
                         float(lo * pm), float(hi * pm))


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


def stress_imbalance(top_pa: Any, bottom_pa: Any) -> np.ndarray:
    """| |top| - |bottom| | / mean(|top|, |bottom|): 0 when both plates carry the same load."""
    t = np.abs(np.asarray(top_pa, float))
    b = np.abs(np.asarray(bottom_pa, float))
    mean = 0.5 * (t + b)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(mean > 0, np.abs(t - b) / np.where(mean > 0, mean, 1.0), 0.0)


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


#: default quasi-static limits (value <= limit passes)
#: the imbalance limit is the protocols' own (hmadem.protocols.results.MAX_IMBALANCE)
QUASI_STATIC_LIMITS = {
    "imbalance_at_peak": (0.02, "top vs bottom plate stress mismatch at peak, |dS|/S"),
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
    "force_segments", "force_statistics", "idt_modulus", "idt_modulus_fit", "idt_strengths",
    "in_contact", "IDTModulusFit",
    "loading_branch", "pair_index", "peak", "quasi_static_checks", "secant_modulus",
    "softening", "stress_imbalance", "tangent_modulus",
]
