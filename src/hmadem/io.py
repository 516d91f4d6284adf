"""Atomic output (a failed command leaves no half-written files), JSON and file hashes.

The one owner of: writing a folder or a file atomically (:func:`atomic_dir`,
:func:`atomic_file`), turning results into plain JSON values (:func:`plain`,
:func:`finite_or_none`, :func:`write_json`) and hashing a file (:func:`file_sha256`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import secrets
import shutil
from collections.abc import Mapping
from pathlib import Path, PurePath
from typing import Any, Iterable, Iterator

from .errors import InputError

__all__ = ["atomic_dir", "atomic_file", "check_output_dir", "file_sha256", "finite_or_none", "plain",
           "write_json"]


@contextlib.contextmanager
def atomic_dir(final: str | os.PathLike, *, overwrite: bool = False,
               owned: Iterable[str] | None = None,
               inputs: Iterable[str | os.PathLike] = ()) -> Iterator[Path]:
    """Yield a temporary folder beside ``final``; rename it to ``final`` on success.

    On any exception the temporary folder is removed and ``final`` is untouched.
    ``final`` must not be a symbolic link (nothing is written or replaced through one).
    An existing ``final`` is an error unless ``overwrite``; then it is replaced only
    after success, and only if it holds nothing but regular files of the names this
    output writes (``owned``, and whatever the new folder holds): a folder with other
    files, subfolders or links is refused, naming them, and so is one holding one of
    ``inputs`` (the files the output is made from). A second writer that finished
    first is never replaced without ``overwrite``.
    """
    given = final
    final = check_output_dir(final, overwrite=overwrite, owned=owned, inputs=inputs)
    owned = set(owned or ())
    made = _make_parents(final)
    try:
        tmp = _temp_dir(final.parent, f".{final.name}.")
    except BaseException:
        _remove_empty(made)
        raise
    try:
        yield tmp
        if final.exists() or os.path.islink(final):
            if os.path.islink(final) or not final.is_dir():
                raise InputError(f"output folder {given} was replaced by a link or a file "
                                 "while the output was made; nothing written")
            if not overwrite:
                raise InputError(f"output folder {final} was written by another command while "
                                 "this one ran; choose another or pass overwrite")
            _check_replaceable(final, given, owned | {f.name for f in tmp.iterdir()})
            old = _temp_dir(final.parent, f".{final.name}.old.")
            os.rmdir(old)
            final.rename(old)
            try:
                tmp.rename(final)
            except BaseException:
                old.rename(final)  # put the earlier folder back
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            try:
                tmp.rename(final)
            except OSError as exc:  # another writer made it meanwhile (ENOTEMPTY/EEXIST)
                raise InputError(f"output folder {final} was written by another command while "
                                 f"this one ran ({exc.strerror}); choose another") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        raise


def check_output_dir(final: str | os.PathLike, *, overwrite: bool = False,
                     owned: Iterable[str] | None = None,
                     inputs: Iterable[str | os.PathLike | None] = ()) -> Path:
    """The checks of :func:`atomic_dir` before anything is made (call it early, before
    long work, to refuse a bad output folder at once); returns ``final`` resolved."""
    given = final
    if Path(final).is_symlink():  # Path drops a trailing slash, which lstat would follow
        raise InputError(f"output folder {given} is a symbolic link; name the folder itself "
                         "(hmadem does not write or replace through links)")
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
    inside = [Path(f) for f in inputs if f is not None
              and (final == Path(f).resolve() or final in Path(f).resolve().parents)]
    if inside:
        raise InputError(f"output folder {given} holds the input {inside[0]}; replacing the "
                         "folder would delete it: write the output elsewhere")
    if final.exists() and owned:
        _check_replaceable(final, given, set(owned))
    return final


def _check_replaceable(final: Path, given: Any, owned: set[str]) -> None:
    """Refuse to replace ``final`` when it holds anything but regular files named in
    ``owned`` (another program's files, subfolders, links)."""
    foreign = sorted(f.name + ("/" if f.is_dir() and not f.is_symlink() else "")
                     + (" (a link)" if f.is_symlink() else "")
                     for f in final.iterdir() if f.name not in owned or f.is_symlink()
                     or not f.is_file())
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise InputError(f"output folder {given} holds {shown}, which this command does not "
                         "write; overwrite replaces only its own output: move them or "
                         "choose another folder")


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
        fd, tmp = _temp_file(final.parent, f".{final.name}.")
    except BaseException:
        _remove_empty(made)
        raise
    try:
        with os.fdopen(fd, mode) as fh:
            yield fh
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        _remove_empty(made)
        raise


# Temporary names made here rather than with tempfile.mkdtemp/mkstemp: those create
# 0700/0600 entries, and restoring the usual mode needs the umask, which Python can
# only read by setting it, racing with other threads (the sweep's pool) that create
# files meanwhile. Created with the usual mode, the kernel applies the umask itself.
_TRIES = 100


def _temp_dir(parent: Path, prefix: str) -> Path:
    """A new empty folder ``parent/prefix<random>``, mode 0777 less the umask."""
    for _ in range(_TRIES):
        path = parent / f"{prefix}{secrets.token_hex(4)}"
        try:
            os.mkdir(path, 0o777)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free temporary name {prefix}* in {parent}")


def _temp_file(parent: Path, prefix: str) -> tuple[int, Path]:
    """(fd, path) of a new empty file ``parent/prefix<random>``, mode 0666 less the umask."""
    flags = os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(_TRIES):
        path = parent / f"{prefix}{secrets.token_hex(4)}"
        try:
            return os.open(path, flags, 0o666), path
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name {prefix}* in {parent}")


def plain(obj: Any) -> Any:
    """A JSON-able copy of ``obj``: mappings become dicts with str keys, lists and
    tuples lists, numpy arrays and scalars Python values, paths strings, -0.0 0.0."""
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if type(obj).__module__ == "numpy" and hasattr(obj, "tolist"):
        return plain(obj.tolist())
    if isinstance(obj, PurePath):
        return str(obj)
    if isinstance(obj, float) and obj == 0.0:
        return 0.0  # -0.0 and 0.0 are one value
    return obj


def finite_or_none(obj: Any) -> Any:
    """:func:`plain` ``obj`` with every NaN or infinite float replaced by None: strict
    JSON has no NaN or Infinity, and a reader must not take them for numbers."""
    obj = plain(obj)
    if isinstance(obj, dict):
        return {k: finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write ``data`` as indented JSON, atomically. Non-finite numbers are written as
    null (never as the NaN / Infinity tokens that strict JSON readers refuse)."""
    text = json.dumps(finite_or_none(data), indent=2, allow_nan=False)
    with atomic_file(path) as fh:
        fh.write(text + "\n")


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes (to record which image or model a result came from)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"file_sha256(): {path} is not a file")
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
