"""The driver's decisions between chunks: the stop rule of lammps_inputs/loop.in
(identical decisions), blow-up diagnosis, and the progress bar."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, Mapping

from ..errors import EngineError, RunError
from .runfolder import read_timeseries

__all__ = ["SPALL_LIMIT", "Progress", "StopState", "diagnose"]

#: fraction of the disks a failing specimen may shed (spalling) before the peak
#: without the run being called a blow-up (1 %: the "columns" lattice sheds the end
#: segments of its edge columns, 8 of 1,454 disks, at 99 % of the peak)
SPALL_LIMIT = 0.01


class StopState:
    """The stop rule of loop.in, applied between chunks (identical decisions).

    ``ke_floor``: M v^2 / 2, J (below it no kinetic-energy runaway is called).
    ``stop_at_peak``: stop once a bond broke and the stress fell below
    ``stop_fraction`` of the peak (False for a load-unload cycle: the deck's
    ``stop_rule 0``)."""

    def __init__(self, ke_floor: float = 0.0, *, stop_at_peak: bool = True) -> None:
        self.peak = 0.0
        self.broken = 0.0
        self.spalled = 0  #: disks lost from a failing specimen (see update)
        self.ke_floor = ke_floor
        self.stop_at_peak = stop_at_peak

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

    def _check_energy(self, row: Mapping[str, float], s: float) -> None:
        ke, f, w = row["ke_j"], row["force_top_n"], row["work_j"]
        if not all(math.isfinite(v) for v in (ke, f, w, s)):
            raise RunError(
                f"blow-up at step {row['step']}: non-finite kinetic energy or plate force "
                f"(KE = {ke}, F = {f}); the time step is unstable or a parameter is wrong"
            )
        if ke > 2.0 * w and ke > self.ke_floor:
            raise RunError(
                f"blow-up at step {row['step']}: kinetic energy runaway, KE = {ke:.4g} J "
                f"exceeds twice the work done by the plate ({w:.4g} J): energy is being "
                "created, the time step is unstable (lower dt or the safety factor)"
            )

    def update(self, row: Mapping[str, float], bonds0, natoms: int, natoms0: int,
               settings: Any) -> str | None:
        """The verdict on one chunk-end ``row``: None (go on), "max_strain", "peak" or
        "atoms_lost_after_peak"; RunError on a blow-up."""
        s = min(row["stress_top_pa"], row["stress_bottom_pa"])
        self._check_energy(row, s)
        self.broken = sum(bonds0) - (row["bonds_1"] + row["bonds_2"] + row["bonds_3"])
        if s > self.peak and row["strain_plate"] > 2.0 * settings.ramp_strain:
            self.peak = s
        if natoms < natoms0:
            lost = natoms0 - natoms
            spalling = lost <= max(SPALL_LIMIT * natoms0, 2)
            # a failing specimen spalls: a few disks whose bonds broke fly off its free
            # sides near the peak. That is not a blow-up; many lost disks, or lost disks
            # with no bond broken, are, unless the stress is already below its peak (an
            # edge column of the "columns" lattice splitting off as the specimen fails).
            if self.broken > 0 and (s < 0.95 * self.peak or (not spalling and s < self.peak)):
                return "atoms_lost_after_peak"
            if not (self.broken > 0 and spalling):
                raise RunError(
                    f"blow-up at step {row['step']}: {lost} atom(s) left the box before the "
                    "peak (particles flying off: unstable time step or far too fast loading)"
                )
            self.spalled = lost
        if row["strain_plate"] >= settings.max_strain:
            return "max_strain"
        if self.stop_at_peak and self.broken > 0 and s < settings.stop_fraction * self.peak:
            return "peak"
        return None


def diagnose(exc: EngineError) -> EngineError:
    """A LAMMPS error inside a chunk, named as a blow-up when it is one."""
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


class Progress:
    """A tqdm bar of the steps on stderr (a no-op when not ``enabled``)."""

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
