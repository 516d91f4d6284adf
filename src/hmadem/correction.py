"""Aggregate-volume correction of DEM predictions (the paper's Eqs. 18-22), fits, bounds.

The paper's regressions are in its own units and this module keeps them there only
inside: every function takes and returns SI (Pa), converting at the call.

- Eq. 18, :func:`modulus_eq18`: E_i* [MPa] = a (E_am* [MPa])^b exp(c V_i)
- Eq. 19, :func:`modulus_cf`: CF = exp(c (V_o - V_i))
- Eq. 20, :func:`corrected_modulus`: E_c* = CF E_i*
- Eq. 21, :func:`strength_eq21`: S_i [kPa] = a (E_am* [MPa])^b V_i^c exp(d %CNF)
- Eq. 22, :func:`strength_cf`: CF = (V_o / V_i)^c; :func:`corrected_strength`: S_c = CF S_i

with a, b, c = 1.983, 0.787, 3.909 (Eq. 18) and a, b, c, d = 287.5, 0.536, 0.655,
-0.031 (Eq. 21); V_o = 0.59 is the aggregate volume fraction of the real mixture.

Table 2 of the paper prints E*_AM @ 1 Hz = 472 MPa for 1.5 % CNF and 679 MPa for
6.5 % CNF; Table 3 (k_n = 2 E t: 1,358 and 944 MPa-m), Table 4 and Table 5 through
Eqs. 18 and 21 all need the reverse (1.5 % CNF = 679, 6.5 % CNF = 472 MPa). The tests
show this; :data:`E_AM_1HZ_PA` holds the consistent values.

:func:`fit_modulus_relation` and :func:`fit_strength_relation` refit the two relations
by linear least squares in log space, :func:`fit_fraction_exponent` and
:func:`fit_fraction_power` their dependence on V_i alone (Fig. 9, the exponents c of
Eqs. 20 and 22); :func:`voigt_reuss_bounds` and
:func:`hashin_shtrikman_bounds` give the two-phase bounds of Fig. 8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, NamedTuple

import numpy as np

from .errors import InputError
from .lab.checks import as_array, as_output, first_bad, positive_array
from .units import KPA, MPA

#: aggregate volume fraction of the paper's mixtures (V_o)
V_O = 0.59

#: E*_AM at 1 Hz, Pa, as Tables 3-5 and Eqs. 18/21 use them (Table 2 swaps the CNF two)
E_AM_1HZ_PA: dict[str, float] = {
    "neat": 391 * MPA,
    "1.5% CNF": 679 * MPA,
    "6.5% CNF": 472 * MPA,
}

#: CNF content, %, of the paper's three mixtures
CNF_PERCENT: dict[str, float] = {"neat": 0.0, "1.5% CNF": 1.5, "6.5% CNF": 6.5}


def _fraction(func: str, name: str, value: Any, *, open_low: bool) -> np.ndarray:
    a = as_array(func, name, value)
    bad = (a <= 0) if open_low else (a < 0)
    bad = bad | (a > 1)
    if np.any(bad):
        rng = "(0, 1]" if open_low else "[0, 1]"
        raise InputError(
            f"{func}(): {name} must be a volume fraction in {rng}, got {first_bad(value, bad)}"
        )
    return a


def _coef(func: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{func}(): {name} must be a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise InputError(f"{func}(): {name} must be finite, got {value!r}")
    return float(value)


# ------------------------------------------------------------------ Eqs. 18-20


def modulus_eq18(
    e_am_pa: Any, v_i: Any, a: float = 1.983, b: float = 0.787, c: float = 3.909
) -> float | np.ndarray:
    """DEM modulus of an image with aggregate fraction V_i, Eq. 18, Pa.

    The paper's regression is in MPa: E_i*[MPa] = a (E_am*[MPa])^b exp(c V_i)
    (R^2 = 0.95, n = 54). ``e_am_pa`` (asphalt-mastic E*, Pa) is converted to MPa, the
    result back to Pa. ``v_i``: aggregate volume fraction in [0, 1].
    """
    func = "modulus_eq18"
    e = positive_array(func, "e_am_pa", e_am_pa)
    v = _fraction(func, "v_i", v_i, open_low=False)
    a = _coef(func, "a", a)
    b = _coef(func, "b", b)
    c = _coef(func, "c", c)
    if a <= 0:
        raise InputError(f"{func}(): a must be positive, got {a!r}")
    return as_output(a * (e / MPA) ** b * np.exp(c * v) * MPA)


def modulus_cf(v_i: Any, v_o: float = V_O, c: float = 3.909) -> float | np.ndarray:
    """Aggregate-volume correction factor for moduli, Eq. 19: CF = exp(c (V_o - V_i))."""
    func = "modulus_cf"
    v = _fraction(func, "v_i", v_i, open_low=False)
    vo = _fraction(func, "v_o", v_o, open_low=False)
    c = _coef(func, "c", c)
    return as_output(np.exp(c * (vo - v)))


def corrected_modulus(
    e_i: Any, v_i: Any, v_o: float = V_O, c: float = 3.909
) -> float | np.ndarray:
    """E_c* = CF E_i*, Eq. 20 (same unit as ``e_i``; SI Pa in hmadem)."""
    e = positive_array("corrected_modulus", "e_i", e_i)
    return as_output(modulus_cf(v_i, v_o, c) * e)


# ------------------------------------------------------------------ Eqs. 21-22


def strength_eq21(
    e_am_pa: Any,
    v_i: Any,
    cnf_percent: Any,
    a: float = 287.5,
    b: float = 0.536,
    c: float = 0.655,
    d: float = -0.031,
) -> float | np.ndarray:
    """DEM compressive strength of an image, Eq. 21, Pa.

    The paper's fit: S_i[kPa] = a (E_am*[MPa])^b V_i^c exp(d %CNF) (R^2 = 0.89,
    n = 18). ``e_am_pa`` in Pa is converted to MPa, S from kPa to Pa.
    ``cnf_percent``: CNF dosage in percent (0, 1.5, 6.5 in the paper).
    """
    func = "strength_eq21"
    e = positive_array(func, "e_am_pa", e_am_pa)
    v = _fraction(func, "v_i", v_i, open_low=True)
    cnf = as_array(func, "cnf_percent", cnf_percent)
    if np.any(cnf < 0):
        raise InputError(
            f"{func}(): cnf_percent must be >= 0, got {first_bad(cnf_percent, cnf < 0)}"
        )
    a = _coef(func, "a", a)
    if a <= 0:
        raise InputError(f"{func}(): a must be positive, got {a!r}")
    b, c, d = (_coef(func, n, x) for n, x in (("b", b), ("c", c), ("d", d)))
    return as_output(a * (e / MPA) ** b * v**c * np.exp(d * cnf) * KPA)


def strength_cf(v_i: Any, v_o: float = V_O, c: float = 0.655) -> float | np.ndarray:
    """Aggregate-volume correction factor for strengths, Eq. 22: CF = (V_o / V_i)^c."""
    func = "strength_cf"
    v = _fraction(func, "v_i", v_i, open_low=True)
    vo = _fraction(func, "v_o", v_o, open_low=True)
    c = _coef(func, "c", c)
    return as_output((vo / v) ** c)


def corrected_strength(
    s_i: Any, v_i: Any, v_o: float = V_O, c: float = 0.655
) -> float | np.ndarray:
    """S_c = (V_o / V_i)^c S_i, Eq. 22 (same unit as ``s_i``; SI Pa in hmadem)."""
    s = positive_array("corrected_strength", "s_i", s_i)
    return as_output(strength_cf(v_i, v_o, c) * s)


# ---------------------------------------------------------------------- fitting


@dataclass(frozen=True)
class FitResult:
    """A log-space least-squares refit of Eq. 18 or Eq. 21.

    ``coefficients`` are in the paper's units (E in MPa, S in kPa) with the names of
    :func:`modulus_eq18` / :func:`strength_eq21`, so ``modulus_eq18(e, v,
    **fit.coefficients)`` evaluates the fit. ``r2`` is the coefficient of
    determination of the fitted (log) quantity; ``n`` the number of rows.
    """

    coefficients: dict
    r2: float
    n: int
    form: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "coefficients": dict(self.coefficients),
            "r2": self.r2,
            "n": self.n,
            "form": self.form,
        }


_FORM_18 = "E_i* [MPa] = a * (E_am* [MPa])^b * exp(c * V_i)  (fit: ln E = ln a + b ln E_am + c V)"
_FORM_21 = (
    "S_i [kPa] = a * (E_am* [MPa])^b * V_i^c * exp(d * %CNF)  "
    "(fit: ln S = ln a + b ln E_am + c ln V + d %CNF)"
)


def _columns(func: str, df: Any, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    if not hasattr(df, "__getitem__"):
        raise InputError(
            f"{func}(): df must be a DataFrame or a mapping of columns, got {type(df).__name__}"
        )
    have = list(getattr(df, "columns", df.keys() if isinstance(df, Mapping) else []))
    missing = [n for n in names if n not in have]
    if missing:
        raise InputError(
            f"{func}(): df must have columns {list(names)}; missing {missing}, got {have}"
        )
    out: dict[str, np.ndarray] = {}
    lengths = set()
    for n in names:
        col = df[n]
        try:
            a = np.asarray(col, dtype=float).ravel()
        except (TypeError, ValueError):
            raise InputError(
                f"{func}(): column {n!r} must be numeric, got {list(col)[:5]!r}"
            ) from None
        if not np.all(np.isfinite(a)):
            i = int(np.argmax(~np.isfinite(a)))
            raise InputError(
                f"{func}(): column {n!r} must be finite, got {float(a[i])!r} in row {i}"
            )
        out[n] = a
        lengths.add(a.size)
    if len(lengths) != 1:
        raise InputError(f"{func}(): columns must have equal lengths, got {sorted(lengths)}")
    return out


def _require(func: str, name: str, a: np.ndarray, bad: np.ndarray, what: str) -> None:
    if np.any(bad):
        i = int(np.argmax(bad))
        raise InputError(
            f"{func}(): column {name!r} must be {what}, got {float(a[i])!r} in row {i}"
        )


def _lstsq(
    func: str, x: np.ndarray, y: np.ndarray, names: tuple[str, ...]
) -> tuple[np.ndarray, float]:
    n, p = x.shape
    if n <= p:
        raise InputError(
            f"{func}(): df must have more rows than the {p} coefficients to fit "
            f"(at least {p + 1}), got {n}"
        )
    scale = np.linalg.norm(x, axis=0)
    scale[scale == 0] = 1.0
    xs = x / scale
    sv = np.linalg.svd(xs, compute_uv=False)
    if sv[-1] <= 1e-10 * sv[0]:
        raise InputError(
            f"{func}(): the design must have full rank to separate {list(names)}, got a "
            "rank-deficient one (a predictor is constant or collinear with another, e.g. "
            "all V_i equal)"
        )
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    resid = y - x @ coef
    ss_res = float(resid @ resid)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    if ss_tot > 0:
        r2 = 1.0 - ss_res / ss_tot
    else:
        r2 = 1.0 if ss_res <= 1e-24 * max(1.0, float(y @ y)) else 0.0
    return coef, r2


def fit_modulus_relation(df: Any) -> FitResult:
    """Refit Eq. 18: ln E = ln a + b ln E_am + c V by least squares.

    df: a DataFrame (or mapping) with columns ``e_am_pa`` (Pa, > 0), ``v_i`` (volume
    fraction in [0, 1]) and ``modulus_pa`` (Pa, > 0). Coefficients are returned in
    the paper's units (a for MPa), comparable with 1.983, 0.787, 3.909.
    """
    func = "fit_modulus_relation"
    cols = _columns(func, df, ("e_am_pa", "v_i", "modulus_pa"))
    e_am, v, e = cols["e_am_pa"], cols["v_i"], cols["modulus_pa"]
    _require(func, "e_am_pa", e_am, e_am <= 0, "positive")
    _require(func, "modulus_pa", e, e <= 0, "positive")
    _require(func, "v_i", v, (v < 0) | (v > 1), "a volume fraction in [0, 1]")
    x = np.column_stack([np.ones_like(v), np.log(e_am / MPA), v])
    coef, r2 = _lstsq(func, x, np.log(e / MPA), ("ln a", "b", "c"))
    return FitResult(
        coefficients={"a": float(math.exp(coef[0])), "b": float(coef[1]), "c": float(coef[2])},
        r2=float(r2),
        n=int(v.size),
        form=_FORM_18,
    )


def fit_strength_relation(df: Any) -> FitResult:
    """Refit Eq. 21: ln S = ln a + b ln E_am + c ln V + d %CNF by least squares.

    df: columns ``e_am_pa`` (Pa, > 0), ``v_i`` (in (0, 1]), ``cnf_percent`` (>= 0) and
    ``strength_pa`` (Pa, > 0). Coefficients in the paper's units (a for S in kPa and
    E_am in MPa), comparable with 287.5, 0.536, 0.655, -0.031.
    """
    func = "fit_strength_relation"
    cols = _columns(func, df, ("e_am_pa", "v_i", "cnf_percent", "strength_pa"))
    e_am, v, cnf, s = cols["e_am_pa"], cols["v_i"], cols["cnf_percent"], cols["strength_pa"]
    _require(func, "e_am_pa", e_am, e_am <= 0, "positive")
    _require(func, "strength_pa", s, s <= 0, "positive")
    _require(func, "v_i", v, (v <= 0) | (v > 1), "a volume fraction in (0, 1]")
    _require(func, "cnf_percent", cnf, cnf < 0, ">= 0")
    x = np.column_stack([np.ones_like(v), np.log(e_am / MPA), np.log(v), cnf])
    coef, r2 = _lstsq(func, x, np.log(s / KPA), ("ln a", "b", "c", "d"))
    return FitResult(
        coefficients={
            "a": float(math.exp(coef[0])),
            "b": float(coef[1]),
            "c": float(coef[2]),
            "d": float(coef[3]),
        },
        r2=float(r2),
        n=int(v.size),
        form=_FORM_21,
    )


class FractionFit(NamedTuple):
    """The dependence on V_i alone at fixed E*_AM: ``c`` the exponent, ``a`` the
    prefactor (in the unit of the values fitted), ``n`` the points."""

    c: float
    a: float
    n: int


def _fraction_fit(func: str, x: np.ndarray, y: Any) -> FractionFit:
    v = positive_array(func, "values", y).ravel()
    if v.shape != x.shape:
        raise InputError(f"{func}(): v_i and values must have the same length, got {x.size} and {v.size}")
    if np.unique(x).size < 2:
        raise InputError(f"{func}(): at least 2 distinct aggregate fractions are needed, "
                         f"got {np.unique(x).size}")
    design = np.column_stack([np.ones_like(x), x])
    (ln_a, c), *_ = np.linalg.lstsq(design, np.log(v), rcond=None)
    return FractionFit(float(c), float(math.exp(ln_a)), int(x.size))


def fit_fraction_exponent(v_i: Any, values: Any) -> FractionFit:
    """Eq. 18's form in V_i alone (Fig. 9): values = a exp(c V_i), by least squares on
    ln(values); the paper's c is 3.909 (the exponent of Eqs. 19-20). ``v_i``: volume
    fractions in [0, 1]; ``values``: positive moduli (any unit; ``a`` is in it)."""
    x = _fraction("fit_fraction_exponent", "v_i", v_i, open_low=False).ravel()
    return _fraction_fit("fit_fraction_exponent", x, values)


def fit_fraction_power(v_i: Any, values: Any) -> FractionFit:
    """Eq. 21's form in V_i alone: values = a V_i^c, by least squares on ln(values)
    against ln(V_i); the paper's c is 0.655 (the exponent of Eq. 22). ``v_i`` in (0, 1];
    ``values``: positive strengths (any unit; ``a`` is in it)."""
    x = _fraction("fit_fraction_power", "v_i", v_i, open_low=True).ravel()
    return _fraction_fit("fit_fraction_power", np.log(x), values)


# ----------------------------------------------------------------------- bounds


class Bounds(NamedTuple):
    """Lower and upper bound of an effective modulus (same unit as the inputs)."""

    lower: float | np.ndarray
    upper: float | np.ndarray


class HSBounds(NamedTuple):
    """Hashin-Shtrikman bounds on bulk K, shear G and the Young's modulus E from them."""

    k_lower: float | np.ndarray
    k_upper: float | np.ndarray
    g_lower: float | np.ndarray
    g_upper: float | np.ndarray
    e_lower: float | np.ndarray
    e_upper: float | np.ndarray


def voigt_reuss_bounds(e1: Any, e2: Any, v2: Any) -> Bounds:
    """Reuss (harmonic) and Voigt (arithmetic) means of a two-phase modulus.

    lower = 1 / ((1 - v2)/e1 + v2/e2), upper = (1 - v2) e1 + v2 e2. Phase 1 is the
    matrix (asphalt mastic), phase 2 the inclusion (aggregate) with volume fraction
    ``v2``. Rigorous bounds for K and G; for E the Reuss mean is a rigorous lower bound
    and the Voigt mean of E is the upper bound when nu1 = nu2 (otherwise the rigorous
    one is E(K_Voigt, G_Voigt)).
    """
    func = "voigt_reuss_bounds"
    a = positive_array(func, "e1", e1)
    b = positive_array(func, "e2", e2)
    f = _fraction(func, "v2", v2, open_low=False)
    return Bounds(as_output(1.0 / ((1 - f) / a + f / b)), as_output((1 - f) * a + f * b))


def _dim(func: str, dim: Any) -> int:
    if dim not in (2, 3) or isinstance(dim, bool):
        raise InputError(f"{func}(): dim must be 2 or 3, got {dim!r}")
    return int(dim)


def e_nu_to_k_g(e: Any, nu: Any, dim: int = 3) -> tuple[Any, Any]:
    """(K, G) from Young's modulus and Poisson's ratio.

    dim=3: K = E / (3 (1 - 2 nu)), G = E / (2 (1 + nu)); nu in (-1, 0.5).
    dim=2 (plane stress, in-plane constants of a 2D continuum): the area bulk modulus
    K = E / (2 (1 - nu)), G = E / (2 (1 + nu)); nu in (-1, 1).
    """
    func = "e_nu_to_k_g"
    dim = _dim(func, dim)
    ee = positive_array(func, "e", e)
    n = as_array(func, "nu", nu)
    hi = 0.5 if dim == 3 else 1.0
    bad = (n <= -1) | (n >= hi)
    if np.any(bad):
        raise InputError(
            f"{func}(): nu must be in (-1, {hi}) for dim={dim}, got {first_bad(nu, bad)}"
        )
    k = ee / (3 * (1 - 2 * n)) if dim == 3 else ee / (2 * (1 - n))
    return as_output(k), as_output(ee / (2 * (1 + n)))


def k_g_to_e_nu(k: Any, g: Any, dim: int = 3) -> tuple[Any, Any]:
    """(E, nu) from bulk and shear moduli; inverse of :func:`e_nu_to_k_g`.

    dim=3: E = 9KG / (3K + G), nu = (3K - 2G) / (2 (3K + G)).
    dim=2: E = 4KG / (K + G), nu = (K - G) / (K + G).
    """
    func = "k_g_to_e_nu"
    dim = _dim(func, dim)
    kk = positive_array(func, "k", k)
    gg = positive_array(func, "g", g)
    if dim == 3:
        return as_output(9 * kk * gg / (3 * kk + gg)), as_output((3 * kk - 2 * gg) / (2 * (3 * kk + gg)))
    return as_output(4 * kk * gg / (kk + gg)), as_output((kk - gg) / (kk + gg))


def _hs_one(k1, g1, k2, g2, f2, km, gm, dim):
    f1 = 1 - f2
    yk = 2 * (dim - 1) / dim * gm
    k = 1 / (f1 / (k1 + yk) + f2 / (k2 + yk)) - yk
    yg = gm * (dim * km / 2 + (dim + 1) * (dim - 2) * gm / dim) / (km + 2 * gm)
    g = 1 / (f1 / (g1 + yg) + f2 / (g2 + yg)) - yg
    return k, g


def hashin_shtrikman_bounds(
    k1: Any, g1: Any, k2: Any, g2: Any, v2: Any, *, dim: int = 3
) -> HSBounds:
    """Hashin-Shtrikman bounds of an isotropic two-phase composite.

    Walpole's form, valid whether or not the stiffer phase in K is the stiffer in G:
    K = [sum f_i / (K_i + y_K)]^-1 - y_K with y_K = 2 (d-1)/d G_m, and
    G = [sum f_i / (G_i + y_G)]^-1 - y_G with
    y_G = G_m (d K_m/2 + (d+1)(d-2) G_m/d) / (K_m + 2 G_m), i.e.
    y_G = G_m (9 K_m + 8 G_m) / (6 (K_m + 2 G_m)) in 3D and K_m G_m / (K_m + 2 G_m)
    in 2D; K_m, G_m are the smallest phase moduli for the lower bound and the largest
    for the upper one. ``dim=2`` uses the plane (area) bulk modulus (see
    :func:`e_nu_to_k_g`). ``e_lower``/``e_upper`` are E(K, G) of the bound pairs
    (E increases with K and G, so they bound E too).
    """
    func = "hashin_shtrikman_bounds"
    dim = _dim(func, dim)
    k1a, g1a = positive_array(func, "k1", k1), positive_array(func, "g1", g1)
    k2a, g2a = positive_array(func, "k2", k2), positive_array(func, "g2", g2)
    f = _fraction(func, "v2", v2, open_low=False)
    kl, gl = _hs_one(k1a, g1a, k2a, g2a, f, np.minimum(k1a, k2a), np.minimum(g1a, g2a), dim)
    ku, gu = _hs_one(k1a, g1a, k2a, g2a, f, np.maximum(k1a, k2a), np.maximum(g1a, g2a), dim)
    el, _ = k_g_to_e_nu(kl, gl, dim)
    eu, _ = k_g_to_e_nu(ku, gu, dim)
    return HSBounds(as_output(kl), as_output(ku), as_output(gl), as_output(gu), el, eu)


def hashin_shtrikman_e_bounds(
    e1: Any, nu1: Any, e2: Any, nu2: Any, v2: Any, *, dim: int = 3
) -> Bounds:
    """HS bounds on Young's modulus from the phases' E and nu (Pa in, Pa out)."""
    k1, g1 = e_nu_to_k_g(e1, nu1, dim)
    k2, g2 = e_nu_to_k_g(e2, nu2, dim)
    hs = hashin_shtrikman_bounds(k1, g1, k2, g2, v2, dim=dim)
    return Bounds(hs.e_lower, hs.e_upper)


__all__ = [
    "Bounds",
    "CNF_PERCENT",
    "E_AM_1HZ_PA",
    "FitResult",
    "FractionFit",
    "HSBounds",
    "V_O",
    "corrected_modulus",
    "corrected_strength",
    "e_nu_to_k_g",
    "fit_fraction_exponent",
    "fit_fraction_power",
    "fit_modulus_relation",
    "fit_strength_relation",
    "hashin_shtrikman_bounds",
    "hashin_shtrikman_e_bounds",
    "k_g_to_e_nu",
    "modulus_cf",
    "modulus_eq18",
    "strength_cf",
    "strength_eq21",
    "voigt_reuss_bounds",
]
