"""Running many sweep points: the local pool and Dask.

Every point runs in its own process (``python -m hmadem.sweep.worker``, which runs
:func:`hmadem.sweep.point.run_point`), so a crash or a SIGKILL of one run costs that
run only:

- :func:`run_sweep` with the local pool (default): ``workers`` threads, each starting
  one worker process at a time; ``workers x ranks_per_run`` should not exceed the
  cores (default: ``cores // ranks_per_run`` workers).
- :func:`run_sweep` with ``scheduler="tcp://..."`` (an existing Dask cluster whose
  workers see the same sweep folder) or ``dask_local=True`` (a LocalCluster of
  ``workers`` single-threaded worker processes started for the run): each point is a
  Dask task that starts the same worker process and returns its outcome.

Points already done are skipped; failed ones are retried unless ``retry_failed`` is
off; a failing point is recorded with its error while the others go on.
:func:`run_point` and :func:`paper_point` are importable from here too: the runner
names ``hmadem.sweep.execute:run_point`` / ``:paper_point`` are recorded in every done
point of a sweep folder.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import as_completed as futures_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from ..errors import HmademError, InputError
from ..lmp.engine import mpirun_executable
from .point import paper_point, run_point
from .spec import Sweep, load_spec
from .store import (DEFAULT_RUNNER, DRY_RUNNER, EXIT_DONE, EXIT_FAILED, EXIT_SKIPPED,
                    StatusReport, Store, runner_of, status)

__all__ = [
    "SweepReport",
    "cpu_count",
    "launch_point",
    "paper_point",
    "plan_pool",
    "run_point",
    "run_sweep",
]


# ---------------------------------------------------------------- executors


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def plan_pool(workers: int | None = None, ranks_per_run: int = 1,
              cores: int | None = None) -> tuple[int, int]:
    """(workers, ranks per run) fitting ``cores`` (default: this machine's): with no
    ``workers`` given, ``max(1, cores // ranks_per_run)``."""
    cores = cpu_count() if cores is None else int(cores)
    if isinstance(ranks_per_run, bool) or not isinstance(ranks_per_run, int) or ranks_per_run < 1:
        raise InputError(f"plan_pool(): ranks_per_run must be an integer >= 1, got {ranks_per_run!r}")
    if workers is None:
        workers = max(1, cores // ranks_per_run)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"plan_pool(): workers must be an integer >= 1, got {workers!r}")
    return workers, ranks_per_run


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


def launch_point(root: str, point_id: str, ranks: int = 1, retry_failed: bool = True,
                 resume: bool = True, python: str | None = None,
                 timeout: float | None = None, runner: str | None = None) -> dict[str, Any]:
    """Run one point in a fresh worker process and wait; returns its outcome.

    The worker's output goes to ``points/<id>/worker.log``. If the worker dies without
    recording an outcome (a signal, a crash, a timeout) the point is recorded failed
    with that cause. This is the task the local pool and Dask both run.
    """
    store = Store(root)
    pdir = store.point_dir(point_id)
    cmd = [python or sys.executable, "-m", "hmadem.sweep.worker", str(store.root), point_id,
           "--ranks", str(int(ranks))]
    token = None
    if ranks > 1:
        token = uuid.uuid4().hex
        cmd = [mpirun_executable(), "-np", str(int(ranks))] + cmd + ["--launch-token", token]
    if not retry_failed:
        cmd.append("--no-retry-failed")
    if not resume:
        cmd.append("--no-resume")
    if runner:
        cmd += ["--runner", runner]
    t0 = time.time()
    timed_out = False
    with open(pdir / "worker.log", "ab") as log:
        log.write(f"--- {time.strftime('%Y-%m-%dT%H:%M:%S')} {' '.join(cmd)}\n".encode())
        log.flush()
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
            timed_out = True
        except BaseException:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            raise
    if token is not None:  # the ranks' handshake files
        for suffix in (".json", ".end"):
            (pdir / f".mpi-{token}{suffix}").unlink(missing_ok=True)
    outcome = {EXIT_DONE: "done", EXIT_FAILED: "failed", EXIT_SKIPPED: "skipped"}.get(code)
    if outcome is None:
        # died without recording an outcome (or gave the point back when interrupted)
        how = (f"worker process {proc.pid} was killed by {_signal_name(code)}" if code < 0 else
               f"worker process {proc.pid} exited with code {code}: {_tail(pdir / 'worker.log')}")
        if timed_out:
            how = f"worker process {proc.pid} timed out after {timeout:g} s and was killed"
        # under mpirun the marker holds rank 0's pid, not the launcher's
        owner = proc.pid if ranks == 1 else None
        outcome = "killed" if store.mark_killed(point_id, owner, how) else "interrupted"
    st = store.state(point_id)
    return {"id": point_id, "outcome": outcome, "state": st.state, "returncode": code,
            "elapsed_s": round(time.time() - t0, 3),
            "error": (st.failed or {}).get("error", "") if st.state == "failed" else ""}


def _tail(path: Path, n: int = 1500) -> str:
    try:
        data = path.read_bytes()[-n:]
    except OSError:
        return ""
    return data.decode("utf-8", "replace").strip()


@dataclass
class SweepReport:
    """What a :func:`run_sweep` call did, and the folder's status after it."""

    root: str
    ids: list[str]
    ran: dict[str, dict[str, Any]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    executor: str = "local"
    workers: int = 1
    ranks_per_run: int = 1
    status: StatusReport | None = None

    @property
    def failed(self) -> dict[str, str]:
        return {i: r.get("error", "") for i, r in self.ran.items() if r.get("state") == "failed"}

    @property
    def interrupted(self) -> list[str]:
        """Points whose worker ended without running them (still pending)."""
        return [i for i, r in self.ran.items()
                if r.get("state") not in ("done", "failed")]

    def summary(self) -> str:
        n_ok = sum(1 for r in self.ran.values() if r.get("state") == "done")
        n_int = len(self.interrupted)
        s = (f"{len(self.ids)} points: ran {len(self.ran)} ({n_ok} done, {len(self.failed)} "
             f"failed{f', {n_int} interrupted and still pending' if n_int else ''}), "
             f"skipped {len(self.skipped)} in {self.elapsed_s:.1f} s "
             f"[{self.executor}: {self.workers} worker(s) x {self.ranks_per_run} rank(s)]")
        if self.status is not None:
            s += "\n" + self.status.summary()
        return s


def run_sweep(spec: Sweep | str | os.PathLike, out: str | os.PathLike | None = None, *,
              workers: int | None = None, ranks_per_run: int = 1,
              scheduler: str | None = None, dask_local: bool = False,
              retry_failed: bool = True, resume: bool = True, progress: bool = True,
              timeout: float | None = None, runner: str | None = None,
              on_result: Callable[[dict[str, Any]], None] | None = None) -> SweepReport:
    """Run every point of ``spec`` (a :class:`Sweep` or a spec path) not done yet into
    the sweep folder ``out`` (default: the spec's ``output``).

    workers: parallel runs (default: cores // ranks_per_run). ranks_per_run: MPI ranks of
    each LAMMPS run. scheduler: a Dask scheduler address; dask_local: start a Dask
    LocalCluster (``workers`` processes) for this call. timeout: seconds per point.
    runner: ``module:function`` to run each point instead of :func:`run_point` (same
    signature; e.g. a cheaper stand-in for testing the machinery).
    on_result: called with each point's outcome as it arrives.
    """
    t0 = time.time()
    sweep = spec if isinstance(spec, Sweep) else load_spec(spec)
    if out is None:
        if sweep.output is None:
            raise InputError("run_sweep(): out must be given (the spec has no output folder)")
        out = sweep.output
    if scheduler is not None and dask_local:
        raise InputError("run_sweep(): give scheduler or dask_local, not both")
    workers, ranks = plan_pool(workers, ranks_per_run)
    if ranks > 1:
        _check_mpi(ranks)
    store = Store(out)
    made = not store.root.exists()
    try:
        ids = store.init(sweep)
    except BaseException:
        if made:  # a sweep folder that could not even be set up is not left half made
            shutil.rmtree(store.root, ignore_errors=True)
        raise
    _check_runner(store, ids, runner)
    todo, skipped = [], []
    for pid in ids:
        st = store.state(pid).state
        if st == "done" or st == "running" or (st == "failed" and not retry_failed):
            skipped.append(pid)
        else:
            todo.append(pid)
    report = SweepReport(str(store.root), ids, skipped=skipped, workers=workers,
                         ranks_per_run=ranks,
                         executor="dask" if (scheduler or dask_local) else "local")
    if todo:
        kwargs = dict(ranks=ranks, retry_failed=retry_failed, resume=resume, timeout=timeout,
                      runner=runner)
        bar = _progress(len(todo), sweep.name, progress)

        def arrived(res: dict[str, Any]) -> None:
            report.ran[res["id"]] = res
            if res.get("outcome") == "skipped":
                report.skipped.append(res["id"])
                report.ran.pop(res["id"])
            bar.update(1)
            n_fail = sum(1 for r in report.ran.values() if r.get("state") == "failed")
            bar.set_postfix(done=len(report.ran) - n_fail, failed=n_fail, refresh=False)
            if on_result is not None:
                on_result(res)

        try:
            if report.executor == "dask":
                _run_dask(str(store.root), todo, arrived, scheduler=scheduler, workers=workers,
                          **kwargs)
            else:
                _run_local(str(store.root), todo, arrived, workers=workers, **kwargs)
        finally:
            bar.close()
    report.elapsed_s = round(time.time() - t0, 3)
    report.status = status(store.root, ids)
    return report


def _check_runner(store: Store, ids: Sequence[str], runner: str | None) -> None:
    """Refuse to mix runners in one sweep folder: the done points of a dry run would
    be skipped by a real run (and collected as its results), and the other way round."""
    want = runner or DEFAULT_RUNNER
    other = {}
    for pid in ids:
        st = store.state(pid)
        if st.state == "done" and runner_of(st.done) != want:
            other.setdefault(runner_of(st.done), []).append(pid)
    if other:
        by, pids = next(iter(other.items()))
        kind = "a dry run (--dry-run: Eqs. 18/21, no LAMMPS)" if by == DRY_RUNNER else f"runner {by}"
        n = sum(len(v) for v in other.values())
        raise InputError(
            f"run_sweep(): {store.root} holds {n} point(s) done by {kind}, e.g. {pids[0]}; "
            f"this run ({'a dry run' if want == DRY_RUNNER else want}) would skip them and "
            "collect would mix the two: use another sweep folder, or remove "
            "points/<id>/result of those points")


def _progress(total: int, name: str, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"sweep {name}", unit="pt", disable=not enabled,
                dynamic_ncols=True)


def _run_local(root: str, todo: Sequence[str], arrived: Callable[[dict[str, Any]], None], *,
               workers: int, **kwargs: Any) -> None:
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="hmadem-sweep") as pool:
        futures = {pool.submit(launch_point, root, pid, **kwargs): pid for pid in todo}
        try:
            for fut in futures_completed(futures):
                arrived(_outcome(fut, futures[fut], root))
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def _outcome(fut, pid: str, root: str) -> dict[str, Any]:
    try:
        return fut.result()
    except HmademError:
        raise
    except Exception as exc:  # the launcher itself broke (not the run): record it
        Store(root)._write_failed(pid, f"{type(exc).__name__}: {exc}", "", None)
        return {"id": pid, "outcome": "failed", "state": "failed", "error": str(exc)}


def _run_dask(root: str, todo: Sequence[str], arrived: Callable[[dict[str, Any]], None], *,
              scheduler: str | None, workers: int, **kwargs: Any) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:  # pragma: no cover - a dependency
        raise HmademError("run_sweep(): Dask distributed is not installed: pip install "
                          "'dask[distributed]'") from exc
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        tag = uuid.uuid4().hex[:8]
        futures = {client.submit(launch_point, root, pid, key=f"hmadem-point-{pid}-{tag}",
                                 pure=False, retries=0, **kwargs): pid for pid in todo}
        for fut in as_completed(list(futures)):
            arrived(_outcome(fut, futures[fut], root))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _check_mpi(ranks: int) -> None:
    """ranks_per_run > 1: the driver runs under ``mpirun -np R python`` (every rank the
    same Python, rank 0 writing files); mpirun must be there."""
    mpirun_executable()
