"""Single-phase calibrations as data: the bundled ones and cached ones, and their scales.

A :class:`Calibration` is what :func:`hmadem.calibrate.calibrate` finds for one
material: the micro-parameter scales (stiffness, strength, shear strength) that make
its virtual tests hit the lab, and how well they did. This module only stores and
reads them, so that building a calibrated model (:func:`hmadem.lmp.build.build_model`)
does not depend on the calibration runner:

- :func:`load_calibrations` -- ``"bundled"`` (by bond model: src/hmadem/data/
  calibrations.json for bpm, calibrations_pfc.json for pfc) or a cache folder of
  ``hmadem calibrate``; :func:`write_calibration_file` writes the bundled schema;
- :func:`calibrated_scales` -- a mixture's per-phase scales (and the interface's own,
  where calibrated), as :func:`hmadem.micro.scaled` takes them.

Every record says which bond model it was found with (``bond_model``): scales of one
model mean nothing for the other, so applying them across is an InputError.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

from .errors import InputError
from .materials import Mixture

__all__ = ["BUNDLED", "BUNDLED_FILES", "Calibration", "calibrated_scales", "load_calibrations",
           "mixture_scales", "read_calibration_file", "write_calibration_file"]


@dataclass(frozen=True)
class Calibration:
    """A phase's calibrated scales and how well its virtual tests hit the targets."""

    material: str  #: a material's name, or an interface's (kind "interface")
    kind: str  #: "matrix", "aggregate" or "interface"
    stiffness_scale: float
    strength_scale: float  #: on Sn and Ss (the interface: on sigma_pt and tau_po)
    shear_strength_scale: float  #: on Ss alone (the second lever)
    target_modulus_pa: float | None  #: None for an interface
    modulus_pa: float | None
    modulus_error: float | None
    target_strength_pa: float  #: sigma_c of a phase, sigma_b of an interface
    strength_pa: float | None
    strength_error: float | None
    target_poisson_ratio: float | None
    poisson_ratio: float | None
    modulus_converged: bool | None
    strength_converged: bool | None
    iterations: tuple[Mapping[str, Any], ...]
    notes: tuple[str, ...]
    options: Mapping[str, Any]
    key: str
    bond_model: str = "bpm"  #: the bond model the scales were found with (coeffs.BOND_MODELS)
    target_tensile_strength_pa: float | None = None  #: sigma_t, where it was a target
    tensile_strength_pa: float | None = None
    tensile_strength_converged: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["iterations"] = [dict(i) for i in self.iterations]
        d["notes"] = list(self.notes)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Calibration":
        d = dict(d)
        d.setdefault("shear_strength_scale", 1.0)  # caches written before the second lever
        d.setdefault("bond_model", DEFAULT_BOND_MODEL)  # records written before bond models
        d["iterations"] = tuple(d["iterations"])
        d["notes"] = tuple(d["notes"])
        return cls(**d)

    @property
    def orientation(self) -> str:
        """The lattice orientation the calibration was made on (records without one:
        "rows", the only lattice there was)."""
        return (self.options or {}).get("orientation", "rows")

    @property
    def scales(self) -> tuple[float, float, float]:
        """(stiffness, strength, shear_strength): what :func:`hmadem.micro.scaled` takes
        per phase."""
        return (self.stiffness_scale, self.strength_scale, self.shear_strength_scale)


def _check_model(c: Calibration, bond_model: str | None, who: str,
                 orientation: str | None = None) -> None:
    if bond_model is not None and c.bond_model != bond_model:
        raise InputError(f"calibration: {who} {c.material!r} was calibrated with bond model "
                         f"{c.bond_model!r}, the model uses {bond_model!r}; calibrate it with "
                         f"--bond-model {bond_model} (or build with --bond-model {c.bond_model})")
    made_on = c.orientation
    if orientation is not None and made_on != orientation:
        raise InputError(f"calibration: {who} {c.material!r} was calibrated on the {made_on!r} "
                         f"lattice, the model uses {orientation!r}; calibrate it with --lattice "
                         f"{orientation} (or build with --lattice {made_on})")


def calibrated_scales(calibrations: Mapping[str, Calibration], mixture: Mixture, *,
                      bond_model: str | None = None,
                      orientation: str | None = None) -> dict[str, tuple[float, ...]]:
    """Per-phase (stiffness, strength, shear_strength) scales of ``mixture`` for
    :func:`hmadem.micro.scaled`, and ``"interface"``: (stiffness, strength) when the
    calibrations hold one for ``mixture.interface`` (else the interface takes the
    matrix's factors, as :func:`hmadem.micro.scaled` does without one). ``bond_model``
    given: every calibration used must be of that bond model, ``orientation`` given: made
    on that lattice orientation (InputError otherwise: even a stiffness factor differs,
    by the static solve's edge correction, 1.5 % for limestone)."""
    out = {}
    for role in ("aggregate", "matrix"):
        name = getattr(mixture, role).name
        if name not in calibrations:
            raise InputError(f"calibrated_scales(): no calibration for {role} {name!r}")
        _check_model(calibrations[name], bond_model, role, orientation)
        out[role] = calibrations[name].scales
    itf = calibrations.get(mixture.interface.name)
    if itf is not None:
        _check_model(itf, bond_model, "interface", orientation)
        for role in ("aggregate", "matrix"):
            _check_model(itf, calibrations[getattr(mixture, role).name].bond_model, f"interface of the {role}")
        if itf.stiffness_scale != out["matrix"][0]:
            raise InputError(f"calibrated_scales(): interface {itf.material!r} has stiffness factor "
                             f"{itf.stiffness_scale:g}, the matrix {out['matrix'][0]:g}: the interface's "
                             "stiffness follows the matrix's (hmadem.micro.scaled)")
        out["interface"] = (itf.stiffness_scale, itf.strength_scale)
    return out


#: the calibrations shipped with hmadem, by bond model (src/hmadem/data/): bpm ones made
#: by ``python workflows/calibrate_presets.py``, pfc ones (phases and interfaces) by
#: ``hmadem calibrate --bond-model pfc ... --write``, both at the models' R = 0.5 mm
BUNDLED = "bundled"
BUNDLED_FILES = {("bpm", "rows"): "data/calibrations.json",
                 ("pfc", "rows"): "data/calibrations_pfc.json",
                 ("pfc", "columns"): "data/calibrations_pfc_columns.json"}
#: what ``bond_model=None`` loads (the bond model of the calibrations written before
#: records had one)
DEFAULT_BOND_MODEL = "bpm"


def read_calibration_file(text: str, where: str) -> dict[str, Calibration]:
    """The calibrations of one calibrations file (the bundled schema: "calibrations" by
    material and, optionally, "interfaces" by interface name; "bond_model" for all)."""
    try:
        data = json.loads(text)
        model = data.get("bond_model", DEFAULT_BOND_MODEL)
        out = {}
        for section in ("calibrations", "interfaces"):
            for name, d in (data.get(section) or {}).items():
                if name in out:
                    raise InputError(f"load_calibrations(): {where} names {name!r} twice")
                out[name] = Calibration.from_dict({"bond_model": model, **d})
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise InputError(f"load_calibrations(): {where} is not a calibrations file ({exc})") from exc
    return out


def write_calibration_file(path: str | os.PathLike, calibrations: Mapping[str, Calibration], *,
                           about: str, command: str, date: str) -> None:
    """Write ``calibrations`` (one bond model) in the bundled schema: phases under
    "calibrations", interfaces under "interfaces"; the runs' folders (``run_dir``, paths
    of the machine that made them) are left out."""
    from . import __version__
    from .io import write_json

    def portable(c: Calibration) -> dict[str, Any]:
        return _without_run_dirs(c.to_dict())

    models = {c.bond_model for c in calibrations.values()}
    if len(models) != 1:
        raise InputError(f"write_calibration_file(): one bond model per file, got {sorted(models)}")
    write_json(path, {
        "about": about, "hmadem_version": __version__, "date": date, "command": command,
        "bond_model": models.pop(),
        "calibrations": {n: portable(c) for n, c in calibrations.items() if c.kind != "interface"},
        "interfaces": {n: portable(c) for n, c in calibrations.items() if c.kind == "interface"}})


def _without_run_dirs(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _without_run_dirs(x) for k, x in v.items() if k != "run_dir"}
    if isinstance(v, (list, tuple)):
        return [_without_run_dirs(x) for x in v]
    return v


def load_calibrations(source: str | os.PathLike = BUNDLED, *,
                      bond_model: str | None = None,
                      orientation: str | None = None) -> dict[str, Calibration]:
    """Finished calibrations by material (or interface) name: ``"bundled"`` for
    hmadem's own of ``bond_model`` (None: bpm's) on the lattice ``orientation`` (None:
    "rows"), or a cache folder of ``hmadem calibrate`` (every ``*/calibration.json`` in
    it; ``bond_model``, ``orientation`` given: only those of that bond model, made on
    that orientation)."""
    if str(source) == BUNDLED:
        from importlib.resources import files

        key = (bond_model or DEFAULT_BOND_MODEL, orientation or "rows")
        if key not in BUNDLED_FILES:
            raise InputError(f"load_calibrations(): no bundled calibrations for bond model "
                             f"{key[0]!r} on the {key[1]!r} lattice; bundled: "
                             + ", ".join(f"{m} on {o}" for m, o in sorted(BUNDLED_FILES))
                             + ("; the square lattice is not calibrated (Eqs. 11 and 13 hold "
                                "on it as they stand): use --calibration none"
                                if key[1] == "square" else ""))
        try:
            text = files("hmadem").joinpath(BUNDLED_FILES[key]).read_text()
        except OSError as exc:
            raise InputError(f"load_calibrations(): hmadem's bundled {key[0]} calibrations cannot be "
                             f"read ({exc}); reinstall hmadem, or give a cache folder") from exc
        return read_calibration_file(text, f"bundled {BUNDLED_FILES[key]}")
    root = Path(source)
    if not root.is_dir():
        raise InputError(f"load_calibrations(): {root} is not a folder of calibrations "
                         "(hmadem calibrate --cache DIR), nor 'bundled'")
    out, others, other_lattice = {}, set(), {}
    for f in sorted(root.glob("*/calibration.json")):
        c = Calibration.from_dict(json.loads(f.read_text()))
        if bond_model is not None and c.bond_model != bond_model:
            others.add(c.bond_model)
            continue
        if orientation is not None and c.orientation != orientation:
            other_lattice.setdefault(c.material, c)  # kept only if nothing else: the
            continue                                 # check then names the lattice
        out[c.material] = c
    for name, c in other_lattice.items():
        out.setdefault(name, c)
    if not out:
        held = f" (it holds {', '.join(sorted(others))} ones)" if others else ""
        raise InputError(f"load_calibrations(): no {bond_model + ' ' if bond_model else ''}"
                         f"calibration.json under {root}{held}")
    return out


def mixture_scales(calibration: str | os.PathLike | Mapping[str, Any] | None,
                   mixture: Mixture, *, bond_model: str | None = None,
                   orientation: str | None = None) -> dict[str, tuple[float, ...]] | None:
    """Per-phase scales of ``mixture`` from ``calibration``: None (none), ``"bundled"``
    or a cache folder (:func:`load_calibrations` of ``bond_model``, each calibration
    checked to be of it), or the scales themselves ({"aggregate": (k, S[, Ss]),
    "matrix": (...)[, "interface": (k, S)]}, checked and returned as tuples)."""
    if calibration is None:
        return None
    if isinstance(calibration, Mapping):
        out = {}
        for role in ("aggregate", "matrix", "interface"):
            f = calibration.get(role)
            if role == "interface" and f is None:
                continue
            sizes = (2,) if role == "interface" else (2, 3)
            if f is None or isinstance(f, (str, bytes)) or len(tuple(f)) not in sizes:
                raise InputError(f"calibration: {role} scales must be (stiffness, strength"
                                 f"{'' if role == 'interface' else '[, shear_strength]'}), got {f!r}")
            out[role] = tuple(float(v) for v in f)
        return out
    return calibrated_scales(load_calibrations(calibration, bond_model=bond_model,
                                               orientation=orientation),
                             mixture, bond_model=bond_model, orientation=orientation)
