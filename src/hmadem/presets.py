"""Named protocols: every choice of a published set-up in one place, each with its basis.

A preset is data: the section's size, the build options (keywords of
:meth:`hmadem.lmp.build.BuildOptions.of`, SI), the keywords of
:func:`hmadem.lmp.build.build_model` (the calibration) and the run settings (fields of
:class:`hmadem.lmp.settings.RunSettings`) that reproduce a publication's virtual test,
and for each choice whether the publication states it, takes it from its code's
documented default, or leaves it open (then the choice here is named as such, and the
alternatives are run beside it). Nothing in a preset is fitted to a result it is used
to predict.

    from hmadem.presets import get_preset
    p = get_preset("paper")
    p.options("section")                     # {"width_m": 0.025, "height_m": 0.05}
    BuildOptions.of(**p.options("build"))    # the model
    build_model(..., **p.options("model"))   # {"calibration": None}
    RunSettings(**p.options("run"))          # the test

``hmadem build --preset paper`` and ``hmadem run --preset paper`` apply the same, with any
option given on the command line taking precedence. docs/virtual-tests.md lists the
choices with their sources.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from .errors import InputError

__all__ = ["BASES", "STAGES", "Choice", "Preset", "PRESETS", "get_preset"]

#: where a choice applies
STAGES = {
    "section": "the section's size (width_m, height_m: m)",
    "build": "a keyword of hmadem.lmp.build.BuildOptions.of",
    "model": "a keyword of hmadem.lmp.build.build_model (calibration)",
    "run": "a field of hmadem.lmp.settings.RunSettings",
}

#: how a preset's choice is grounded
BASES = {
    "stated": "stated in the publication",
    "code_default": "the documented default of the publication's code (PFC2D 4.0 here)",
    "inferred": "not stated; inferred from the publication's own numbers",
    "open": "not stated and no default: hmadem's choice, alternatives run beside it",
}


@dataclass(frozen=True)
class Choice:
    """One choice of a preset: ``stage`` (a key of :data:`STAGES`), its ``option`` name and ``value`` (SI),
    its ``basis`` (a key of :data:`BASES`) and ``source`` (where it comes from)."""

    stage: str
    option: str
    value: Any
    basis: str
    source: str

    def __post_init__(self) -> None:
        if self.stage not in STAGES:
            raise InputError(f"Choice(): stage must be one of {sorted(STAGES)}, got {self.stage!r}")
        if self.basis not in BASES:
            raise InputError(f"Choice(): basis must be one of {sorted(BASES)}, got {self.basis!r}")


@dataclass(frozen=True)
class Preset:
    """A named set of :class:`Choice` (see the module docstring)."""

    name: str
    summary: str
    choices: tuple[Choice, ...]

    def options(self, stage: str) -> dict[str, Any]:
        """The choices of one stage (a key of :data:`STAGES`) as keywords, SI."""
        if stage not in STAGES:
            raise InputError(f"Preset.options(): stage must be one of {sorted(STAGES)}, "
                             f"got {stage!r}")
        return {c.option: c.value for c in self.choices if c.stage == stage}

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "summary": self.summary,
                "choices": [{"stage": c.stage, "option": c.option, "value": c.value,
                             "basis": c.basis, "source": c.source} for c in self.choices]}


_PFC = "Itasca, PFC2D 4.0 manual (Command Reference)"

#: the paper's uniaxial compression in PFC2D (Sect. 4; Tables 2-3)
PAPER = Preset(
    "paper",
    "the paper's PFC2D uniaxial test: 0.05 m/s top plate, fixed bottom plate, PFC2D's "
    "local damping 0.7 and no dashpots, Eqs. 9-17 uncalibrated, square lattice of "
    "R = 0.127 mm unit-thickness disks in a 25 x 50 mm section",
    (
        Choice("run", "rate_m_s", 0.05, "stated",
               "Sect. 4: the top plate moves at a constant 0.05 m/s, the bottom plate is fixed"),
        Choice("run", "local_damping", 0.7, "code_default",
               f"{_PFC}, DAMP: local damping coefficient 0.7 by default on every ball"),
        Choice("run", "timestep_rule", "pfc_local", "code_default",
               f"{_PFC}: the time step from each ball's mass over the sum of its contact "
               "stiffnesses, min sqrt(m / k), not from the eigenvalues"),
        Choice("run", "safety", 0.8, "code_default",
               f"{_PFC}, SET safety_fac: 0.8 times that estimate by default"),
        Choice("run", "density_scaling", False, "code_default",
               f"{_PFC}: no density scaling unless asked for"),
        Choice("run", "low_mode_damping", 0.0, "code_default",
               "PFC2D has no such damping; local damping is its only default one"),
        Choice("build", "radius_m", 0.127e-3, "stated",
               "Sect. 4: up to 20,000 disks of radius 0.127 mm"),
        Choice("build", "thickness_m", 1.0, "stated", "Sect. 3.5: unit thickness"),
        Choice("section", "width_m", 25e-3, "stated", "Sect. 4: a 25 mm x 50 mm image"),
        Choice("section", "height_m", 50e-3, "stated", "Sect. 4: a 25 mm x 50 mm image"),
        Choice("build", "orientation", "square", "inferred",
               "one disk per pixel: R = 0.127 mm is half a 100 dpi pixel, and 98 x 196 = "
               "19,208 disks fill 25 x 50 mm ('up to 20,000'); docs/hma-strength.md"),
        Choice("build", "bond_model", "pfc", "stated",
               "Sect. 4: contact bonds in each phase, parallel bonds at the interface "
               "(hmadem's bond_style hmadem/pfc is PFC2D's pair of laws)"),
        Choice("model", "calibration", None, "stated",
               "Table 3: the micro parameters of Eqs. 9-17 as they stand"),
        Choice("build", "contact_bending", 0.0, "code_default",
               f"{_PFC}: a contact bond carries no moment"),
        Choice("build", "damping_ratio", 0.0, "code_default",
               f"{_PFC}: contacts have no viscous dashpots unless installed"),
        Choice("build", "plate_friction", 0.0, "code_default",
               f"{_PFC}, WALL: wall friction 0 unless set"),
        Choice("build", "interface_contact_in_bond", True, "open",
               "how PFC2D's property assignment reached the aggregate-matrix contacts is not "
               "stated: the parallel bond sits beside the contact's own spring here; the "
               "interface as one contact + parallel bond measured +25 % S_i at the paper's "
               "speed (issue 22's forensic runs), not a package option yet"),
        Choice("build", "density", None, "open",
               "the paper gives no density: the materials' (materials.toml: 2,700 kg/m3 "
               "limestone, 2,250 mastic); x 4 gave +19 % S_i (workflows/paper_protocol.py)"),

    ),
)

#: the presets by name
PRESETS: Mapping[str, Preset] = {PAPER.name: PAPER}


def get_preset(name: str) -> Preset:
    """The preset ``name`` (a key of :data:`PRESETS`)."""
    try:
        return PRESETS[name]
    except (KeyError, TypeError):
        raise InputError(f"get_preset(): unknown preset {name!r} (known: "
                         f"{', '.join(sorted(PRESETS))})") from None
