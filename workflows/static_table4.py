#!/usr/bin/env python
"""Table 4 by the exact static solve: every row the reproduction's DEM modulus runs make.

    python workflows/static_table4.py [OUTDIR] [--calibrations bundled]

Builds the reproduction's default sections (25 x 50 mm, R = 0.5 mm; the fraction
sweep's 0.4 and 0.6 too) with the calibration factors applied, writes each frequency's
coefficients as hmadem.protocols.quasi_elastic does (E*_AM(f), 1 Hz strengths), and
solves the linear static plate test at 150 microstrain: E_i* (the limit a quasi-static,
elastic DEM run must reach), the bonds the static solution puts past their break
threshold with the breakable strengths, and the strain of the first break. No LAMMPS;
seconds per row. Prints a table and writes OUTDIR/static_table4.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hmadem.calibrate import load_calibrations
from hmadem.correction import corrected_modulus
from hmadem.materials import load_library
from hmadem.paper import TABLE4
from hmadem.protocols.quasi_elastic import write_frequency_coefficients
from hmadem.protocols.static import static_plate_test
from hmadem.reproduce import (PAPER_FREQUENCIES_HZ, PAPER_MIXTURES, ReproduceOptions,
                              default_matrix_moduli, e_am_source, section_model,
                              synthetic_section)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    ap.add_argument("outdir", nargs="?", default="static_table4")
    ap.add_argument("--calibrations", default="bundled")
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    lib = load_library()
    cals = load_calibrations(args.calibrations)
    opts = ReproduceOptions()
    moduli = default_matrix_moduli(lib, PAPER_MIXTURES, PAPER_FREQUENCIES_HZ)
    rows = []
    cases = [(m, opts.fraction) for m in PAPER_MIXTURES] + [("ac5_neat", v) for v in opts.fraction_sweep]
    for mix_name, frac in cases:
        mix = lib.mixture(mix_name)
        scales = {role: cals[getattr(mix, role).name].scales for role in ("aggregate", "matrix")}
        sec = synthetic_section(opts.width_m, opts.height_m, frac, opts.seed, opts.min_stone_m)
        model = out / f"{mix_name}_v{frac:.2f}"
        folder, _ = section_model(model, sec, mix, scales, opts.radius_m, overwrite=True)
        vi = float(folder.aggregate_fraction)
        for f, (e_am, src) in sorted(moduli[mix_name].items()):
            coeffs = model / f"coeffs_{f:g}Hz.in"
            write_frequency_coefficients(model, coeffs, e_am, mixture=mix)
            st = static_plate_test(model, coeffs=coeffs)
            ec = float(corrected_modulus(st["modulus_pa"], vi)) / 1e6
            measured, paper = TABLE4[(mix_name, int(f))]
            rows.append({"mixture": mix_name, "target_fraction": frac, "v_i": vi, "frequency_hz": f,
                         "e_am_source": e_am_source(src), "e_am_mpa": e_am / 1e6,
                         "static_ei_mpa": st["modulus_pa"] / 1e6, "static_ec_mpa": ec,
                         "measured_mpa": measured, "paper_dem_mpa": paper,
                         "ec_vs_measured_percent": 100 * (ec / measured - 1),
                         "bonds_past_threshold_at_150ue": st["bonds_past_threshold"],
                         "first_break_strain": st["first_break_strain"],
                         "n_disks": int(folder.counts["atoms_total"])})
    print(f"{'mixture':<12}{'V_i':>6}{'f':>4} {'source':<16}{'E_AM':>7}{'E_i*':>7}{'E_c*':>7}{'meas':>7}"
          f"{'diff%':>7}{'past thr (itf/mat/agg)':>24}{'eps_1st':>10}")
    for r in rows:
        b = r["bonds_past_threshold_at_150ue"] or {}
        print(f"{r['mixture']:<12}{r['v_i']:6.3f}{r['frequency_hz']:4g} {r['e_am_source']:<16}"
              f"{r['e_am_mpa']:7.0f}{r['static_ei_mpa']:7.0f}{r['static_ec_mpa']:7.0f}{r['measured_mpa']:7.0f}"
              f"{r['ec_vs_measured_percent']:+7.1f}"
              f"{'%d/%d/%d' % (b.get('interface', 0), b.get('matrix', 0), b.get('aggregate', 0)):>24}"
              f"{r['first_break_strain']:10.3g}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "static_table4.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
