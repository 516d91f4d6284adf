"""Helpers shared by the CLI subcommands."""

from __future__ import annotations

import json
import sys
from typing import Any

from ..io import finite_or_none

__all__ = ["emit_json"]


def emit_json(data: Any) -> None:
    """Print ``data`` as strict JSON on stdout (numpy values allowed; NaN and infinity
    are printed as null)."""
    json.dump(finite_or_none(data), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")
