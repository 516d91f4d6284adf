"""Shared fixtures of the robustness probes: a tiny model folder (48 disks, runs in
about a second), copies of it to tamper with, and a helper for one-line CLI errors."""

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "integration"))
sys.path.insert(0, str(Path(__file__).parent))  # probes.py

import vt_models  # noqa: E402


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory) -> Path:
    """A 3 mm x 3 mm single-phase matrix lattice with plates (hmadem's own writer)."""
    return vt_models.lattice_model(tmp_path_factory.mktemp("tiny") / "model", 0.003, 0.003)


@pytest.fixture
def model_copy(tiny_model, tmp_path) -> Path:
    """A copy of the tiny model to tamper with."""
    dst = tmp_path / "model"
    shutil.copytree(tiny_model, dst)
    return dst


@pytest.fixture(scope="session")
def full_run(tiny_model, tmp_path_factory) -> Path:
    """A finished short uniaxial run of the tiny model (6 chunks, restarts every 2;
    real LAMMPS, about a second). Read it, or copy it to tamper with."""
    from hmadem.lmp.driver import run_protocol

    from probes import fast

    run = tmp_path_factory.mktemp("full") / "run"
    run_protocol("uniaxial", tiny_model, run, fast())
    return run
