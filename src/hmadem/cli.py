"""The ``hmadem`` command line: one subcommand per job, thin over the public API.

Each module in :mod:`hmadem.commands` defines ``register(subparsers)``, which adds its
subcommand(s) with ``set_defaults(func=...)``; ``func(args)`` returns the exit code.
Command modules import heavy third-party libraries (LAMMPS, OpenCV, MDAnalysis,
matplotlib, pandas) inside their functions only, so ``hmadem --help`` stays fast. A :class:`~hmadem.errors.HmademError` becomes one line on stderr
and exit code 1 (``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__, commands
from .errors import HmademError

__all__ = ["build_parser", "main", "Terminated"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hmadem",
        description="Image-based DEM of hot mix asphalt on LAMMPS.",
    )
    parser.add_argument("--version", action="version", version=f"hmadem {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that a run ends as after Ctrl-C: its
    folder records the interruption and the command says what was kept."""


def _on_sigterm(signum, frame) -> None:
    raise Terminated()


def _os_error_message(exc: OSError) -> str:
    """``cannot write /x/y: Read-only file system`` from an OSError."""
    what = exc.strerror or str(exc) or type(exc).__name__
    names = [n for n in (exc.filename, exc.filename2) if n]
    if names:
        return f"{' -> '.join(map(str, names))}: {what}"
    return what


def _parse_errors() -> tuple[type[BaseException], ...]:
    """Errors of reading a file someone handed us: bad JSON, TOML, text encoding, CSV."""
    import json
    import tomllib

    errs: list[type[BaseException]] = [json.JSONDecodeError, tomllib.TOMLDecodeError,
                                       UnicodeDecodeError]
    if "pandas" in sys.modules:
        import pandas

        errs += [pandas.errors.ParserError, pandas.errors.EmptyDataError]
    return tuple(errs)


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    else:  # pragma: no cover - e.g. called from a worker thread
        previous = None
    try:
        return int(args.func(args) or 0)
    except HmademError as exc:
        if args.debug:
            raise
        return _error(args, str(exc))
    except BrokenPipeError:  # e.g. `hmadem micro --json | head`
        sys.stderr.close()
        return 0
    except Terminated:
        print(f"hmadem {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"hmadem {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a folder under /proc, a read-only or full file system, ...
        if args.debug:
            raise
        return _error(args, _os_error_message(exc))
    except Exception as exc:
        if args.debug or not isinstance(exc, _parse_errors()):
            raise
        return _error(args, f"cannot parse input: {exc}")
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _error(args: argparse.Namespace, text: str) -> int:
    first = text.strip().splitlines()
    print(f"hmadem {args.command}: error: {first[0] if first else 'failed'}", file=sys.stderr)
    if len(first) > 1:
        print("\n".join(first[1:]), file=sys.stderr)
    return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
