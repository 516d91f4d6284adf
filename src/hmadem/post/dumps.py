"""LAMMPS text dumps and the column names of hmadem's tables, read without MDAnalysis.

:func:`index_dump` locates the frames of a ``dump custom`` / ``dump local`` file by its
``ITEM:`` headers only; :func:`read_local_dump` parses the entries of ``dump local``
frames with :func:`pandas.read_csv`. :data:`COLUMN_ALIASES` and :func:`resolve_column`
name the columns the post-processing looks for (used by :mod:`hmadem.post.run`).
"""

from __future__ import annotations

import io
import mmap
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence

if TYPE_CHECKING:
    import pandas as pd

import numpy as np

from ..errors import InputError

__all__ = ["COLUMN_ALIASES", "DumpIndex", "canonical_columns", "dump_kind", "index_dump",
           "looks_numeric", "read_local_dump", "resolve_column"]

#: canonical column -> names accepted in time series and local dumps (first match wins)
COLUMN_ALIASES: dict[str, tuple[str, ...]] = {
    "step": ("step", "timestep", "Step", "time_step"),
    "time_s": ("time_s", "time", "t_s"),
    "strain": ("strain", "strain_plate", "plate_strain", "axial_strain", "strain_yy", "eps_yy",
               "strain_axial"),
    "stress_top_pa": ("stress_top_pa", "top_stress_pa", "sigma_top_pa", "stress_pa",
                      "plate_top_stress_pa", "stress_yy_top_pa"),
    "stress_bottom_pa": ("stress_bottom_pa", "bottom_stress_pa", "sigma_bottom_pa",
                         "plate_bottom_stress_pa", "stress_yy_bottom_pa"),
    "load_n": ("load_n", "force_top_n", "top_force_n", "plate_top_force_n"),
    "load_bottom_n": ("force_bottom_n", "bottom_force_n", "plate_bottom_force_n"),
    "ke_j": ("ke_j", "kinetic_energy_j", "ke"),
    # local dumps
    "id1": ("id1", "batom1", "patom1", "atom1", "i", "c_bprop[1]"),
    "id2": ("id2", "batom2", "patom2", "atom2", "j", "c_bprop[2]"),
    "type": ("type", "btype", "bond_type"),
    "dist_m": ("dist_m", "dist", "distance_m", "r_m"),
    "force_n": ("force_n", "force_x_dist_n_m", "force_normal_n", "force", "f_n", "fmag_n"),
    "fx_n": ("fx_n", "fx"),
    "fy_n": ("fy_n", "fy"),
    "x_m": ("x_m", "x", "xc_m"),
    "y_m": ("y_m", "y", "yc_m"),
}


def resolve_column(columns: Iterable[str], canonical: str, *, required: bool = True,
                   where: str = "table") -> str | None:
    """The name in ``columns`` standing for ``canonical`` (see :data:`COLUMN_ALIASES`)."""
    cols = list(columns)
    for name in COLUMN_ALIASES.get(canonical, (canonical,)):
        if name in cols:
            return name
    if required:
        raise InputError(
            f"{where} has no {canonical!r} column (looked for "
            f"{', '.join(COLUMN_ALIASES.get(canonical, (canonical,)))}); it has: {', '.join(cols)}"
        )
    return None


# ---------------------------------------------------------------- dump headers


@dataclass(frozen=True)
class DumpIndex:
    """Where the frames of a LAMMPS text dump are: steps, entry counts, byte spans."""

    path: Path
    kind: str  #: "atoms" or "entries"
    steps: np.ndarray
    counts: np.ndarray
    columns: tuple[str, ...]
    starts: np.ndarray  #: byte offset of each frame's first data line
    ends: np.ndarray  #: byte offset after each frame's last data line
    box: tuple[float, float, float, float, float, float]  #: first frame's bounds

    def __len__(self) -> int:
        return len(self.steps)


def index_dump(path: str | os.PathLike) -> DumpIndex:
    """Locate the frames of a text dump (``dump custom`` or ``dump local``) by its headers.

    Only the ``ITEM:`` header lines are read (memory-mapped search); the data lines are
    left to MDAnalysis (particles) or :func:`read_local_dump` (entries).
    """
    path = Path(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise InputError(f"index_dump(): cannot open {path}: {exc.strerror}") from exc
    with fh:
        size = os.fstat(fh.fileno()).st_size
        if size == 0:
            raise InputError(f"index_dump(): {path} is empty")
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            if not mm[:14] == b"ITEM: TIMESTEP":
                raise InputError(f"index_dump(): {path} is not a LAMMPS text dump "
                                 "(it does not start with 'ITEM: TIMESTEP')")
            steps, counts, starts, ends = [], [], [], []
            columns: tuple[str, ...] = ()
            kind = ""
            box: tuple[float, ...] = ()
            pos = 0
            while pos < size:
                head_end = pos
                lines = []
                while True:  # header: up to and including the ITEM: ATOMS/ENTRIES line
                    nl = mm.find(b"\n", head_end)
                    if nl < 0:
                        raise InputError(f"index_dump(): {path} ends inside a frame header")
                    line = mm[head_end:nl].decode("ascii", "replace").strip()
                    lines.append(line)
                    head_end = nl + 1
                    if line.startswith("ITEM: ATOMS") or line.startswith("ITEM: ENTRIES"):
                        break
                    if len(lines) > 20:
                        raise InputError(f"index_dump(): malformed frame header in {path} "
                                         f"at byte {pos}")
                try:
                    step = int(lines[1])
                    n = int(lines[3])
                except (IndexError, ValueError) as exc:
                    raise InputError(f"index_dump(): malformed frame header in {path} at "
                                     f"byte {pos}: {lines[:4]}") from exc
                last = lines[-1].split()
                this_kind = "atoms" if last[1] == "ATOMS" else "entries"
                if not kind:
                    kind, columns = this_kind, tuple(last[2:])
                    try:
                        bi = next(i for i, s in enumerate(lines) if s.startswith("ITEM: BOX"))
                        box = tuple(float(v) for ln in lines[bi + 1: bi + 4]
                                    for v in ln.split()[:2])
                    except (StopIteration, ValueError):
                        box = (np.nan,) * 6
                nxt = mm.find(b"ITEM: TIMESTEP", head_end)
                end = size if nxt < 0 else nxt
                steps.append(step)
                counts.append(n)
                starts.append(head_end)
                ends.append(end)
                pos = end
    return DumpIndex(path, kind, np.asarray(steps, dtype=np.int64),
                     np.asarray(counts, dtype=np.int64), columns,
                     np.asarray(starts, dtype=np.int64), np.asarray(ends, dtype=np.int64),
                     tuple(box))  # type: ignore[arg-type]


def looks_numeric(path: Path) -> bool:
    """Whether the first line of a file is whitespace-separated numbers (or it is empty)."""
    try:
        with open(path, "rb") as fh:
            line = fh.readline(4096).split()
    except OSError:
        return False
    try:
        [float(w) for w in line]
    except ValueError:
        return False
    return True


def dump_kind(path: Path) -> str | None:
    """'atoms', 'entries' or None, from the first ~12 lines only."""
    try:
        with open(path, "rb") as fh:
            if fh.read(14) != b"ITEM: TIMESTEP":
                return None
            fh.seek(0)
            for _ in range(12):
                line = fh.readline()
                if line.startswith(b"ITEM: ATOMS"):
                    return "atoms"
                if line.startswith(b"ITEM: ENTRIES"):
                    return "entries"
    except OSError:
        return None
    return None


def read_local_dump(path: str | os.PathLike | DumpIndex, *,
                    frames: Sequence[int] | int | None = None) -> "pd.DataFrame":
    """A ``dump local`` file as one DataFrame with a leading ``step`` column.

    The leading column holds the frame's step; it is named ``frame_step`` instead when
    the entries have a ``step`` column of their own (as the broken-bond dump's break step).

    ``frames``: frame indices to read (negative counts from the end; default all).
    Columns keep the names of the file's ``ITEM: ENTRIES`` line; integer-valued id and
    type columns become integers. An empty frame contributes no rows.
    """
    import pandas as pd

    idx = path if isinstance(path, DumpIndex) else index_dump(path)
    if idx.kind != "entries":
        raise InputError(f"read_local_dump(): {idx.path} is a particle dump, not a dump local")
    sel = range(len(idx)) if frames is None else (
        [frames] if isinstance(frames, (int, np.integer)) else list(frames))
    sel = [int(f) + len(idx) if int(f) < 0 else int(f) for f in sel]
    for f in sel:
        if not 0 <= f < len(idx):
            raise InputError(f"read_local_dump(): frame {f} out of range for {idx.path} "
                             f"({len(idx)} frames)")
    cols = list(idx.columns)
    with open(idx.path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        blob = b"".join(mm[idx.starts[f]: idx.ends[f]] for f in sel if idx.counts[f] > 0)
    if blob.strip():
        df = pd.read_csv(io.BytesIO(blob), sep=r"\s+", header=None, names=cols,
                         index_col=False, engine="c")
    else:
        df = pd.DataFrame({c: np.empty(0) for c in cols})
    counts = np.array([idx.counts[f] for f in sel], dtype=np.int64)
    if len(df) != counts.sum():
        raise InputError(f"read_local_dump(): {idx.path}: {len(df)} entry lines where the "
                         f"headers announce {counts.sum()}")
    # the frame's step; an entry column named 'step' (e.g. the break step) keeps its name
    df.insert(0, "frame_step" if "step" in cols else "step", np.repeat(idx.steps[sel], counts))
    for c in df.columns:
        if c in ("step", "frame_step") or any(c in COLUMN_ALIASES[k] for k in ("id1", "id2", "type")):
            v = df[c].to_numpy()
            if v.dtype.kind == "f" and len(v) and np.all(np.isfinite(v)) and np.all(v == np.round(v)):
                df[c] = v.astype(np.int64)
    return df


def canonical_columns(df, names: Sequence[str], where: str, optional: Sequence[str] = ()):
    """Rename the columns standing for ``names`` (+ optional ones) to canonical names."""
    ren = {}
    for n in names:
        ren[resolve_column(df.columns, n, where=where)] = n
    for n in optional:
        c = resolve_column(df.columns, n, required=False)
        if c is not None and c not in ren:
            ren[c] = n
    return df.rename(columns=ren)
