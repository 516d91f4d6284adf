"""Uniaxial compression to failure (the paper's Section 5.1; lammps_inputs/in.uniaxial)."""

from __future__ import annotations

import os
from typing import Any, Mapping

from ..lmp.decks import DECKS
from . import results as R
from ._run import run_and_record

__all__ = ["MODULUS_WINDOW", "analyse_uniaxial", "uniaxial"]

#: loading-branch window of the modulus fit, fractions of the peak stress
MODULUS_WINDOW = (0.1, 0.5)


def analyse_uniaxial(df, info: Mapping[str, Any], *, max_imbalance: float = R.MAX_IMBALANCE,
                     window: tuple[float, float] = MODULUS_WINDOW, instant=None,
                     geometry: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Peak stress, strain at peak, tangent modulus and Poisson's ratio of the
    loading branch (rows before the peak with stress in ``window`` x peak and fewer than
    1 % of the bonds broken), and the quasi-static checks, from a uniaxial (or direct
    tension) time series. ``geometry`` is not needed (the registry's signature)."""
    i = R.peak_row(df)
    peak = float(df["stress_pa"].iloc[i])
    out: dict[str, Any] = {
        "peak_stress_pa": peak,
        "peak_force_n": float(0.5 * (df["force_top_n"].iloc[i] + df["force_bottom_n"].iloc[i])),
        "strain_at_peak": float(df["strain_plate"].iloc[i]),
        "strain_axial_at_peak": float(df["strain_axial"].iloc[i]),
        "broken_bonds_at_peak": R.broken_counts(df, i),
        "broken_bonds": dict(info.get("broken_bonds_end") or R.broken_counts(df, len(df) - 1)),
    }
    rows, filtered = R.elastic_rows(df, "stress_pa", window[0] * peak, window[1] * peak, upto=i)
    fit = R.linear_fit(rows["strain_axial"], rows["stress_pa"])
    fit_p = R.linear_fit(rows["strain_plate"], rows["stress_pa"])
    nu = R.linear_fit(rows["strain_axial"], rows["strain_lateral"])
    out["modulus_pa"] = fit[0] if fit else None
    out["modulus_plate_pa"] = fit_p[0] if fit_p else None
    out["poisson_ratio"] = nu[0] if nu else None
    out.update(R.quasi_static_metrics(df, peak=i, max_imbalance=max_imbalance, instant=instant))
    warnings = []
    if not out["quasi_static"]:
        fig = out.get("imbalance_instant_max")
        what = ("largest instantaneous imbalance up to the peak" if fig is not None
                else "imbalance at the peak")
        fig = fig if fig is not None else out["imbalance_at_peak"]
        # the percentile tells a loading too fast (most samples over) from a few
        # bond-break spikes (docs/virtual-tests.md, "Low-mode damping")
        spread = ("" if out.get("imbalance_instant_p99") is None else
                  f" (99th percentile {100 * out['imbalance_instant_p99']:.3g} %, "
                  f"{100 * out['imbalance_instant_fraction_over']:.2g} % of the samples over)")
        warnings.append(
            f"{what} {100 * (fig if fig is not None else float('nan')):.3g} % > "
            f"{100 * max_imbalance:g} %{spread}: not quasi-static; lower rate_m_s")
    if fit is None:
        warnings.append("fewer than 3 rows on the loading branch: no modulus (lower row_strain)")
    if out["broken_bonds"].get("total", 0) == 0:
        warnings.append("no bond broke: the specimen did not fail (raise max_strain)")
    if not filtered:
        warnings.append("more than 1 % of the bonds broke inside the modulus window: the "
                        "modulus includes damage")
    out["warnings"] = tuple(warnings)
    out["extra"] = {"modulus_window_fraction_of_peak": list(window), "modulus_rows": int(len(rows))}
    return out


def uniaxial(model_dir: str | os.PathLike, run_dir: str | os.PathLike, settings=None, *,
             resume: bool = False, overwrite: bool = False, coeffs=None,
             extra_vars: Mapping[str, Any] | None = None, **overrides: Any) -> R.TestResult:
    """Compress the rectangular specimen of ``model_dir`` to failure; everything goes to
    ``run_dir`` (timeseries.csv, results.json, run.json, log.lammps, dumps, restarts).

    ``settings`` is a :class:`hmadem.lmp.settings.RunSettings`; keyword ``overrides``
    replace its fields (e.g. ``rate_m_s=0.02, max_strain=0.01``).
    """
    return run_and_record(DECKS["uniaxial"], analyse_uniaxial, model_dir, run_dir, settings,
                          resume=resume, overwrite=overwrite, coeffs=coeffs,
                          extra_vars=extra_vars, overrides=overrides)
