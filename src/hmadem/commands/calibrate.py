"""``hmadem calibrate``: single-phase calibration of the micro parameters."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate",
        help="adjust a phase's stiffness and strength scales until its virtual tests hit E and sigma_c",
        description="Build the paper's single-phase specimen (5,000 disks of R = 0.25 mm) of "
        "MATERIAL, run 150 microstrain modulus tests and compressions to failure, and "
        "scale kn, ks (and Sn, Ss) until E is within 2 %% and sigma_c within 5 %% of the "
        "lab values. Results are cached by the hash of their inputs.",
    )
    p.add_argument("materials", nargs="+", metavar="MATERIAL")
    p.add_argument("--cache", default="hmadem-calibration", help="cache folder [hmadem-calibration]")
    p.add_argument("--materials-file", action="append", default=[], metavar="TOML")
    p.add_argument("--particles", type=int, default=1459,
                   help="disks in the specimen: about the models' [1459: 25 x 50 mm at R = 0.5 mm; "
                        "the paper: 5000]")
    p.add_argument("--radius-mm", type=float, default=0.5,
                   help="disk radius, mm: the models' [0.5; the paper's calibration: 0.25]")
    p.add_argument("--max-iterations", type=int, default=5)
    p.add_argument("--match", choices=("E", "G", "compromise"), default="E",
                   help="what the stiffness matches: the lattice's nu is fixed (0.2), so E and "
                        "G = E / (2 (1 + nu)) cannot both be matched [E]")
    p.add_argument("--modulus-method", choices=("static", "dem"), default="static",
                   help="iterate the stiffness on the static solve, then one DEM check run "
                        "[static], or on DEM runs")
    p.add_argument("--modulus-only", action="store_true", help="skip the strength calibration")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..calibrate import CalibrationOptions, calibrate
    from ..materials import load_library
    from ..units import MM
    from ._common import emit_json

    lib = load_library(*args.materials_file)
    opts = CalibrationOptions(n_particles=args.particles, radius=args.radius_mm * MM,
                              max_iterations=args.max_iterations,
                              calibrate_strength=not args.modulus_only, match=args.match,
                              modulus_method=args.modulus_method)
    say = (lambda s: None) if args.json else print
    out = {}
    for name in args.materials:
        c = calibrate(name, args.cache, library=lib, options=opts, log=say, progress=False)
        out[name] = c.to_dict()
        if not args.json:
            print(f"{name}: stiffness x {c.stiffness_scale:.4g} -> E = {c.modulus_pa / 1e6:.5g} MPa "
                  f"(target {c.target_modulus_pa / 1e6:.5g}, {100 * c.modulus_error:+.2f} %)")
            if c.strength_pa is not None:
                print(f"{name}: shear strength x {c.shear_strength_scale:.4g} -> sigma_c = "
                      f"{c.strength_pa / 1e6:.4g} MPa (target {c.target_strength_pa / 1e6:.4g}, "
                      f"{100 * c.strength_error:+.1f} %, "
                      f"{'converged' if c.strength_converged else 'NOT converged'})")
            for n in c.notes:
                print(f"  note: {n}")
    if args.json:
        emit_json(out)
    return 0 if all(v["modulus_converged"] for v in out.values()) else 1
