"""What the paper's DEM strengths measure: its protocol (hmadem's preset "paper") against
the same sections quasi-statically, and the paper's own regression (Eq. 21) refitted.

    python workflows/paper_protocol.py OUT [--radius-mm 0.5] [--jobs 2] [--qs-rate 0.005]
        [--only paper|qs|shares|idt|all] [--materials ...] [--fractions ...] [--seeds ...]

Every model is the preset's (:data:`hmadem.presets.PRESETS` "paper": square lattice,
pfc bonds, Eqs. 9-17 uncalibrated, no dashpots) on seeded synthetic 25 x 50 mm sections
of aggregate fraction 0.40 / 0.50 / 0.60, for the three mixtures, and for AC5-neat with
every matrix and interface stiffness x 2 (its E*_AM doubled, strengths unchanged: E*_AM
varied alone). The runs:

- ``paper``: the preset's test (0.05 m/s, local damping 0.7, safety 0.8) on every section;
- ``qs``: the same models quasi-statically: local damping 0.7 (it vanishes in steady
  motion) at ``--qs-rate``, on the V_i = 0.5 sections and the AC5-neat V_i series; the
  AC5-neat V_i = 0.5 one also at half that speed (the rate-convergence pair of the
  criterion: S moves <= 3 %);
- ``shares``: one effect at a time on AC5-neat V_i = 0.5, from the preset's run: no local
  damping at 0.05 m/s (damping), density x 4 (mass), and the open choices: hmadem's own
  time-step rule (0.7 of the stable step) instead of PFC2D's, plate friction 0.5; and the
  quasi-static runs of AC5-neat and its E*_AM x 2 with local damping 0.1 instead of 0.7;
- ``idt``: like for like with the lab (Sect. 3.3): the virtual IDT of a 150 mm disk of
  each mixture, a seeded synthetic section of Table 1's gradation at V_i = 0.59, with the
  preset's model, at the preset's 0.05 m/s (``idt``) and quasi-statically at ``--qs-rate``
  (``idt_qs``): ITS and ICS by Eqs. 2-3 beside the lab's ICS.

Then S_i = a (E*_AM / MPa)^b (V_i)^c exp(d %CNF) (S_i in kPa, as Eq. 21) is fitted by
least squares on the logarithms to the ``paper`` runs and to the ``qs`` runs, beside the
paper's a, b, c, d = 287.5, 0.536, 0.655, -0.031 (and Eq. 18's form to the compressions'
loading-branch modulus, beside 1.983, 0.787, 3.909), and S_c = (0.59 / V_i)^0.655 S_i
(Eq. 22) of each mixture's V_i = 0.5 section beside Table 5's DEM column. Nothing is
fitted to Table 5. Runs are resumable: a case whose results.json exists is read, not
rerun. Writes OUT/paper_protocol.json; prints the tables (kPa, MPa).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from hmadem.correction import corrected_strength
from hmadem.image.synth import SynthParams
from hmadem.io import write_json
from hmadem.lmp.build import BuildOptions, Section, build_model
from hmadem.lmp.settings import RunSettings
from hmadem.materials import load_library
from hmadem.micro import mixture_micro, scaled
from hmadem.presets import get_preset
from hmadem.protocols.registry import get

MM = 1e-3
MIXTURES = ("ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5")
FRACTIONS = (0.40, 0.50, 0.60)
#: the paper's Eq. 21 (S_i kPa, E*_AM MPa) and Table 5's DEM column S_c, kPa
PAPER_EQ21 = {"a": 287.5, "b": 0.536, "c": 0.655, "d": -0.031}
PAPER_EQ18 = {"a": 1.983, "b": 0.787, "c": 3.909}
PAPER_SC_KPA = {"ac5_neat": 4974, "ac5_cnf1_5": 6471, "ac5_cnf6_5": 4543}
LAB_ICS_KPA = {"ac5_neat": 5022, "ac5_cnf1_5": 6561, "ac5_cnf6_5": 4424}
#: "mixtures" of the study: (mixture, matrix stiffness factor)
MATERIALS = {**{m: (m, 1.0) for m in MIXTURES}, "ac5_neat_E2": ("ac5_neat", 2.0)}
#: the lab's IDT specimen diameter, mm (Sect. 3.3)
IDT_DIAMETER_MM = 150.0


def cases(qs_rate: float, only: str, materials=tuple(MATERIALS), fractions=FRACTIONS,
          seeds=(1,)) -> list[dict]:
    """The runs: dicts of tag, material, fraction, family and RunSettings overrides
    (``materials`` and ``fractions`` narrow the preset's runs; ``seeds``: its sections,
    one per seed of the synthetic section)."""
    out = []
    if only in ("paper", "all"):
        out += [{"family": "paper", "material": m, "fraction": f, "run": {}, "seed": seed}
                for m in materials for f in fractions for seed in seeds]
    if only in ("qs", "all"):
        qs = [(m, 0.5) for m in MATERIALS] + [("ac5_neat", 0.40), ("ac5_neat", 0.60)]
        out += [{"family": "qs", "material": m, "fraction": f, "run": {"rate_m_s": qs_rate}}
                for m, f in qs]
        out += [{"family": "qs_half", "material": m, "fraction": 0.5,
                 "run": {"rate_m_s": qs_rate / 2}} for m in ("ac5_neat", "ac5_neat_E2")]
    if only in ("shares", "all"):
        out.append({"family": "undamped", "material": "ac5_neat", "fraction": 0.5,
                    "run": {"local_damping": 0.0}})
        out.append({"family": "mass_x4", "material": "ac5_neat", "fraction": 0.5, "run": {},
                    "density_factor": 4.0})
        # the open choices, one at a time: hmadem's own time-step rule, plate friction
        out.append({"family": "dt_critical", "material": "ac5_neat", "fraction": 0.5,
                    "run": {"timestep_rule": "critical", "safety": 0.7}})
        out.append({"family": "plate_mu0.5", "material": "ac5_neat", "fraction": 0.5, "run": {},
                    "plate_friction": 0.5})
        # does the quasi-static strength's dependence on E*_AM come from the damping?
        out += [{"family": "qs_ld0.1", "material": m, "fraction": 0.5,
                 "run": {"rate_m_s": qs_rate, "local_damping": 0.1}}
                for m in ("ac5_neat", "ac5_neat_E2")]
    if only in ("idt", "all"):
        out += [{"family": fam, "material": m, "fraction": 0.59, "run": run, "protocol": "idt"}
                for fam, run in (("idt", {}), ("idt_qs", {"rate_m_s": qs_rate}))
                for m in materials if m in MIXTURES]
    for c in out:
        c["tag"] = (f"{c['family']}-{c['material']}-{c['fraction']:.2f}"
                    + ("" if c.get("seed", 1) == 1 else f"-s{c['seed']}"))
    return out


def model(out: Path, material: str, fraction: float, radius: float,
          density_factor: float = 1.0, diameter_mm: float | None = None,
          seed: int = 1, plate_friction: float | None = None) -> tuple[Path, float]:
    """The preset's model of one section (built once; a disk of ``diameter_mm`` for
    the IDT, else the preset's rectangle); its folder and V_i."""
    preset = get_preset("paper")
    name, stiff = MATERIALS[material]
    tag = (f"{material}-{fraction:.2f}" + ("" if density_factor == 1 else f"-rho{density_factor:g}")
           + ("" if diameter_mm is None else f"-disk{diameter_mm:g}")
           + ("" if seed == 1 else f"-s{seed}")
           + ("" if plate_friction is None else f"-mu{plate_friction:g}"))
    path = out / "models" / tag
    lib = load_library()
    mix = lib.mixture(name)
    bopts = {**preset.options("build"), "radius_m": radius, "figure": False}
    if plate_friction is not None:
        bopts["plate_friction"] = plate_friction
    if density_factor != 1:
        bopts["density"] = {"aggregate": mix.aggregate.density * density_factor,
                            "matrix": mix.matrix.density * density_factor}
    if diameter_mm is not None:
        bopts["shape"] = "disk"
    options = BuildOptions.of(**bopts)
    if not (path / "model.json").is_file():
        sec = preset.options("section")
        size = (dict(diameter_mm=diameter_mm) if diameter_mm is not None else
                dict(width_mm=sec["width_m"] / MM, height_mm=sec["height_m"] / MM))
        section = Section.synthetic(SynthParams(**size, target_fraction=fraction, seed=seed,
                                                min_size_mm=2.0))
        micro = None
        if stiff != 1:
            micro = scaled(mixture_micro(mix, options.micro_options()), matrix=(stiff, 1.0))
        build_model(path, section, mix, options, micro=micro, **preset.options("model"),
                    provenance={"workflow": "paper_protocol", "material": material})
    meta = json.loads((path / "model.json").read_text())
    return path, float(meta["aggregate_fraction"])


def _model_of(out: Path, case: dict, radius: float) -> tuple[Path, float]:
    return model(out, case["material"], case["fraction"], radius, case.get("density_factor", 1.0),
                 IDT_DIAMETER_MM if case.get("protocol") == "idt" else None, case.get("seed", 1),
                 case.get("plate_friction"))


def run_case(out: Path, case: dict, radius: float) -> dict:
    path, v_i = _model_of(out, case, radius)
    protocol = case.get("protocol", "uniaxial")
    run_dir = out / "runs" / case["tag"]
    res_file = run_dir / "results.json"
    t0 = time.perf_counter()
    if res_file.is_file() and json.loads((run_dir / "run.json").read_text()).get("status") == "done":
        res = json.loads(res_file.read_text())
    else:
        settings = RunSettings(**{**get_preset("paper").options("run"), **case["run"],
                                  "progress": False, "max_strain": 0.02})
        res = get(protocol).run(path, run_dir, settings, overwrite=True).to_dict()
    name, stiff = MATERIALS[case["material"]]
    mat = load_library().mixture(name).matrix
    return {**{k: case[k] for k in ("tag", "family", "material", "fraction")},
            "seed": case.get("seed", 1),
            "v_i": v_i, "e_am_mpa": mat.elastic_modulus * stiff / 1e6, "cnf_percent": mat.cnf_percent,
            "s_i_kpa": res["peak_stress_pa"] / 1e3, "strain_at_peak": res.get("strain_at_peak"),
            "modulus_mpa": None if res.get("modulus_pa") is None else res["modulus_pa"] / 1e6,
            **({"its_kpa": res["its_pa"] / 1e3, "ics_kpa": res["ics_pa"] / 1e3}
               if protocol == "idt" and res.get("its_pa") else {}),
            "rate_m_s": res.get("rate_m_s") or case["run"].get("rate_m_s", 0.05),
            "imbalance_p99": res.get("imbalance_instant_p99"),
            "imbalance_max": res.get("imbalance_instant_max"),
            "broken_bonds_at_peak": res.get("broken_bonds_at_peak"),
            "wall_s": time.perf_counter() - t0}


def fit_eq21(rows: list[dict]) -> dict | None:
    """a, b, c, d of S_i = a E^b V^c exp(d CNF) by least squares on log S_i (None when
    the rows cannot determine them: fewer than 5, or E, V, CNF not independent)."""
    if len(rows) < 5:
        return None
    A = np.array([[1.0, math.log(r["e_am_mpa"]), math.log(r["v_i"]), r["cnf_percent"]] for r in rows])
    y = np.array([math.log(r["s_i_kpa"]) for r in rows])
    if np.linalg.matrix_rank(A) < 4:
        return None
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ coef
    r2 = 1 - float(resid @ resid) / float(((y - y.mean()) ** 2).sum()) if len(y) > 1 else float("nan")
    return {"a": float(math.exp(coef[0])), "b": float(coef[1]), "c": float(coef[2]),
            "d": float(coef[3]), "r2": r2, "n": len(rows)}


def fit_eq18(rows: list[dict]) -> dict | None:
    """a, b, c of E_i = a (E*_AM)^b exp(c V_i) (MPa, as Eq. 18) by least squares on log E_i,
    from the loading-branch modulus of the compressions (None: too few rows)."""
    rows = [r for r in rows if r.get("modulus_mpa")]
    if len(rows) < 4:
        return None
    A = np.array([[1.0, math.log(r["e_am_mpa"]), r["v_i"]] for r in rows])
    if np.linalg.matrix_rank(A) < 3:
        return None
    y = np.array([math.log(r["modulus_mpa"]) for r in rows])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ coef
    r2 = 1 - float(resid @ resid) / float(((y - y.mean()) ** 2).sum())
    return {"a": float(math.exp(coef[0])), "b": float(coef[1]), "c": float(coef[2]), "r2": r2,
            "n": len(rows)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--radius-mm", type=float, default=0.5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--qs-rate", type=float, default=0.005, help="quasi-static plate speed, m/s")
    ap.add_argument("--only", choices=("paper", "qs", "shares", "idt", "all"), default="all")
    ap.add_argument("--materials", nargs="+", choices=tuple(MATERIALS), default=tuple(MATERIALS),
                    help="the preset's runs for these only")
    ap.add_argument("--fractions", nargs="+", type=float, default=FRACTIONS,
                    help="the preset's runs at these target aggregate fractions only")
    ap.add_argument("--seeds", nargs="+", type=int, default=(1,),
                    help="the preset's runs on the sections of these seeds (repeats)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    radius = args.radius_mm * MM
    todo = cases(args.qs_rate, args.only, tuple(args.materials), tuple(args.fractions),
                 tuple(args.seeds))
    # build the models first, serially (runs in parallel then only read them)
    for c in todo:
        _model_of(out, c, radius)
    store = out / "paper_protocol.json"

    def stored() -> dict:  # re-read before each write: other invocations may add rows
        return {r["tag"]: r for r in json.loads(store.read_text())["rows"]} if store.is_file() else {}

    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {c["tag"]: pool.submit(run_case, out, c, radius) for c in todo}
        for tag, fut in futures.items():
            row = fut.result()
            print(f"{tag:34s} S_i {row['s_i_kpa']:8.0f} kPa  V_i {row['v_i']:.3f}  "
                  f"{row['wall_s']:6.0f} s", flush=True)
            rows = {**stored(), tag: row}
            write_json(store, {"radius_m": radius, "rows": list(rows.values())})
    rows = stored()
    summary = summarise(list(rows.values()))
    write_json(store, {"radius_m": radius, "rows": list(rows.values()), **summary})
    print_summary(summary)
    return 0


def summarise(rows: list[dict]) -> dict:
    by = {r["tag"]: r for r in rows}
    fits = {fam: fit_eq21([r for r in rows if r["family"] == fam]) for fam in ("paper", "qs")}
    fits_eq18 = {fam: fit_eq18([r for r in rows if r["family"] == fam]) for fam in ("paper", "qs")}
    table5 = []
    for m in MIXTURES:
        row = {"mixture": m, "lab_ics_kpa": LAB_ICS_KPA[m], "paper_dem_sc_kpa": PAPER_SC_KPA[m]}
        for fam in ("paper", "qs"):
            r = by.get(f"{fam}-{m}-0.50")
            if r:
                row[f"{fam}_sc_kpa"] = float(corrected_strength(r["s_i_kpa"], r["v_i"]))
                row[f"{fam}_sc_vs_lab"] = row[f"{fam}_sc_kpa"] / LAB_ICS_KPA[m] - 1
        for fam in ("idt", "idt_qs"):
            r = by.get(f"{fam}-{m}-0.59")
            if r and r.get("ics_kpa"):
                row[f"{fam}_ics_kpa"] = r["ics_kpa"]
                row[f"{fam}_its_kpa"] = r["its_kpa"]
                row[f"{fam}_ics_vs_lab"] = r["ics_kpa"] / LAB_ICS_KPA[m] - 1
        table5.append(row)
    shares = {}
    base = by.get("paper-ac5_neat-0.50")
    if base:
        for fam in ("qs", "undamped", "mass_x4", "qs_half", "dt_critical", "plate_mu0.5"):
            r = by.get(f"{fam}-ac5_neat-0.50")
            if r:
                shares[fam] = r["s_i_kpa"] / base["s_i_kpa"] - 1
    conv = {}
    for m in ("ac5_neat", "ac5_neat_E2"):
        qs, half = by.get(f"qs-{m}-0.50"), by.get(f"qs_half-{m}-0.50")
        if qs and half:
            conv[m] = half["s_i_kpa"] / qs["s_i_kpa"] - 1
    return {"fits": fits, "paper_eq21": PAPER_EQ21, "fits_eq18": fits_eq18,
            "paper_eq18": PAPER_EQ18, "table5": table5,
            "shares_vs_paper_protocol": shares, "qs_rate_halving_change": conv}


def print_summary(s: dict) -> None:
    print("\nEq. 21 refitted (S_i kPa = a E^b V^c exp(d CNF)):")
    print(f"{'':8s} {'a':>9s} {'b':>7s} {'c':>7s} {'d':>8s} {'R2':>6s} {'n':>3s}")
    p = s["paper_eq21"]
    print(f"{'paper':8s} {p['a']:9.1f} {p['b']:7.3f} {p['c']:7.3f} {p['d']:8.3f}")
    for fam, f in s["fits"].items():
        if f:
            print(f"{fam:8s} {f['a']:9.1f} {f['b']:7.3f} {f['c']:7.3f} {f['d']:8.3f} {f['r2']:6.2f} {f['n']:3d}")
        else:
            print(f"{fam:8s} (too few independent runs to fit)")
    print("\nEq. 18 refitted to the compressions' loading-branch modulus (E_i MPa = a E^b exp(c V)):")
    p = s["paper_eq18"]
    print(f"{'paper':8s} {p['a']:9.3f} {p['b']:7.3f} {p['c']:7.3f}")
    for fam, f in s["fits_eq18"].items():
        if f:
            print(f"{fam:8s} {f['a']:9.3f} {f['b']:7.3f} {f['c']:7.3f} {f['r2']:6.2f} {f['n']:3d}")
    print("\nTable 5 (V_i = 0.5 sections, S_c by Eq. 22, kPa):")
    for r in s["table5"]:
        cols = " ".join(f"{k} {r[k]:7.0f} ({100 * r[k.replace('_kpa', '_vs_lab')]:+.1f} %)"
                        for k in ("paper_sc_kpa", "qs_sc_kpa", "idt_ics_kpa", "idt_qs_ics_kpa")
                        if k in r)
        print(f"{r['mixture']:12s} lab {r['lab_ics_kpa']:6d}  paper's DEM {r['paper_dem_sc_kpa']:6d}  {cols}")
    if s["shares_vs_paper_protocol"]:
        print("\nAC5-neat V_i 0.5, S_i relative to the preset's run:",
              ", ".join(f"{k} {100 * v:+.1f} %" for k, v in s["shares_vs_paper_protocol"].items()))
    for m, v in (s["qs_rate_halving_change"] or {}).items():
        print(f"quasi-static check, {m}: halving the speed moved S_i by {100 * v:+.1f} %")


if __name__ == "__main__":
    sys.exit(main())
