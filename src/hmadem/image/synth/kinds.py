"""The named kinds of synthetic scan (:data:`SCAN_KINDS`) and :func:`synthetic_scan`."""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from .pack import synthesize
from .params import SyntheticSection, SynthParams
from .render import add_voids, make_scan_like, render_binary_speckle

__all__ = ['SCAN_KINDS', 'synthetic_scan', 'render_kind']


#: the kinds of synthetic scan :func:`synthetic_scan` makes, each with a known truth
SCAN_KINDS = {
    "scan": "grey-brown colour scan of a sawn face: speckled matrix, stones of varied "
            "tone, vignetting, dark surround (a 40 mm disk at 10 px/mm)",
    "binary_speckle": "black-and-white scan of a drilled core: black stones with faint "
                      "white streaks, salt-and-pepper mastic, black surround (a 30 mm disk "
                      "at 16 px/mm, stones cut by the core's edge)",
    "colour_uneven": "colour photograph of a sawn face lit from one side: a lighting "
                     "gradient of up to 0.6 across, strong vignetting (a 25 x 25 mm window "
                     "at 10 px/mm)",
    "grey_voids": "grey scan of a sawn face with 4-7 % air voids, the darkest phase (a "
                  "25 x 25 mm window at 10 px/mm)",
}



def synthetic_scan(kind: str, seed: int = 0, *, fraction: float | None = None,
                   px_per_mm: float | None = None) -> tuple[np.ndarray, SyntheticSection]:
    """A synthetic scan of one of the :data:`SCAN_KINDS` and its truth: returns
    ``(image, section)``, ``section.labels`` being the truth (with label 3 for voids
    in ``'grey_voids'``). ``fraction``: target aggregate fraction (default drawn from
    0.40-0.55 with the seed); ``px_per_mm`` overrides the kind's resolution. The same
    ``kind`` and ``seed`` give the same arrays."""
    if kind not in SCAN_KINDS:
        raise InputError(f"synthetic_scan(): kind must be one of {', '.join(SCAN_KINDS)}, got {kind!r}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 77]))
    f = float(rng.uniform(0.40, 0.55)) if fraction is None else fraction
    res = (lambda default: default if px_per_mm is None else px_per_mm)  # 0 is refused, not a default
    if kind == "scan":
        sec = synthesize(SynthParams(diameter_mm=40, target_fraction=f, seed=seed,
                                     px_per_mm=res(10.0)))
    elif kind == "binary_speckle":
        sec = synthesize(SynthParams(diameter_mm=30, target_fraction=f, seed=seed, cut_edges=True,
                                     margin_mm=2.0, px_per_mm=res(16.0)))
    else:
        sec = synthesize(SynthParams(width_mm=25, height_mm=25, target_fraction=f, seed=seed,
                                     px_per_mm=res(10.0)))
    return render_kind(sec, kind, seed)



def render_kind(section: SyntheticSection, kind: str, seed: int = 0) -> tuple[np.ndarray, SyntheticSection]:
    """Render ``section`` as a scan of one of the :data:`SCAN_KINDS`; returns
    ``(image, truth)``, the truth being ``section`` itself except for
    ``'grey_voids'``, which first cuts 4-7 % air voids into the matrix."""
    if kind not in SCAN_KINDS:
        raise InputError(f"render_kind(): kind must be one of {', '.join(SCAN_KINDS)}, got {kind!r}")
    if kind == "scan":
        return make_scan_like(section, seed=seed), section
    if kind == "binary_speckle":
        return render_binary_speckle(section, seed=seed), section
    if kind == "colour_uneven":
        return make_scan_like(section, seed=seed, vignetting=0.4, lighting=0.6), section
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 78]))
    sec = add_voids(section, fraction=float(rng.uniform(0.04, 0.07)), seed=seed)
    return make_scan_like(sec, seed=seed, grey=True), sec
