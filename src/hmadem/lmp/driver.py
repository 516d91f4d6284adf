"""Run a virtual test through the LAMMPS Python module, in chunks, with the plain decks.

The driver does not write LAMMPS commands of its own: it sets the decks' variables
(``variable NAME index VALUE``, exactly what ``lmp -var NAME VALUE`` does), includes
``lammps_inputs/in.<protocol>`` with ``driver = 1`` (the deck then sets everything
up and returns before its own chunk loop), and runs the chunks itself --
``run N`` first, ``run N pre no post no`` afterwards, like ``loop.in`` -- applying
the same stop rule between chunks. Driver and plain deck therefore cannot drift: the
time series LAMMPS writes is the same file from the same commands (a test compares
them).

Between chunks it reads the last time-series row (fix ``series``), shows a progress
bar, stops after the peak or at the strain limit, and diagnoses blow-ups within one
chunk (atoms lost before the peak, non-finite or runaway kinetic energy: a kinetic
energy above twice the work done by the plate means energy is being created, i.e. an
unstable step). Binary restarts every ``restart_every_chunks`` chunks make a run
resumable (``resume=True``); the bonds' reference lengths travel in the restart.

Under MPI (``mpirun -np N python ...``) every rank runs the same Python; the values
read between chunks are LAMMPS's global (all-reduced) values, so every rank takes
the same decisions; only rank 0 writes files.

Units SI throughout (m, s, N, Pa, J).
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping

from ..errors import EngineError, InputError, RunError
from ..safety import check_path, check_token
from ..validate import is_number, number_text, positive_number
from . import timestep as ts
from .folder import CHECKED_COEFF_FILE, ModelFolder, read_json_object

PROTOCOLS = ("uniaxial", "modulus", "idt", "tension")

#: columns of fix series (output.in), in order, after TimeStep
SERIES_COLUMNS = (
    "time_s", "disp_m", "strain_plate", "strain_axial", "strain_lateral", "gauge_v_m",
    "gauge_h_m", "force_top_n", "force_bottom_n", "stress_top_pa", "stress_bottom_pa",
    "stress_pa", "ke_j", "bonds_1", "bonds_2", "bonds_3", "work_j", "pin_force_x_n",
)
_COL = {name: i for i, name in enumerate(SERIES_COLUMNS)}

#: columns of the broken_bonds.txt that bond_style hmadem/pfc appends to
PFC_BROKEN_COLUMNS = ("step", "type", "id1", "id2", "mode", "x_m", "y_m", "fn_n", "fs_n", "m_nm")
#: default top-plate speeds, m/s (see docs/virtual-tests.md for why)
DEFAULT_RATE_M_S = {"uniaxial": 0.02, "modulus": 0.005, "idt": 0.02, "tension": 0.01}
#: fraction of the disks a failing specimen may shed (spalling) before the peak
#: without the run being called a blow-up
SPALL_LIMIT = 0.005
#: deck variables read back after setup, per protocol (absent ones are skipped)
INFO_VARIABLES = ("H0", "W", "R", "M_spec", "L_v0", "L_h0", "tau_s", "t_reverse_s", "cycle_s",
                  "D", "GL", "D_m", "x_c0", "y_c0")


def decks_dir() -> Path:
    """The folder of the plain decks: ``HMADEM_DECKS``, else the repository's
    lammps_inputs (an editable install), else the copy a normal install puts in
    ``<prefix>/share/hmadem/lammps_inputs``."""
    import sys

    env = os.environ.get("HMADEM_DECKS")
    candidates = [Path(env)] if env else []
    here = Path(__file__).resolve()
    candidates += [here.parents[3] / "lammps_inputs",
                   Path(sys.prefix) / "share" / "hmadem" / "lammps_inputs"]
    for c in candidates:
        if (c / "common.in").is_file():
            return c.resolve()
    raise InputError("cannot find the lammps_inputs decks; set HMADEM_DECKS to their folder")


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


# ----------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class RunSettings:
    """How a virtual test is run (SI; None = chosen automatically).

    rate_m_s: top plate speed, m/s (None: 0.02 uniaxial/IDT, 0.005 modulus).
    max_strain: plate strain that ends a test. stop_fraction: a test to failure stops
    once a bond has broken and the stress has fallen below this fraction of its peak.
    ramp_strain: plate strain covered by the smooth start (uniaxial, IDT).
    target_strain: peak plate strain of the modulus cycle (the paper: 150 microstrain).
    gauge_m: IDT gauge length, m (None: 50.8/150 of the diameter). dt_s: time step, s
    (None: safety x the critical step of :mod:`hmadem.lmp.timestep`). safety: that
    fraction. density_scaling: scale the masses of the fast (stiff) disks up to the
    matrix's sqrt(m/k) (off by default; docs/virtual-tests.md says why);
    mass_factor_max: cap on those factors (None: no cap). row_strain: plate strain
    between time-series rows (sets nout); nout / nevery / chunk_rows: steps per row,
    sampling interval inside a row's average, rows per run chunk (None: enough rows
    for min_chunk_steps steps; the stop rule and the progress bar act between chunks).
    dump_every / bond_dump_every: particle / bond dump interval in steps (0: none).
    restart_every_chunks: binary restart interval (0: none). max_chunks: chunks at
    most (None: enough for max_strain). allow_unstable: accept dt above the stable
    step (to provoke a blow-up on purpose). progress: tqdm bar (None: when stderr is a
    terminal). width_m, height_m: override the load-bearing width and the specimen
    height of the stress and plate strain.
    """

    rate_m_s: float | None = None
    max_strain: float = 0.05
    stop_fraction: float = 0.7
    ramp_strain: float = 1e-4
    target_strain: float = 150e-6
    gauge_m: float | None = None
    dt_s: float | None = None
    safety: float = ts.DEFAULT_SAFETY
    density_scaling: bool = False
    mass_factor_max: float | None = None
    row_strain: float = 2e-5
    nout: int | None = None
    nevery: int | None = None
    chunk_rows: int | None = None
    min_chunk_steps: int = 200
    dump_every: int = 0
    bond_dump_every: int = 0
    restart_every_chunks: int = 50
    max_chunks: int | None = None
    allow_unstable: bool = False
    progress: bool | None = None
    width_m: float | None = None
    height_m: float | None = None

    def __post_init__(self) -> None:
        def positive(name: str, allow_none: bool = True) -> None:
            v = getattr(self, name)
            if v is None and allow_none:
                return
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                    and v > 0):
                raise InputError(f"RunSettings(): {name} must be a positive number, got {v!r}")

        for name in ("rate_m_s", "gauge_m", "dt_s", "width_m", "height_m"):
            positive(name)
        for name in ("max_strain", "ramp_strain", "target_strain", "row_strain"):
            positive(name, allow_none=False)
        if not (isinstance(self.stop_fraction, (int, float)) and 0 < self.stop_fraction < 1):
            raise InputError(f"RunSettings(): stop_fraction must be in (0, 1), got {self.stop_fraction!r}")
        if not (isinstance(self.safety, (int, float)) and 0 < self.safety <= 1):
            raise InputError(f"RunSettings(): safety must be in (0, 1], got {self.safety!r}")
        for name in ("nout", "nevery", "max_chunks"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 1):
                raise InputError(f"RunSettings(): {name} must be a positive integer, got {v!r}")
        for name in ("chunk_rows", "min_chunk_steps"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 1):
                raise InputError(f"RunSettings(): {name} must be a positive integer, got {v!r}")
        for name in ("dump_every", "bond_dump_every", "restart_every_chunks"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise InputError(f"RunSettings(): {name} must be an integer >= 0, got {v!r}")
        if self.nout is not None and self.nevery is not None and self.nout % self.nevery:
            raise InputError(f"RunSettings(): nevery ({self.nevery}) must divide nout ({self.nout})")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# ----------------------------------------------------------------------------- records
@dataclass(frozen=True)
class RunRecord:
    """What a driver run produced: the time series (pandas DataFrame) and its facts.
    Under MPI only rank 0's record holds the series (the others get an empty one)."""

    protocol: str
    run_dir: Path
    timeseries: Any  #: pandas.DataFrame
    info: Mapping[str, Any]
    timestep: ts.TimestepReport = field(repr=False)


def read_timeseries(path: str | os.PathLike, *, initial_bonds: tuple[float, float, float] | None = None):
    """The time series of a run (timeseries.txt from fix ave/time) as a DataFrame.

    Column names carry their units (``time_s``, ``stress_pa``...); ``step`` is the
    last step of each averaging window. Repeated steps (a resumed run appends) keep
    the last occurrence. Adds broken_1..3 (bonds broken per bond type) when
    ``initial_bonds`` is given, stored_energy_j (1/2 force_top_n disp_m, the secant
    estimate of the energy stored in the specimen and its plate contacts),
    ke_ratio (ke_j / stored_energy_j) and imbalance (|F_top - F_bottom| / their mean).
    """
    import numpy as np
    import pandas as pd

    p = Path(path)
    if not p.is_file():
        raise InputError(f"read_timeseries(): {p} does not exist")
    names = ["step", *SERIES_COLUMNS]
    df = pd.read_csv(p, sep=r"\s+", comment="#", header=None, names=names, engine="python")
    df = df.drop_duplicates(subset="step", keep="last").sort_values("step").reset_index(drop=True)
    df["step"] = df["step"].astype(np.int64)
    if initial_bonds is not None:
        for k in (1, 2, 3):
            df[f"broken_{k}"] = np.rint(initial_bonds[k - 1] - df[f"bonds_{k}"]).astype(np.int64)
        df["broken_total"] = df["broken_1"] + df["broken_2"] + df["broken_3"]
    df["stored_energy_j"] = 0.5 * df["force_top_n"] * df["disp_m"]
    with np.errstate(divide="ignore", invalid="ignore"):
        df["ke_ratio"] = np.where(df["stored_energy_j"] > 0,
                                  df["ke_j"] / df["stored_energy_j"], np.nan)
        mean = 0.5 * (df["force_top_n"] + df["force_bottom_n"])
        df["imbalance"] = np.where(mean.abs() > 0,
                                   (df["force_top_n"] - df["force_bottom_n"]).abs() / mean.abs(),
                                   np.nan)
    return df


# ----------------------------------------------------------------------------- the driver
class _Progress:
    def __init__(self, total: int, enabled: bool, desc: str):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", desc=desc, dynamic_ncols=True,
                            file=sys.stderr, initial=0)

    def update(self, n: int, **post: Any) -> None:
        if self.bar is not None:
            self.bar.update(n)
            self.bar.set_postfix(post, refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


_RESTART = re.compile(r"restart\.(\d+)")
#: LAMMPS writes restarts under this prefix; the driver renames a finished one to
#: restart.<step> (a half-written restart never carries the name a resume reads)
PARTIAL_RESTART = ".restart-partial"
#: files of a run folder that a run writes (removed by overwrite; a model folder or a
#: sweep's section.json beside them is left alone)
RUN_FILES = ("run.json", "results.json", "timeseries.txt", "timeseries.csv",
             "broken_bonds.txt", "particles.lammpstrj", "bonds.dump", "log.lammps",
             "geometry0.in", "gauge0.in", "restart_state.json", "mass_factors.txt",
             CHECKED_COEFF_FILE, "report.html")
LOCK_FILE = ".hmadem-run.lock"
#: the start-geometry files a resumed run includes: their only lines
_GEOMETRY_FILES = {
    "geometry0.in": ("R", "x_min0", "x_max0", "y_min0", "y_max0", "n_spec",
                     "bonds1_0", "bonds2_0", "bonds3_0", "body_extent_m"),
    "gauge0.in": ("L_v0", "L_h0"),
}


def _restarts(run_dir: Path) -> list[tuple[Path, int]]:
    """The binary restarts ``restart.<step>`` in ``run_dir``, newest first."""
    found = [(f, int(m.group(1))) for f in run_dir.glob("restart.*")
             if (m := _RESTART.fullmatch(f.name)) and f.is_file()]
    return sorted(found, key=lambda fs: -fs[1])


def _latest_restart(run_dir: Path) -> tuple[Path, int] | None:
    """The newest binary restart ``restart.<step>`` in ``run_dir`` and its step."""
    found = _restarts(run_dir)
    return found[0] if found else None


def _prune_restarts(run_dir: Path, keep: int = 2) -> None:
    """Delete all but the ``keep`` newest restart files (rank 0)."""
    for f, _ in _restarts(run_dir)[keep:]:
        try:
            f.unlink()
        except OSError:
            pass


def _publish_restart(run_dir: Path, step: int) -> bool:
    """Move the restart LAMMPS finished at ``step`` into place: flush it to disk and
    rename it ``restart.<step>`` (rank 0). False if there is none to move."""
    tmp = run_dir / f"{PARTIAL_RESTART}.{int(step)}"
    if not tmp.is_file() or tmp.stat().st_size == 0:
        return False
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(tmp, run_dir / f"restart.{int(step)}")
    return True


def _probe_restart(path: Path, plugin: Path | None = None) -> str | None:
    """None if serial LAMMPS reads the restart ``path``, else its error line. Runs
    ``lmp`` in a child process without the MPI launcher's environment, so every rank
    of an MPI run gets the same answer and a bad file cannot hang the ranks. A run of
    the hmadem/pfc bond style names it in its restarts: ``plugin`` is loaded first."""
    import subprocess

    from .engine import lmp_executable

    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("PMI_", "PMIX_", "HYDRA_", "MPIR_", "OMPI_", "MPI_LOCAL"))}
    try:
        proc = subprocess.run([lmp_executable(), "-nocite", "-log", "none"],
                              input=(f"plugin load {check_path(str(plugin), 'plugin path')}\n"
                                     if plugin else "")
                              + f"read_restart {check_path(str(path), 'restart file')}\n",
                              capture_output=True, text=True, env=env, timeout=600)
    except (OSError, subprocess.SubprocessError) as exc:
        return f"cannot run lmp to read it: {exc}"
    if proc.returncode == 0:
        return None
    lines = [ln for ln in (proc.stdout + proc.stderr).splitlines() if "ERROR" in ln]
    return lines[0].strip() if lines else f"lmp exited with code {proc.returncode}"


def _good_restart(run_dir: Path, rank0: bool, plugin: Path | None = None
                  ) -> tuple[tuple[Path, int] | None, list[str]]:
    """The newest restart LAMMPS can read, and what was wrong with the newer ones
    (those are renamed ``.corrupt-restart.<step>`` by rank 0, so no later resume tries
    them again)."""
    skipped = []
    for path, step in _restarts(run_dir):
        why = _probe_restart(path, plugin)
        if why is None:
            return (path, step), skipped
        skipped.append(f"{path.name}: {why}")
        if rank0:
            try:
                os.replace(path, run_dir / f".corrupt-{path.name}")
            except OSError:
                pass
    return None, skipped


def _check_geometry_file(path: Path) -> None:
    """A resumed run includes ``geometry0.in`` / ``gauge0.in`` of the run folder: they
    must hold only ``variable NAME equal NUMBER`` lines for the names the deck wrote."""
    names = _GEOMETRY_FILES[path.name]
    if not path.is_file():
        raise InputError(f"resume: {path} is missing (the run that wrote the restart "
                         "keeps its start geometry there); start the run again")
    try:
        text = path.read_text("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"resume: cannot read {path}: {exc}") from exc
    seen = set()
    for n, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip():
            continue
        words = raw.split()
        ok = (len(words) == 4 and words[0] == "variable" and words[1] in names
              and words[2] == "equal" and number_text(words[3]) is not None
              and words[1] not in seen)
        if not ok:
            raise InputError(f"resume: {path}, line {n}: expected 'variable NAME equal NUMBER' "
                             f"with NAME one of {', '.join(names)} (once each), got {raw[:120]!r}")
        seen.add(words[1])
    missing = [k for k in names if k not in seen]
    if missing:
        raise InputError(f"resume: {path} lacks {', '.join(missing)}; start the run again")


def _truncate_after(path: Path, step: int, kind: str) -> None:
    """Drop output lines written after ``step`` (rank 0, before a resume appends).
    Lines that do not start with a step number are dropped too (a torn last line)."""
    if not path.is_file():
        return

    def step_of(ln: str) -> int | None:
        s = ln.split()
        try:
            return int(float(s[0])) if s else None
        except ValueError:
            return None

    lines = path.read_text(errors="replace").splitlines(keepends=True)
    out = []
    if kind == "series":
        for ln in lines:
            k = step_of(ln)
            if ln.startswith("#") or not ln.split() or (k is not None and k <= step):
                out.append(ln)
    elif kind == "broken":
        out = [ln for ln in lines if not ln.split() or ln.startswith("#")
               or ((k := step_of(ln)) is not None and k <= step)]
    elif kind == "dump":  # frames start with ITEM: TIMESTEP
        keep = True
        for i, ln in enumerate(lines):
            if ln.startswith("ITEM: TIMESTEP"):
                k = step_of(lines[i + 1]) if i + 1 < len(lines) else None
                keep = k is not None and k <= step
            if keep:
                out.append(ln)
    if out and not out[-1].endswith("\n"):
        out = out[:-1]
    from ..io import atomic_file

    with atomic_file(path) as fh:
        fh.write("".join(out))


def _clear_run_files(run_dir: Path) -> None:
    """What ``overwrite`` removes: the files an earlier run wrote, its restarts above
    all (a later resume would start from another run's state)."""
    for name in RUN_FILES:
        (run_dir / name).unlink(missing_ok=True)
    for f in run_dir.iterdir():
        if (_RESTART.fullmatch(f.name) or f.name.startswith((PARTIAL_RESTART, ".corrupt-restart."))) \
                and f.is_file():
            f.unlink()


class RunFolderLock:
    """An exclusive lock on a run folder (``flock`` of ``.hmadem-run.lock``), held
    while a run writes there; a second run on the same folder is refused. The kernel
    drops it when the process ends, however it ends."""

    def __init__(self, run_dir: Path):
        import fcntl

        self.path = run_dir / LOCK_FILE
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                holder = os.pread(self.fd, 64, 0).decode("ascii", "replace").strip()
            except OSError:
                holder = ""
            os.close(self.fd)
            raise InputError(f"run folder {run_dir} is in use by another hmadem run"
                             f"{f' (pid {holder})' if holder else ''}; wait for it to end or "
                             "use another folder") from None
        try:  # the holder's pid, for the message above (a full disk may refuse it)
            os.ftruncate(self.fd, 0)
            os.pwrite(self.fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:
            pass

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def _resume_coeffs(run_dir: Path, prior: Mapping[str, Any], coeffs) -> Path | None:
    """The coefficient override of a resumed run: only the one the caller gives, and
    it must be the file the run started with (run.json names it; a path read from a
    run folder is never used by itself)."""
    recorded = prior.get("coeffs_override")
    if recorded is not None and not isinstance(recorded, str):
        raise InputError(f"resume: {run_dir / 'run.json'}: coeffs_override must be a path or "
                         f"null, got {recorded!r}")
    given = None if coeffs is None else Path(coeffs).resolve()
    if recorded is None and given is None:
        return None
    if recorded is None:
        raise InputError(f"resume: {run_dir} ran with the model's own coeffs.in, not {given}; "
                         "resume it without a coefficient override")
    if given is None:
        raise InputError(f"resume: {run_dir} ran with the coefficient override {recorded}; "
                         "give that file again (--coeffs) to resume")
    if given != Path(recorded).resolve():
        raise InputError(f"resume: {run_dir} ran with the coefficient override {recorded}, "
                         f"not {given}")
    return given


def _check_extra_vars(extra: Any, reserved: set[str], what: str) -> dict[str, str]:
    """Extra deck variables: token names the driver does not set itself, plain
    finite numbers as values (they reach LAMMPS)."""
    if extra is None:
        return {}
    if not isinstance(extra, Mapping):
        raise InputError(f"{what} must map deck variable names to numbers, got {extra!r}")
    out = {}
    for k, v in extra.items():
        check_token(k, f"{what}: deck variable name")
        if k in reserved:
            raise InputError(f"{what}: {k!r} is set by the driver itself and cannot be given")
        text = _fmt(v) if is_number(v) else v
        if number_text(text) is None:
            raise InputError(f"{what}: the value of {k!r} must be a finite number, got {v!r}")
        out[k] = text
    return out


#: deck variables the driver sets (never from extra_vars)
_DRIVER_VARIABLES = {"data", "coeffs", "out", "dt", "decks", "thickness", "width", "height",
                     "nout", "nevery", "nchunk", "dump_every", "bond_dump_every",
                     "restart_every", "rate_m_s", "ramp_strain", "max_strain",
                     "stop_fraction", "max_chunks", "mass_file", "target_strain", "gauge_m",
                     "restart", "work0_j", "driver", "restart_name", "protocol", "resuming",
                     "scaling", "stop_rule", "log"}


def _prior_run(run_dir: Path, protocol: str) -> dict[str, Any]:
    """run.json of a run to resume, checked."""
    rj = run_dir / "run.json"
    if not rj.is_file():
        raise InputError(f"resume: {run_dir} has no run.json; start the run without --resume")
    prior = read_json_object(rj, "resume: run record")
    if prior.get("protocol") != protocol:
        raise InputError(f"resume: {run_dir} holds a {prior.get('protocol')!r} run, not {protocol!r}")
    for key, kind in (("settings", Mapping), ("model_dir", str), ("timestep_report", Mapping)):
        if not isinstance(prior.get(key), kind):
            raise InputError(f"resume: {rj}: {key} is missing or of the wrong type; start the "
                             "run again")
    positive_number(prior.get("dt_s"), f"resume: {rj}: dt_s", "s")
    return prior


def _update_record(run_dir: Path, **changes: Any) -> None:
    """Rewrite fields of run.json (rank 0), keeping the rest."""
    from ..io import write_json

    f = run_dir / "run.json"
    try:
        record = json.loads(f.read_text())
    except (OSError, ValueError):
        return
    record.update(changes)
    write_json(f, record)


def run_protocol(
    protocol: str,
    model_dir: str | os.PathLike,
    run_dir: str | os.PathLike,
    settings: RunSettings = RunSettings(),
    *,
    resume: bool = False,
    coeffs: str | os.PathLike | None = None,
    overwrite: bool = False,
    extra_vars: Mapping[str, Any] | None = None,
    on_chunk: Callable[[dict[str, float]], None] | None = None,
) -> RunRecord:
    """Run ``protocol`` (uniaxial, modulus, idt) on the model in ``model_dir`` and
    write everything to ``run_dir`` (see the module docstring).

    ``coeffs`` replaces the model's coeffs.in (the quasi-elastic sweep). ``resume``
    continues from the newest readable restart in ``run_dir`` with the settings stored
    in its run.json (a run started with ``coeffs`` needs the same ``coeffs`` again).
    ``overwrite`` allows an existing, non-empty ``run_dir`` and removes what an earlier
    run wrote there. ``extra_vars``: further deck variables, numbers only.

    The model's coefficient file is parsed strictly
    (:func:`hmadem.lmp.coeffs.read_coefficient_file`) and LAMMPS gets only the
    commands rebuilt from its numbers (``RUN_DIR/coeffs.checked.in``). The run folder
    is locked while the run writes there; run.json's ``status`` says ``running``,
    ``done``, ``failed`` or ``interrupted``.
    """
    if protocol not in PROTOCOLS:
        raise InputError(f"run_protocol(): protocol must be one of {PROTOCOLS}, got {protocol!r}")
    if not isinstance(settings, RunSettings):
        raise InputError(f"run_protocol(): settings must be a RunSettings, got {type(settings).__name__}")
    t_start = time.perf_counter()
    rank0 = mpi_rank() == 0
    run_dir = Path(run_dir).resolve()
    check_path(str(run_dir), "run folder")
    if run_dir.exists() and not run_dir.is_dir():
        raise InputError(f"run folder {run_dir} is a file, not a folder")
    prior: dict[str, Any] = {}
    if resume:
        prior = _prior_run(run_dir, protocol)
        if _latest_restart(run_dir) is None:
            raise InputError(f"resume: {run_dir} has no restart file yet; start the run again")
        keep_progress = settings.progress
        try:
            settings = RunSettings(**prior["settings"])
        except TypeError as exc:
            raise InputError(f"resume: {run_dir / 'run.json'}: settings: {exc}") from None
        settings = replace(settings, progress=keep_progress)
        model_dir = prior["model_dir"]
        coeffs = _resume_coeffs(run_dir, prior, coeffs)
        extra_vars = prior.get("extra_vars") or extra_vars
    elif (mpi_rank() == 0 and run_dir.is_dir()  # the other ranks would see rank 0's files
          and any(f.name != LOCK_FILE for f in run_dir.iterdir()) and not overwrite):
        raise InputError(f"run folder {run_dir} exists and is not empty; choose another, "
                         "pass overwrite, or resume")
    extra_vars = _check_extra_vars(extra_vars, _DRIVER_VARIABLES,
                                   "resume: run.json extra_vars" if resume else "extra_vars")
    model = ModelFolder(model_dir, coeffs=coeffs)
    checked = model.checked_coefficients()  # before anything is written
    made = not run_dir.exists()
    run_dir.mkdir(parents=True, exist_ok=True)
    lock = None
    try:
        lock = RunFolderLock(run_dir) if rank0 else None
        return _run_locked(protocol, model, checked, run_dir, settings, resume=resume,
                           overwrite=overwrite, prior=prior, extra_vars=extra_vars,
                           coeffs_override=coeffs, on_chunk=on_chunk, t_start=t_start)
    except BaseException:
        if made and rank0 and all(f.name == LOCK_FILE for f in run_dir.iterdir()):
            import shutil

            shutil.rmtree(run_dir, ignore_errors=True)  # a failed run leaves no empty folder
        raise
    finally:
        if lock is not None:
            lock.release()


def _run_locked(protocol: str, model: ModelFolder, checked, run_dir: Path, settings: RunSettings,
                *, resume: bool, overwrite: bool, prior: Mapping[str, Any],
                extra_vars: Mapping[str, str], coeffs_override, on_chunk, t_start: float
                ) -> RunRecord:
    import numpy as np

    from .engine import Engine

    rank0 = mpi_rank() == 0
    decks = decks_dir()
    restart_from: tuple[Path, int] | None = None
    if resume:
        plugin = None
        if model.bond_model == "pfc":
            from .plugin import ensure_plugin

            plugin = ensure_plugin()
        restart_from, skipped = _good_restart(run_dir, rank0, plugin)
        if restart_from is None:
            raise InputError(f"resume: no restart in {run_dir} can be read "
                             f"({'; '.join(skipped)}); start the run again")
        if skipped and rank0:
            print(f"hmadem: {'; '.join(skipped)}; resuming from {restart_from[0].name} "
                  "instead", file=sys.stderr, flush=True)
        for name in _GEOMETRY_FILES:
            _check_geometry_file(run_dir / name)
    elif overwrite and rank0:
        _clear_run_files(run_dir)

    # ---- time step (identical on every rank: deterministic Lanczos start vector)
    arrays = model.arrays()
    springs = model.springs(checked.text())
    if resume:
        try:
            rep = ts.TimestepReport(**{k: v for k, v in prior["timestep_report"].items()
                                       if k in ts.TimestepReport.__dataclass_fields__},
                                    mass_factors=np.ones(arrays.n_atoms))
        except TypeError as exc:
            raise InputError(f"resume: {run_dir / 'run.json'}: timestep_report: {exc}") from None
        dt = float(prior["dt_s"])
    else:
        rep = ts.critical_timestep(arrays, springs, safety=settings.safety,
                                   density_scaling=settings.density_scaling,
                                   max_factor=(math.inf if settings.mass_factor_max is None
                                               else settings.mass_factor_max))
        dt = settings.dt_s if settings.dt_s is not None else rep.dt_s
        dt = float(f"{dt:.6g}")
        ts.check_timestep(dt, rep, allow_unstable=settings.allow_unstable)

    # ---- output layout and deck variables
    mob = arrays.mobile
    y = arrays.positions[mob, 1]
    h0 = settings.height_m or float(y.max() - y.min() + 2 * arrays.radii[mob].max())
    rate = settings.rate_m_s or DEFAULT_RATE_M_S[protocol]
    if settings.nout is None:
        nout = max(20, int(round(settings.row_strain * h0 / rate / dt)))
        if protocol == "modulus":  # at least ~100 rows per cycle
            cycle = math.pi * settings.target_strain * h0 / rate
            nout = min(nout, max(20, int(cycle / dt / 100)))
        nout = int(math.ceil(nout / 10.0) * 10)
    else:
        nout = settings.nout
    nevery = settings.nevery or max(1, nout // 10)
    if nout % nevery:
        raise InputError(f"nevery ({nevery}) must divide nout ({nout})")
    chunk_rows = settings.chunk_rows or max(1, math.ceil(settings.min_chunk_steps / nout))
    nchunk = nout * chunk_rows
    restart_every = nchunk * settings.restart_every_chunks
    mass_file = run_dir / "mass_factors.txt"
    coeffs_file = run_dir / CHECKED_COEFF_FILE
    variables: dict[str, Any] = {
        "data": model.data_path, "coeffs": coeffs_file, "out": run_dir, "dt": dt,
        "decks": decks, "thickness": model.thickness_m,
        "width": settings.width_m or _load_width(protocol, model), "height": settings.height_m or 0,
        "nout": nout, "nevery": nevery, "nchunk": nchunk,
        "dump_every": settings.dump_every, "bond_dump_every": settings.bond_dump_every,
        "restart_every": restart_every, "rate_m_s": rate,
        "ramp_strain": settings.ramp_strain, "max_strain": settings.max_strain,
        "stop_fraction": settings.stop_fraction,
        "max_chunks": settings.max_chunks or 0,
        "mass_file": mass_file if (settings.density_scaling and not resume) else "none",
    }
    if protocol == "modulus":
        variables["target_strain"] = settings.target_strain
    if protocol == "idt":
        variables["gauge_m"] = settings.gauge_m or 0
    if restart_from is not None:
        variables["restart"] = restart_from[0]
        variables["work0_j"] = _recalled_work(run_dir, restart_from[1])
    bond_model = model.bond_model
    variables["bond_model"] = bond_model
    if bond_model == "pfc":
        from .plugin import ensure_plugin

        variables["plugin"] = ensure_plugin()
    variables.update(extra_vars)
    deck_cmd = _deck_command(protocol, decks, {k: v for k, v in variables.items()
                                               if k not in ("restart",)})

    if rank0:
        from ..io import atomic_file, write_json

        with atomic_file(coeffs_file) as fh:
            fh.write(checked.text())
        if settings.density_scaling and not resume:
            ts.write_mass_factors(mass_file, arrays, rep.mass_factors)
        if resume and restart_from is not None:
            step0 = restart_from[1]
            _truncate_after(run_dir / "timeseries.txt", step0, "series")
            _truncate_after(run_dir / "instant.txt", step0, "series")
            _truncate_after(run_dir / "broken_bonds.txt", step0, "broken")
            _truncate_after(run_dir / "particles.lammpstrj", step0, "dump")
            _truncate_after(run_dir / "bonds.dump", step0, "dump")
            _update_record(run_dir, status="running", resumed_from_step=step0,
                           coeffs_override=None if coeffs_override is None else str(model.coeff_path))
        if not resume:
            write_json(run_dir / "run.json", {
                "protocol": protocol, "status": "running", "model_dir": str(model.path),
                "coeffs_override": str(model.coeff_path) if coeffs_override is not None else None,
                "extra_vars": dict(extra_vars),
                "settings": settings.to_dict(), "dt_s": dt,
                "timestep_report": rep.to_dict(), "deck_variables": {k: str(v) for k, v in variables.items()},
                "equivalent_deck_command": deck_cmd,
                **({"broken_columns": list(PFC_BROKEN_COLUMNS)} if bond_model == "pfc" else {}),
            })

    # ---- LAMMPS
    log = run_dir / "log.lammps"
    engine = Engine(log=None)
    info: dict[str, Any] = {}
    stopped_by = "max_chunks"
    steps_done = 0
    loop_time = 0.0
    last_step = restart_from[1] if restart_from else 0
    try:
        engine.log = check_path(str(log), "LAMMPS log path")
        engine.command(f"log {engine.log}" + (" append" if resume else ""))
        # LAMMPS writes restarts under a temporary name; _publish_restart renames them
        for name, value in {**variables, "restart_name": PARTIAL_RESTART}.items():
            check_token(name, "deck variable name")
            engine.command(f"variable {name} index {check_path(_fmt(value), f'deck variable {name}')}")
        engine.command("variable driver index 1")
        engine.command(f"include {check_path(str(decks / f'in.{protocol}'), 'deck path')}")
        n_chunks = int(engine.scalar("v_n_chunks"))
        h0 = engine.scalar("v_H0")
        width = engine.scalar("v_W")
        bonds0 = tuple(engine.scalar(f"v_bonds{k}_0") for k in (1, 2, 3))
        natoms0 = engine.natoms()
        step_start = int(engine.thermo("step"))
        deck_values = {}
        for name in INFO_VARIABLES:
            try:  # LAMMPS raises a bare Exception for an undefined variable
                value = engine.lmp.extract_variable(name)
            except Exception:
                continue
            if value is not None:
                deck_values[name] = float(value)
        info.update({"deck": deck_values})
        info.update({"height_m": h0, "width_m": width, "initial_bonds": list(bonds0),
                     "natoms": natoms0, "nout": nout, "nevery": nevery, "nchunk": nchunk,
                     "n_chunks_max": n_chunks, "rate_m_s": rate, "nprocs": engine.nprocs,
                     "restart_every_steps": restart_every,
                     "resumed_from_step": restart_from[1] if restart_from else None,
                     "lammps_version": int(engine.lmp.version())})
        progress = settings.progress if settings.progress is not None else sys.stderr.isatty()
        bar = _Progress(n_chunks * nchunk, bool(progress) and rank0, protocol)
        bar.update(step_start)

        state = _StopState(ke_floor=0.5 * engine.scalar("v_M_spec") * rate ** 2)
        if resume:
            state.restore(run_dir / "timeseries.txt", restart_from[1] if restart_from else 0,
                          nchunk, settings.ramp_strain)
        first = True
        chunk_index = step_start // nchunk
        while chunk_index < n_chunks:
            t0 = time.perf_counter()
            try:
                engine.command(f"run {nchunk}" if first else f"run {nchunk} pre no post no")
            except EngineError as exc:
                raise _diagnose(exc, state) from exc
            loop_time += time.perf_counter() - t0
            first = False
            chunk_index += 1
            steps_done += nchunk
            row = {name: float(engine.lmp.extract_fix("series", 0, 1, i))
                   for name, i in _COL.items()}
            row["step"] = int(engine.thermo("step"))
            last_step = row["step"]
            natoms = engine.natoms()
            if rank0 and restart_every and row["step"] % restart_every == 0:
                _remember(run_dir, row["step"], engine.scalar("v_work_j"))
                _publish_restart(run_dir, row["step"])
                _prune_restarts(run_dir)
            verdict = state.update(row, bonds0, natoms, natoms0, settings, protocol)
            bar.update(nchunk, strain=f"{row['strain_plate']:.3e}",
                       stress_MPa=f"{row['stress_pa'] / 1e6:.4g}", broken=int(state.broken))
            if on_chunk is not None:
                on_chunk(row)
            if verdict:
                stopped_by = verdict
                break
        bar.close()
        # exact intact-bond counts at the end (the series rows are window averages)
        bonds_end = [engine.scalar(f"v_bonds_{k}") for k in (1, 2, 3)]
        info["broken_bonds_end"] = {name: int(round(b0 - b)) for name, b0, b in
                                    zip(("aggregate", "matrix", "interface"), bonds0, bonds_end)}
        info["broken_bonds_end"]["total"] = int(sum(info["broken_bonds_end"].values()))
        if bond_model == "pfc":
            info["broken_bonds_by_mode"] = _pfc_modes(engine)
        info["atoms_lost"] = int(natoms0 - engine.natoms())
        info.update({"stopped_by": stopped_by, "steps": int(engine.thermo("step")),
                     "steps_this_session": steps_done, "peak_stress_pa_live": state.peak})
    except BaseException as exc:
        if rank0:
            interrupted = isinstance(exc, (KeyboardInterrupt, SystemExit))
            first_line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            latest = _latest_restart(run_dir)
            _update_record(run_dir, status="interrupted" if interrupted else "failed",
                           error=("interrupted (Ctrl-C or SIGTERM)" if interrupted else
                                  f"{type(exc).__name__}: {first_line}"[:500]),
                           last_step=last_step,
                           latest_restart=latest[0].name if latest else None)
        raise
    finally:
        engine.close()

    wall = time.perf_counter() - t_start
    # rank 0 wrote the file and reads it back; the other ranks must not read a file
    # that rank 0 may not have flushed yet: they return an empty series
    if rank0:
        df = read_timeseries(run_dir / "timeseries.txt", initial_bonds=bonds0)
    else:
        import pandas as pd

        df = pd.DataFrame(columns=["step", *SERIES_COLUMNS])
    info.update({
        "run_time_s": wall, "lammps_loop_time_s": loop_time,
        "particle_steps_per_s": (natoms0 * steps_done / loop_time) if loop_time > 0 else None,
        "dt_s": dt, "timestep": rep.to_dict(),
    })
    if rank0:
        from ..io import atomic_file

        with atomic_file(run_dir / "timeseries.csv") as fh:
            df.to_csv(fh, index=False, float_format="%.12g")
        _update_record(run_dir, status="done", info=info, error=None)
    return RunRecord(protocol, run_dir, df, info, rep)


def _remember(run_dir: Path, step: int, work: float) -> None:
    """Keep the plate work at each restart step (a resumed run continues the sum)."""
    from ..io import write_json

    f = run_dir / "restart_state.json"
    try:
        data = json.loads(f.read_text()) if f.is_file() else {}
    except (OSError, ValueError):
        data = {}
    if not isinstance(data, dict):
        data = {}
    data[str(int(step))] = {"work_j": float(work)}
    write_json(f, data)


def _recalled_work(run_dir: Path, step: int) -> float:
    f = run_dir / "restart_state.json"
    if f.is_file():
        data = read_json_object(f, "resume: restart record")
        entry = data.get(str(int(step)))
        if entry is not None:
            work = entry.get("work_j") if isinstance(entry, Mapping) else None
            if not is_number(work):
                raise InputError(f"resume: {f}: work_j of step {step} must be a finite "
                                 f"number, got {work!r}")
            return float(work)
    return 0.0


def _pfc_modes(engine) -> dict[str, dict[str, int]]:
    """Broken hmadem/pfc bonds by bond type and mode (the style's own count)."""
    from .plugin import BREAK_MODES

    vec = engine.lmp.extract_compute("pfc_bonds", 0, 1)
    return {name: {mode: int(round(vec[4 * t + k])) for k, mode in enumerate(BREAK_MODES, 1)}
            for t, name in enumerate(("aggregate", "matrix", "interface"))}


def _load_width(protocol: str, model: ModelFolder) -> float:
    """The load-bearing width the deck divides by when the user gave none: a dogbone's
    neck in direct tension, else 0 (the deck's area-equivalent width)."""
    if protocol != "tension":
        return 0.0
    w = model.geometry.get("neck_width_m")
    if not (isinstance(w, (int, float)) and math.isfinite(w) and w > 0):
        raise InputError(f"tension: {model.path} is not a dogbone model (no neck_width_m in "
                         "model.json); build one with hmadem.assembly.tension.dogbone, or give "
                         "width_m")
    return float(w)


def _deck_command(protocol: str, decks: Path, variables: Mapping[str, Any]) -> str:
    parts = ["lmp", "-in", str(decks / f"in.{protocol}")]
    for k, v in variables.items():
        parts += ["-var", k, _fmt(v)]
    return " ".join(parts)


class _StopState:
    """The stop rule of loop.in, applied between chunks (identical decisions)."""

    def __init__(self, ke_floor: float = 0.0) -> None:
        self.peak = 0.0
        self.broken = 0.0
        self.spalled = 0  #: disks lost from a failing specimen (see update)
        self.ke_floor = ke_floor  #: M v^2 / 2, J

    def restore(self, series: Path, step: int, nchunk: int, ramp_strain: float) -> None:
        """The peak so far from the chunk-end rows up to ``step`` (resume)."""
        import numpy as np

        if not series.is_file():
            return
        df = read_timeseries(series)
        rows = df[(df["step"] <= step) & (df["step"] % nchunk == 0)]
        rows = rows[rows["strain_plate"] > 2.0 * ramp_strain]
        if len(rows):
            self.peak = max(self.peak, float(np.minimum(rows["stress_top_pa"],
                                                        rows["stress_bottom_pa"]).max()))

    def update(self, row: Mapping[str, float], bonds0, natoms: int, natoms0: int,
               settings: RunSettings, protocol: str) -> str | None:
        ke, f, w = row["ke_j"], row["force_top_n"], row["work_j"]
        s = min(row["stress_top_pa"], row["stress_bottom_pa"])
        if not all(math.isfinite(v) for v in (ke, f, w, s)):
            raise RunError(
                f"blow-up at step {row['step']}: non-finite kinetic energy or plate force "
                f"(KE = {ke}, F = {f}); the time step is unstable or a parameter is wrong"
            )
        self.broken = sum(bonds0) - (row["bonds_1"] + row["bonds_2"] + row["bonds_3"])
        if ke > 2.0 * w and ke > self.ke_floor:
            raise RunError(
                f"blow-up at step {row['step']}: kinetic energy runaway, KE = {ke:.4g} J "
                f"exceeds twice the work done by the plate ({w:.4g} J): energy is being "
                "created, the time step is unstable (lower dt or the safety factor)"
            )
        if s > self.peak and row["strain_plate"] > 2.0 * settings.ramp_strain:
            self.peak = s
        if natoms < natoms0:
            lost = natoms0 - natoms
            if self.broken > 0 and s < 0.95 * self.peak:
                return "atoms_lost_after_peak"
            # a failing specimen spalls: a few disks whose bonds broke fly off its free
            # sides near the peak. That is not a blow-up; many lost disks, or lost disks
            # with no bond broken, are.
            if not (self.broken > 0 and lost <= max(SPALL_LIMIT * natoms0, 2)):
                raise RunError(
                    f"blow-up at step {row['step']}: {lost} atom(s) left the box before the "
                    "peak (particles flying off: unstable time step or far too fast loading)"
                )
            self.spalled = lost
        if row["strain_plate"] >= settings.max_strain:
            return "max_strain"
        if (protocol != "modulus" and self.broken > 0
                and s < settings.stop_fraction * self.peak):
            return "peak"
        return None


def _diagnose(exc: EngineError, state: _StopState) -> EngineError:
    msg = str(exc)
    for key, why in (("Lost atoms", "atoms left the box"),
                     ("Bond atoms", "bonded atoms flew apart beyond the communication cutoff"),
                     ("Out of range atoms", "atoms moved out of range"),
                     ("Non-numeric atom coords", "positions became NaN"),
                     ("nan", "a value became NaN")):
        if key in msg:
            return RunError(f"blow-up: {why} (LAMMPS: {msg.splitlines()[0]}); the time step is "
                            "unstable or the loading far too fast", log_tail=exc.log_tail)
    return exc
