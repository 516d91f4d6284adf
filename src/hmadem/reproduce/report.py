"""The reproduction's figures (cf. the paper's Figs. 6-12) and its self-contained HTML
report, built from the public blocks of :mod:`hmadem.post.report` and the figure
functions of :mod:`hmadem.post.figures`."""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .. import __version__
from ..correction import V_O, modulus_eq18
from ..errors import InputError
from ..io import atomic_file
from ..paper import MIXTURE_LABELS
from ..post import figures as F
from ..post.report import cell, escape, figure_img, html_page, png_img, rows_table, verdict_cell
from ..post.run import open_run
from ..post.summary import run_figures, theoretical_bounds
from ..units import KPA, MM, MPA
from .inputs import ReproduceOptions

__all__ = ["figures", "label", "write_report"]

Figures = dict[str, tuple[Any, str]]


def label(mix: str) -> str:
    """The paper's name of a mixture (e.g. "AC5 + 1.5% CNF"), else the name itself."""
    return MIXTURE_LABELS.get(mix, mix)


# --------------------------------------------------------------------- figures


def _curves(result: Mapping[str, Any]) -> dict[str, Any]:
    curves = {}
    for r in result["strength_runs"]:
        try:
            curves[r["mixture"]] = open_run(r["run_dir"]).curve()
        except InputError:
            pass
    return curves


def _fig8(first: str, t4, library) -> Figures:
    rows = [r for r in t4 if r["mixture"] == first and r["ours_ec_mpa"]]
    if not rows:
        return {}
    mix = library.mixture(first)
    e_am = np.array([r["matrix_modulus_mpa"] for r in rows]) * MPA
    grid = np.linspace(0.5 * e_am.min(), 1.5 * e_am.max(), 60)
    b = theoretical_bounds(grid, mix.aggregate.elastic_modulus, V_O,
                           nu_am=mix.matrix.poisson_ratio, nu_agg=mix.aggregate.poisson_ratio)
    meas = [(r["matrix_modulus_mpa"] * MPA, r["measured_e_mpa"] * MPA) for r in rows if r["measured_e_mpa"]]
    fig = F.bounds(grid, b, predicted=(e_am, np.array([r["ours_ec_mpa"] for r in rows]) * MPA),
                   measured=tuple(np.array(v) for v in zip(*meas)) if meas else None,
                   title=f"{label(first)}: E* vs E*_AM within bounds (V = {V_O:g})")
    pap = [(r["matrix_modulus_mpa"], r["paper_dem_ec_mpa"]) for r in rows if r["paper_dem_ec_mpa"]]
    if pap:
        ax = fig.axes[0]
        x, y = zip(*pap)
        ax.plot(x, y, "^", ms=6, mfc="none", color="C2", label="paper's DEM (Table 4)")
        ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return {"fig8_bounds": (fig, "Cf. Fig. 8: our corrected E_c* (dots), the measured E* and the "
                            "paper's DEM E_c* (Table 4) against E*_AM, between the Voigt-Reuss "
                            "and Hashin-Shtrikman bounds at V = 0.59.")}


def _fig9(result: Mapping[str, Any], options: ReproduceOptions) -> Figures:
    name = options.fraction_sweep_mixture
    sweep = result["fraction_sweep_runs"]
    pts = [r for r in list(result["modulus_runs"]) + list(sweep)
           if r["mixture"] == name and r.get("modulus_pa")
           and (not sweep or r["frequency_hz"] in options.fraction_sweep_frequencies_hz)]
    if not pts:
        return {}
    fig = F.modulus_vs_fraction([r["aggregate_fraction"] for r in pts], [r["modulus_pa"] for r in pts],
                                groups=[f"ours, {r['frequency_hz']:g} Hz" for r in pts],
                                title=f"{label(name)}: DEM E_i* vs V_i")
    ax = fig.axes[0]
    vv = np.linspace(min(r["aggregate_fraction"] for r in pts) - 0.05,
                     max(r["aggregate_fraction"] for r in pts) + 0.05, 40)
    for f in sorted({r["frequency_hz"] for r in pts}, reverse=True):
        e_am = next(r["matrix_modulus_pa"] for r in pts if r["frequency_hz"] == f)
        ax.plot(vv, np.asarray(modulus_eq18(e_am, vv)) / MPA, "--", lw=1, label=f"Eq. 18 (paper), {f:g} Hz")
    ax.legend(fontsize="small")
    return {"fig9_modulus_vs_fraction": (fig, "Cf. Fig. 9: our DEM modulus E_i* against the "
                                         "section's aggregate fraction V_i with exponential fits, "
                                         "and the paper's Eq. 18 (dashed) at the same E*_AM.")}


def _fig10_12(t4, t5) -> Figures:
    figs: Figures = {}
    rows = [r for r in t4 if r["measured_e_mpa"] and r["ours_ec_mpa"]]
    if rows:
        m = [r["measured_e_mpa"] * MPA for r in rows] * 2
        p = [r["ours_ec_mpa"] * MPA for r in rows] + [r["paper_dem_ec_mpa"] * MPA for r in rows]
        g = [f"ours, {label(r['mixture'])}" for r in rows] + ["paper's DEM"] * len(rows)
        figs["fig10_measured_vs_predicted_modulus"] = (
            F.measured_vs_predicted(m, p, groups=g, quantity="E*", unit="MPa", band=0.15,
                                    title="measured vs DEM E* (Table 4)"),
            "Cf. Fig. 10: measured E* against our corrected E_c* (per mixture) and the paper's "
            "DEM E_c* (Table 4), with the line of equality and +/-15 %.")
    rows = [r for r in t5 if r["measured_ics_kpa"] and r["ours_sc_kpa"]]
    if rows:
        m = [r["measured_ics_kpa"] * KPA for r in rows] * 2
        p = [r["ours_sc_kpa"] * KPA for r in rows] + [r["paper_dem_sc_kpa"] * KPA for r in rows]
        g = [f"ours, {label(r['mixture'])}" for r in rows] + ["paper's DEM"] * len(rows)
        figs["fig12_measured_vs_predicted_strength"] = (
            F.measured_vs_predicted(m, p, groups=g, quantity="compressive strength", unit="kPa",
                                    band=0.05, title="measured ICS vs DEM S_c (Table 5)"),
            "Cf. Fig. 12: measured ICS against our corrected S_c and the paper's DEM S_c "
            "(Table 5), with the line of equality and +/-5 %.")
    return figs


_FIG6_CAPTIONS = {
    "force_chains": "Cf. Fig. 6a-b: force chains of the first mixture's compression at the frame "
                    "nearest the peak (black compression, red tension).",
    "cracks": "Cf. Fig. 6c: where the bonds of the first mixture's compression broke, by bond "
              "type (aggregate, matrix, interface).",
    "broken": "Broken bonds per bond type against strain (first mixture).",
}


def _fig6(run_dir: str | None) -> Figures:
    if run_dir is None:
        return {}
    try:
        rf = run_figures(open_run(run_dir))
    except InputError:
        return {}
    figs = {f"fig6_{k}": (rf.pop(k), cap) for k, cap in _FIG6_CAPTIONS.items() if k in rf}
    for f in rf.values():
        f.clear()
    return figs


def figures(out: Path, result: Mapping[str, Any], options: ReproduceOptions, library) -> Figures:
    """name -> (matplotlib Figure, caption); each also saved as figures/<name>.png."""
    figs: Figures = {}
    curves = _curves(result)
    first = next(iter(result["models"]))
    if first in curves:
        figs["fig7_stress_strain"] = (
            F.stress_strain({f"{label(first)} (DEM, ours)": curves[first]},
                            title=f"{label(first)}: uniaxial compression"),
            "Cf. Fig. 7: stress-strain response of the DEM compression of the first mixture "
            "(the paper's laboratory curve is not available as data and is not drawn).")
    figs.update(_fig8(first, result["table4"], library))
    figs.update(_fig9(result, options))
    f10_12 = _fig10_12(result["table4"], result["table5"])
    figs.update({k: v for k, v in f10_12.items() if k.startswith("fig10")})
    if curves:
        figs["fig11_stress_strain_mixtures"] = (
            F.stress_strain({label(k): v for k, v in curves.items()},
                            title="uniaxial compression of the mixtures (DEM, ours)"),
            "Cf. Fig. 11: stress-strain curves of the DEM compressions of each mixture.")
    figs.update({k: v for k, v in f10_12.items() if k.startswith("fig12")})
    runs = {r["mixture"]: r["run_dir"] for r in result["strength_runs"]}
    figs.update(_fig6(runs.get(first)))
    for name, (fig, _) in figs.items():
        F.save_figure(fig, out / "figures" / f"{name}.png", dpi=options.figures_dpi)
    return figs


# ------------------------------------------------------------------ the report

_T4_COLUMNS = [
    ("mixture", "mix", None), ("frequency_hz", "f (Hz)", "g"), ("e_am_source", "E*_AM source", None),
    ("matrix_modulus_mpa", "E*_AM (MPa)", ".4g"), ("aggregate_fraction", "V_i", ".3f"),
    ("measured_e_mpa", "measured E*", ".4g"), ("paper_dem_ec_mpa", "paper DEM E_c*", ".4g"),
    ("ours_ei_mpa", "ours E_i*", ".4g"), ("ours_ec_mpa", "ours E_c*", ".4g"),
    ("ours_vs_measured_percent", "ours vs measured (%)", "pct"),
    ("paper_vs_measured_percent", "paper vs measured (%)", "pct"),
    ("ours_vs_paper_percent", "ours vs paper DEM (%)", "pct"),
    ("own_c", "own c", ".3g"), ("ours_ec_own_c_mpa", "ours E_c* (own c)", ".4g"),
    ("ours_own_c_vs_measured_percent", "own c vs measured (%)", "pct"),
    ("paper_eq18_at_our_vi_mpa", "Eq. 18 at our V_i", ".4g"),
    ("static_difference_percent", "DEM vs static (%)", "pct"),
    ("imbalance_instant_max", "max inst. imbalance", ".2g"),
    ("elastic", "elastic", None), ("quasi_static", "quasi-static", None)]
_T5_COLUMNS = [
    ("mixture", "mix", None), ("aggregate_fraction", "V_i", ".3f"),
    ("measured_ics_kpa", "measured ICS", ".4g"), ("paper_dem_sc_kpa", "paper DEM S_c", ".4g"),
    ("ours_si_kpa", "ours S_i", ".4g"), ("ours_sc_kpa", "ours S_c", ".4g"),
    ("ours_vs_measured_percent", "ours vs measured (%)", "pct"),
    ("paper_vs_measured_percent", "paper vs measured (%)", "pct"),
    ("ours_vs_paper_percent", "ours vs paper DEM (%)", "pct"),
    ("own_c", "own c", ".3g"), ("ours_sc_own_c_kpa", "ours S_c (own c)", ".4g"),
    ("ours_own_c_vs_measured_percent", "own c vs measured (%)", "pct"),
    ("paper_eq21_at_our_vi_kpa", "Eq. 21 at our V_i", ".4g"),
    ("strain_at_peak", "strain at peak", ".3g"), ("quasi_static", "quasi-static", None)]
_T5_FOUR_COLUMNS = [
    ("mixture", "mix", None), ("measured_ics_kpa", "lab ICS", ".4g"),
    ("preset_sc_kpa", "S_c, paper's preset", ".4g"), ("preset_vs_measured_percent", "vs lab (%)", "pct"),
    ("qs_sc_kpa", "S_c, quasi-static", ".4g"), ("qs_vs_measured_percent", "vs lab (%)", "pct"),
    ("idt_ics_kpa", "ICS, virtual IDT", ".4g"), ("idt_vs_measured_percent", "vs lab (%)", "pct"),
    ("measured_ics_rank", "rank: lab", "d"), ("preset_sc_rank", "preset", "d"),
    ("qs_sc_rank", "quasi-static", "d"), ("idt_ics_rank", "IDT", "d"),
    ("preset_aggregate_fraction", "V_i preset model", ".3f"), ("preset_si_kpa", "S_i preset", ".4g"),
    ("qs_si_kpa", "S_i quasi-static", ".4g"), ("qs_rate_m_s", "quasi-static rate (m/s)", "g"),
    ("idt_aggregate_fraction", "V_i IDT disk", ".3f"), ("idt_diameter_mm", "IDT D (mm)", "g"),
    ("idt_its_kpa", "ITS, virtual IDT", ".4g"),
    ("preset_quasi_static", "preset quasi-static", None), ("qs_quasi_static", "quasi-static check", None),
    ("idt_quasi_static", "IDT quasi-static", None)]
_T5_FOUR = {"measured_ics_kpa": "lab ICS", "preset_sc_kpa": "S_c, paper's preset",
            "qs_sc_kpa": "S_c, quasi-static", "idt_ics_kpa": "ICS, virtual IDT"}
_T3_COLUMNS = [
    ("column", "phase / interface", None), ("unit", "parameter (unit)", None),
    ("paper_value", "paper", ".5g"), ("ours_value", "ours (Eqs. 9-17)", ".5g"),
    ("ours_vs_paper_percent", "ours vs paper (%)", "pct"), ("as_run_value", "as run", ".5g")]
_CAL_COLUMNS = [
    ("material", "material", None), ("target_modulus_mpa", "target E (MPa)", ".5g"),
    ("uncalibrated_modulus_mpa", "E, Eqs. 9-17 (MPa)", ".5g"),
    ("stiffness_scale", "stiffness scale", ".4g"), ("modulus_mpa", "E, calibrated (MPa)", ".5g"),
    ("modulus_error_percent", "E error (%)", "pct"), ("target_strength_mpa", "target sigma_c (MPa)", ".4g"),
    ("strength_scale", "S scale (Sn, Ss)", ".4g"), ("shear_strength_scale", "Ss scale", ".4g"),
    ("strength_mpa", "sigma_c (MPa)", ".4g"),
    ("strength_error_percent", "sigma_c error (%)", "pct"), ("strength_runs", "strength runs", "d"),
    ("poisson_ratio", "nu lattice", ".3f"), ("target_poisson_ratio", "nu target", ".3g"),
    ("shear_modulus_mpa", "G lattice (MPa)", ".4g"),
    ("target_shear_modulus_mpa", "G = E/(2(1+nu)), Table 2 (MPa)", ".4g"), ("matched", "matched", None)]
_MODULI_COLUMNS = [
    ("mixture", "mix", None), ("frequency_hz", "f (Hz)", "g"),
    ("matrix_modulus_mpa", "E*_AM used (MPa)", ".5g"), ("source", "source", None),
    ("eq18_at_vo_mpa", "Eq. 18 at V_o (MPa)", ".5g"), ("paper_dem_ec_mpa", "Table 4 DEM E_c*", ".5g"),
    ("back_calculated_mpa", "back-calculated (MPa)", ".5g"), ("table2_1hz_mpa", "Table 2 (MPa)", ".5g")]


def _modulus_target_text(t: Mapping[str, Any]) -> str:
    val = (f"{t['value_percent']:.1f} % over the {t['n']} rows with measured E*_AM (the "
           f"paper's DEM: {t['paper_dem_value_percent']:.1f} %)" if t["value_percent"] is not None
           else "no row with a measured E*_AM")
    if t.get("value_own_c_percent") is not None:
        val += f"; with our own c: {t['value_own_c_percent']:.1f} %"
    cmp_ = t.get("comparison_with_paper_dem") or {}
    if cmp_.get("n"):
        val += (f". Beside it, {cmp_['n']} rows with back-calculated E*_AM (a comparison with "
                f"the paper's DEM): ours vs paper DEM {cmp_['ours_vs_paper_dem_mean_abs_percent']:.1f} %")
    if t.get("rejected_rows"):
        val += f". Rejected (bond broken or not quasi-static): {', '.join(t['rejected_rows'])}"
    return val


def _targets_html(result: Mapping[str, Any]) -> str:
    rows = []
    for key, t in result["targets"].items():
        if "values_percent" in t:
            val = ", ".join(f"{k}: {v:+.1f} %" for k, v in t["values_percent"].items()) or "-"
        elif key == "wall_time":
            val = f"{t['value_s']:.0f} s ({t['value_s'] / 60:.1f} min)" if t["value_s"] else "-"
            if t.get("calibrations_from_cache"):
                val += (f"; {t['calibrations_from_cache']} of {len(result['calibration'])} "
                        "calibrations read from the cache (not timed)")
        else:
            val = _modulus_target_text(t)
        rows.append(f"<tr><td>{escape(t['target'])}</td><td>{escape(val)}</td>{verdict_cell(t['met'])}</tr>")
    return f"<table><tr><th>target</th><th>this run</th><th>outcome</th></tr>{''.join(rows)}</table>"


def _models_html(models: Mapping[str, Any]) -> str:
    parts = []
    for name, m in models.items():
        png = Path(m["model_dir"]) / "model.png"
        img = png_img(png, alt=f"model {name}") if png.is_file() else ""
        parts.append(f"<figure>{img}<figcaption>{escape(label(name))}: {m['n_disks']:,} disks, "
                     f"{m['n_bonds']:,} bonds, V_i = {m['aggregate_fraction']:.3f} "
                     f"({escape(m['section']['kind'])} section). Cf. Fig. 5.</figcaption></figure>")
    return "".join(parts)


def _fit_html(fit: Mapping[str, Any]) -> str:
    refit = fit.get("refit")
    out = ""
    if refit:
        c = refit["coefficients"]
        out = (f"<p>Refit of Eq. 18 over our {refit['n']} modulus runs: a = {c['a']:.4g}, "
               f"b = {c['b']:.4g}, c = {c['c']:.4g} (R<sup>2</sup> = {refit['r2']:.3f}); "
               f"the paper: a = 1.983, b = 0.787, c = 3.909.</p>")
    elif fit.get("refit_note"):
        out = f"<p class='na'>No refit of Eq. 18: {escape(fit['refit_note'])}</p>"
    for f, v in (fit.get("exponent_c_per_frequency") or {}).items():
        out += (f"<p>Exponent c of E_i* = A exp(c V_i) at {escape(f)} Hz: {v['c']:.4g} ({v['n']} "
                "sections; Eq. 18: 3.909).</p>")
    return out or "<p class='na'>not enough distinct V_i and E*_AM for a refit</p>"


_TABLE4_TEXT = """<p>E_i*: our DEM modulus of the section (150 microstrain load-unload, quasi-elastic: matrix
modulus E*_AM(f), bonds that cannot break); E_c* = exp(c (0.59 - V_i)) E_i* (Eqs. 19-20) with the
paper's c = 3.909 and with our own c (fitted on our V_i sweep). Rows whose E*_AM is
"back-calculated" (from the paper's DEM E_c*) compare our DEM with the paper's; only the
"measured" rows are independent predictions of the measured E*. A run in which a bond broke
or that failed the quasi-static check gives no E_i*. Differences: 100 (x / reference - 1).</p>"""
_MODULI_TEXT = """<p>1 Hz: Table 2. 5 and 25 Hz: not in the paper; back-calculated so that Eq. 18 at V_o = 0.59
returns Table 4's DEM E_c*: E*_AM = (E_c* / (1.983 exp(3.909 x 0.59)))^(1/0.787), MPa.
A --matrix-moduli file replaces any of them.</p>"""


def _table5_four_html(result: Mapping[str, Any]) -> str:
    """Table 5's four columns (lab, preset, quasi-static, virtual IDT) with what each
    measures and whether it ranks the mixtures as the lab does."""
    t5 = result["table5"]
    if not any(r.get(k) is not None for r in t5 for k in list(_T5_FOUR)[1:]):
        return "<p class='na'>the paper's protocol's tests not run</p>"
    meaning = result.get("table5_columns") or {}
    rank = result.get("table5_ranking") or {"lab_order": [], "columns": {}}
    items = []
    for key, name in _T5_FOUR.items():
        col = rank["columns"].get(key)
        verdict = ("" if col is None or col["matches_lab"] is None else
                   f" Ranking: {' > '.join(label(m) for m in col['order'])}, "
                   f"{'as' if col['matches_lab'] else 'NOT as'} the lab's.")
        items.append(f"<li><b>{escape(name)}</b> ({escape(key)}): {escape(meaning.get(key, ''))}"
                     f"{escape(verdict)}</li>")
    lab = " > ".join(label(m) for m in rank["lab_order"])
    return (f"<ul class='notes'>{''.join(items)}</ul>"
            + (f"<p>The lab's ranking: {escape(lab)}.</p>" if lab else "")
            + rows_table(t5, _T5_FOUR_COLUMNS))


def _run_facts_html(result: Mapping[str, Any]) -> str:
    st = result.get("stage_times_s", {})
    stages = "".join(f"<tr><td>{escape(k)}</td>{cell(v, '.1f')}</tr>" for k, v in st.items())
    return (f"<table><tr><th>stage</th><th>s</th></tr>{stages}</table>"
            f"<details><summary>options</summary><pre>"
            f"{escape(json.dumps(result['options'], indent=1, default=str))}</pre></details>"
            f"<table><tr><th>hmadem</th><td>{escape(__version__)}</td></tr><tr><th>python</th>"
            f"<td>{escape(platform.python_version())}</td></tr>"
            f"<tr><th>host cores</th><td>{os.cpu_count()}</td></tr></table>")


def write_report(path: Path, result: Mapping[str, Any], figs: Figures, options: ReproduceOptions) -> Path:
    """The self-contained HTML report (figures embedded); the figures are closed."""
    fig_html = "\n".join(
        f"<figure id='{escape(n)}'>{figure_img(f, dpi=options.figures_dpi)}"
        f"<figcaption>{escape(c)}</figcaption></figure>"
        for n, (f, c) in figs.items()) or "<p class='na'>no figures</p>"
    wall = result["wall_time_s"]
    cal = (rows_table(result["calibration"], _CAL_COLUMNS) if result["calibration"]
           else "<p class='na'>calibration off</p>")
    body = f"""
<h1>hmadem: reproduction of the paper's Tables 3-5 and Figs. 7-12</h1>
<p class="sub">{len(result['models'])} mixture(s), R = {options.radius_m / MM:g} mm,
frequencies {', '.join(f'{f:g}' for f in options.frequencies_hz)} Hz,
{'calibrated phases' if options.calibrate else 'uncalibrated (Eqs. 9-17 as they are)'};
wall time {wall:.0f} s ({wall / 60:.1f} min) on {os.cpu_count()} cores;
{escape(result['output_folder'])}</p>
<h2>Targets (issue 7)</h2>
{_targets_html(result)}
<h2>Table 4: dynamic modulus E* (MPa)</h2>
{_TABLE4_TEXT}
{rows_table(result['table4'], _T4_COLUMNS)}
<h2>Table 5: compressive strength (kPa)</h2>
<p>S_i: peak stress of our DEM compression; S_c = (0.59 / V_i)^0.655 S_i (Eq. 22).</p>
{rows_table(result['table5'], _T5_COLUMNS)}
<h3>Table 5, four columns: the lab, the paper's protocol, quasi-static, the virtual IDT (kPa)</h3>
{_table5_four_html(result)}
<h2>Table 3: micro parameters</h2>
<p>Ours: Eqs. 9-17 at the paper's R = 0.127 mm; as run: at R = {options.radius_m / MM:g} mm with
the calibration scales.</p>
{rows_table(result['table3'], _T3_COLUMNS)}
<h2>Calibration of the single phases</h2>
{cal}
<h2>Matrix moduli E*_AM per frequency</h2>
{_MODULI_TEXT}
{rows_table(result['matrix_moduli'], _MODULI_COLUMNS)}
<h2>Eq. 18 against our DEM</h2>
{_fit_html(result.get('eq18_fit') or {})}
<h2>What differs from the paper, and why</h2>
<ul class="notes">{''.join(f'<li>{escape(n)}</li>' for n in result['differences'])}</ul>
<h2>Figures</h2>
{fig_html}
<h2>Models</h2>
{_models_html(result['models'])}
<h2>Run facts</h2>
{_run_facts_html(result)}
"""
    with atomic_file(path) as fh:
        fh.write(html_page("hmadem reproduction of the paper", body))
    for f, _ in figs.values():
        f.clear()
    return path
