"""Calibrate the bundled materials and write hmadem's bundled calibrations.

    python workflows/calibrate_presets.py [--cache DIR] [--particles 5000] [--write]

For each phase of the bundled library (limestone and the three AC5 matrices) this runs
hmadem.calibrate at the paper's calibration specimen (5,000 disks of R = 0.25 mm,
aspect 2): the stiffness scale that makes the 150 microstrain load-unload test give
Table 2's E, then the bonds' shear-strength scale that makes the compression to failure
give its sigma_c. Limestone is 128 times stiffer than the matrices; its modulus test
runs at 10x the plates' default speed (its wave speed is 11x higher, so it stays as
quasi-static, which the run checks), and its strength is not calibrated: in the HMA
tests the aggregate never breaks (0 aggregate bonds broken in every reproduction run),
and a 5,000-disk compression of it to 55 MPa costs more than all the rest. Results are cached in --cache; --write copies them, without the
run folders' paths, into src/hmadem/data/calibrations.json (what `hmadem demo` applies
by default). Prints one line per iteration and a summary table.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

MATERIALS = ("ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5", "limestone")
#: plate speeds (m/s) of the modulus and strength tests per material (None: defaults)
RATES = {"limestone": (0.05, 0.2)}
#: phases whose strength is calibrated
STRENGTH = ("ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5")


def options_for(name: str, particles: int, radius_m: float = 0.25e-3, max_iterations: int = 6,
                modulus_method: str = "static", match: str = "E"):
    from hmadem.calibrate import CalibrationOptions

    rates = RATES.get(name)
    return CalibrationOptions(
        n_particles=particles, radius=radius_m, max_iterations=max_iterations,
        modulus_method=modulus_method, match=match,
        calibrate_strength=name in STRENGTH,
        modulus_settings={"rate_m_s": rates[0]} if rates else {},
        strength_settings={"rate_m_s": rates[1]} if rates else {})


def main(argv: list[str] | None = None) -> int:
    from hmadem import __version__
    from hmadem.calibrate import calibrate

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    ap.add_argument("--cache", default="hmadem-calibration", help="calibration cache folder")
    ap.add_argument("--particles", type=int, default=1459,
                    help="disks of the calibration specimen (default 1459: the reproduction's "
                         "25 x 50 mm models at R = 0.5 mm; the paper's: 5000 at 0.25 mm)")
    ap.add_argument("--radius-mm", type=float, default=0.5,
                    help="disk radius, mm (default 0.5: the reproduction's models)")
    ap.add_argument("--max-iterations", type=int, default=6)
    ap.add_argument("--modulus-method", choices=("static", "dem"), default="static",
                    help="iterate the stiffness on the static solve (then one DEM check run) "
                         "or on DEM runs")
    ap.add_argument("--match", choices=("E", "G", "compromise"), default="E",
                    help="what the stiffness matches (hmadem.calibrate.CalibrationOptions)")
    ap.add_argument("--materials", nargs="+", default=list(MATERIALS))
    ap.add_argument("--write", action="store_true",
                    help="write src/hmadem/data/calibrations.json from the results")
    args = ap.parse_args(argv)

    cals, times = {}, {}
    for name in args.materials:
        t0 = time.perf_counter()
        cals[name] = calibrate(name, args.cache, options=options_for(name, args.particles, args.radius_mm * 1e-3,
                                                   args.max_iterations, args.modulus_method,
                                                   args.match),
                               log=lambda line: print(line, flush=True), progress=False)
        times[name] = time.perf_counter() - t0
    print(f"\n{'material':<12} {'k scale':>8} {'S scale':>8} {'Ss scale':>8} {'E err %':>8} "
          f"{'sc err %':>8}  strength converged   s")
    for name, c in cals.items():
        se = "-" if c.strength_error is None else f"{100 * c.strength_error:+.1f}"
        print(f"{name:<12} {c.stiffness_scale:8.4f} {c.strength_scale:8.4f} "
              f"{c.shear_strength_scale:8.4f} "
              f"{100 * c.modulus_error:+8.2f} {se:>8}  {str(c.strength_converged):<19} "
              f"{times[name]:.0f}")
    if args.write:
        from hmadem.io import write_json

        out = Path(__file__).resolve().parents[1] / "src" / "hmadem" / "data" / "calibrations.json"
        data = {}
        for name, c in cals.items():
            d = c.to_dict()
            d["iterations"] = [{k: ([{a: b for a, b in r.items() if a != "run_dir"} for r in v]
                                    if k == "rejected_runs" else v)
                                for k, v in it.items() if k != "run_dir"}
                               for it in d["iterations"]]
            data[name] = d
        write_json(out, {
            "about": "hmadem's bundled single-phase calibrations (workflows/calibrate_presets.py)",
            "hmadem_version": __version__,
            "date": datetime.date.today().isoformat(),
            "command": "python workflows/calibrate_presets.py --write "
                       f"--particles {args.particles} --radius-mm {args.radius_mm:g} "
                       f"--max-iterations {args.max_iterations} --modulus-method "
                       f"{args.modulus_method} --match {args.match}",
            "calibrations": data,
        })
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
