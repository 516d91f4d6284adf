"""``hmadem calibrate``: calibration of the micro parameters, per bond model."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate",
        help="adjust a phase's (and, with pfc, an interface's) scales until its virtual tests hit the lab",
        description="bpm (bpm/rotational): build the single-phase specimen of MATERIAL, run "
        "150 microstrain modulus tests and compressions to failure, and scale kn, ks (and "
        "Sn, Ss) until E is within 2 %% and sigma_c within 5 %% of the lab values. pfc "
        "(hmadem's PFC bonds): a MATERIAL or a MIXTURE (its matrix, aggregate and "
        "interface): E by the lattice's closed form and the static solve, checked by one "
        "DEM run; sigma_t by the dogbone (Sn, Ss); sigma_c by Ss; the interface's "
        "strengths by the dogbone with an aggregate block against sigma_b. Runs failing "
        "the quasi-static check are rejected and run slower. Results are cached by the "
        "hash of their inputs; --write FILE writes them in the bundled file's schema.",
    )
    p.add_argument("materials", nargs="+", metavar="NAME",
                   help="material names (bpm, pfc) or mixture names (pfc)")
    p.add_argument("--bond-model", choices=("bpm", "pfc"), default="bpm",
                   help="the bond model the scales are for [bpm]")
    p.add_argument("--cache", default="hmadem-calibration", help="cache folder [hmadem-calibration]")
    p.add_argument("--write", metavar="FILE", help="also write the calibrations to FILE (the "
                   "bundled schema: src/hmadem/data/calibrations[_pfc].json)")
    p.add_argument("--about", metavar="TEXT", help="the written file's 'about' line")
    p.add_argument("--materials-file", action="append", default=[], metavar="TOML")
    p.add_argument("--particles", type=int, default=1459,
                   help="bpm: disks in the specimen: about the models' [1459: 25 x 50 mm at R = 0.5 mm; "
                        "the paper: 5000]")
    p.add_argument("--radius-mm", type=float, default=0.5,
                   help="disk radius, mm: the models' [0.5; the paper's calibration: 0.25]")
    p.add_argument("--max-iterations", type=int, default=None,
                   help="runs per target at most [bpm 5, pfc 4]")
    p.add_argument("--compression-rate", type=float, default=None, metavar="M_S",
                   help="pfc: the plate speed of the compressions, m/s [0.005; slower after a "
                        "failed quasi-static check]")
    p.add_argument("--lattice", choices=("rows", "columns"), default="rows",
                   help="pfc: the hexagonal lattice's orientation, the one the models are built "
                        "with (hmadem build --lattice) [rows]")
    p.add_argument("--low-mode-damping", type=float, default=0.0, metavar="ZETA",
                   help="pfc: the compressions' low-mode damping ratio, for models compressed "
                        "with the same (hmadem run --low-mode-damping) [0: none]")
    p.add_argument("--match", choices=("E", "G", "compromise"), default="E",
                   help="bpm: what the stiffness matches: the lattice's nu is fixed (0.2), so E and "
                        "G = E / (2 (1 + nu)) cannot both be matched [E]")
    p.add_argument("--modulus-method", choices=("static", "dem"), default="static",
                   help="bpm: iterate the stiffness on the static solve, then one DEM check run "
                        "[static], or on DEM runs")
    p.add_argument("--modulus-only", action="store_true", help="bpm: skip the strength calibration")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def _calibrate(args: argparse.Namespace, lib, say) -> dict:
    from ..units import MM

    if args.bond_model == "pfc":
        from ..calibrate_pfc import PfcCalibrationOptions, calibrate_pfc

        kw = {"radius": args.radius_mm * MM, "orientation": args.lattice,
              "low_mode_damping": args.low_mode_damping}
        if args.max_iterations is not None:
            kw["max_iterations"] = args.max_iterations
        if args.compression_rate is not None:
            kw["compression_rate_m_s"] = args.compression_rate
        return calibrate_pfc(args.materials, args.cache, library=lib,
                             options=PfcCalibrationOptions(**kw), say=say)
    from ..calibrate import CalibrationOptions, calibrate
    from ..errors import InputError

    if args.lattice != "rows" or args.low_mode_damping:
        raise InputError("calibrate: --lattice and --low-mode-damping are for --bond-model pfc "
                         "(the bpm calibrations are made undamped on the rows lattice)")
    opts = CalibrationOptions(n_particles=args.particles, radius=args.radius_mm * MM,
                              max_iterations=5 if args.max_iterations is None else args.max_iterations,
                              calibrate_strength=not args.modulus_only, match=args.match,
                              modulus_method=args.modulus_method)
    return {name: calibrate(name, args.cache, library=lib, options=opts, log=say, progress=False)
            for name in args.materials}


def _print(name: str, c) -> None:
    if c.modulus_pa is not None:
        print(f"{name}: stiffness x {c.stiffness_scale:.4g} -> E = {c.modulus_pa / 1e6:.5g} MPa "
              f"(target {c.target_modulus_pa / 1e6:.5g}, {100 * c.modulus_error:+.2f} %)")
    if c.tensile_strength_pa is not None:
        print(f"{name}: strength x {c.strength_scale:.4g} -> sigma_t = "
              f"{c.tensile_strength_pa / 1e3:.4g} kPa (target {c.target_tensile_strength_pa / 1e3:.4g})")
    if c.strength_pa is not None:
        what = "interface strength" if c.kind == "interface" else "shear strength"
        f = c.strength_scale if c.kind == "interface" else c.shear_strength_scale
        print(f"{name}: {what} x {f:.4g} -> {'sigma_b' if c.kind == 'interface' else 'sigma_c'} = "
              f"{c.strength_pa / 1e6:.4g} MPa (target {c.target_strength_pa / 1e6:.4g}, "
              f"{100 * c.strength_error:+.1f} %, "
              f"{'converged' if c.strength_converged else 'NOT converged'})")
    for n in c.notes:
        print(f"  note: {n}")


def run(args: argparse.Namespace) -> int:
    import shlex
    import sys
    import time

    from ..calibration import write_calibration_file
    from ..materials import load_library
    from ._common import emit_json

    lib = load_library(*args.materials_file)
    say = (lambda s: None) if args.json else print
    cals = _calibrate(args, lib, say)
    if args.write:
        write_calibration_file(
            args.write, cals, date=time.strftime("%Y-%m-%d", time.gmtime()),
            command="hmadem " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
            about=args.about or f"{args.bond_model} calibrations made by hmadem calibrate at "
                                f"R = {args.radius_mm:g} mm")
    if args.json:
        emit_json({n: c.to_dict() for n, c in cals.items()})
    else:
        for name, c in cals.items():
            _print(name, c)
    return 0 if all(c.modulus_converged is not False for c in cals.values()) else 1
