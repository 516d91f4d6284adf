"""Run a protocol with the driver, analyse its series, write results.json (rank 0).

Under MPI the other ranks return a TestResult with the run facts only."""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Mapping

from ..errors import InputError
from . import results as R


def _settings(settings, overrides: Mapping[str, Any]):
    from ..lmp.driver import RunSettings

    if settings is None:
        settings = RunSettings()
    if not isinstance(settings, RunSettings):
        raise InputError(f"settings must be a RunSettings, got {type(settings).__name__}")
    unknown = set(overrides) - set(RunSettings.__dataclass_fields__)
    if unknown:
        raise InputError(f"unknown run setting(s) {sorted(unknown)}; see hmadem.lmp.driver.RunSettings")
    return replace(settings, **overrides) if overrides else settings


def run_and_record(protocol: str, analyse: Callable[..., dict[str, Any]], model_dir, run_dir,
                   settings, *, resume: bool, overwrite: bool, coeffs, extra_vars,
                   overrides: Mapping[str, Any], analyse_kw: Mapping[str, Any] | None = None,
                   ) -> R.TestResult:
    from ..io import write_json
    from ..lmp.driver import mpi_rank, run_protocol

    s = _settings(settings, overrides)
    rec = run_protocol(protocol, model_dir, run_dir, s, resume=resume, overwrite=overwrite,
                       coeffs=coeffs, extra_vars=extra_vars)
    if mpi_rank() != 0:  # rank 0 reads the series and analyses it (see RunRecord)
        return R.TestResult(protocol=protocol, run_dir=str(Path(run_dir).resolve()),
                            **R.run_facts(rec.info))
    values = analyse(rec.timeseries, rec.info, **(analyse_kw or {}))
    extra = dict(values.pop("extra", {}))
    extra["timestep"] = rec.info.get("timestep")
    extra["deck"] = rec.info.get("deck")
    if rec.info.get("broken_bonds_by_mode"):  # hmadem/pfc: by bond type and break mode
        extra["broken_bonds_by_mode"] = rec.info["broken_bonds_by_mode"]
    result = R.TestResult(protocol=protocol, run_dir=str(Path(run_dir).resolve()),
                          **values, **R.run_facts(rec.info), extra=extra)
    if mpi_rank() == 0:
        write_json(Path(run_dir) / "results.json", result.to_dict())
    return result


def model_geometry(model_dir: str | os.PathLike) -> dict[str, Any]:
    """Geometry entries of model.json (diameter_m, strip_width_m, ...)."""
    from ..lmp.driver import ModelDir

    m = ModelDir.open(model_dir)
    keys = ("shape", "width_m", "height_m", "diameter_m", "strip_width_m", "thickness_m", "radius_m")
    out = {k: m.get(k) for k in keys}
    out["thickness_m"] = m.thickness_m
    out["radius_m"] = m.radius_m
    return out
