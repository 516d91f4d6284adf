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
