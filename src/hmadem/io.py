"""Atomic output: a failed command leaves no half-written files."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import threading
from pathlib import Path
from typing import Any, Iterator


@contextlib.contextmanager
def atomic_dir(final: str | os.PathLike, *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``final``; rename it to ``final`` on success.

    On any exception the temporary folder is removed and ``final`` is untouched.
    With ``overwrite`` an existing ``final`` is replaced only after success.
    """
    from .errors import InputError

    given = final
    final = Path(final).resolve()
    cwd = Path.cwd().resolve()
    if final == cwd or final in cwd.parents or final == Path(final.anchor):
        what = ("the current folder" if final == cwd else "the root folder"
                if final == Path(final.anchor) else "a folder that holds the current one")
        raise InputError(f"output folder {given} is {what}; it cannot be replaced by the "
                         "output: name a new folder")
    if final.exists() and not final.is_dir():
        raise InputError(f"output folder {given} is a file; choose another name")
    if final.exists() and not overwrite:
        raise InputError(f"output folder {final} exists; choose another or pass overwrite")
    made = _make_parents(final)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    except BaseException:
        _remove_empty(made)
        raise
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700; give it the usual mode
        yield tmp
        if final.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old.", dir=final.parent))
            os.rmdir(old)
            final.rename(old)
            try:
                tmp.rename(final)
            except BaseException:
                old.rename(final)  # put the earlier folder back
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        raise


def _make_parents(final: Path) -> list[Path]:
    """Create the missing parent folders of ``final``; return those made (outermost
    first), so that a failure can take them away again."""
    missing = []
    p = final.parent
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    missing.reverse()
    for d in missing:
        d.mkdir(exist_ok=True)
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders of :func:`_make_parents` that are still empty (innermost first)."""
    for d in reversed(folders):
        try:
            d.rmdir()
        except OSError:
            break


@contextlib.contextmanager
def atomic_file(final: str | os.PathLike, mode: str = "w") -> Iterator[Any]:
    """Open a temporary file beside ``final`` and move it into place on success."""
    final = Path(final)
    made = _make_parents(final)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", dir=final.parent)
    except BaseException:
        _remove_empty(made)
        raise
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600; give it the usual mode
        with os.fdopen(fd, mode) as fh:
            yield fh
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        _remove_empty(made)
        raise


_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    """The process's umask, read without changing it (Linux: /proc/self/status), so
    that another thread creating a file meanwhile never sees a umask of 0."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    with _UMASK_LOCK:  # elsewhere: set and restore, one thread at a time
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def finite_or_none(obj: Any) -> Any:
    """``obj`` with every NaN or infinite float (also numpy's) replaced by None: strict
    JSON has no NaN or Infinity, and a reader must not take them for numbers."""
    import math

    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if type(obj).__module__ == "numpy":
        return finite_or_none(_default(obj))
    return obj


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write ``data`` as indented JSON, atomically. Non-finite numbers are written as
    null (never as the NaN / Infinity tokens that strict JSON readers refuse)."""
    text = json.dumps(finite_or_none(data), indent=2, sort_keys=False, default=_default,
                      allow_nan=False)
    with atomic_file(path) as fh:
        fh.write(text + "\n")


def _default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__} to JSON")
