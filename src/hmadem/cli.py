"""The ``hmadem`` command line: one subcommand per job, thin over the public API.

Each module in :mod:`hmadem.commands` defines ``register(subparsers)``, which adds its
subcommand(s) with ``set_defaults(func=...)``; ``func(args)`` returns the exit code.
Command modules import heavy libraries inside their functions only, so ``hmadem
--help`` stays fast. A :class:`~hmadem.errors.HmademError` becomes one line on stderr
and exit code 1 (``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__
from .errors import HmademError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hmadem",
        description="Image-based DEM of hot mix asphalt on LAMMPS.",
    )
    parser.add_argument("--version", action="version", version=f"hmadem {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    from . import commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except HmademError as exc:
        if args.debug:
            raise
        first = str(exc).strip().splitlines()
        print(f"hmadem {args.command}: error: {first[0] if first else type(exc).__name__}",
              file=sys.stderr)
        if len(first) > 1:
            print("\n".join(first[1:]), file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. `hmadem micro --json | head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print(f"hmadem {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
