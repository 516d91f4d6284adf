"""Validation of every string that ends up inside a LAMMPS command.

LAMMPS input can run shell commands (``shell``), include other files and expand
variables (``$x``, ``${x}``, ``v_x``), so names and paths handed to it must be plain
tokens. These checks are the only gate; call them where a string is turned into a
command, not earlier.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from .errors import UnsafeStringError

__all__ = ["check_token", "check_path", "safe_path"]

_TOKEN = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")
# printable path characters without whitespace, quotes, $, &, ;, |, #, *, ?, <, >, `, {, }
_PATH_CHARS = re.compile(r"^[A-Za-z0-9_./+\-=,:@%~]+$")


def check_token(name: str, what: str = "name") -> str:
    """Return ``name`` if it is a safe LAMMPS identifier (letter then [A-Za-z0-9_]).

    Raises :class:`UnsafeStringError` naming ``what`` otherwise.
    """
    if not isinstance(name, str) or not _TOKEN.match(name):
        raise UnsafeStringError(
            f"{what} must be a letter followed by up to 63 letters, digits or "
            f"underscores (it is passed to LAMMPS), got {name!r}"
        )
    return name


def check_path(path: str | os.PathLike, what: str = "path") -> str:
    """Return ``path`` as a string if LAMMPS can take it as one plain word.

    Whitespace, quotes, ``$``, ``;``, ``&``, ``|``, ``#``, ``*``, ``?``, braces and
    backticks are refused: LAMMPS would split, expand or comment them.
    """
    s = os.fspath(path)
    if not isinstance(s, str) or not s or not _PATH_CHARS.match(s):
        raise UnsafeStringError(
            f"{what} must contain only letters, digits and ./_+-=,:@%~ with no spaces "
            f"(it is passed to LAMMPS), got {s!r}"
        )
    return s


def safe_path(path: str | os.PathLike, what: str = "path") -> str:
    """Absolute form of ``path`` checked with :func:`check_path`."""
    return check_path(str(Path(path).resolve()), what)
