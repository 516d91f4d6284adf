"""One error hierarchy for hmadem.

Every error the package raises on purpose is a :class:`HmademError`. Subclasses also
inherit the built-in exception they resemble, so callers can catch either
(``except ValueError`` keeps working for bad input).
"""

from __future__ import annotations

__all__ = ["HmademError", "InputError", "MaterialError", "ImageError", "UnsafeStringError",
           "EngineError", "MissingStyleError", "RunError"]


class HmademError(Exception):
    """Root of all errors raised by hmadem."""


class InputError(HmademError, ValueError):
    """A parameter, file or table given by the user is not acceptable."""


class MaterialError(InputError):
    """A material definition is missing, incomplete or physically impossible."""


class ImageError(InputError):
    """A section image cannot be read, scaled or segmented."""


class UnsafeStringError(InputError):
    """A string that would reach a LAMMPS command is not a safe token or path."""


class EngineError(HmademError, RuntimeError):
    """LAMMPS could not start, lacks a needed style, or failed during a run.

    ``log_tail`` holds the last lines of the LAMMPS log when there is one, and
    ``deck`` the commands that were sent (or the deck path), so the message alone is
    enough to diagnose the failure.
    """

    def __init__(self, message: str, *, log_tail: str = "", deck: str = ""):
        self.log_tail = log_tail
        self.deck = deck
        full = message
        if deck:
            full += f"\n--- commands / deck ---\n{deck}"
        if log_tail:
            full += f"\n--- last lines of the LAMMPS log ---\n{log_tail}"
        super().__init__(full)


class MissingStyleError(EngineError):
    """The LAMMPS build lacks a style hmadem needs."""


class RunError(EngineError):
    """A virtual test went wrong physically (blow-up, lost atoms, NaN)."""
