"""``hmadem reproduce``: the paper's Tables 3-5 and Figs. 7-12, end to end.

:func:`add_arguments` and :func:`options_from_args` are shared with
workflows/reproduce_paper.py, so the script and the command take the same options.
"""

from __future__ import annotations

import argparse

from ..errors import InputError
from ..units import MM
from ._common import emit_json

# hmadem.reproduce (the whole pipeline: ~0.6 s to import) is imported when the command
# runs, not when the CLI starts

__all__ = ["DESCRIPTION", "add_arguments", "options_from_args", "print_summary", "register", "run"]

DESCRIPTION = (
    "For each mixture (default: the paper's three): a section (seeded synthetic, or --scan), "
    "calibrated phases (cached), quasi-elastic modulus tests at 25, 5 and 1 Hz, a compression "
    "to failure, the Eqs. 19-22 corrections; Table 5's columns with the paper's protocol "
    "(its preset compressed at 0.05 m/s and quasi-statically, a virtual IDT of a 150 mm disk); "
    "then Tables 3-5 side by side with the paper's, "
    "Figs. 6-12 and one HTML report in OUTDIR. Lengths on the command line are in mm, "
    "moduli in MPa; the files are SI with units in their names."
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="reproduce the paper's Tables 3-5 and Figs. 7-12 "
                       "(about 25 minutes on 2 cores, plus ~10 for Table 5's preset compressions and "
                       "~45 for its 150 mm virtual IDT, --no-idt-tests; --quick: about a minute)",
                       description=DESCRIPTION)
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of the reproduction (all default to None = ReproduceOptions' own)."""
    p.add_argument("outdir", metavar="OUTDIR", help="output folder")
    p.add_argument("--quick", action="store_true",
                   help="tiny smoke route: one mixture, 25 Hz only, a 6 x 12 mm window, "
                   "stiffness-only calibrations of 150 disks, no fraction sweep")
    p.add_argument("--mixtures", nargs="+", metavar="MIXTURE",
                   help="mixtures of the library [ac5_neat ac5_cnf1_5 ac5_cnf6_5]")
    p.add_argument("--frequencies-hz", nargs="+", type=float, metavar="F",
                   help="quasi-elastic frequencies, Hz [25 5 1]")
    p.add_argument("--matrix-moduli", metavar="FILE",
                   help="TOML/JSON file of E*_AM per mixture and frequency "
                   "([matrix_modulus_mpa.MIXTURE] \"25\" = 1144 ...); overrides the defaults "
                   "(1 Hz: Table 2; 5, 25 Hz: back-calculated from Eq. 18 and Table 4)")
    p.add_argument("--matrix-modulus", action="append", default=None, metavar="MIXTURE:F=MPA",
                   help="one E*_AM in MPa, e.g. ac5_neat:10=800 (repeatable; over --matrix-moduli)")
    p.add_argument("--materials", action="append", default=None, metavar="TOML",
                   help="add materials and mixtures from a TOML file (repeatable)")
    p.add_argument("--radius-mm", type=float, help="disk radius, mm [0.5; the paper's 0.127]")
    p.add_argument("--width-mm", type=float, help="synthetic section width, mm [25]")
    p.add_argument("--height-mm", type=float, help="synthetic section height, mm [50]")
    p.add_argument("--fraction", type=float, help="target aggregate fraction of the synthetic section [0.5]")
    p.add_argument("--seed", type=int, help="seed of the synthetic section [1]")
    p.add_argument("--scan", action="append", default=None, metavar="MIXTURE=PATH",
                   help="use a section image for MIXTURE instead of the synthetic section (repeatable)")
    p.add_argument("--scan-mm-per-px", type=float, help="scale of the scans, mm per pixel")
    p.add_argument("--scan-dpi", type=float, help="scale of the scans, dots per inch")
    p.add_argument("--scan-window-mm", type=float, nargs=4, metavar=("X", "Y", "W", "H"),
                   help="window of the scans to model, mm from the top-left corner [whole image]")
    p.add_argument("--scan-polarity", choices=("lighter", "darker", "auto"),
                   help="aggregate lighter or darker than the matrix [lighter]")
    p.add_argument("--scan-specimen-mask", choices=("auto", "circle", "hull", "none"),
                   help="how the specimen is found in the scans [auto]")
    p.add_argument("--scan-min-aggregate-mm", type=float,
                   help="smallest aggregate kept in the scans, equivalent diameter mm [2.0]")
    p.add_argument("--calibration-dir", metavar="DIR",
                   help="cache of the single-phase calibrations run here [OUTDIR/calibration]")
    p.add_argument("--calibrations", metavar="SOURCE",
                   help="finished calibrations to apply: 'bundled' (hmadem's own, at the "
                   "models' R = 0.5 mm and 1,459 disks; the default), a folder of hmadem calibrate "
                   "--cache DIR, or 'run' to run them here (--calibration-particles ...)")
    p.add_argument("--no-calibration", action="store_true", help="Eqs. 9-17 as they are")
    p.add_argument("--calibration-particles", type=int, help="disks of a calibration specimen [1459: the default section at R = 0.5 mm]")
    p.add_argument("--calibration-iterations", type=int, help="runs per calibration target at most [3]")
    p.add_argument("--calibrate-strength-of", nargs="*", choices=("matrix", "aggregate"),
                   help="phases whose strength is calibrated [matrix]; none: give the flag alone")
    p.add_argument("--no-strength-tests", action="store_true",
                   help="skip the tests to failure (Table 5: all of its DEM columns)")
    p.add_argument("--no-preset-tests", action="store_true",
                   help="skip Table 5's compressions with the paper's preset (its S_c at 0.05 m/s "
                   "and quasi-statically)")
    p.add_argument("--quasi-static-rate", type=float, metavar="M_S",
                   help="plate speed of Table 5's quasi-static preset compressions, m/s [0.005]")
    p.add_argument("--no-idt-tests", action="store_true",
                   help="skip Table 5's virtual IDT (a 150 mm disk: ~15 minutes per mixture at R = 0.5 mm)")
    p.add_argument("--idt-diameter-mm", type=float,
                   help="diameter of Table 5's virtual IDT disk, mm [150, the lab's]")
    p.add_argument("--fraction-sweep", nargs="*", type=float, metavar="V",
                   help="extra synthetic sections at these aggregate fractions for Fig. 9 "
                   "[0.4 0.6]; none: give the flag alone")
    p.add_argument("--sweep-mixture", help="mixture of the fraction sweep [ac5_neat]")
    p.add_argument("--sweep-frequencies-hz", nargs="+", type=float, metavar="F",
                   help="frequencies of the fraction sweep, Hz [25 1]")
    p.add_argument("--dump-every", type=int, help="dump interval of the compressions, steps [6000]")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier reproduction in OUTDIR")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--json", action="store_true", help="print reproduce.json's content")


def _pairs(values, what: str, sep: str) -> list[tuple[str, str]]:
    out = []
    for v in values or []:
        key, s, rest = v.partition(sep)
        if not s or not key or not rest:
            raise InputError(f"{what} must look like {'MIXTURE=PATH' if sep == '=' else 'MIXTURE:F=MPA'}, got {v!r}")
        out.append((key, rest))
    return out


def options_from_args(args: argparse.Namespace):
    """ReproduceOptions from the parsed arguments (``--quick`` starts from the quick route)."""
    from ..reproduce import ReproduceOptions

    ch: dict = {}
    if args.mixtures is not None:
        ch["mixtures"] = tuple(args.mixtures)
    if args.frequencies_hz is not None:
        ch["frequencies_hz"] = tuple(args.frequencies_hz)
    if args.matrix_moduli is not None:
        ch["matrix_moduli_file"] = args.matrix_moduli
    if args.matrix_modulus:
        mm: dict = {}
        for mix, rest in _pairs(args.matrix_modulus, "--matrix-modulus", ":"):
            f, s, v = rest.partition("=")
            try:
                mm.setdefault(mix, {})[float(f)] = float(v) * 1e6
            except ValueError:
                raise InputError(f"--matrix-modulus must look like MIXTURE:F=MPA (numbers), "
                                 f"got {mix}:{rest!r}") from None
            if not s:
                raise InputError(f"--matrix-modulus must look like MIXTURE:F=MPA, got {mix}:{rest!r}")
        ch["matrix_moduli_pa"] = mm
    if args.materials:
        ch["materials_files"] = tuple(args.materials)
    for arg, key in (("radius_mm", "radius_m"), ("width_mm", "width_m"), ("height_mm", "height_m")):
        if getattr(args, arg) is not None:
            ch[key] = getattr(args, arg) * MM
    for arg in ("fraction", "seed", "scan_dpi", "scan_polarity", "scan_specimen_mask",
                "calibration_dir", "dump_every"):
        if getattr(args, arg) is not None:
            ch[arg] = getattr(args, arg)
    if args.scan:
        ch["scans"] = dict(_pairs(args.scan, "--scan", "="))
    if args.scan_mm_per_px is not None:
        ch["scan_m_per_px"] = args.scan_mm_per_px * MM
    if args.scan_min_aggregate_mm is not None:
        ch["scan_min_aggregate_m"] = args.scan_min_aggregate_mm * MM
    if args.scan_window_mm is not None:
        ch["scan_window_m"] = tuple(v * MM for v in args.scan_window_mm)
    if args.calibrations is not None:
        ch["calibration_source"] = None if args.calibrations == "run" else args.calibrations
    elif any(v is not None for v in (args.calibration_dir, args.calibration_particles,
                                     args.calibration_iterations, args.calibrate_strength_of)):
        ch["calibration_source"] = None  # options of calibrations run here: run them
    if args.no_calibration:
        ch["calibrate"] = False
    if args.calibration_particles is not None:
        ch["calibration_particles"] = args.calibration_particles
    if args.calibration_iterations is not None:
        ch["calibration_max_iterations"] = args.calibration_iterations
    if args.calibrate_strength_of is not None:
        ch["calibrate_strength_kinds"] = tuple(args.calibrate_strength_of)
    if args.no_strength_tests:
        ch["strength_tests"] = False
    if args.no_preset_tests:
        ch["preset_tests"] = False
    if args.no_idt_tests:
        ch["idt_tests"] = False
    if args.quasi_static_rate is not None:
        ch["quasi_static_rate_m_s"] = args.quasi_static_rate
    if args.idt_diameter_mm is not None:
        ch["idt_diameter_m"] = args.idt_diameter_mm * MM
    if args.fraction_sweep is not None:
        ch["fraction_sweep"] = tuple(args.fraction_sweep)
    if args.sweep_mixture is not None:
        ch["fraction_sweep_mixture"] = args.sweep_mixture
    if args.sweep_frequencies_hz is not None:
        ch["fraction_sweep_frequencies_hz"] = tuple(args.sweep_frequencies_hz)
    if args.no_progress:
        ch["progress"] = False
    return ReproduceOptions.quick(**ch) if args.quick else ReproduceOptions(**ch)


def print_summary(r: dict) -> None:
    """The tables and targets of a finished reproduction, as text."""
    print()
    def f(v):
        return "       -" if v is None else f"{v:8.0f}"

    def p(v):
        return "      -" if v is None else f"{v:+6.1f}%"

    print("Table 4: E* (MPa)      f    measured  paper DEM  ours E_i  ours E_c  ours-meas  paper-meas")
    for t in r["table4"]:
        print(f"  {t['mixture']:<14} {t['frequency_hz']:5g}  {f(t['measured_e_mpa'])}  "
              f"{f(t['paper_dem_ec_mpa'])}   {f(t['ours_ei_mpa'])}  {f(t['ours_ec_mpa'])}  "
              f"{p(t['ours_vs_measured_percent'])}   {p(t['paper_vs_measured_percent'])}")
    if r["table5"]:
        print("Table 5: strength (kPa)      measured  paper DEM  ours S_i  ours S_c  ours-meas  paper-meas")
        for t in r["table5"]:
            print(f"  {t['mixture']:<14}          {f(t['measured_ics_kpa'])}  {f(t['paper_dem_sc_kpa'])}"
                  f"   {f(t['ours_si_kpa'])}  {f(t['ours_sc_kpa'])}  {p(t['ours_vs_measured_percent'])}"
                  f"   {p(t['paper_vs_measured_percent'])}")
    _print_four_columns(r)
    print("Targets:")
    for t in r["targets"].values():
        met = {True: "MET", False: "NOT MET", None: "not measured"}[t["met"]]
        print(f"  {met:<13} {t['target']}")
    print(f"report: {r['report']}   ({r['wall_time_s']:.0f} s)")


_FOUR = (("measured_ics_kpa", None, "lab ICS"), ("preset_sc_kpa", "preset_vs_measured_percent", "preset S_c"),
         ("qs_sc_kpa", "qs_vs_measured_percent", "quasi-static S_c"),
         ("idt_ics_kpa", "idt_vs_measured_percent", "IDT ICS"))


def _print_four_columns(r: dict) -> None:
    """Table 5's four columns, their rankings and what each measures."""
    if not any(t.get(k) is not None for t in r["table5"] for k, _, _ in _FOUR[1:]):
        return
    print("Table 5, four columns (kPa, % vs lab ICS)")
    print("  " + " " * 14 + "".join(f"{name:>22}" for _, _, name in _FOUR))
    for t in r["table5"]:
        cells = ("-" if t.get(k) is None else f"{t[k]:.0f}" + ("" if pct is None or t.get(pct) is None
                                                             else f" ({t[pct]:+.1f}%)")
                 for k, pct, _ in _FOUR)
        print(f"  {t['mixture']:<14}" + "".join(f"{c:>22}" for c in cells))
    rank = r.get("table5_ranking") or {}
    print(f"  ranking, lab: {' > '.join(rank.get('lab_order', []))}")
    for key, _, name in _FOUR[1:]:
        col = (rank.get("columns") or {}).get(key)
        if col and col["order"]:
            ok = {True: "as the lab", False: "NOT as the lab",
                  None: "fewer than two mixtures to rank"}[col["matches_lab"]]
            print(f"  ranking, {name}: {' > '.join(col['order'])} ({ok})")
    print("  what each column measures:")
    for key, _, _ in _FOUR:
        print(f"    - {(r.get('table5_columns') or {}).get(key, '')}")


def run(args: argparse.Namespace) -> int:
    from ..reproduce import run_reproduction

    opts = options_from_args(args)
    say = (lambda s: None) if args.json else (lambda s: print(s, flush=True))
    r = run_reproduction(args.outdir, opts, overwrite=args.overwrite, say=say)
    if args.json:
        emit_json(r)
    else:
        print_summary(r)
    return 0
