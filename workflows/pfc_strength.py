"""Calibrate the phases and the interface of each paper mixture with hmadem's PFC bonds
(bond_model "pfc") against the LAB's single-phase tests, then PREDICT the HMA
compressive strength of Table 5 (nothing here is fitted to Tables 4 or 5).

    python workflows/pfc_strength.py OUT [--radius-mm 0.5] [--mixtures ac5_neat ...]
        [--calibrations bundled|DIR|none] [--compression-rate 0.005] [--lattice rows|columns|square]

1-4. the calibration, by :func:`hmadem.calibrate_pfc.calibrate_pfc` (its docstring has
   the steps: E by the lattice's closed form and the static solve, checked by a DEM
   modulus run; sigma_t by the dogbone; sigma_c by Ss; the interface's sigma_pt, tau_po
   against sigma_b by the dogbone with an aggregate block), cached in OUT/cache; or,
   with ``--calibrations``, pfc calibrations already made ("bundled":
   src/hmadem/data/calibrations_pfc.json, or a cache folder of ``hmadem calibrate
   --bond-model pfc``), or none (``--calibrations none``: Eqs. 9-17 as they stand, which
   hold on the square lattice, ``--lattice square``, docs/hma-strength.md);
5. the HMA model (the reproduction's seeded 25 x 50 mm section), built by
   :func:`hmadem.lmp.build.build_model` with those calibrations and compressed to
   failure at a rate that passes its instantaneous quasi-static check (a run that fails
   it is rejected and run slower): S_i, and S_c by Eq. 22, beside the measured ICS,
   with the broken bonds by type and mode at the peak and at the end.

Writes OUT/pfc_strength.json and prints a table. SI inside; kPa/MPa in the printout.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from hmadem.calibrate_pfc import PfcCalibrationOptions, PfcRunner, calibrate_pfc
from hmadem.calibration import load_calibrations
from hmadem.correction import corrected_strength
from hmadem.image.synth import SynthParams
from hmadem.lmp.build import BuildOptions, Section, build_model
from hmadem.materials import load_library

MM = 1e-3
#: Table 5's measured ICS, Pa (what the model predicts; never an input)
MEASURED_ICS_PA = {"ac5_neat": 5022e3, "ac5_cnf1_5": 6561e3, "ac5_cnf6_5": 4424e3}
#: the HMA compressions' first plate speed, m/s (the calibration's; slower if rejected)
COMPRESSION_RATE = PfcCalibrationOptions().compression_rate_m_s


def hma_section(width: float = 25 * MM, height: float = 50 * MM) -> Section:
    """The reproduction's seeded section (V_i about 0.5)."""
    return Section.synthetic(SynthParams(width_mm=width / MM, height_mm=height / MM,
                                         target_fraction=0.5, seed=1, min_size_mm=2.0))


def predict(name: str, lib, runner: PfcRunner, calibration, radius: float, rate: float,
            micro=None, tag: str = "hma", orientation: str = "rows") -> dict:
    """Build the HMA model of mixture ``name`` with ``calibration`` (a source for
    build_model) and compress it: S_i, S_c (Eq. 22), the measured ICS, broken bonds."""
    mix = lib.mixture(name)
    d = runner.next_folder(f"{name}-{tag}")
    folder = build_model(d / "model", hma_section(), mix,
                         BuildOptions.of(radius_m=radius, bond_model="pfc", figure=False,
                                         overwrite=True, orientation=orientation),
                         calibration=calibration, micro=micro,
                         provenance={"workflow": "pfc_strength", "tag": tag})
    res, rec = runner.run_model(f"{name}-{tag}", d / "model", "uniaxial", rate_m_s=rate)
    v_i = folder.aggregate_fraction  # disks: aggregate / specimen, as the assembly counts
    s_c = float(corrected_strength(res.peak_stress_pa, v_i))
    return {"mixture": name, "radius_m": radius, "lattice": orientation, "v_i": v_i, "s_i_pa": res.peak_stress_pa,
            "s_c_pa": s_c, "measured_ics_pa": MEASURED_ICS_PA[name],
            "s_c_vs_measured": s_c / MEASURED_ICS_PA[name] - 1,
            "calibration": folder.meta["provenance"].get("calibration"), **{
                f"hma_{k}": rec[k] for k in ("rate_m_s", "quasi_static", "imbalance_instant_max",
                                            "imbalance_at_peak", "broken_bonds_at_peak",
                                            "broken_by_mode", "rejected_runs", "wall_s")}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--radius-mm", type=float, default=0.5)
    ap.add_argument("--mixtures", nargs="+", default=list(MEASURED_ICS_PA))
    ap.add_argument("--calibrations", help="pfc calibrations to use ('bundled', a cache "
                    "folder, or 'none' for Eqs. 9-17 as they stand: the square lattice's) "
                    "instead of calibrating into OUT/cache")
    ap.add_argument("--compression-rate", type=float, default=COMPRESSION_RATE)
    ap.add_argument("--lattice", choices=("rows", "columns", "square"), default="rows",
                    help="the lattice of the calibration specimens and the HMA model (square: "
                         "give --calibrations none)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lib = load_library()
    r = args.radius_mm * MM
    say = print
    t0 = time.perf_counter()
    source = args.calibrations
    if source is None:
        source = out / "cache"
        calibrate_pfc(args.mixtures, source, library=lib, say=say,
                      options=PfcCalibrationOptions(radius=r, compression_rate_m_s=args.compression_rate,
                                                    orientation=args.lattice))
    cals = ({} if source == "none" else
            load_calibrations(source, bond_model="pfc", orientation=args.lattice))
    runner = PfcRunner(out / "hma", say=say)
    rows = []
    for name in args.mixtures:
        row = predict(name, lib, runner, None if source == "none" else source, r,
                      args.compression_rate, orientation=args.lattice)
        mix = lib.mixture(name)
        for role, key in (("matrix", mix.matrix.name), ("interface", mix.interface.name)):
            if key not in cals:
                continue
            c = cals[key]
            row[f"{role}_calibration"] = {"scales": list(c.scales), "modulus_error": c.modulus_error,
                                          "strength_error": c.strength_error,
                                          "tensile_error": None if c.tensile_strength_pa is None else
                                          c.tensile_strength_pa / c.target_tensile_strength_pa - 1}
        rows.append(row)
        (out / "pfc_strength.json").write_text(json.dumps(
            {"calibrations": str(source), "rows": rows, "wall_s": time.perf_counter() - t0},
            indent=1, default=str))
    print(f"\n{'mixture':12s} {'S_i kPa':>8s} {'S_c kPa':>8s} {'ICS kPa':>8s} {'diff':>7s} "
          f"{'rate m/s':>9s} {'max imb':>8s}  broken at peak (agg/mat/itf)")
    for w in rows:
        b = w["hma_broken_bonds_at_peak"]
        print(f"{w['mixture']:12s} {w['s_i_pa'] / 1e3:8.0f} {w['s_c_pa'] / 1e3:8.0f} "
              f"{w['measured_ics_pa'] / 1e3:8.0f} {100 * w['s_c_vs_measured']:+6.1f}% "
              f"{w['hma_rate_m_s']:9.4g} {100 * (w['hma_imbalance_instant_max'] or 0):7.2f}%  "
              f"{b.get('aggregate', 0)}/{b.get('matrix', 0)}/{b.get('interface', 0)}")
    print(f"wall {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
