"""``hmadem lab``: reduce laboratory records and summary values (Eqs. 1-6).

::

    hmadem lab idt-modulus RECORD.csv --thickness-mm 32 [--frequency-hz 1]
    hmadem lab idt-modulus --load-kn 0.75 --dv-mm 0.0088 --dh-mm 0.00455 --thickness-mm 32
    hmadem lab strength RECORD.csv --kind its --diameter-mm 150 --thickness-mm 32
    hmadem lab its --load-kn 10 --diameter-mm 150 --thickness-mm 32
    hmadem lab tensile --load-kn 0.29 --area-mm2 645

Options say their unit; ``--json`` prints SI values with unit-carrying keys.
"""

from __future__ import annotations

import argparse
from typing import Any

from .. import lab
from ..errors import InputError
from ..lab import KIM_150MM, idt_coefficients
from ..lab.checks import plausibility_warnings
from ..units import KPA, MM, MPA, UM
from ._common import emit_json

_STRENGTH_HELP = {
    "its": "indirect tensile strength 2P/(pi D t), Eq. 2",
    "ics": "indirect compressive strength 6P/(pi D t), Eq. 3",
    "tensile": "direct tensile strength P/A, Eq. 4",
    "bond": "AM-aggregate bond strength P/A, Eq. 4",
    "compressive": "uniaxial compressive strength P/A, Eq. 5",
    "shear": "direct shear strength P/A, Eq. 6",
}


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "lab",
        help="reduce lab records: IDT E* (Eq. 1), strengths (Eqs. 2-6)",
        description="Reduce laboratory records and summary values with the paper's Eqs. 1-6. "
        "CSV columns declare their unit: time_s, load_n|load_kn, dv_mm|dv_um|dv_m, dh_mm|...",
    )
    p.set_defaults(func=lambda args: _help(p))
    sub = p.add_subparsers(dest="lab_command", metavar="TEST")

    idt = sub.add_parser(
        "idt-modulus",
        help="dynamic modulus E* from a cyclic IDT record or amplitudes (Eq. 1)",
        description="E* of HMA from an indirect-tension cyclic test (Eq. 1, Kim et al.). "
        "Give a RECORD.csv (time, load, dv, dh columns) or the amplitudes "
        "--load-kn/--load-n, --dv-mm, --dh-mm (positive magnitudes).",
    )
    idt.add_argument("record", nargs="?", metavar="RECORD.csv", help="cyclic IDT record")
    add = idt.add_argument
    add("--thickness-mm", type=float, required=True, help="specimen thickness d, mm")
    add("--strip-width-mm", type=float, default=19.0, help="loading strip width a, mm (default 19)")
    add("--diameter-mm", type=float, default=150.0, help="specimen diameter, mm (default 150)")
    add("--gauge-mm", type=float, default=50.8, help="LVDT gauge length, mm (default 50.8)")
    add("--frequency-hz", type=float, default=None,
        help="loading frequency, Hz (default: estimated from the load)")
    add("--cycles", type=int, default=5, help="steady-state cycles analysed (default 5)")
    idt.add_argument("--method", choices=("fit", "peak"), default="fit",
                     help="amplitude by sinusoid fit or mean peak-to-peak (default fit)")
    load = idt.add_mutually_exclusive_group()
    load.add_argument("--load-kn", type=float, help="load amplitude, kN (summary mode)")
    load.add_argument("--load-n", type=float, help="load amplitude, N (summary mode)")
    add("--dv-mm", type=float, help="vertical deformation amplitude, mm (summary mode)")
    add("--dh-mm", type=float, help="horizontal deformation amplitude, mm (summary mode)")
    idt.add_argument("--json", action="store_true", help="print SI results as JSON")
    idt.set_defaults(func=_cmd_idt)

    st = sub.add_parser(
        "strength",
        help="strength from a failure record or load (Eqs. 2-6)",
        description="Strength from the peak |load| of RECORD.csv, or from --load-kn/--load-n.",
    )
    st.add_argument("--kind", required=True, choices=tuple(_STRENGTH_HELP),
                    help="; ".join(f"{k}: {v}" for k, v in _STRENGTH_HELP.items()))
    _strength_args(st)
    for kind, text in _STRENGTH_HELP.items():
        sp = sub.add_parser(kind, help=text, description=f"{text}; same options as 'lab strength'.")
        _strength_args(sp)
        sp.set_defaults(kind=kind)


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _strength_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("record", nargs="?", metavar="RECORD.csv", help="ramp-to-failure record")
    load = p.add_mutually_exclusive_group()
    load.add_argument("--load-kn", type=float, help="failure load, kN (summary mode)")
    load.add_argument("--load-n", type=float, help="failure load, N (summary mode)")
    p.add_argument("--diameter-mm", type=float,
                   help="specimen diameter D, mm (its/ics; else a circular section)")
    p.add_argument("--thickness-mm", type=float, help="specimen thickness t, mm (its/ics)")
    p.add_argument("--area-mm2", type=float,
                   help="loaded cross-section A, mm^2 (tensile/bond/compressive/shear)")
    p.add_argument("--json", action="store_true", help="print SI results as JSON")
    p.set_defaults(func=_cmd_strength)


def _load_n(args: argparse.Namespace) -> float | None:
    if args.load_kn is not None:
        return args.load_kn * 1e3
    return args.load_n


def _opts(names: Any) -> str:
    return ", ".join("--" + n.replace("_", "-") for n in names)


def _mode(args: argparse.Namespace, summary: dict[str, Any], what: str) -> bool:
    """True for summary mode; InputError if both or neither mode is given."""
    given = [k for k, v in summary.items() if v is not None]
    if args.record is not None and given:
        raise InputError(
            f"lab {what}: give RECORD.csv or summary values, not both (got RECORD and "
            f"{_opts(given)})"
        )
    if args.record is None and not given:
        raise InputError(f"lab {what}: give RECORD.csv or the summary values ({_opts(summary)})")
    return args.record is None


def _coefficients(args: argparse.Namespace):

    geom = (args.strip_width_mm * MM, args.diameter_mm * MM, args.gauge_mm * MM)
    preset = (KIM_150MM.strip_width_m, KIM_150MM.diameter_m, KIM_150MM.gauge_m)
    if all(abs(a - b) <= 1e-9 * b for a, b in zip(geom, preset)):
        return KIM_150MM
    return idt_coefficients(*geom)


def _cmd_idt(args: argparse.Namespace) -> int:

    p_n = _load_n(args)
    summary = {"load_kn": p_n, "dv_mm": args.dv_mm, "dh_mm": args.dh_mm}
    coeffs = _coefficients(args)
    thickness = args.thickness_mm * MM
    if _mode(args, summary, "idt-modulus"):
        missing = [k for k, v in summary.items() if v is None]
        if missing:
            raise InputError(
                "lab idt-modulus: summary mode needs --load-kn (or --load-n), --dv-mm and "
                f"--dh-mm; missing {_opts(missing)}"
            )
        dv, dh = args.dv_mm * MM, args.dh_mm * MM
        e = lab.idt_dynamic_modulus(
            p_n, coeffs.strip_width_m, thickness, dv, dh, coeffs, signs="magnitude"
        )
        nu = lab.idt_poisson_ratio(dv, dh, coeffs, signs="magnitude")
        _warn(plausibility_warnings(modulus_pa=e, thickness_m=thickness, dv_amplitude_m=dv,
                                    dh_amplitude_m=dh))
        out = {
            "equation": "1",
            "modulus_pa": e,
            "poisson_ratio": nu,
            "load_amplitude_n": p_n,
            "dv_amplitude_m": dv,
            "dh_amplitude_m": dh,
            "horizontal_microstrain": dh / coeffs.gauge_m * 1e6,
            "thickness_m": thickness,
            "coefficients": coeffs.to_dict(),
        }
        if args.json:
            emit_json(out)
            return 0
        print(f"E* = {e / MPA:.1f} MPa   (Eq. 1; nu = {nu:.3f})")
        print(f"  P = {p_n / 1e3:.4g} kN, Dv = {dv / UM:.4g} um, Dh = {dh / UM:.4g} um, "
              f"d = {args.thickness_mm:g} mm")
        _print_geometry(coeffs)
        _strain_note(dh / coeffs.gauge_m * 1e6)
        return 0
    res = lab.reduce_idt_modulus_record(
        args.record, thickness_m=thickness, coeffs=coeffs, frequency_hz=args.frequency_hz,
        n_cycles=args.cycles, method=args.method,
    )
    _warn(res.warnings)
    if args.json:
        emit_json(res.to_dict())
        return 0
    a = res.amplitudes
    print(f"{res.source}: E* = {res.modulus_pa / MPA:.1f} MPa at {res.frequency_hz:.4g} Hz   "
          f"(Eq. 1; nu = {res.poisson_ratio:.3f})")
    print(f"  amplitudes over the last {a.n_cycles} cycles ({a.method}, "
          f"{a.t_start_s:.4g}-{a.t_end_s:.4g} s, frequency {a.frequency_source}):")
    print(f"  P = {res.load_amplitude_n / 1e3:.4g} kN (mean {a.load_mean_n / 1e3:.4g} kN), "
          f"Dv = {res.dv_amplitude_m / UM:.4g} um, Dh = {res.dh_amplitude_m / UM:.4g} um")
    print(f"  phase lag: Dv {res.dv_phase_lag_deg:.2f} deg, Dh {res.dh_phase_lag_deg:.2f} deg")
    _print_geometry(coeffs)
    _strain_note(res.horizontal_microstrain)
    return 0


def _warn(warnings) -> None:
    import sys

    for w in warnings:
        print(f"hmadem lab: warning: {w}", file=sys.stderr)


def _print_geometry(coeffs) -> None:
    print(f"  geometry: strip {coeffs.strip_width_m / MM:g} mm, "
          f"diameter {coeffs.diameter_m / MM:g} mm, gauge {coeffs.gauge_m / MM:g} mm")
    print(f"  coefficients: {coeffs.source}")


def _strain_note(microstrain: float) -> None:
    note = "" if 80 <= microstrain <= 100 else "  (outside the paper's 80-100 target)"
    print(f"  horizontal strain amplitude = {microstrain:.1f} microstrain{note}")


def _cmd_strength(args: argparse.Namespace) -> int:

    kind = args.kind
    p_n = _load_n(args)
    geom = {
        "diameter_m": None if args.diameter_mm is None else args.diameter_mm * MM,
        "thickness_m": None if args.thickness_mm is None else args.thickness_mm * MM,
        "area_m2": None if args.area_mm2 is None else args.area_mm2 * MM * MM,
    }
    if _mode(args, {"load_kn": p_n}, kind if args.lab_command == kind else "strength"):
        res = lab.reduce_strength(kind, p_n, **geom)
    else:
        res = lab.reduce_strength_record(args.record, kind, **geom)
    _warn(res.warnings)
    if args.json:
        emit_json(res.to_dict())
        return 0
    where = f"{res.source}: " if res.source else ""
    print(f"{where}{kind} = {res.strength_pa / KPA:.1f} kPa   ({_STRENGTH_HELP[kind]})")
    parts = [f"P = {res.peak_load_n / 1e3:.4g} kN"]
    if res.time_at_peak_s is not None:
        parts.append(f"at t = {res.time_at_peak_s:.4g} s")
    if res.diameter_m is not None:
        parts.append(f"D = {res.diameter_m / MM:g} mm")
    if res.thickness_m is not None:
        parts.append(f"t = {res.thickness_m / MM:g} mm")
    if res.area_m2 is not None:
        parts.append(f"A = {res.area_m2 / MM / MM:.5g} mm^2")
    print("  " + ", ".join(parts))
    return 0


__all__ = ["register"]
