"""``hmadem coeffs FILE [-o CHECKED]``: check a coefficient file before LAMMPS reads it.

A plain ``lmp -in lammps_inputs/in.*`` run ``include``-s its ``-var coeffs`` file, and
LAMMPS runs every command in it (``shell`` included): that file is trusted input. This
command is the check ``hmadem run`` makes (:func:`hmadem.lmp.coeffcheck.read_coefficient_file`,
and with ``--model`` the model's bond model, R and t:
:meth:`hmadem.lmp.folder.ModelFolder.checked_coefficients`); ``-o`` writes the checked
copy, only the pair_coeff / bond_coeff commands rebuilt from the file's numbers, for
``-var coeffs``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import InputError

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "coeffs",
        help="check a coefficient file strictly and write the checked copy a plain "
        "`lmp -in` run should include",
        description="Parse a coeffs.in strictly (only hmadem's pair_coeff / bond_coeff lines "
        "and comments; any other command, a $ variable or & is refused, naming the line) "
        "and, with -o, write the commands rebuilt from its numbers: give that copy to "
        "`lmp -in lammps_inputs/in.* -var coeffs CHECKED`. LAMMPS runs every command of "
        "the file it includes; `hmadem run` does this check itself.",
    )
    p.add_argument("file", metavar="FILE", help="the coefficient file (e.g. MODEL/coeffs.in)")
    p.add_argument("-o", "--output", metavar="CHECKED", default=None,
                   help="write the checked copy here (e.g. OUTDIR/coeffs.checked.in)")
    p.add_argument("--model", metavar="MODEL_DIR", default=None,
                   help="also check that FILE fits this model folder (bond model, R and t; "
                   "the folder's files against model.json's hashes)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing CHECKED")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..lmp.coeffcheck import read_coefficient_file
    from ..lmp.folder import ModelFolder

    src = Path(args.file)
    if not src.is_file():
        raise InputError(f"coefficient file {src} is not a file")
    if args.model is not None:
        cs = ModelFolder(args.model, coeffs=src).verify(coeffs=False, required=False) \
            .checked_coefficients()
    else:
        cs = read_coefficient_file(src)
    if args.output is not None:
        out = Path(args.output)
        if out.resolve() == src.resolve():
            raise InputError(f"-o {out} is FILE itself; write the checked copy elsewhere")
        if (out.exists() or out.is_symlink()) and not args.overwrite:
            raise InputError(f"-o {out} exists; choose another name or pass --overwrite")
        if out.is_dir():
            raise InputError(f"-o {out} is a folder; give a file name")
        cs.write(out)
    geometry = (f", R = {cs.radius_m:g} m, t = {cs.thickness_m:g} m"
                if cs.radius_m is not None else "")
    print(f"{src}: checked: {len(cs.pair)} pair_coeff and {len(cs.bond)} bond_coeff lines, "
          f"bond model {cs.bond_model}{geometry}"
          + (f"; checked copy {args.output}" if args.output else ""))
    return 0
