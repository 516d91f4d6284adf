"""``hmadem micro``: the paper's Table 3 (micro parameters) for chosen materials."""

from __future__ import annotations

import argparse

from ..materials import load_library
from ..micro import MicroOptions, mixture_micro, table3
from ..units import MM
from ._common import emit_json

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "micro",
        help="micro parameters from macro properties (Eqs. 9-17): the Table 3 equivalent",
        description="Compute contact stiffnesses, contact-bond strengths, parallel-bond "
        "parameters and friction (Eqs. 9-17) for mixtures of the material library and "
        "print them as the paper's Table 3 (units in the row labels).",
    )
    p.add_argument("mixtures", nargs="*", metavar="MIXTURE",
                   help="mixture names (default: all in the library)")
    p.add_argument("--materials", action="append", default=[], metavar="TOML",
                   help="add materials from a TOML file (repeatable)")
    p.add_argument("--radius-mm", type=float, default=0.127, help="particle radius R, mm")
    p.add_argument("--thickness-m", type=float, default=1.0, help="disk thickness t, m")
    p.add_argument("--friction-method", default="angle",
                   choices=("angle", "mohr_coulomb", "griffith"),
                   help="phi from the measured angle (Eq. 15), or from the Mohr-Coulomb "
                   "envelope with measured tau_o (Eq. 16) or tau_o = 2 sigma_t (Eq. 17)")
    p.add_argument("--parallel-bond-radius", type=float, default=1.0,
                   help="parallel-bond radius multiplier lambda (R_p = lambda * mean R)")
    p.add_argument("--interface-stiffness", default="matrix", choices=("matrix", "series"))
    p.add_argument("--interface-shear-strength", default="matrix_tensile",
                   choices=("matrix_tensile", "griffith"))
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="JSON in SI with unit-carrying keys")
    fmt.add_argument("--csv", action="store_true", help="Table 3 as CSV (paper's units)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    lib = load_library(*args.materials)
    names = args.mixtures or sorted(lib.mixtures)
    mixtures = [lib.mixture(n) for n in names]
    opts = MicroOptions(
        radius=args.radius_mm * MM, thickness=args.thickness_m,
        friction_method=args.friction_method,
        parallel_bond_radius_multiplier=args.parallel_bond_radius,
        interface_stiffness=args.interface_stiffness,
        interface_shear_strength=args.interface_shear_strength,
    )
    if args.json:
        emit_json({"options": opts.to_dict(),
                   "mixtures": {m.name: mixture_micro(m, opts).to_dict() for m in mixtures}})
        return 0
    table = table3(mixtures, opts)
    if args.csv:
        import sys

        table.to_csv(sys.stdout, index_label="parameter")
        return 0
    import pandas as pd

    with pd.option_context("display.width", 250, "display.max_columns", None,
                           "display.float_format", lambda v: f"{v:,.4g}"):
        print(f"Micro parameters (Table 3 equivalent), R = {args.radius_mm} mm, "
              f"t = {args.thickness_m} m, friction: {args.friction_method}")
        print(table.fillna("-").to_string())
    return 0
