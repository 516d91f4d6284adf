"""Direct tension of a dogbone to failure (the paper's Sect. 3.4.2, Eq. 4;
lammps_inputs/in.tension): the matrix's tensile strength sigma_t, or, with an aggregate
block cast across the neck, the aggregate-matrix bond strength sigma_b.

The model is a :func:`hmadem.assembly.tension.dogbone`; the grips pull it apart and the
stress is the mean grip force over the neck's section W t (tension positive). The
analysis is the uniaxial one (peak, strain at peak, loading-branch modulus, the
quasi-static checks) read in the pulling direction: ``peak_stress_pa`` is Eq. 4's
strength, and the modulus and Poisson's ratio are the neck's (the deck puts both gauges
inside it).
"""

from __future__ import annotations

import os
from typing import Any, Mapping

from ..lmp.decks import DECKS
from ._run import run_and_record
from .results import TestResult
from .uniaxial import analyse_uniaxial

__all__ = ["tension"]


def tension(model_dir: str | os.PathLike, run_dir: str | os.PathLike, settings=None, *,
            resume: bool = False, overwrite: bool = False, coeffs=None,
            extra_vars: Mapping[str, Any] | None = None, **overrides: Any) -> TestResult:
    """Pull the dogbone of ``model_dir`` apart to failure; outputs as
    :func:`hmadem.protocols.uniaxial`, with ``peak_stress_pa`` the tensile (or, with the
    aggregate block, the bond) strength."""
    return run_and_record(DECKS["tension"], analyse_uniaxial, model_dir, run_dir, settings,
                          resume=resume, overwrite=overwrite, coeffs=coeffs,
                          extra_vars=extra_vars, overrides=overrides)
