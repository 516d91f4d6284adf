"""One sweep point in its own process: ``python -m hmadem.sweep.worker SWEEP_DIR ID``.

Claims the point (a running marker with this process's pid), runs
:func:`hmadem.sweep.execute.run_point` in the point's work folder, then publishes the
result atomically or records the failure. Exit codes: 0 done, 1 failed, 3 skipped
(done already, or running in another process), 2 usage error.

With ``--ranks R > 1`` the LAMMPS run inside uses R MPI ranks (the driver launches
them); this process stays one.
"""

from __future__ import annotations

import argparse
import sys

EXIT_DONE, EXIT_FAILED, EXIT_USAGE, EXIT_SKIPPED = 0, 1, 2, 3


DEFAULT_RUNNER = "hmadem.sweep.execute:run_point"


def load_runner(spec: str):
    """The function named ``module:function`` (a point runner with the signature of
    :func:`hmadem.sweep.execute.run_point`)."""
    import importlib

    from ..errors import InputError

    mod, sep, name = spec.partition(":")
    if not sep or not mod or not name.isidentifier():
        raise InputError(f"load_runner(): spec must be 'module:function', got {spec!r}")
    try:
        fn = getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError) as exc:
        raise InputError(f"load_runner(): cannot import {spec!r}: {exc}") from None
    if not callable(fn):
        raise InputError(f"load_runner(): {spec!r} is not callable")
    return fn


def run_one(root: str, point_id: str, *, ranks: int = 1, retry_failed: bool = True,
            resume: bool = True, runner: str = DEFAULT_RUNNER) -> int:
    """Claim, run and record one point in this process; returns the exit code."""
    from .spec import point_from_dict
    from .store import Store

    store = Store(root)
    run_point = load_runner(runner)
    claim = store.claim(point_id, ranks=ranks, retry_failed=retry_failed)
    if claim is None:
        return EXIT_SKIPPED
    try:
        config = point_from_dict(store.config(point_id))
        summary = run_point(config, claim.workdir, ranks=ranks, resume=resume)
    except (KeyboardInterrupt, SystemExit):
        claim.release()  # interrupted, not failed: the point stays pending
        raise
    except BaseException as exc:  # noqa: BLE001 - every failure is recorded
        claim.failed(exc)
        return EXIT_FAILED
    claim.done(claim.workdir / "outputs", summary)
    return EXIT_DONE


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hmadem.sweep.worker",
                                description="run one point of a sweep folder")
    p.add_argument("root", help="the sweep folder")
    p.add_argument("point_id", help="the point's id (its folder name under points/)")
    p.add_argument("--ranks", type=int, default=1, help="MPI ranks of the LAMMPS run")
    p.add_argument("--no-retry-failed", action="store_true",
                   help="skip the point if its last attempt failed")
    p.add_argument("--no-resume", action="store_true",
                   help="start the run afresh even if a checkpoint exists")
    p.add_argument("--runner", default=DEFAULT_RUNNER,
                   help="the point runner, module:function (default %(default)s)")
    args = p.parse_args(argv)
    import signal

    # SIGTERM (pool shut down, Ctrl-C of the parent): give the point back as pending
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    from ..errors import HmademError

    try:
        return run_one(args.root, args.point_id, ranks=args.ranks,
                       retry_failed=not args.no_retry_failed, resume=not args.no_resume,
                       runner=args.runner)
    except HmademError as exc:
        print(f"hmadem sweep worker: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
