import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # tests/paper_tables.py, tests/datafiles.py

from datafiles import DATA  # noqa: E402


@pytest.fixture
def data_dir() -> Path:
    """tests/data: the small real files the tests use."""
    return DATA
