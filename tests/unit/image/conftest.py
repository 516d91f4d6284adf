"""Shared synthetic sections for the image tests (built once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from datafiles import TINY_SECTION


@pytest.fixture(scope="session")
def tiny_path() -> Path:
    """The hand-made 64 x 48 px section (see tests/data/image/README.md)."""
    return TINY_SECTION


@pytest.fixture(scope="session")
def rect_section():
    """A 25 x 50 mm synthetic window at 10 px/mm, aggregate fraction ~0.5."""
    from hmadem.image.synth import SynthParams, synthesize

    return synthesize(SynthParams(width_mm=25, height_mm=50, target_fraction=0.5, seed=11))


@pytest.fixture(scope="session")
def disk_section():
    """A 60 mm diameter synthetic slice at 10 px/mm on a background margin."""
    from hmadem.image.synth import SynthParams, synthesize

    return synthesize(SynthParams(diameter_mm=60, target_fraction=0.5, seed=5))


@pytest.fixture(scope="session")
def disk_scan(disk_section):
    """The disk rendered as a noisy colour scan: speckled matrix, textured stones of
    varied tone, vignetting, dark background, blur and JPEG artefacts."""
    from hmadem.image.synth import make_scan_like

    return make_scan_like(disk_section, seed=3)
