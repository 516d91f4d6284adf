#!/usr/bin/env python
"""Does a calibration transfer to the models? One run each, on a single-phase specimen of
the mixture model's size and radius.

    python workflows/calibration_transfer.py OUTDIR [--material ac5_neat]
        [--calibrations bundled] [--width-mm 25 --height-mm 50 --radius-mm 0.5]
        [--strength-rate-m-s 0.02]

Builds a single-phase lattice of the material (the reproduction's 25 x 50 mm window at
R = 0.5 mm), applies the calibration's scales, and measures E (the 150-microstrain
modulus test, bonds that cannot break, against the static solution) and sigma_c (a
compression to failure at --strength-rate-m-s, judged by the instantaneous quasi-static
check), against Table 2's E and sigma_c. Writes OUTDIR/transfer.json.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from hmadem import protocols
    from hmadem.assembly.build import single_phase
    from hmadem.lmp.folder import write_model
    from hmadem.calibrate import load_calibrations, single_phase_mixture
    from hmadem.materials import load_library
    from hmadem.micro import MicroOptions, mixture_micro, scaled
    from hmadem.protocols.quasi_elastic import UNBREAKABLE_SCALE

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    ap.add_argument("outdir")
    ap.add_argument("--material", default="ac5_neat")
    ap.add_argument("--calibrations", default="bundled")
    ap.add_argument("--width-mm", type=float, default=25.0)
    ap.add_argument("--height-mm", type=float, default=50.0)
    ap.add_argument("--radius-mm", type=float, default=0.5)
    ap.add_argument("--strength-rate-m-s", type=float, default=0.02)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    mat = load_library().material(args.material)
    cal = load_calibrations(args.calibrations)[args.material]
    k, s, ss = cal.scales
    r = args.radius_mm * 1e-3
    mix = single_phase_mixture(mat)
    micro0 = mixture_micro(mix, MicroOptions(radius=r))
    asm = single_phase(mat.kind, args.width_mm * 1e-3, args.height_mm * 1e-3, r,
                       density={"aggregate": mat.density, "matrix": mat.density})
    res = {"material": mat.name, "calibration": {"scales": list(cal.scales),
           "radius_m": (cal.options or {}).get("radius_m"), "n_particles": (cal.options or {}).get("n_particles")},
           "specimen": {"width_m": args.width_mm * 1e-3, "height_m": args.height_mm * 1e-3, "radius_m": r}}
    m_dir = out / "model-modulus"
    write_model(m_dir, asm, scaled(micro0, stiffness=k, matrix=(1.0, s * UNBREAKABLE_SCALE, ss),
                                   aggregate=(1.0, s * UNBREAKABLE_SCALE, ss)),
                {"calibration_transfer": True}, mixture=mix, overwrite=True, figure=False)
    e = protocols.modulus(m_dir, out / "run-modulus", overwrite=True, progress=False)
    res["n_disks"] = int(e.n_particles or 0)
    res["modulus"] = {"target_pa": mat.elastic_modulus, "dem_pa": e.modulus_pa,
                      "error_percent": 100 * (e.modulus_pa / mat.elastic_modulus - 1),
                      "static_pa": e.static_modulus_pa, "dem_vs_static_percent": e.static_difference_percent,
                      "calibration_specimen_pa": cal.modulus_pa, "poisson_ratio": e.poisson_ratio,
                      "elastic": e.elastic, "quasi_static": e.quasi_static,
                      "imbalance_instant_max": e.imbalance_instant_max}
    print(f"{mat.name}: E = {e.modulus_pa / 1e6:.5g} MPa ({res['modulus']['error_percent']:+.2f} % of Table 2; "
          f"DEM vs static {e.static_difference_percent:+.2f} %; calibration specimen {cal.modulus_pa / 1e6:.5g} MPa)",
          flush=True)
    s_dir = out / "model-strength"
    write_model(s_dir, asm, scaled(micro0, stiffness=k, matrix=(1.0, s, ss), aggregate=(1.0, s, ss)),
                {"calibration_transfer": True}, mixture=mix, overwrite=True, figure=False)
    u = protocols.uniaxial(s_dir, out / "run-strength", overwrite=True, progress=False,
                           rate_m_s=args.strength_rate_m_s)
    res["strength"] = {"target_pa": mat.compressive_strength, "dem_pa": u.peak_stress_pa,
                       "error_percent": 100 * (u.peak_stress_pa / mat.compressive_strength - 1),
                       "calibration_specimen_pa": cal.strength_pa, "quasi_static": u.quasi_static,
                       "imbalance_instant_max": u.imbalance_instant_max,
                       "imbalance_at_peak": u.imbalance_at_peak, "rate_m_s": u.rate_m_s}
    print(f"{mat.name}: sigma_c = {u.peak_stress_pa / 1e6:.4g} MPa ({res['strength']['error_percent']:+.1f} % of "
          f"Table 2; calibration specimen {(cal.strength_pa or float('nan')) / 1e6:.4g} MPa); quasi-static "
          f"{u.quasi_static} (max instantaneous imbalance {100 * (u.imbalance_instant_max or float('nan')):.2f} %)")
    out.mkdir(parents=True, exist_ok=True)
    (out / "transfer.json").write_text(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
