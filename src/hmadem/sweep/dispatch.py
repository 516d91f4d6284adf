"""The protocols a sweep point may run: the one place the sweep reads them.

A point runs one of the virtual tests of :mod:`hmadem.protocols` whose specimen the
sweep can build from a section: a rectangle (uniaxial, modulus) or a disk (IDT). For
each, :func:`run_function` is the protocol's own run function (the one the CLI calls:
it analyses the run, writes results.json and, when the point leaves the plate speed to
it, chooses and records the rate) and :func:`options_class` the dataclass a point's
``[run]`` table is checked against.
"""

from __future__ import annotations

from typing import Any, Callable

from .. import protocols
from ..errors import InputError
from ..lmp.driver import RunSettings

__all__ = ["PROTOCOLS", "SPECIMEN", "OPTION_SKIP", "options_class", "run_function"]

#: protocol -> the specimen shape the sweep builds for it
SPECIMEN: dict[str, str] = {"uniaxial": "rectangle", "modulus": "rectangle", "idt": "disk"}
#: protocols a point may run
PROTOCOLS: tuple[str, ...] = tuple(SPECIMEN)
#: fields of the options class a point sets itself: the plate speed comes from the
#: point's ``loading_rate_m_s``; ``progress`` is not a parameter
OPTION_SKIP: tuple[str, ...] = ("rate_m_s", "progress")


def _check(protocol: str) -> str:
    if protocol not in SPECIMEN:
        raise InputError(f"protocol must be one of {PROTOCOLS}, got {protocol!r}")
    return protocol


def options_class(protocol: str) -> type:
    """The options dataclass of a ``protocol`` point's ``[run]`` table."""
    _check(protocol)
    return RunSettings


def run_function(protocol: str) -> Callable[..., Any]:
    """The run function of ``protocol``: ``f(model_dir, run_dir, settings, *, resume,
    overwrite)`` -> a result with ``to_dict()``, results.json written by it."""
    return getattr(protocols, _check(protocol))
