"""Single-phase calibrations as data: the bundled ones and cached ones, and their scales.

A :class:`Calibration` is what :func:`hmadem.calibrate.calibrate` finds for one
material: the micro-parameter scales (stiffness, strength, shear strength) that make
its virtual tests hit the lab, and how well they did. This module only stores and
reads them, so that building a calibrated model (:func:`hmadem.lmp.build.build_model`)
does not depend on the calibration runner:

- :func:`load_calibrations` -- ``"bundled"`` (src/hmadem/data/calibrations.json) or a
  cache folder of ``hmadem calibrate``;
- :func:`calibrated_scales` -- a mixture's per-phase scales, as
  :func:`hmadem.micro.scaled` takes them.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

from .errors import InputError
from .materials import Mixture

__all__ = ["BUNDLED", "Calibration", "calibrated_scales", "load_calibrations", "mixture_scales"]


@dataclass(frozen=True)
class Calibration:
    """A phase's calibrated scales and how well its virtual tests hit the targets."""

    material: str
    kind: str
    stiffness_scale: float
    strength_scale: float  #: on Sn and Ss (the first compressive-strength lever)
    shear_strength_scale: float  #: on Ss alone (the second lever)
    target_modulus_pa: float
    modulus_pa: float
    modulus_error: float
    target_strength_pa: float
    strength_pa: float | None
    strength_error: float | None
    target_poisson_ratio: float
    poisson_ratio: float | None
    modulus_converged: bool
    strength_converged: bool | None
    iterations: tuple[Mapping[str, Any], ...]
    notes: tuple[str, ...]
    options: Mapping[str, Any]
    key: str

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["iterations"] = [dict(i) for i in self.iterations]
        d["notes"] = list(self.notes)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Calibration":
        d = dict(d)
        d.setdefault("shear_strength_scale", 1.0)  # caches written before the second lever
        d["iterations"] = tuple(d["iterations"])
        d["notes"] = tuple(d["notes"])
        return cls(**d)

    @property
    def scales(self) -> tuple[float, float, float]:
        """(stiffness, strength, shear_strength): what :func:`hmadem.micro.scaled` takes
        per phase."""
        return (self.stiffness_scale, self.strength_scale, self.shear_strength_scale)


def calibrated_scales(calibrations: Mapping[str, Calibration], mixture: Mixture) -> dict[str, tuple[float, ...]]:
    """Per-phase (stiffness, strength, shear_strength) scales of ``mixture`` for
    :func:`hmadem.micro.scaled`."""
    out = {}
    for role in ("aggregate", "matrix"):
        name = getattr(mixture, role).name
        if name not in calibrations:
            raise InputError(f"calibrated_scales(): no calibration for {role} {name!r}")
        out[role] = calibrations[name].scales
    return out


#: the calibrations shipped with hmadem (src/hmadem/data/calibrations.json), made by
#: ``python workflows/calibrate_presets.py`` at the paper's specimen (5,000 disks,
#: R = 0.25 mm)
BUNDLED = "bundled"


def load_calibrations(source: str | os.PathLike = BUNDLED) -> dict[str, Calibration]:
    """Finished calibrations by material name: ``"bundled"`` for hmadem's own, or a
    cache folder of :func:`calibrate` (every ``*/calibration.json`` in it)."""
    if str(source) == BUNDLED:
        from importlib.resources import files

        try:
            data = json.loads(files("hmadem").joinpath("data/calibrations.json").read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"load_calibrations(): hmadem's bundled calibrations cannot be "
                             f"read ({exc}); reinstall hmadem, or give a cache folder") from exc
        return {name: Calibration.from_dict(d) for name, d in data["calibrations"].items()}
    root = Path(source)
    if not root.is_dir():
        raise InputError(f"load_calibrations(): {root} is not a folder of calibrations "
                         "(hmadem calibrate --cache DIR), nor 'bundled'")
    out = {}
    for f in sorted(root.glob("*/calibration.json")):
        c = Calibration.from_dict(json.loads(f.read_text()))
        out[c.material] = c
    if not out:
        raise InputError(f"load_calibrations(): no calibration.json under {root}")
    return out


def mixture_scales(calibration: str | os.PathLike | Mapping[str, Any] | None,
                   mixture: Mixture) -> dict[str, tuple[float, ...]] | None:
    """Per-phase scales of ``mixture`` from ``calibration``: None (none), ``"bundled"``
    or a cache folder (:func:`load_calibrations`), or the scales themselves
    ({"aggregate": (k, S[, Ss]), "matrix": (...)}, checked and returned as tuples)."""
    if calibration is None:
        return None
    if isinstance(calibration, Mapping):
        out = {}
        for role in ("aggregate", "matrix"):
            f = calibration.get(role)
            if f is None or isinstance(f, (str, bytes)) or len(tuple(f)) not in (2, 3):
                raise InputError(f"calibration: {role} scales must be (stiffness, strength"
                                 f"[, shear_strength]), got {f!r}")
            out[role] = tuple(float(v) for v in f)
        return out
    return calibrated_scales(load_calibrations(calibration), mixture)
