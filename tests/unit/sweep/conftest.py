import os
from pathlib import Path

import pytest

HERE = Path(__file__).parent
FAKE = "fake_runner:run"


@pytest.fixture
def fake_runner_env(monkeypatch):
    """Let worker processes import tests/unit/sweep/fake_runner.py."""
    old = os.environ.get("PYTHONPATH", "")
    monkeypatch.setenv("PYTHONPATH", str(HERE) + (os.pathsep + old if old else ""))
    monkeypatch.setenv("FAKE_RUNNER_DELAY", "0")
    return FAKE


def spec_text(seeds=(1, 2, 3), fraction=0.4, extra=""):
    return f"""
name = "t"
[base]
protocol = "modulus"
mixture = "ac5_neat"
radius_mm = 0.25
{extra}
[base.section]
source = "synthetic"
fraction = {fraction}
seed = 1
width_mm = 5
height_mm = 10
[axes]
"section.seed" = {list(seeds)}
"""
