#!/usr/bin/env python
"""Reproduce the paper end to end: Tables 3-5 and Figs. 7-12 next to the paper's.

    python workflows/reproduce_paper.py OUTDIR [--radius-mm 0.5] [--mixtures ...]
        [--scan MIXTURE=PATH --scan-mm-per-px S] [--matrix-moduli FILE]
        [--calibration-dir DIR] [--quick] [--overwrite]

The same as ``hmadem reproduce OUTDIR``: see docs/reproduction.md and
:func:`hmadem.reproduce.run_reproduction`. Writes OUTDIR/report.html,
OUTDIR/reproduce.json (with the wall time), tables.csv and the per-table CSVs.
"""

from __future__ import annotations

import argparse
import sys

from hmadem.commands.reproduce import DESCRIPTION, add_arguments, run
from hmadem.errors import HmademError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="reproduce_paper.py", description=DESCRIPTION)
    add_arguments(parser)
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    args = parser.parse_args(argv)
    try:
        return run(args)
    except HmademError as exc:
        if args.debug:
            raise
        print(f"reproduce_paper.py: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
