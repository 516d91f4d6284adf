"""Helpers shared by the CLI subcommands."""

from __future__ import annotations

import json
import sys
from typing import Any


def emit_json(data: Any) -> None:
    """Print ``data`` as JSON on stdout (numpy scalars allowed)."""
    from ..io import _default

    json.dump(data, sys.stdout, indent=2, default=_default)
    sys.stdout.write("\n")
