"""Every workflow and benchmark script imports against today's package and answers
--help (they use only the public API: a moved module breaks them here, not in a user's
hands)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = sorted(p for p in [*ROOT.glob("workflows/*.py"), *ROOT.glob("benchmarks/*.py")]
                 if "__main__" in p.read_text())  # not the shared helper modules


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_script_answers_help(script):
    proc = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "usage" in proc.stdout.lower()
