"""Elastic modulus by one load-unload cycle to 150 microstrain (the paper's calibration
of aggregate and matrix models; lammps_inputs/in.modulus)."""

from __future__ import annotations

import os
from typing import Any, Mapping

import numpy as np

from ..lmp.decks import DECKS
from . import results as R
from ._run import run_and_record, run_settings

__all__ = ["CYCLE_RAMP_FRACTION", "FIT_WINDOW", "analyse_modulus", "modulus"]

#: fit window on each branch, fractions of the peak plate strain
FIT_WINDOW = (0.2, 0.8)
#: plate strain of the cycle's smooth start, fraction of the target strain (deck
#: variable cycle_ramp_strain; the deck's own default is 1/8). With 1/8 the start lasts
#: ~3.7 fundamental periods of the reproduction's 25 x 50 mm models at 0.005 m/s and
#: leaves an oscillation of 5.4 % plate-force imbalance inside the fitted window; with
#: 1/3 (~10 periods) 0.39 %, at the same speed and the same modulus (-0.16 % from the
#: static solution). It must stay below 1 / 2.27 (motion_cycle.in).
CYCLE_RAMP_FRACTION = 1.0 / 3.0


def analyse_modulus(df, info: Mapping[str, Any], *, max_imbalance: float = R.MAX_IMBALANCE,
                    window: tuple[float, float] = FIT_WINDOW, instant=None,
                    geometry: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Loading- and unloading-branch moduli of a cycle series.

    The loading branch is the rows before the reversal (``info['deck']['t_reverse_s']``;
    the plate moves at constant speed there), restricted to plate strains within
    ``window`` x the peak plate strain; modulus_pa is the slope of stress_pa against
    the gauge strain (strain_axial), modulus_plate_pa against the plate strain.
    ``geometry`` is not needed (the registry's signature).
    """
    deck = info.get("deck", {}) or {}
    t_rev = deck.get("t_reverse_s")
    tau = deck.get("tau_s", 0.0)
    i = R.peak_row(df, "strain_plate")
    e_max = float(df["strain_plate"].iloc[i])
    t = df["time_s"].to_numpy()
    loading = df[(t <= (t_rev if t_rev is not None else t[i])) & (np.arange(len(df)) <= i)]
    rows = R.window(loading, "strain_plate", window[0] * e_max, window[1] * e_max)
    fit = R.linear_fit(rows["strain_axial"], rows["stress_pa"])
    fit_p = R.linear_fit(rows["strain_plate"], rows["stress_pa"])
    nu = R.linear_fit(rows["strain_axial"], rows["strain_lateral"])
    after = t >= ((t_rev if t_rev is not None else t[i]) + 2.0 * (tau or 0.0))
    unload = R.window(df[after], "strain_plate", window[0] * e_max, window[1] * e_max)
    fit_u = R.linear_fit(unload["strain_axial"], unload["stress_pa"])
    ip = R.peak_row(df)
    out: dict[str, Any] = {
        "modulus_pa": fit[0] if fit else None,
        "modulus_plate_pa": fit_p[0] if fit_p else None,
        "modulus_unloading_pa": fit_u[0] if fit_u else None,
        "poisson_ratio": nu[0] if nu else None,
        "peak_stress_pa": float(df["stress_pa"].iloc[ip]),
        "peak_force_n": float(0.5 * (df["force_top_n"].iloc[ip] + df["force_bottom_n"].iloc[ip])),
        "strain_at_peak": e_max,
        "strain_axial_at_peak": float(df["strain_axial"].iloc[i]),
        "broken_bonds": dict(info.get("broken_bonds_end") or R.broken_counts(df, len(df) - 1)),
        "broken_bonds_at_peak": R.broken_counts(df, ip),
    }
    # quasi-static checks: rows at the top of the cycle (second figure); the run is
    # judged on the instantaneous imbalance over the fitted window (the plate moves
    # there; at the reversal it is at rest)
    win = None
    if len(rows) >= 2:
        tr = rows["time_s"].to_numpy()
        half = 0.5 * float(np.median(np.diff(t))) if len(t) > 1 else 0.0
        win = (float(tr[0]) - half, float(tr[-1]) + half)
    out.update(R.quasi_static_metrics(df, peak=ip, max_imbalance=max_imbalance,
                                      instant=instant, window_s=win))
    warnings = []
    if not out["quasi_static"]:
        fig = out.get("imbalance_instant_max")
        what = ("largest instantaneous imbalance over the fitted window" if fig is not None
                else "imbalance at the peak")
        fig = fig if fig is not None else out["imbalance_at_peak"]
        warnings.append(
            f"{what} {100 * (fig if fig is not None else float('nan')):.3g} % > "
            f"{100 * max_imbalance:g} %: not quasi-static; lower rate_m_s")
    if fit is None:
        warnings.append("fewer than 3 rows on the loading branch: no modulus")
    out["elastic"] = not out["broken_bonds"].get("total", 0)
    if not out["elastic"]:
        warnings.append(f"{out['broken_bonds']['total']} bond(s) broke during the cycle "
                        f"({', '.join(f'{k} {v}' for k, v in out['broken_bonds'].items() if k != 'total')}): "
                        "the modulus is not elastic")
    out["warnings"] = tuple(warnings)
    out["extra"] = {"fit_window_fraction_of_peak_strain": list(window),
                    "loading_rows": int(len(rows)), "unloading_rows": int(len(unload)),
                    "residual_strain_axial": float(df["strain_axial"].iloc[-1])}
    return out


def modulus(model_dir: str | os.PathLike, run_dir: str | os.PathLike, settings=None, *,
            resume: bool = False, overwrite: bool = False, coeffs=None,
            extra_vars: Mapping[str, Any] | None = None, **overrides: Any) -> R.TestResult:
    """Load the specimen of ``model_dir`` to ``target_strain`` (default 150e-6) and
    unload it; the modulus is the slope of the loading branch (see
    :func:`analyse_modulus`). Other arguments as :func:`hmadem.protocols.uniaxial`."""
    target = run_settings(settings, overrides).target_strain
    extra_vars = dict(extra_vars or {})
    extra_vars.setdefault("cycle_ramp_strain", float(f"{CYCLE_RAMP_FRACTION * target:.6g}"))
    return run_and_record(DECKS["modulus"], analyse_modulus, model_dir, run_dir, settings,
                          resume=resume, overwrite=overwrite, coeffs=coeffs,
                          extra_vars=extra_vars, overrides=overrides)
