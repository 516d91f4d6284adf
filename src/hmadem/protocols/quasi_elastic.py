"""The quasi-elastic E*(f) of the paper: the modulus test repeated with the matrix
modulus replaced by the matrix's dynamic modulus E*_AM(f) at each frequency.

Only the coefficients change between frequencies (Eqs. 11-14 scale with E_AM), so
every run reuses the model's geometry (model.data) with a coeffs.in rewritten from
the same micro options and coefficient options as the model (read from its
model.json). The time step is recomputed per frequency.

Elastic moduli (the lab's cyclic test is non-destructive by design): by default
(``unbreakable=True``) every bond strength of the runs is multiplied by
UNBREAKABLE_SCALE, so no bond can break during the 150-microstrain cycle and the
modulus is the intact lattice's. The raised E*_AM(f) comes with the 1 Hz strengths
(the paper gives no strengths per frequency), so with breakable bonds the stiffer
25 Hz models would break interface bonds below 150 microstrain. Every row reports the
bonds broken by type (a row with any is flagged ``elastic`` False), the linear
static solution of the same model and coefficients (:func:`static_plate_test`) and
the DEM's difference from it, and how many bonds the static solution puts past their
break threshold with the breakable (1 Hz) strengths at the peak strain.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..errors import InputError
from ..lmp.folder import ModelFolder, sidecar_calibration
from . import results as R


@dataclass(frozen=True)
class QuasiElasticResult:
    """E* per frequency: ``rows`` of dicts (frequency_hz, matrix_modulus_pa,
    modulus_pa, modulus_plate_pa, imbalance_at_peak, run_dir) and the per-run
    TestResults."""

    rows: tuple[Mapping[str, Any], ...]
    results: tuple[R.TestResult, ...] = field(repr=False)

    def to_frame(self):
        import pandas as pd

        flat = []
        for r in self.rows:
            r = dict(r)
            for k, v in dict(r.pop("broken_bonds", None) or {}).items():
                if k != "total":
                    r[f"broken_{k}"] = v
            past = r.pop("static_bonds_past_threshold_breakable", None) or {}
            r["static_past_threshold_breakable_total"] = past.get("total")
            flat.append(r)
        return pd.DataFrame(flat)

    def to_dict(self) -> dict[str, Any]:
        return {"rows": [dict(r) for r in self.rows],
                "results": [r.to_dict() for r in self.results]}


#: factor on every bond strength of an elastic modulus run (bonds that cannot break)
UNBREAKABLE_SCALE = 1.0e6


def _mixture(folder: ModelFolder, mixture):
    from ..materials import Mixture, load_library

    if isinstance(mixture, Mixture):
        return mixture
    name = mixture or folder.mixture_name
    if not name:
        raise InputError("quasi_elastic(): give mixture= (a Mixture or a library name); "
                         "the model's model.json names none")
    return load_library().mixture(name)


def model_scales(model: Mapping[str, Any] | str | os.PathLike) -> dict[str, tuple[float, ...]] | None:
    """The per-phase calibration factors a model was built with (model.json's
    ``provenance.calibration``: {"aggregate": (k, S, Ss), "matrix": (...)}), or None;
    ``model``: a model folder or its model.json dict."""
    if isinstance(model, Mapping):
        return sidecar_calibration(model)
    return ModelFolder(model).calibration


def write_frequency_coefficients(model_dir: str | os.PathLike, path: str | os.PathLike,
                                 matrix_modulus_pa: float, *, mixture=None,
                                 scales: Mapping[str, Any] | None = None,
                                 strength_scale: float = 1.0) -> dict[str, Any]:
    """coeffs.in for the model of ``model_dir`` with the matrix modulus replaced (Pa).

    The micro parameters are rebuilt by Eqs. 9-17 from the mixture with that modulus,
    then the model's calibration factors are applied again: ``scales`` (per phase, as
    :func:`hmadem.micro.scaled` takes them), by default those recorded in its model.json
    (:func:`model_scales`), so a calibrated model stays calibrated at every frequency.
    ``strength_scale`` multiplies every bond strength on top (UNBREAKABLE_SCALE: bonds
    that cannot break).
    """
    from ..lmp.coeffs import write_coefficients
    from ..micro import mixture_micro, scaled

    if not (isinstance(matrix_modulus_pa, (int, float)) and math.isfinite(matrix_modulus_pa)
            and matrix_modulus_pa > 0):
        raise InputError(f"quasi_elastic(): E*_AM must be a positive modulus (Pa), got {matrix_modulus_pa!r}")
    folder = ModelFolder(model_dir)
    if not folder.has_sidecar:
        raise InputError(f"quasi_elastic(): {folder.sidecar_path} is missing (hmadem build writes it)")
    mix = _mixture(folder, mixture).with_matrix_modulus(float(matrix_modulus_pa))
    mopt, copt, density = folder.micro_options, folder.coeff_options, folder.density_by_type
    micro = mixture_micro(mix, mopt)
    factors = scales if scales is not None else folder.calibration
    if factors:
        micro = scaled(micro, aggregate=factors.get("aggregate"), matrix=factors.get("matrix"))
    if strength_scale != 1.0:
        micro = scaled(micro, strength=strength_scale)
    from ..lmp.driver import mpi_rank

    if mpi_rank() == 0:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        return write_coefficients(path, micro, density=density or None, options=copt)
    # other MPI ranks: wait until rank 0's file holds exactly what it must hold
    import time

    from ..lmp.coeffs import coefficients, format_coefficients

    data = coefficients(micro, density=density or None, options=copt)
    expected = format_coefficients(data)
    deadline = time.monotonic() + 120.0
    while True:
        try:
            if Path(path).read_text() == expected:
                return data
        except OSError:
            pass
        if time.monotonic() > deadline:
            raise InputError(f"quasi_elastic(): rank 0 did not write {path} within 120 s")
        time.sleep(0.05)


def quasi_elastic(model_dir: str | os.PathLike, run_root: str | os.PathLike,
                  moduli: Mapping[float, float], settings=None, *, mixture=None,
                  scales: Mapping[str, Any] | None = None, unbreakable: bool = True,
                  overwrite: bool = False, **overrides: Any) -> QuasiElasticResult:
    """Run the modulus protocol once per frequency of ``moduli`` (frequency in Hz ->
    E*_AM in Pa) on the model of ``model_dir``; runs go to ``run_root/f_<f>Hz``; the
    table goes to ``run_root/quasi_elastic.csv``. ``mixture`` (a Mixture or library
    name) defaults to the one named in model.json; ``scales`` (calibration factors per
    phase) to those recorded there (see :func:`write_frequency_coefficients`).
    ``unbreakable``: bonds that cannot break (see the module's docstring)."""
    from ..io import atomic_file, write_json
    from ..lmp.driver import mpi_rank
    from .modulus import modulus

    if not isinstance(moduli, Mapping) or not moduli:
        raise InputError("quasi_elastic(): moduli must be a non-empty mapping of frequency "
                         "(Hz) to matrix modulus E*_AM (Pa)")
    root = Path(run_root)
    rows, results = [], []
    for f, e_am in sorted(moduli.items()):
        if not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise InputError(f"quasi_elastic(): frequencies must be positive (Hz), got {f!r}")
        run = root / f"f_{f:g}Hz"
        coeffs = root / f"coeffs_f_{f:g}Hz.in"
        breakable = root / f"coeffs_f_{f:g}Hz_breakable.in"
        write_frequency_coefficients(model_dir, breakable, e_am, mixture=mixture, scales=scales)
        if unbreakable:
            write_frequency_coefficients(model_dir, coeffs, e_am, mixture=mixture, scales=scales,
                                         strength_scale=UNBREAKABLE_SCALE)
        else:
            coeffs = breakable
        # the linear static solution with the breakable strengths: bonds past threshold
        from .static import static_plate_test

        target = overrides.get("target_strain") or getattr(settings, "target_strain", None) or 150e-6
        try:
            st = static_plate_test(model_dir, strain=target, coeffs=breakable)
        except InputError:
            st = {}
        res = modulus(model_dir, run, settings, coeffs=coeffs, overwrite=overwrite, **overrides)
        results.append(res)
        bb = dict(res.broken_bonds or {})
        rows.append({"frequency_hz": float(f), "matrix_modulus_pa": float(e_am),
                     "modulus_pa": res.modulus_pa, "modulus_plate_pa": res.modulus_plate_pa,
                     "poisson_ratio": res.poisson_ratio,
                     "imbalance_at_peak": res.imbalance_at_peak,
                     "imbalance_instant_max": res.imbalance_instant_max,
                     "quasi_static": res.quasi_static,
                     "unbreakable_bonds": bool(unbreakable),
                     "broken_bonds": bb, "broken_total": int(bb.get("total", 0)),
                     "elastic": res.elastic,
                     "static_modulus_pa": res.static_modulus_pa,
                     "static_difference_percent": res.static_difference_percent,
                     "static_bonds_past_threshold_breakable": st.get("bonds_past_threshold"),
                     "static_first_break_strain_breakable": st.get("first_break_strain"),
                     "rate_m_s": res.rate_m_s,
                     "run_dir": str(run)})
    out = QuasiElasticResult(tuple(rows), tuple(results))
    if mpi_rank() == 0:
        with atomic_file(root / "quasi_elastic.csv") as fh:
            out.to_frame().to_csv(fh, index=False, float_format="%.10g")
        write_json(root / "quasi_elastic.json", out.to_dict())
    return out
