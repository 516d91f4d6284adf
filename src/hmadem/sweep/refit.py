"""Refitting the paper's aggregate-volume relations from a collected sweep table.

From the done modulus tests (columns ``e_am_pa``, ``v_i``, ``modulus_pa``) Eq. 18,
``E_i* = a (E_am*)^b exp(c V_i)``, and from the done strength tests (``e_am_pa``,
``v_i``, ``cnf_percent`` and the compressive strength, by default ``peak_stress_pa``
of the uniaxial tests) Eq. 21, ``S_i = a (E_am*)^b V_i^c exp(d %CNF)``, are refitted
with :func:`hmadem.correction.fit_modulus_relation` /
:func:`~hmadem.correction.fit_strength_relation`; the coefficients, R^2 and n are
reported next to the paper's. :func:`fig9` draws the modulus against V_i per E*_AM
(the paper's Fig. 9) with the fitted and the paper's curves.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..correction import fit_modulus_relation, fit_strength_relation, modulus_eq18
from ..errors import InputError
from ..post.figures import modulus_vs_fraction, save_figure
from ..units import MPA
from .store import collect

__all__ = ["PAPER", "RefitReport", "refit", "fig9", "modulus_rows", "strength_rows"]

#: the paper's fits: coefficients (E in MPa, S in kPa), R^2 and n
PAPER: dict[str, dict[str, Any]] = {
    "eq18": {"coefficients": {"a": 1.983, "b": 0.787, "c": 3.909}, "r2": 0.95, "n": 54},
    "eq21": {"coefficients": {"a": 287.5, "b": 0.536, "c": 0.655, "d": -0.031}, "r2": 0.89,
             "n": 18},
}


@dataclass
class RefitReport:
    """The two refits (None where the table could not support one, with the reason)."""

    modulus: Any = None  # hmadem.correction.FitResult
    strength: Any = None
    notes: dict[str, str] = field(default_factory=dict)
    figure: str | None = None

    def table(self):
        """Coefficients next to the paper's, one row per coefficient (plus R^2 and n)."""
        import pandas as pd

        rows = []
        for key, fit in (("eq18", self.modulus), ("eq21", self.strength)):
            paper = PAPER[key]
            for name, pv in paper["coefficients"].items():
                rows.append({"relation": key, "quantity": name, "paper": pv,
                             "refit": None if fit is None else fit.coefficients[name]})
            rows.append({"relation": key, "quantity": "R^2", "paper": paper["r2"],
                         "refit": None if fit is None else fit.r2})
            rows.append({"relation": key, "quantity": "n", "paper": paper["n"],
                         "refit": None if fit is None else fit.n})
        return pd.DataFrame(rows, columns=["relation", "quantity", "paper", "refit"])

    def to_dict(self) -> dict[str, Any]:
        return {
            "eq18": {"paper": PAPER["eq18"],
                     "refit": None if self.modulus is None else self.modulus.to_dict()},
            "eq21": {"paper": PAPER["eq21"],
                     "refit": None if self.strength is None else self.strength.to_dict()},
            "notes": dict(self.notes),
            "figure": self.figure,
        }

    def text(self) -> str:
        lines = []
        for key, fit, label in (("eq18", self.modulus, "Eq. 18  E_i* = a E_am*^b exp(c V_i)"),
                                ("eq21", self.strength,
                                 "Eq. 21  S_i = a E_am*^b V_i^c exp(d %CNF)")):
            paper = PAPER[key]
            lines.append(label)
            if fit is None:
                lines.append(f"  not fitted: {self.notes.get(key, 'no data')}")
                continue
            for name, pv in paper["coefficients"].items():
                lines.append(f"  {name:>4}  refit {fit.coefficients[name]:>10.4g}   paper {pv:>8.4g}")
            lines.append(f"   R^2  refit {fit.r2:>10.4f}   paper {paper['r2']:>8.2f}")
            lines.append(f"     n  refit {fit.n:>10d}   paper {paper['n']:>8d}")
        if self.figure:
            lines.append(f"Fig. 9: {self.figure}")
        return "\n".join(lines)


def _load(table_or_dir: Any):
    import pandas as pd

    if isinstance(table_or_dir, (str, os.PathLike)):
        root = Path(table_or_dir)
        if root.is_dir():
            return collect(root, write=True), root
        if root.suffix == ".parquet":
            return pd.read_parquet(root), root.parent
        if root.suffix == ".csv":
            return pd.read_csv(root), root.parent
        raise InputError(f"refit(): table_or_dir must be a sweep folder, a .parquet or a .csv, "
                         f"got {root}")
    if not hasattr(table_or_dir, "columns"):
        raise InputError(f"refit(): table_or_dir must be a DataFrame or a path, got "
                         f"{type(table_or_dir).__name__}")
    return table_or_dir, None


def _done(df, quasi_static_only: bool = False):
    d = df[df["state"] == "done"] if "state" in df.columns else df
    if quasi_static_only and "quasi_static" in d.columns:
        d = d[d["quasi_static"].fillna(False).astype(bool)]
    return d


def _numbers(d, columns: list[str]):
    """``d[columns]`` as floats; InputError naming the point and the value when one
    holds text (a damaged or hand-edited results.json)."""
    import pandas as pd

    out = d[columns].copy()
    for c in columns:
        num = pd.to_numeric(out[c], errors="coerce")
        bad = num.isna() & out[c].notna()
        if bad.any():
            i = bad.to_numpy().argmax()
            who = f"point {d['id'].iloc[i]}" if "id" in d.columns else f"row {i + 1}"
            raise InputError(f"refit(): {who}: {c} is {out[c].iloc[i]!r}, not a number "
                             "(its results.json or the table is damaged); run the point "
                             "again or remove it")
        out[c] = num.astype(float)
    return out


def modulus_rows(df, *, column: str = "modulus_pa", quasi_static_only: bool = False):
    """The done modulus tests: columns e_am_pa, v_i, modulus_pa (finite, positive)."""
    d = _done(df, quasi_static_only)
    if "protocol" in d.columns:
        d = d[d["protocol"] == "modulus"]
    if column not in d.columns:
        return d.iloc[0:0].assign(e_am_pa=[], v_i=[], modulus_pa=[])[["e_am_pa", "v_i", "modulus_pa"]]
    out = _numbers(d, ["e_am_pa", "v_i", column] + (["e_am_mpa"] if "e_am_mpa" in d.columns else []))
    out = out.rename(columns={column: "modulus_pa"})
    ok = out.notna().all(axis=1) & (out["modulus_pa"] > 0)
    return out[ok]


def strength_rows(df, *, column: str = "peak_stress_pa", protocols: tuple[str, ...] = ("uniaxial",),
                  quasi_static_only: bool = False):
    """The done strength tests: columns e_am_pa, v_i, cnf_percent, strength_pa."""
    d = _done(df, quasi_static_only)
    if "protocol" in d.columns:
        d = d[d["protocol"].isin(protocols)]
    if column not in d.columns:
        return d.iloc[0:0].assign(e_am_pa=[], v_i=[], cnf_percent=[], strength_pa=[])[
            ["e_am_pa", "v_i", "cnf_percent", "strength_pa"]]
    out = _numbers(d, ["e_am_pa", "v_i", "cnf_percent", column])
    out = out.rename(columns={column: "strength_pa"})
    ok = out.notna().all(axis=1) & (out["strength_pa"] > 0) & (out["v_i"] > 0)
    return out[ok]


def refit(table_or_dir: Any, *, modulus_column: str = "modulus_pa",
          strength_column: str = "peak_stress_pa",
          strength_protocols: tuple[str, ...] = ("uniaxial",),
          quasi_static_only: bool = False,
          figure: str | os.PathLike | bool | None = None) -> RefitReport:
    """Refit Eqs. 18 and 21 from a collected table (or a sweep folder, which is
    collected first, or a results .parquet/.csv).

    figure: a path for Fig. 9 (PNG), True for ``fig9_modulus_vs_vi.png`` in the sweep
    folder, None/False for none. A relation the data cannot support (too few rows, one
    E*_AM only) is reported in ``notes`` instead of raising. ``quasi_static_only``
    leaves out the runs whose results say ``quasi_static = false``.
    """
    df, root = _load(table_or_dir)
    report = RefitReport()
    mod = modulus_rows(df, column=modulus_column, quasi_static_only=quasi_static_only)
    if len(mod):
        try:
            report.modulus = fit_modulus_relation(mod)
        except InputError as exc:
            report.notes["eq18"] = str(exc)
    else:
        report.notes["eq18"] = f"no done modulus test with a {modulus_column} value"
    st = strength_rows(df, column=strength_column, protocols=strength_protocols,
                       quasi_static_only=quasi_static_only)
    if len(st):
        try:
            report.strength = fit_strength_relation(st)
        except InputError as exc:
            report.notes["eq21"] = str(exc)
    else:
        report.notes["eq21"] = (f"no done {'/'.join(strength_protocols)} test with a "
                                f"{strength_column} value")
    if figure and len(mod):
        if figure is True:
            if root is None:
                raise InputError("refit(): figure=True needs a sweep folder; give a path")
            figure = Path(root) / "fig9_modulus_vs_vi.png"
        report.figure = str(fig9(mod, figure, fit=report.modulus))
    return report


def fig9(rows, path: str | os.PathLike, *, fit=None):
    """The paper's Fig. 9: DEM modulus against V_i, one series per E*_AM, written to
    ``path`` (PNG/SVG/PDF). ``rows``: columns e_am_pa, v_i, modulus_pa. Drawn by
    :func:`hmadem.post.figures.modulus_vs_fraction` (points and an exponential fit per
    E*_AM) with the refitted Eq. 18 (solid, when ``fit``) and the paper's (dashed)
    at each E*_AM added. Returns the path."""
    path = Path(path)
    e_mpa = np.round(np.asarray(rows["e_am_pa"], float) / MPA, 6)
    v = np.asarray(rows["v_i"], float)
    e = np.asarray(rows["modulus_pa"], float)
    labels = [f"E*_AM = {x:g} MPa" for x in e_mpa]
    fig = modulus_vs_fraction(v, e, groups=labels, fit=False,
                              title="Fig. 9: solid refit Eq. 18, dashed paper Eq. 18")
    ax = fig.axes[0]
    colours = {ln.get_label(): ln.get_color() for ln in ax.get_lines()}
    vv = np.linspace(max(0.0, v.min() - 0.05), min(1.0, v.max() + 0.05), 60)
    for x, lab in dict.fromkeys(zip(e_mpa, labels)):
        c = colours.get(lab, "0.3")
        if fit is not None:
            ax.plot(vv, modulus_eq18(x * MPA, vv, **fit.coefficients) / MPA, "-", color=c, lw=1)
        ax.plot(vv, modulus_eq18(x * MPA, vv) / MPA, "--", color=c, lw=1, alpha=0.7)
    return save_figure(fig, path)
