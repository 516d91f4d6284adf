"""Starting LAMMPS from Python after a plain ``pip install "lammps[mpi]"``.

The wheel's Python module needs mpich's ``libmpi.so.12`` loaded first
(``OSError: libmpi.so.12: cannot open shared object file`` otherwise); the ``lmp``
executable sets that up itself. :func:`preload_mpi` does it once, here and nowhere
else. :class:`Engine` wraps a ``lammps.lammps`` instance so every LAMMPS error arrives
as :class:`~hmadem.errors.EngineError` with the command and the tail of the log.
"""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import subprocess
import sys
from collections import deque
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..errors import EngineError, MissingStyleError
from ..safety import check_path, check_token

__all__ = ["REQUIRED_STYLES", "Engine", "lmp_executable", "mpi_rank", "mpi_size",
           "mpirun_executable", "preload_mpi", "run_deck", "run_process_group",
           "stop_process_group"]

#: (category, style) pairs hmadem's models and protocols use
REQUIRED_STYLES: tuple[tuple[str, str], ...] = (
    ("atom", "bpm/sphere"),
    ("bond", "bpm/rotational"),
    ("pair", "granular"),
    ("fix", "nve/bpm/sphere"),
    ("fix", "enforce2d"),
    ("fix", "move"),
    ("fix", "setforce"),
    ("fix", "viscous"),
    ("fix", "ave/time"),
    ("compute", "bond/local"),
    ("compute", "pair/local"),
    ("compute", "reduce"),
    ("compute", "property/local"),
    ("compute", "erotate/sphere"),
    ("compute", "nbond/atom"),
    ("dump", "custom"),
    ("dump", "local"),
)

_LOG_TAIL_LINES = 30


@functools.cache
def preload_mpi() -> str | None:
    """Load mpich's ``libmpi.so.12`` globally so ``lammps.lammps()`` can start.

    Returns the path loaded, or None when the mpich wheel is absent (a LAMMPS built
    against a system MPI then finds its own). Raises EngineError if the file exists
    but cannot be loaded.
    """
    from importlib import metadata

    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return None
    for f in files:
        if str(f).endswith("libmpi.so.12"):
            path = str(Path(f.locate()).resolve())
            try:
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
            except OSError as exc:
                raise EngineError(f"cannot load mpich's MPI library {path}: {exc}") from exc
            return path
    return None


def _lammps_module():
    preload_mpi()
    try:
        import lammps
    except ImportError as exc:  # pragma: no cover - dependency missing
        raise EngineError(
            "the LAMMPS Python module is not installed; pip install 'lammps[mpi]'"
        ) from exc
    return lammps


def _tail(path: str | os.PathLike | None, n: int = _LOG_TAIL_LINES) -> str:
    if not path:
        return ""
    try:
        with open(path, errors="replace") as fh:
            return "".join(deque(fh, maxlen=n)).rstrip()
    except OSError:
        return ""


class Engine:
    """One LAMMPS instance. Use as a context manager, or call :meth:`close`.

    ``log`` is the LAMMPS log file (None: no log); ``screen=False`` keeps LAMMPS quiet
    on stdout. Commands go through :meth:`command`, which raises EngineError with the
    failing command and the log tail.
    """

    def __init__(self, *, log: str | os.PathLike | None = None, screen: bool = False,
                 args: Sequence[str] = ()):
        lammps = _lammps_module()
        self.log = None if log is None else check_path(Path(log).resolve(), "LAMMPS log path")
        cmdargs = ["-nocite", "-log", self.log or "none"]
        if not screen:
            cmdargs += ["-screen", "none"]
        cmdargs += list(args)
        try:
            self.lmp = lammps.lammps(cmdargs=cmdargs)
        except Exception as exc:  # LAMMPS raises bare Exception
            raise EngineError(f"LAMMPS did not start: {exc}") from exc
        self._history: deque[str] = deque(maxlen=40)

    # -- commands ---------------------------------------------------------------
    def command(self, cmd: str) -> None:
        """Send one command; LAMMPS errors become EngineError."""
        self._history.append(cmd)
        try:
            self.lmp.command(cmd)
        except Exception as exc:
            raise EngineError(
                f"LAMMPS failed on {cmd!r}: {str(exc).strip()}",
                log_tail=_tail(self.log),
                deck="\n".join(self._history),
            ) from exc

    def commands(self, cmds: Iterable[str] | str) -> None:
        """Send several commands (an iterable, or a multi-line string)."""
        if isinstance(cmds, str):
            cmds = cmds.splitlines()
        for c in cmds:
            c = c.strip()
            if c and not c.startswith("#"):
                self.command(c)

    def file(self, path: str | os.PathLike) -> None:
        """Run the commands of an input file (path validated for LAMMPS)."""
        self.command(f"include {check_path(path, 'LAMMPS include file')}")

    # -- reading state ------------------------------------------------------------
    def scalar(self, compute_or_variable: str) -> float:
        """A global compute scalar ``c_ID`` or an equal-style variable ``v_NAME``."""
        kind, _, name = compute_or_variable.partition("_")
        check_token(name, "compute or variable name")
        if kind == "c":
            from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR

            return float(self.lmp.extract_compute(name, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR))
        if kind == "v":
            return float(self.lmp.extract_variable(name))
        raise EngineError(f"scalar(): expected c_ID or v_NAME, got {compute_or_variable!r}")

    def thermo(self, keyword: str) -> float:
        """A thermo keyword (step, time, atoms, ke, ...)."""
        return float(self.lmp.get_thermo(keyword))

    def natoms(self) -> int:
        return int(self.lmp.get_natoms())

    @property
    def rank(self) -> int:
        return int(self.lmp.extract_setting("world_rank"))

    @property
    def nprocs(self) -> int:
        return int(self.lmp.extract_setting("world_size"))

    def missing_styles(self, required: Iterable[tuple[str, str]] | None = None) -> list[str]:
        """The ``category style`` names of ``required`` (default REQUIRED_STYLES) missing."""
        required = REQUIRED_STYLES if required is None else required
        return [f"{cat} {style}" for cat, style in required if not self.lmp.has_style(cat, style)]

    def require_styles(self, required: Iterable[tuple[str, str]] | None = None) -> None:
        missing = self.missing_styles(required)
        if missing:
            raise MissingStyleError(
                f"this LAMMPS build lacks style(s) hmadem needs: {', '.join(missing)}"
            )

    def info(self) -> dict[str, Any]:
        lmp = self.lmp
        return {
            "lammps_version": int(lmp.version()),
            "packages": list(lmp.installed_packages),
            "mpi_support": bool(lmp.has_mpi_support),
            "mpi_ranks": self.nprocs,
            "openmp": bool(lmp.has_package("OPENMP")),
            "exceptions": bool(lmp.has_exceptions),
            "missing_styles": self.missing_styles(),
        }

    def close(self) -> None:
        if getattr(self, "lmp", None) is not None:
            try:
                self.lmp.close()
            finally:
                self.lmp = None

    def __enter__(self) -> "Engine":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def lmp_executable() -> str:
    """Path of the wheel's ``lmp`` executable (beside this Python first)."""
    here = Path(sys.executable).parent / "lmp"
    if here.exists():
        return str(here)
    found = shutil.which("lmp")
    if not found:
        raise EngineError("the `lmp` executable was not found; pip install 'lammps[mpi]'")
    return found


def mpirun_executable() -> str:
    here = Path(sys.executable).parent / "mpirun"
    if here.exists():
        return str(here)
    found = shutil.which("mpirun")
    if not found:
        raise EngineError("`mpirun` was not found; pip install 'lammps[mpi]' brings mpich's")
    return found


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """Ask Linux to send SIGTERM to this process when its parent dies (prctl
    PR_SET_PDEATHSIG), so mpirun does not outlive a killed hmadem."""
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def run_process_group(cmd: Sequence[str], *, grace: float = 5.0, **popen: Any) -> int:
    """Run ``cmd`` (e.g. mpirun and its ranks) in a process group of its own and wait
    for it; return its exit code. If this process is interrupted (Ctrl-C, SIGTERM
    turned into KeyboardInterrupt) the whole group gets SIGTERM, then SIGKILL after
    ``grace`` seconds; if this process is killed outright the child gets SIGTERM
    from the kernel (PR_SET_PDEATHSIG)."""
    proc = subprocess.Popen(list(cmd), start_new_session=True, preexec_fn=_die_with_parent,
                            **popen)
    try:
        return proc.wait()
    except BaseException:
        stop_process_group(proc, grace=grace)
        raise


def stop_process_group(proc: subprocess.Popen, *, grace: float = 5.0) -> None:
    """SIGTERM to ``proc``'s process group, SIGKILL after ``grace`` s if it is still there."""
    import signal

    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            proc.wait(timeout=wait)
            break
        except subprocess.TimeoutExpired:
            continue


def run_deck(deck: str | os.PathLike, *, variables: Mapping[str, Any] | None = None,
             log: str | os.PathLike, nprocs: int = 1, cwd: str | os.PathLike | None = None,
             timeout: float | None = None) -> subprocess.CompletedProcess:
    """Run a plain deck with ``lmp -in deck -var k v ...`` (under mpirun if nprocs > 1).

    Variable names must be tokens and values plain words (numbers, safe paths): they
    are handed to LAMMPS. A non-zero exit raises EngineError with the log tail.
    """
    cmd = [lmp_executable(), "-nocite", "-in", check_path(deck, "deck path"),
           "-log", check_path(log, "log path"), "-screen", "none"]
    for key, value in (variables or {}).items():
        cmd += ["-var", check_token(key, "deck variable name"),
                check_path(str(value), f"deck variable {key}")]
    if nprocs > 1:
        cmd = [mpirun_executable(), "-np", str(int(nprocs))] + cmd
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise EngineError(
            f"`lmp -in {deck}` exited with code {proc.returncode}: "
            f"{(proc.stderr or proc.stdout).strip()[-2000:]}",
            log_tail=_tail(log), deck=" ".join(cmd),
        )
    return proc


def mpi_size() -> int:
    """The number of MPI ranks from the launcher's environment (1 without MPI)."""
    for key in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS"):
        if key in os.environ:
            try:
                return max(1, int(os.environ[key]))
            except ValueError:
                pass
    return 1


def mpi_rank() -> int:
    """This process's MPI rank from the launcher's environment (0 without MPI)."""
    for key in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "MPI_LOCALRANKID"):
        if key in os.environ:
            try:
                return int(os.environ[key])
            except ValueError:
                pass
    return 0
