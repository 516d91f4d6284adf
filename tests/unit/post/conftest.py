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

from datafiles import DRIVER_RUN, POST_DATA, TIMESERIES_HEAD, TINY_RUN  # noqa: F401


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
