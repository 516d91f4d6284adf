"""Resuming a run from its folder: the run record to resume, the coefficient override
it ran with, and the newest binary restart LAMMPS can read."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

from ..errors import InputError
from ..safety import check_path
from ..validate import positive_number
from .runfolder import RUN_RECORD, read_json_object, restarts

__all__ = ["good_restart", "prior_run", "probe_restart", "resume_coeffs"]


def probe_restart(path: Path, plugin: Path | None = None) -> str | None:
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


def good_restart(run_dir: Path, rank0: bool, plugin: Path | None = None
                 ) -> tuple[tuple[Path, int] | None, list[str]]:
    """The newest restart LAMMPS can read, and what was wrong with the newer ones
    (those are renamed ``.corrupt-restart.<step>`` by rank 0, so no later resume tries
    them again)."""
    skipped = []
    for path, step in restarts(run_dir):
        why = probe_restart(path, plugin)
        if why is None:
            return (path, step), skipped
        skipped.append(f"{path.name}: {why}")
        if rank0:
            try:
                os.replace(path, run_dir / f".corrupt-{path.name}")
            except OSError:
                pass
    return None, skipped


def resume_coeffs(run_dir: Path, prior: Mapping[str, Any], coeffs) -> Path | None:
    """The coefficient override of a resumed run: only the one the caller gives, and
    it must be the file the run started with (run.json names it; a path read from a
    run folder is never used by itself)."""
    recorded = prior.get("coeffs_override")
    if recorded is not None and not isinstance(recorded, str):
        raise InputError(f"resume: {run_dir / RUN_RECORD}: coeffs_override must be a path or "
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


def prior_run(run_dir: Path, protocol: str) -> dict[str, Any]:
    """run.json of a run to resume, checked."""
    rj = run_dir / RUN_RECORD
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
