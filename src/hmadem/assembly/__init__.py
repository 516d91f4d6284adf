"""Phase maps -> :class:`~hmadem.assembly.model.Assembly` of typed, bonded disks."""

from .model import Assembly  # noqa: F401
