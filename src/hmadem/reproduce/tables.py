"""The reproduction's tables: Tables 3, 4 and 5 side by side with the paper's, the
matrix moduli, the calibrations, the issue's targets, the fits of Eqs. 18 and 22 to our
own DEM, the notes on what differs, and the CSV files. Pure functions of the run rows
(plain dicts), except :func:`write_tables`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..correction import (V_O, corrected_modulus, corrected_strength, fit_fraction_exponent,
                          fit_fraction_power, fit_modulus_relation, modulus_eq18, strength_eq21)
from ..errors import InputError
from ..io import atomic_file
from ..micro import TABLE3_ROWS, table3
from ..paper import TABLE3, TABLE4, TABLE4_SPREAD, TABLE5, TABLE5_SPREAD
from ..units import KPA, MM, MPA
from .inputs import (EQ18, TARGET_MODULUS_MEAN_ABS, TARGET_STRENGTH, TARGET_WALL_TIME_S,
                     ReproduceOptions, back_calculated_matrix_modulus, e_am_source)

__all__ = ["TABLE5_MEANINGS", "differences", "fits", "matrix_moduli_rows", "own_modulus_c",
           "own_strength_c", "percent_difference", "table3_rows", "table4_rows", "table5_ranking",
           "table5_rows", "targets", "usable", "write_tables"]


def percent_difference(ours: float | None, reference: float | None) -> float | None:
    """100 (ours / reference - 1), or None when either is missing or reference is 0."""
    if ours is None or reference is None:
        return None
    try:
        ours, reference = float(ours), float(reference)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(ours) and math.isfinite(reference)) or reference == 0:
        return None
    return 100.0 * (ours / reference - 1.0)


def _mean_abs(values: Iterable[float | None]) -> float | None:
    v = [abs(x) for x in values if x is not None]
    return sum(v) / len(v) if v else None


def table3_rows(mixtures, micro_as_run: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Table 3 long: one row per (parameter, phase or interface): the paper's value,
    ours by Eqs. 9-17 at the paper's R = 0.127 mm, their % difference, and (when
    ``micro_as_run``: mixture name -> MixtureMicro) the value the runs used (our R,
    calibrated). Values in Table 3's units (named in ``unit``)."""
    ours = table3(mixtures)
    factor = {key: f for key, _, f in TABLE3_ROWS}
    as_run: dict[str, dict[str, float]] = {}
    for m in (micro_as_run or {}).values():
        for part in (m.aggregate, m.matrix, m.interface):
            as_run.setdefault(part.name, {k: getattr(part, k) * factor[k]
                                          for k in factor if hasattr(part, k)})
    rows = []
    for column in ours.columns:
        for key, label, _ in TABLE3_ROWS:
            v = ours.at[label, column]
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue
            paper = TABLE3.get(column, {}).get(key)
            rows.append({"parameter": key, "unit": label, "column": column,
                         "paper_value": paper, "ours_value": float(v),
                         "ours_vs_paper_percent": percent_difference(v, paper),
                         "as_run_value": as_run.get(column, {}).get(key)})
    return rows


def table4_rows(modulus_rows: Sequence[Mapping[str, Any]],
                own_c: Mapping[float, tuple[float, str]] | None = None) -> list[dict[str, Any]]:
    """Table 4 side by side: each (mixture, frequency) run with E_i*, E_c* by Eq. 20 with
    the paper's c = 3.909 and with ``own_c`` (frequency -> (c, where it came from): the
    exponent our DEM fits on its own V_i sweep), the measured E*, the paper's DEM E_c*,
    Eq. 18 at our V_i, and the % differences. ``e_am_source`` says whether the row's
    E*_AM is measured (an independent prediction) or back-calculated from the paper's
    DEM (a comparison with the paper's DEM). A run in which a bond broke (``elastic``
    False) or that failed the quasi-static check gives no E_i* here (its value stays in
    ``ours_ei_rejected_mpa``)."""
    out = []
    for r in modulus_rows:
        mix, f, v_i = r["mixture"], float(r["frequency_hz"]), float(r["aggregate_fraction"])
        raw = r["modulus_pa"]
        elastic = r.get("elastic", True) is not False
        qs = r.get("quasi_static", True) is not False
        e_i = raw if (raw and elastic and qs) else None
        e_c = float(corrected_modulus(e_i, v_i)) if e_i else None
        c_own, c_src = (own_c or {}).get(f, (None, None))
        e_c_own = float(corrected_modulus(e_i, v_i, c=c_own)) if (e_i and c_own) else None
        key = (mix, int(f)) if f.is_integer() else None
        measured, paper = TABLE4.get(key, (None, None))
        spread = TABLE4_SPREAD.get(key)
        src = e_am_source(r.get("matrix_modulus_source"))
        out.append({
            "mixture": mix, "frequency_hz": f,
            "matrix_modulus_mpa": r["matrix_modulus_pa"] / MPA,
            "e_am_source": src,
            "matrix_modulus_source": r.get("matrix_modulus_source"),
            "aggregate_fraction": v_i,
            "ours_ei_mpa": e_i / MPA if e_i else None,
            "ours_ec_mpa": e_c / MPA if e_c else None,
            "own_c": c_own, "own_c_from": c_src,
            "ours_ec_own_c_mpa": e_c_own / MPA if e_c_own else None,
            "measured_e_mpa": measured, "measured_sd_mpa": spread[0] if spread else None,
            "paper_dem_ec_mpa": paper,
            "paper_printed_difference_percent": spread[4] if spread else None,
            "paper_eq18_at_our_vi_mpa": float(modulus_eq18(r["matrix_modulus_pa"], v_i)) / MPA,
            "ours_vs_measured_percent": percent_difference(e_c, measured * MPA if measured else None),
            "ours_own_c_vs_measured_percent": percent_difference(e_c_own, measured * MPA if measured else None),
            "paper_vs_measured_percent": percent_difference(paper, measured),
            "ours_vs_paper_percent": percent_difference(e_c, paper * MPA if paper else None),
            "ours_own_c_vs_paper_percent": percent_difference(e_c_own, paper * MPA if paper else None),
            "quasi_static": r.get("quasi_static"),
            "elastic": r.get("elastic"),
            "broken_bonds": r.get("broken_bonds"),
            "ours_ei_rejected_mpa": (raw / MPA) if (raw and e_i is None) else None,
            "static_difference_percent": r.get("static_difference_percent"),
            "imbalance_instant_max": r.get("imbalance_instant_max"),
        })
    return out


#: Table 5's strength columns (a key of a :func:`table5_rows` row, kPa) and what each measures
TABLE5_MEANINGS = {
    "measured_ics_kpa": "lab ICS (Table 5): Eq. 3, 6 P / (pi D t), at the peak load P of the "
                        "lab's indirect tension tests of 150 mm specimens (Sect. 3.3), the "
                        "reference of every error here.",
    "preset_sc_kpa": "S_c with the paper's protocol (preset 'paper': square lattice, pfc bonds, "
                     "Eqs. 9-17 uncalibrated, 0.05 m/s top plate, local damping 0.7) compressed "
                     "uniaxially on the reproduction's section, Eq. 22: what the paper's DEM "
                     "column measures, its loading protocol's share included.",
    "qs_sc_kpa": "S_c quasi-static: the same preset model and settings with the plate at "
                 "quasi_static_rate_m_s (rate-converged; the local damping then acts on "
                 "near-zero out-of-balance forces only), Eq. 22: the model material's own "
                 "uniaxial strength, apart from the protocol.",
    "idt_ics_kpa": "ICS of the virtual IDT: Eq. 3 at the peak load of an indirect tension test "
                   "of an idt_diameter_m disk (synthetic section at V_i ~ 0.59, the preset's "
                   "model and settings), no Eq. 22: like for like with the lab's test.",
    "ours_sc_kpa": "S_c of hmadem's own model (calibrated phases, hexagonal lattice) compressed "
                   "uniaxially at compression_rate_m_s, Eq. 22.",
    "paper_dem_sc_kpa": "S_c of the paper's PFC2D model as printed in Table 5.",
}
#: the preset's tests (the ``column`` of a :mod:`hmadem.reproduce.preset` row) -> row prefix
_PRESET_PREFIX = {"preset": "preset", "quasi_static": "qs", "idt": "idt"}


def _kpa(v: float | None) -> float | None:
    return None if v is None else v / KPA


def _ours_columns(r: Mapping[str, Any], measured, paper, own_c) -> dict[str, Any]:
    """The columns of the reproduction's own compression (``r``: its row, or {})."""
    v_i, s_i = r.get("aggregate_fraction"), r.get("peak_stress_pa")
    s_c = float(corrected_strength(s_i, v_i)) if s_i and s_i > 0 and v_i else None
    c_own, c_src = own_c or (None, None)
    s_c_own = float(corrected_strength(s_i, v_i, c=c_own)) if (s_c and c_own) else None
    eq21 = None
    if r.get("matrix_modulus_pa") and r.get("cnf_percent") is not None and v_i:
        eq21 = float(strength_eq21(r["matrix_modulus_pa"], v_i, r["cnf_percent"])) / KPA
    return {"aggregate_fraction": None if v_i is None else float(v_i),
            "ours_si_kpa": s_i / KPA if s_i else None, "ours_sc_kpa": _kpa(s_c),
            "own_c": c_own, "own_c_from": c_src, "ours_sc_own_c_kpa": _kpa(s_c_own),
            "ours_own_c_vs_measured_percent": percent_difference(s_c_own, measured * KPA if measured else None),
            "paper_eq21_at_our_vi_kpa": eq21,
            "ours_vs_measured_percent": percent_difference(s_c, measured * KPA if measured else None),
            "ours_vs_paper_percent": percent_difference(s_c, paper * KPA if paper else None),
            "strain_at_peak": r.get("strain_at_peak"), "quasi_static": r.get("quasi_static")}


def _preset_columns(runs: Mapping[str, Mapping[str, Any]], measured) -> dict[str, Any]:
    """The columns of the preset's tests of one mixture (``runs``: column -> row): S_i and
    S_c by Eq. 22 at the preset model's own V_i (compressions), ITS and ICS (IDT)."""
    out: dict[str, Any] = {}
    for column, p in _PRESET_PREFIX.items():
        r = runs.get(column) or {}
        v_i = r.get("aggregate_fraction")
        if column == "idt":
            value = r.get("ics_pa") or None
            vals = {"its_kpa": _kpa(r.get("its_pa") or None), "ics_kpa": _kpa(value),
                    "diameter_mm": None if r.get("diameter_m") is None else r["diameter_m"] / MM}
        else:
            s_i = r.get("peak_stress_pa")
            value = float(corrected_strength(s_i, v_i)) if s_i and s_i > 0 and v_i else None
            vals = {"si_kpa": _kpa(s_i), "sc_kpa": _kpa(value)}
        out.update({f"{p}_aggregate_fraction": v_i, **{f"{p}_{k}": v for k, v in vals.items()},
                    f"{p}_vs_measured_percent": percent_difference(value, measured * KPA if measured else None),
                    f"{p}_rate_m_s": r.get("rate_m_s"), f"{p}_quasi_static": r.get("quasi_static")})
    return out


def _rank_key(key: str) -> str:
    return key.replace("_kpa", "_rank")


def table5_rows(strength_rows: Sequence[Mapping[str, Any]],
                own_c: tuple[float, str] | None = None,
                preset_rows: Sequence[Mapping[str, Any]] = ()) -> list[dict[str, Any]]:
    """Table 5 side by side, one row per mixture (kPa, as Table 5): the measured ICS and
    the paper's DEM S_c; our S_i and S_c (Eq. 22 with the paper's c = 0.655, and with
    ``own_c`` = (c, where from): the exponent our DEM fits on its own V_i sweep), Eq. 21
    at our V_i; the paper's protocol's columns from ``preset_rows`` (rows of
    :mod:`hmadem.reproduce.preset`): ``preset_*`` and ``qs_*`` (S_i, S_c by Eq. 22 at the
    preset model's V_i), ``idt_*`` (ITS, ICS by Eq. 3); every strength's % difference
    from the measured ICS and its rank among the mixtures (``*_rank``, 1 = strongest;
    see :data:`TABLE5_MEANINGS`). A column not run is None."""
    ours = {r["mixture"]: r for r in strength_rows}
    runs: dict[str, dict[str, Mapping[str, Any]]] = {}
    for r in preset_rows:
        runs.setdefault(r["mixture"], {})[r["column"]] = r
    out = []
    for mix in list(dict.fromkeys(list(ours) + list(runs))):
        measured, paper = TABLE5.get(mix, (None, None))
        spread = TABLE5_SPREAD.get(mix)
        out.append({
            "mixture": mix, "measured_ics_kpa": measured,
            "measured_sd_kpa": spread[0] if spread else None, "paper_dem_sc_kpa": paper,
            "paper_printed_difference_percent": spread[4] if spread else None,
            "paper_vs_measured_percent": percent_difference(paper, measured),
            **_ours_columns(ours.get(mix, {}), measured, paper, own_c),
            **_preset_columns(runs.get(mix, {}), measured)})
    for key in TABLE5_MEANINGS:
        vals = [r[key] for r in out if r[key] is not None]
        for r in out:
            r[_rank_key(key)] = None if r[key] is None else 1 + sum(v > r[key] for v in vals)
    return out


def table5_ranking(t5: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Does each strength column of Table 5 rank the mixtures as the lab's ICS does? The
    lab's order (strongest first) and, per column of :data:`TABLE5_MEANINGS`, its order
    and ``matches_lab``: every pair of mixtures with both values in the lab's order
    (None: fewer than two such mixtures)."""
    lab = "measured_ics_kpa"

    def order(key: str) -> list[str]:
        rows = [r for r in t5 if r.get(key) is not None]
        return [r["mixture"] for r in sorted(rows, key=lambda r: -r[key])]

    cols = {}
    for key in TABLE5_MEANINGS:
        if key == lab:
            continue
        both = [r for r in t5 if r.get(key) is not None and r.get(lab) is not None]
        pairs = [(a, b) for i, a in enumerate(both) for b in both[i + 1:] if a[lab] != b[lab]]
        ok = all((a[key] - b[key]) * (a[lab] - b[lab]) > 0 for a, b in pairs)
        cols[key] = {"order": order(key), "n": len(both), "matches_lab": ok if len(both) >= 2 else None}
    return {"lab_order": order(lab), "columns": cols}


def matrix_moduli_rows(moduli: Mapping[str, Mapping[float, tuple[float, str]]], library) -> list[dict[str, Any]]:
    """Where each E*_AM comes from, with Eq. 18 at V_o put next to Table 4's DEM E_c*
    (equal for the back-calculated ones) and the back-calculated value next to Table 2
    at 1 Hz (a consistency check of the back-calculation)."""
    rows = []
    for mix, per in moduli.items():
        for f, (e, src) in per.items():
            key = (mix, int(f)) if float(f).is_integer() else None
            paper = TABLE4.get(key, (None, None))[1]
            back = back_calculated_matrix_modulus(paper * MPA) / MPA if paper else None
            e18 = float(modulus_eq18(e, V_O)) / MPA
            rows.append({"mixture": mix, "frequency_hz": float(f), "matrix_modulus_mpa": e / MPA,
                         "source": src, "eq18_at_vo_mpa": e18, "paper_dem_ec_mpa": paper,
                         "eq18_vs_paper_dem_percent": percent_difference(e18, paper),
                         "back_calculated_mpa": back,
                         "table2_1hz_mpa": library.mixture(mix).matrix.elastic_modulus / MPA
                         if f == 1.0 else None})
    return rows


def targets(cal_rows: Sequence[Mapping[str, Any]], t4: Sequence[Mapping[str, Any]],
            t5: Sequence[Mapping[str, Any]], wall_time_s: float | None) -> dict[str, Any]:
    """The issue's targets with their outcome (None: not measured in this run)."""
    mod_ok = [r["modulus_within_2_percent"] for r in cal_rows]
    str_ok = [r["strength_within_5_percent"] for r in cal_rows if r["strength_within_5_percent"] is not None]
    meas = [r for r in t4 if r.get("e_am_source") == "measured" and r["ours_vs_measured_percent"] is not None]
    back = [r for r in t4 if r.get("e_am_source") != "measured" and r["ours_ec_mpa"] is not None]
    d4 = [r["ours_vs_measured_percent"] for r in meas]
    p4 = [r["paper_vs_measured_percent"] for r in meas]
    o4 = [r["ours_own_c_vs_measured_percent"] for r in meas]
    d5 = [r["ours_vs_measured_percent"] for r in t5 if r["ours_vs_measured_percent"] is not None]
    mean4 = _mean_abs(d4)
    rejected = [f"{r['mixture']} {r['frequency_hz']:g} Hz" for r in t4 if r["ours_ei_mpa"] is None]
    return {
        "calibration_modulus_within_2_percent": {
            "target": "every calibrated phase's E within 2 % of the lab value",
            "values_percent": {r["material"]: r["modulus_error_percent"] for r in cal_rows},
            "met": all(mod_ok) if mod_ok else None},
        "calibration_strength_within_5_percent": {
            "target": "every strength-calibrated phase's sigma_c within 5 % of the lab value",
            "values_percent": {r["material"]: r["strength_error_percent"] for r in cal_rows
                               if r["strength_error_percent"] is not None},
            "met": all(str_ok) if str_ok else None},
        "modulus_mean_abs_difference": {
            "target": "mean |E_c* - measured E*| / measured E* <= 15 % over the rows whose "
                      "E*_AM is measured (Table 2, 1 Hz): the independent predictions",
            "value_percent": mean4, "paper_dem_value_percent": _mean_abs(p4), "n": len(d4),
            "value_own_c_percent": _mean_abs(o4),
            "rows": [f"{r['mixture']} {r['frequency_hz']:g} Hz" for r in meas],
            "rejected_rows": rejected,
            "comparison_with_paper_dem": {
                "what": "rows whose E*_AM is back-calculated from the paper's DEM (Eq. 18 "
                        "inverted on Table 4): a comparison with the paper's DEM, not a "
                        "prediction of the measured E*",
                "n": len(back),
                "ours_vs_paper_dem_mean_abs_percent": _mean_abs(r["ours_vs_paper_percent"] for r in back),
                "ours_own_c_vs_paper_dem_mean_abs_percent": _mean_abs(
                    r["ours_own_c_vs_paper_percent"] for r in back),
                "ours_vs_measured_mean_abs_percent": _mean_abs(r["ours_vs_measured_percent"] for r in back),
                "paper_vs_measured_mean_abs_percent": _mean_abs(r["paper_vs_measured_percent"] for r in back)},
            "met": (mean4 <= 100 * TARGET_MODULUS_MEAN_ABS) if mean4 is not None else None},
        "strength_within_5_percent": {
            "target": "every S_c within 5 % of Table 5's measured ICS",
            "values_percent": {r["mixture"]: r["ours_vs_measured_percent"] for r in t5
                               if r["ours_vs_measured_percent"] is not None},
            "met": all(abs(d) <= 100 * TARGET_STRENGTH for d in d5) if d5 else None},
        "wall_time": {"target": "the whole reproduction <= 30 minutes on 2 cores",
                      "value_s": wall_time_s,
                      "calibrations_from_cache": sum(bool(r.get("from_cache")) for r in cal_rows),
                      "met": (wall_time_s <= TARGET_WALL_TIME_S) if wall_time_s is not None else None},
    }



def usable(r: Mapping[str, Any]) -> bool:
    """A modulus run that may enter a fit or a table: a modulus, no bond broken,
    quasi-static."""
    return bool(r.get("modulus_pa")) and r.get("elastic") is not False and r.get("quasi_static") is not False


def _modulus_fits(modulus_rows, sweep_rows, options: ReproduceOptions) -> dict[str, Any]:
    """Our DEM against Eq. 18's form: exp(c V) per frequency of the sweep mixture, and
    the full refit ln E = ln a + b ln E_am + c V over all usable modulus runs."""
    out: dict[str, Any] = {"paper": dict(EQ18)}
    rows = [r for r in list(modulus_rows) + list(sweep_rows) if usable(r)]
    per_f = {}
    for f in options.fraction_sweep_frequencies_hz:
        pts = [r for r in rows if r["mixture"] == options.fraction_sweep_mixture and r["frequency_hz"] == f]
        try:
            fit = fit_fraction_exponent([r["aggregate_fraction"] for r in pts], [r["modulus_pa"] for r in pts])
        except InputError:  # fewer than two distinct V_i
            continue
        per_f[f"{f:g}"] = {"c": fit.c, "n": fit.n}
    out["exponent_c_per_frequency"] = per_f
    try:
        refit = fit_modulus_relation({"e_am_pa": [r["matrix_modulus_pa"] for r in rows],
                                      "v_i": [r["aggregate_fraction"] for r in rows],
                                      "modulus_pa": [r["modulus_pa"] for r in rows]})
        out["refit"] = refit.to_dict()
    except InputError as exc:
        out["refit"] = None
        out["refit_note"] = str(exc)
    return out


def _strength_fit(strength_rows, sweep_rows, options: ReproduceOptions) -> dict[str, Any]:
    """Our DEM's S_i against V_i^c (Eq. 21's form) over the sweep mixture's sections."""
    pts = [r for r in list(strength_rows) + list(sweep_rows)
           if r["mixture"] == options.fraction_sweep_mixture and r.get("peak_stress_pa")
           and r.get("quasi_static") is not False]
    try:
        fit = fit_fraction_power([r["aggregate_fraction"] for r in pts], [r["peak_stress_pa"] for r in pts])
    except InputError:
        return {"strength_exponent_c": None}
    return {"strength_exponent_c": {"c": fit.c, "n": fit.n, "paper": 0.655}}


def fits(modulus_rows, sweep_rows, strength_rows, sweep_strength_rows,
         options: ReproduceOptions) -> dict[str, Any]:
    """The constants our DEM fits on its own runs, as the paper fitted its own: Eq. 18's
    exponent per frequency and its full refit, and Eq. 22's exponent (reproduce.json's
    ``eq18_fit``)."""
    out = _modulus_fits(modulus_rows, sweep_rows, options)
    out.update(_strength_fit(strength_rows, sweep_strength_rows, options))
    return out


def own_modulus_c(fit: Mapping[str, Any], frequencies: Sequence[float]) -> dict[float, tuple[float, str]]:
    """Eq. 20's exponent c per frequency as our DEM fits it: the sweep's exp(c V_i) at
    that frequency; at a frequency the sweep did not test, the c of the refit of Eq. 18
    over every modulus run."""
    out: dict[float, tuple[float, str]] = {}
    per = fit.get("exponent_c_per_frequency") or {}
    refit = ((fit.get("refit") or {}).get("coefficients") or {}).get("c")
    for f in frequencies:
        v = per.get(f"{f:g}")
        if v:
            out[float(f)] = (float(v["c"]), f"our V_i sweep at {f:g} Hz ({v['n']} sections)")
        elif refit is not None:
            out[float(f)] = (float(refit), "refit of Eq. 18 over all our modulus runs")
    return out


def own_strength_c(fit: Mapping[str, Any]) -> tuple[float, str] | None:
    """Eq. 22's exponent c as our DEM fits it, with where it came from (None: no fit)."""
    v = fit.get("strength_exponent_c")
    if not v:
        return None
    return float(v["c"]), f"our V_i sweep ({v['n']} sections)"


def differences(result: Mapping[str, Any], options: ReproduceOptions) -> list[str]:
    """What differs from the paper and why, with this run's numbers."""
    notes = []
    for r in result["calibration"]:
        if r.get("uncalibrated_modulus_error_percent") is not None:
            notes.append(
                f"{r['material']}: Eqs. 9-17 on the regular hexagonal lattice give E = "
                f"{r['uncalibrated_modulus_mpa']:.4g} MPa ({r['uncalibrated_modulus_error_percent']:+.1f} % "
                f"off the target {r['target_modulus_mpa']:.4g} MPa); the calibration scales kn, ks by "
                f"{r['stiffness_scale']:.4g} ({r['modulus_error_percent']:+.2f} % left).")
        if r["strength_runs"]:
            hist = ", ".join(f"S x {a:.3g} / Ss x {b:.3g} -> {v:.3g} MPa"
                             for a, b, v in r["strength_history"])
            met = r["strength_within_5_percent"]
            notes.append(
                f"{r['material']}: the compressive strength calibration {'met' if met else 'did NOT meet'} "
                f"5 % in {r['strength_runs']} run(s) (target sigma_c = {r['target_strength_mpa']:.3g} MPa; "
                f"{hist}). Its levers are the scale S of both bond strengths Sn, Ss and the "
                "scale Ss of the shear strength alone (LAMMPS's bpm/rotational breaks a bond on "
                "a linear sum of signed normal and shear forces over their strengths, so which "
                "one moves sigma_c depends on how the lattice fails); where neither moves it "
                "within the runs allowed, sigma_c stays where the lattice geometry puts it. The "
                f"best tested run (S x {r['strength_scale']:.4g}, Ss x {r['shear_strength_scale']:.4g}: "
                f"{r['strength_error_percent']:+.1f} %) is applied.")
        if r["target_poisson_ratio"] and r["poisson_ratio"] is not None \
                and r["target_poisson_ratio"] > r["poisson_ratio"] + 0.02:
            notes.append(f"{r['material']}: Poisson's ratio {r['poisson_ratio']:.3f} on the lattice "
                         f"vs {r['target_poisson_ratio']:g} (a hexagonal lattice with ks = kn/3 gives "
                         "0.2 and can never exceed 1/3).")
    if not options.calibrate:
        notes.append("no calibration: Eqs. 9-17 as they are; the lattice is ~1.35-1.4x stiffer "
                     "than its phases' target moduli.")
    other_r = sorted({r["calibration_radius_m"] for r in result["calibration"]
                      if r.get("calibration_radius_m") and abs(r["calibration_radius_m"] - options.radius_m)
                      > 1e-9 * options.radius_m})
    if other_r:
        notes.append(f"the calibrations applied were made at R = {', '.join(f'{r / MM:g}' for r in other_r)} "
                     f"mm and are applied at R = {options.radius_m / MM:g} mm: the stiffness scale is a "
                     "property of the lattice geometry (R-independent), the strength scales need not be.")
    notes.append("the interface has no calibration of its own: it takes the matrix's stiffness and "
                 "common strength factors, untested (no virtual bond test yet).")
    runs = list(result.get("modulus_runs", [])) + list(result.get("fraction_sweep_runs", []))
    if runs:
        past = [r.get("static_bonds_past_threshold_breakable") or {} for r in runs]
        tot = [p.get("total", 0) for p in past if p]
        diffs = [r["static_difference_percent"] for r in runs if r.get("static_difference_percent") is not None]
        notes.append(
            "modulus runs: bonds that cannot break (the lab's cyclic test is non-destructive; "
            + (f"with breakable bonds the static solution puts {min(tot)}-{max(tot)} bonds past their "
               "threshold at 150 microstrain" if tot else "")
            + "); "
            + (f"DEM vs static solution {min(diffs):+.2f} to {max(diffs):+.2f} %" if diffs else "")
            + f"; {sum(1 for r in runs if r.get('elastic') is False)} run(s) with a broken bond, "
            f"{sum(1 for r in runs if r.get('quasi_static') is False)} not quasi-static.")
    notes.append(f"resolution: R = {options.radius_m / MM:g} mm disks (the paper's 0.127 mm: "
                 f"{(options.radius_m / (0.127 * MM)) ** 2:.0f}x fewer disks), one section per "
                 "mixture (the paper: 2 images of 3 specimens each); the paper's SDs are not "
                 "reproduced.")
    idt = [r for r in result.get("preset_strength_runs", []) if r.get("column") == "idt"]
    notes.append("test type: the measured E* is a dynamic (IDT) modulus and the ICS an indirect "
                 "compressive strength; the DEM runs (ours and the paper's) are uniaxial "
                 "compressions of a 2D section (the paper names both as causes of its differences)"
                 + (f"; Table 5's virtual IDT column is the like-for-like test (a "
                    f"{idt[0]['diameter_m'] / MM:g} mm disk, the lab's: 150 mm)" if idt else "") + ".")
    one = [percent_difference(r["back_calculated_mpa"], r["table2_1hz_mpa"])
           for r in result["matrix_moduli"] if r["table2_1hz_mpa"] and r["back_calculated_mpa"]]
    notes.append("E*_AM at 5 and 25 Hz are not in the paper: back-calculated from Eq. 18 and "
                 "Table 4's DEM E_c* (see the matrix-moduli table)"
                 + (f"; at 1 Hz the same back-calculation gives "
                    f"{', '.join(f'{d:+.1f} %' for d in one)} against Table 2, the scatter of "
                    "the paper's own regression" if one else "") + ".")
    for r in result.get("strength_runs", []):
        bb = r.get("broken_bonds") or {}
        if bb.get("total"):
            notes.append(
                f"{r['mixture']}: of the {bb['total']} bonds broken in the compression, "
                f"{bb.get('interface', 0)} ({100 * bb.get('interface', 0) / bb['total']:.0f} %) are "
                f"interface bonds, {bb.get('matrix', 0)} matrix, {bb.get('aggregate', 0)} aggregate: "
                "the HMA fails at the aggregate-matrix interface, whose parallel bonds (Table 2's "
                "bond strengths) are not calibrated, and under LAMMPS's linear-sum rule fail "
                "earlier under combined loading than PFC's separate checks would let them.")
    fit = result.get("eq18_fit") or {}
    if fit.get("exponent_c_per_frequency"):
        cs = ", ".join(f"{f} Hz: c = {v['c']:.3g}" for f, v in fit["exponent_c_per_frequency"].items())
        notes.append(f"aggregate-fraction dependence of our DEM (Fig. 9): {cs} (Eq. 18: 3.909); "
                     "Eqs. 20 and 22 are applied both with the paper's exponents and with these "
                     "(Table 4's and Table 5's 'own c' columns), as the paper fitted its constants "
                     "to its own DEM.")
    return notes



def _csv(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> None:
    import pandas as pd

    df = pd.DataFrame(list(rows), columns=columns)
    with atomic_file(path) as fh:
        df.to_csv(fh, index=False, float_format="%.6g")


def write_tables(out: Path, result: Mapping[str, Any]) -> None:
    _csv(out / "table3.csv", result["table3"],
         ["parameter", "unit", "column", "paper_value", "ours_value", "ours_vs_paper_percent",
          "as_run_value"])
    _csv(out / "table4.csv", result["table4"], list(_T4_COLUMNS_CSV))
    _csv(out / "table5.csv", result["table5"], list(_T5_COLUMNS_CSV))
    cal = [{k: v for k, v in r.items() if k not in ("notes", "strength_history", "calibration_options",
                                                   "scales_reported_by_calibrate")}
           for r in result["calibration"]]
    _csv(out / "calibration.csv", cal)
    _csv(out / "matrix_moduli.csv", result["matrix_moduli"])
    long = []
    for r in result["table4"]:
        long.append({"table": "Table 4", "quantity": "dynamic modulus E*", "e_am_source": r["e_am_source"],
                     "mixture": r["mixture"],
                     "frequency_hz": r["frequency_hz"], "aggregate_fraction": r["aggregate_fraction"],
                     "measured_mpa": r["measured_e_mpa"], "paper_dem_mpa": r["paper_dem_ec_mpa"],
                     "ours_raw_mpa": r["ours_ei_mpa"], "ours_corrected_mpa": r["ours_ec_mpa"],
                     "ours_vs_measured_percent": r["ours_vs_measured_percent"],
                     "paper_vs_measured_percent": r["paper_vs_measured_percent"],
                     "ours_vs_paper_percent": r["ours_vs_paper_percent"]})
    for r in result["table5"]:
        k = lambda v: None if v is None else v * KPA / MPA  # noqa: E731
        long.append({"table": "Table 5", "quantity": "compressive strength", "mixture": r["mixture"],
                     "frequency_hz": None, "aggregate_fraction": r["aggregate_fraction"],
                     "measured_mpa": k(r["measured_ics_kpa"]), "paper_dem_mpa": k(r["paper_dem_sc_kpa"]),
                     "ours_raw_mpa": k(r["ours_si_kpa"]), "ours_corrected_mpa": k(r["ours_sc_kpa"]),
                     "ours_vs_measured_percent": r["ours_vs_measured_percent"],
                     "paper_vs_measured_percent": r["paper_vs_measured_percent"],
                     "ours_vs_paper_percent": r["ours_vs_paper_percent"]})
    _csv(out / "tables.csv", long,
         ["table", "quantity", "e_am_source", "mixture", "frequency_hz", "aggregate_fraction", "measured_mpa",
          "paper_dem_mpa", "ours_raw_mpa", "ours_corrected_mpa", "ours_vs_measured_percent",
          "paper_vs_measured_percent", "ours_vs_paper_percent"])


_T4_COLUMNS_CSV = ("mixture", "frequency_hz", "matrix_modulus_mpa", "e_am_source",
                   "matrix_modulus_source",
                   "aggregate_fraction", "ours_ei_mpa", "ours_ec_mpa", "own_c", "ours_ec_own_c_mpa",
                   "measured_e_mpa",
                   "measured_sd_mpa", "paper_dem_ec_mpa", "paper_printed_difference_percent",
                   "paper_eq18_at_our_vi_mpa", "ours_vs_measured_percent",
                   "ours_own_c_vs_measured_percent",
                   "paper_vs_measured_percent", "ours_vs_paper_percent", "ours_own_c_vs_paper_percent",
                   "quasi_static", "imbalance_instant_max", "elastic", "ours_ei_rejected_mpa",
                   "static_difference_percent")
_T5_COLUMNS_CSV = ("mixture", "aggregate_fraction", "ours_si_kpa", "ours_sc_kpa", "measured_ics_kpa",
                   "measured_sd_kpa", "paper_dem_sc_kpa", "paper_printed_difference_percent",
                   "paper_eq21_at_our_vi_kpa", "ours_vs_measured_percent", "own_c",
                   "ours_sc_own_c_kpa", "ours_own_c_vs_measured_percent",
                   "paper_vs_measured_percent", "ours_vs_paper_percent", "strain_at_peak",
                   "quasi_static",
                   "preset_aggregate_fraction", "preset_si_kpa", "preset_sc_kpa",
                   "preset_vs_measured_percent", "preset_rate_m_s", "preset_quasi_static",
                   "qs_aggregate_fraction", "qs_si_kpa", "qs_sc_kpa", "qs_vs_measured_percent",
                   "qs_rate_m_s", "qs_quasi_static",
                   "idt_aggregate_fraction", "idt_diameter_mm", "idt_its_kpa", "idt_ics_kpa",
                   "idt_vs_measured_percent", "idt_rate_m_s", "idt_quasi_static",
                   *(_rank_key(k) for k in TABLE5_MEANINGS))

