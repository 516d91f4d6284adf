"""The real run folders the hmadem.post tests read, named in one place.

- TINY_RUN: 63 bonded disks between plates, written by LAMMPS through
  tests/data/post/make_lattice_run.py (3 frames at .17g, contacts dump, and the
  positions LAMMPS held at each dump step in expected_positions.npz)
- DRIVER_RUN: a real folder of hmadem.lmp.driver (90 disks, 3 frames),
  tests/data/post/make_driver_run.py
- TIMESERIES_HEAD: the first rows of that run's fix ave/time file
"""

from pathlib import Path

import pytest

POST_DATA = Path(__file__).parents[2] / "data" / "post"
TINY_RUN = POST_DATA / "tiny_run"
DRIVER_RUN = POST_DATA / "driver_run"
TIMESERIES_HEAD = POST_DATA / "timeseries_head.txt"


@pytest.fixture(scope="session")
def post_data() -> Path:
    return POST_DATA


@pytest.fixture(scope="session")
def tiny_dir() -> Path:
    return TINY_RUN


@pytest.fixture(scope="session")
def driver_dir() -> Path:
    return DRIVER_RUN


@pytest.fixture(scope="session")
def timeseries_head() -> Path:
    return TIMESERIES_HEAD
