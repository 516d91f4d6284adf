#!/usr/bin/env python
"""E or G: what matching the lattice's E, its G, or a compromise does to Table 4's 1 Hz rows.

    python workflows/e_or_g.py [OUTDIR] [--radius-mm 0.5] [--particles 1459]

A hexagonal lattice's Poisson's ratio is fixed by kn/ks (0.2 with Eq. 12), so it can
match the material's E or its G = E / (2 (1 + nu)), not both. For each choice this
calibrates the stiffness of every phase on the exact static plate test (no DEM: the
quasi-static DEM modulus equals it within 0.2 %, docs/verification.md), builds the
reproduction's 25 x 50 mm sections of the three mixtures, and solves their static
plate test at 1 Hz (Table 2's E*_AM, the measured input): E_i*, E_c* by Eq. 20 with
the paper's c, and the difference from the measured E*. Prints a table and writes
OUTDIR/e_or_g.json. Takes a few seconds per model.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from hmadem.calibrate import CalibrationOptions, calibrate
    from hmadem.correction import corrected_modulus
    from hmadem.materials import load_library
    from hmadem.paper import TABLE4
    from hmadem.protocols.static import static_plate_test
    from hmadem.reproduce import PAPER_MIXTURES, ReproduceOptions, section_model, synthetic_section

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    ap.add_argument("outdir", nargs="?", default="e_or_g")
    ap.add_argument("--radius-mm", type=float, default=0.5)
    ap.add_argument("--particles", type=int, default=1459)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    lib = load_library()
    opts = ReproduceOptions(radius_m=args.radius_mm * 1e-3)
    sec = synthetic_section(opts.width_m, opts.height_m, opts.fraction, opts.seed, opts.min_stone_m)
    rows = []
    for match in ("E", "G", "compromise"):
        co = CalibrationOptions(n_particles=args.particles, radius=opts.radius_m, modulus_method="static",
                                dem_check=False, calibrate_strength=False, match=match)
        cals = {}
        for name in ("limestone", "ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5"):
            cals[name] = calibrate(name, out / "cal", options=co)
        for mix_name in PAPER_MIXTURES:
            mix = lib.mixture(mix_name)
            scales = {role: (cals[getattr(mix, role).name].stiffness_scale, 1.0, 1.0)
                      for role in ("aggregate", "matrix")}
            folder, _ = section_model(out / match / mix_name, sec, mix, scales, opts.radius_m, overwrite=True)
            st = static_plate_test(out / match / mix_name)
            vi = float(folder.aggregate_fraction)
            e_c = float(corrected_modulus(st["modulus_pa"], vi)) / 1e6
            measured = TABLE4[(mix_name, 1)][0]
            m = cals[mix.matrix.name]
            rows.append({"match": match, "mixture": mix_name, "v_i": vi,
                         "matrix_stiffness_scale": m.stiffness_scale,
                         "matrix_lattice_e_mpa": m.modulus_pa / 1e6,
                         "matrix_lattice_nu": m.poisson_ratio,
                         "matrix_lattice_g_mpa": m.modulus_pa / 1e6 / (2 * (1 + m.poisson_ratio)),
                         "matrix_table2_e_mpa": mix.matrix.elastic_modulus / 1e6,
                         "matrix_table2_g_mpa": mix.matrix.elastic_modulus / 1e6 / (2 * (1 + mix.matrix.poisson_ratio)),
                         "static_ei_mpa": st["modulus_pa"] / 1e6, "static_nu": st["poisson_ratio"],
                         "ec_mpa": e_c, "measured_mpa": measured,
                         "ec_vs_measured_percent": 100 * (e_c / measured - 1)})
    print(f"{'match':<11}{'mixture':<12}{'k_m':>7}{'E_lat':>8}{'G_lat':>8}{'G_T2':>8}{'E_i*':>8}{'E_c*':>8}{'meas':>7}{'diff %':>8}")
    for r in rows:
        print(f"{r['match']:<11}{r['mixture']:<12}{r['matrix_stiffness_scale']:7.4f}{r['matrix_lattice_e_mpa']:8.1f}"
              f"{r['matrix_lattice_g_mpa']:8.1f}{r['matrix_table2_g_mpa']:8.1f}{r['static_ei_mpa']:8.0f}"
              f"{r['ec_mpa']:8.0f}{r['measured_mpa']:7.0f}{r['ec_vs_measured_percent']:+8.1f}")
    for match in ("E", "G", "compromise"):
        d = [abs(r["ec_vs_measured_percent"]) for r in rows if r["match"] == match]
        print(f"mean |diff| at 1 Hz, match {match}: {sum(d) / len(d):.1f} %")
    out.mkdir(parents=True, exist_ok=True)
    (out / "e_or_g.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
