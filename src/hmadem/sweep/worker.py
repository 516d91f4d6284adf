"""One sweep point in its own process: ``python -m hmadem.sweep.worker SWEEP_DIR ID``.

Claims the point (a running marker with this process's pid), runs it in the point's
work folder, then publishes the result atomically or records the failure. Exit
codes: 0 done, 1 failed, 3 skipped (done already, or running in another process),
2 usage error.

With ``--ranks R > 1`` the executor starts ``mpirun -np R python -m
hmadem.sweep.worker ... --launch-token T``. Every rank runs this module (the driver's
MPI model: the same Python everywhere, files written by rank 0 only). Rank 0 claims
the point, builds the model and decides whether the run resumes, then writes
``points/<id>/.mpi-T.json``; the other ranks wait for that file (a barrier through the
file system: hmadem does not need mpi4py), and all ranks run the LAMMPS test
together. Rank 0 alone records the outcome.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Callable

from ..errors import HmademError, InputError
from ..io import write_json
from ..lmp.engine import mpi_rank
from .point import execute_plan, finish_point, paper_point, prepare_point, run_point
from .spec import point_from_dict
from .store import (DEFAULT_RUNNER, DRY_RUNNER, EXIT_DONE, EXIT_FAILED, EXIT_SKIPPED, EXIT_USAGE,
                    Store)

__all__ = ["EXIT_DONE", "EXIT_FAILED", "EXIT_SKIPPED", "EXIT_USAGE", "load_runner", "main",
           "run_one"]

#: the runners of this package, by the names recorded in done points
_OWN_RUNNERS: dict[str, Callable] = {DEFAULT_RUNNER: run_point, DRY_RUNNER: paper_point}


def load_runner(spec: str) -> Callable:
    """The function named ``module:function`` (a point runner with the signature of
    :func:`hmadem.sweep.point.run_point`)."""
    if spec in _OWN_RUNNERS:
        return _OWN_RUNNERS[spec]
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
            resume: bool = True, runner: str = DEFAULT_RUNNER,
            launch_token: str | None = None) -> int:
    """Claim, run and record one point in this process; returns the exit code."""
    store = Store(root)
    if ranks > 1:
        if runner != DEFAULT_RUNNER:
            raise InputError("run_one(): ranks > 1 runs the default runner only")
        if not launch_token:
            raise InputError("run_one(): ranks > 1 needs the launch token of the executor")
        go_file = store.point_dir(point_id) / f".mpi-{launch_token}.json"
        end_file = go_file.with_suffix(".end")
        if mpi_rank() != 0:
            return _follow(store, point_id, go_file, end_file)
        try:
            return _lead(store, point_id, go_file, ranks=ranks, retry_failed=retry_failed,
                         resume=resume)
        finally:
            # mpirun ends every rank as soon as one exits: the others wait for this
            end_file.write_text("end\n")

    runner_fn = load_runner(runner)
    claim = store.claim(point_id, ranks=ranks, retry_failed=retry_failed)
    if claim is None:
        return EXIT_SKIPPED
    try:
        config = point_from_dict(store.config(point_id))
        summary = runner_fn(config, claim.workdir, ranks=ranks, resume=resume)
    except (KeyboardInterrupt, SystemExit):
        claim.release()  # interrupted, not failed: the point stays pending
        raise
    except BaseException as exc:  # noqa: BLE001 - every failure is recorded
        claim.failed(exc)
        return EXIT_FAILED
    claim.done(claim.workdir / "outputs", summary, runner=runner)
    return EXIT_DONE


def _lead(store, point_id: str, go_file: Path, *, ranks: int, retry_failed: bool,
          resume: bool) -> int:
    claim = store.claim(point_id, ranks=ranks, retry_failed=retry_failed)
    if claim is None:
        write_json(go_file, {"proceed": False})
        return EXIT_SKIPPED
    try:
        try:
            config = point_from_dict(store.config(point_id))
            plan = prepare_point(config, claim.workdir, resume=resume)
        except BaseException:
            write_json(go_file, {"proceed": False})
            raise
        write_json(go_file, {"proceed": True, "plan": plan})
        record = execute_plan(config, plan)
        # every rank has read the plan once the collective run is over
        go_file.unlink(missing_ok=True)
        summary = finish_point(config, plan, record)
    except (KeyboardInterrupt, SystemExit):
        claim.release()
        raise
    except BaseException as exc:  # noqa: BLE001
        claim.failed(exc)
        return EXIT_FAILED
    claim.done(claim.workdir / "outputs", summary)
    return EXIT_DONE


def _follow(store, point_id: str, go_file: Path, end_file: Path,
            timeout: float = 3600.0) -> int:
    """Ranks > 0: wait for rank 0's plan, run the LAMMPS test with it, then wait until
    rank 0 has recorded the outcome (mpirun would end rank 0 when this rank exits)."""
    t0 = time.time()
    while True:
        try:
            go = json.loads(go_file.read_text("utf-8"))
            break
        except (FileNotFoundError, ValueError):
            if end_file.exists():  # rank 0 finished without a plan for us
                return EXIT_SKIPPED
            if time.time() - t0 > timeout:
                print(f"rank {os.environ.get('PMI_RANK')}: no plan from rank 0 in {timeout:g} s",
                      file=sys.stderr)
                return EXIT_FAILED
            time.sleep(0.05)
    code = EXIT_SKIPPED
    if go.get("proceed"):
        config = point_from_dict(store.config(point_id))
        try:
            execute_plan(config, go["plan"])
            code = EXIT_DONE
        except Exception:  # noqa: BLE001 - rank 0 records the failure
            code = EXIT_FAILED
    while not end_file.exists():
        time.sleep(0.05)
    return code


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
    p.add_argument("--launch-token", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    # SIGTERM (pool shut down, Ctrl-C of the parent): give the point back as pending
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    try:
        return run_one(args.root, args.point_id, ranks=args.ranks,
                       retry_failed=not args.no_retry_failed, resume=not args.no_resume,
                       runner=args.runner, launch_token=args.launch_token)
    except HmademError as exc:
        print(f"hmadem sweep worker: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
