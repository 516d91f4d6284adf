"""Indirect tension (IDT) of a disk specimen between loading strips (lammps_inputs/in.idt).

ITS = 2 P / (pi D t) and ICS = 6 P / (pi D t) at the peak load P (Eqs. 2-3,
:mod:`hmadem.lab`); E by Eq. 1 from the slopes of the vertical and horizontal gauge
deformations against the load on the loading branch, with Eq. 1's coefficients
computed for this specimen's strip width, diameter and gauge length
(:func:`hmadem.lab.idt_coefficients`; the paper's printed ones hold only for 19 mm /
150 mm / 50.8 mm).
"""

from __future__ import annotations

import os
from typing import Any, Mapping

from ..errors import InputError
from ..lab import (idt_coefficients, idt_dynamic_modulus, idt_poisson_ratio,
                   indirect_compressive_strength, indirect_tensile_strength)
from ..lmp.decks import DECKS
from . import results as R
from ._run import model_geometry, run_and_record

__all__ = ["FIT_WINDOW", "analyse_idt", "idt", "idt_analysis"]

#: loading-branch window of the Eq. 1 fit, fractions of the peak load
FIT_WINDOW = (0.05, 0.5)


def analyse_idt(df, info: Mapping[str, Any], *, diameter_m: float, strip_width_m: float,
                thickness_m: float, gauge_m: float, max_imbalance: float = R.MAX_IMBALANCE,
                window: tuple[float, float] = FIT_WINDOW, instant=None) -> dict[str, Any]:
    """ITS, ICS, E (Eq. 1) and nu of an IDT series (load = mean of the strip forces).

    E and nu come from the slopes of D_V and D_H against the load on the loading
    branch: load in ``window`` x peak, fewer than 1 % of the bonds broken. The one
    place Eq. 1 is applied to a run."""

    df = df.copy()
    df["load_n"] = 0.5 * (df["force_top_n"] + df["force_bottom_n"])
    i = R.peak_row(df, "load_n")
    p = float(df["load_n"].iloc[i])
    out: dict[str, Any] = {
        "peak_force_n": p,
        "peak_stress_pa": float(df["stress_pa"].iloc[i]),
        "strain_at_peak": float(df["strain_plate"].iloc[i]),
        "its_pa": float(indirect_tensile_strength(p, diameter_m, thickness_m)) if p > 0 else None,
        "ics_pa": float(indirect_compressive_strength(p, diameter_m, thickness_m)) if p > 0 else None,
        "broken_bonds": dict(info.get("broken_bonds_end") or R.broken_counts(df, len(df) - 1)),
        "broken_bonds_at_peak": R.broken_counts(df, i),
    }
    rows, filtered = R.elastic_rows(df, "load_n", window[0] * p, window[1] * p, upto=i)
    fv = R.linear_fit(rows["load_n"], rows["gauge_v_m"])
    fh = R.linear_fit(rows["load_n"], rows["gauge_h_m"])
    warnings = [] if filtered else ["more than 1 % of the bonds broke inside the Eq. 1 window: "
                                    "E includes damage"]
    e = nu = None
    coeffs = None
    try:
        coeffs = idt_coefficients(strip_width_m, diameter_m, gauge_m)
    except InputError as exc:
        warnings.append(f"no Eq. 1 coefficients for this geometry: {exc}")
    if coeffs is not None and fv and fh:
        try:
            # per newton of load: D_V = fv[0] P, D_H = fh[0] P
            e = float(idt_dynamic_modulus(1.0, strip_width_m, thickness_m, fv[0], fh[0], coeffs))
            nu = float(idt_poisson_ratio(fv[0], fh[0], coeffs))
        except InputError as exc:
            warnings.append(f"Eq. 1 not applicable to the gauge readings: {exc}")
    elif coeffs is not None:
        warnings.append("fewer than 3 rows on the loading branch: no Eq. 1 modulus")
    out["idt_modulus_pa"] = e
    out["idt_poisson_ratio"] = nu
    out.update(R.quasi_static_metrics(df, peak=i, column="load_n", max_imbalance=max_imbalance,
                                      instant=instant))
    if not out["quasi_static"]:
        warnings.append(
            f"imbalance at the peak {100 * (out['imbalance_at_peak'] or float('nan')):.3g} % > "
            f"{100 * max_imbalance:g} %: not quasi-static; lower rate_m_s")
    out["warnings"] = tuple(warnings)
    out["extra"] = {
        "diameter_m": diameter_m, "strip_width_m": strip_width_m, "gauge_m": gauge_m,
        "thickness_m": thickness_m, "fit_window_fraction_of_peak_load": list(window),
        "dv_per_n": fv[0] if fv else None, "dh_per_n": fh[0] if fh else None,
        "eq1_coefficients": coeffs.to_dict() if coeffs is not None else None,
    }
    return out


def idt_analysis(df, info: Mapping[str, Any], *, geometry: Mapping[str, Any],
                 instant=None) -> dict[str, Any]:
    """:func:`analyse_idt` with the diameter, strip width, thickness and gauge length
    of the model's ``geometry`` (:func:`hmadem.protocols._run.model_geometry`) and the
    deck's values in ``info`` (the registry's analysis of the IDT)."""
    deck = info.get("deck", {}) or {}
    d = geometry.get("diameter_m") or deck.get("D")
    strip = geometry.get("strip_width_m")
    if not d:
        raise InputError("idt(): neither model.json nor the deck gives the diameter")
    if strip is None:
        raise InputError("idt(): model.json gives no strip_width_m")
    gauge = deck.get("GL") or (50.8 / 150.0) * d
    return analyse_idt(df, info, diameter_m=float(d), strip_width_m=float(strip),
                       thickness_m=float(geometry["thickness_m"]), gauge_m=float(gauge),
                       instant=instant)


def idt(model_dir: str | os.PathLike, run_dir: str | os.PathLike, settings=None, *,
        resume: bool = False, overwrite: bool = False, coeffs=None,
        extra_vars: Mapping[str, Any] | None = None, **overrides: Any) -> R.TestResult:
    """Load the disk specimen of ``model_dir`` between its strips to failure; see the
    module docstring. Other arguments as :func:`hmadem.protocols.uniaxial`."""
    geo = model_geometry(model_dir)
    if geo.get("shape") not in (None, "disk"):
        raise InputError(f"idt(): the model in {model_dir} is a {geo.get('shape')!r} specimen; "
                         "the IDT needs a disk (hmadem build --shape disk)")
    if geo.get("strip_width_m") is None:
        raise InputError(f"idt(): {model_dir}/model.json gives no strip_width_m")
    return run_and_record(DECKS["idt"], idt_analysis, model_dir, run_dir, settings,
                          resume=resume, overwrite=overwrite, coeffs=coeffs,
                          extra_vars=extra_vars, overrides=overrides)
