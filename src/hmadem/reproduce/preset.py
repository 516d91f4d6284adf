"""Table 5's columns run with the paper's protocol (:data:`hmadem.presets.PRESETS`
"paper"), beside the lab's ICS and the reproduction's own compression:

- ``preset``: each mixture's section (the one the reproduction's own model has) built
  as the preset's model (``BuildOptions.of(**preset.options("build"))`` at the
  reproduction's radius_m; calibration None, as the preset says) and compressed with
  ``RunSettings(**preset.options("run"))``: 0.05 m/s, local damping 0.7, PFC2D's time
  step; S_c by Eq. 22;
- ``quasi_static``: the same model, the same settings but the plate at
  :attr:`~hmadem.reproduce.inputs.ReproduceOptions.quasi_static_rate_m_s`; S_c by Eq. 22;
- ``idt``: the virtual IDT (protocol ``idt``; ITS, ICS by Eqs. 2-3) of a disk of
  ``idt_diameter_m`` of a seeded synthetic section of Table 1's gradation at target
  fraction 0.59, one section for all mixtures, with the preset's model at the
  preset's settings.

Every test stops at :data:`MAX_STRAIN` plate strain if it has not failed (as
workflows/paper_protocol.py does). Runs go to ``mixtures/<mixture>/preset/`` and
``mixtures/<mixture>/idt/``; :func:`preset_strength_tests` returns one row per test.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Mapping

from ..correction import V_O
from ..image.synth import SynthParams
from ..lmp.build import BuildOptions, Section, build_model
from ..lmp.folder import ModelFolder
from ..lmp.settings import RunSettings
from ..presets import get_preset
from ..protocols.registry import get
from ..units import MM, MPA
from .inputs import ReproduceOptions

__all__ = ["IDT_TARGET_FRACTION", "MAX_STRAIN", "PRESET", "idt_section", "preset_model",
           "preset_settings", "preset_strength_tests", "preset_test"]

#: the preset these columns run
PRESET = "paper"
#: target aggregate fraction of the IDT disk's section: the mixtures' V_o (Sect. 3.5)
IDT_TARGET_FRACTION = V_O
#: plate strain that ends a preset test which has not failed
MAX_STRAIN = 0.02


def preset_model(model_dir: str | os.PathLike, section: Section, mixture, radius_m: float, *,
                 disk: bool = False, overwrite: bool = False) -> ModelFolder:
    """The preset's model of ``section`` at ``radius_m`` (a disk specimen with
    ``disk``, else the section's rectangle), no model.png."""
    preset = get_preset(PRESET)
    opts = {**preset.options("build"), "radius_m": radius_m, "figure": False, "overwrite": overwrite}
    if disk:
        opts["shape"] = "disk"
    return build_model(model_dir, section, mixture, BuildOptions.of(**opts), **preset.options("model"),
                       provenance={"source": "hmadem reproduce", "preset": PRESET})


def preset_settings(rate_m_s: float | None = None, progress: bool | None = None) -> RunSettings:
    """The preset's run settings (``rate_m_s``: another plate speed, m/s)."""
    run = {**get_preset(PRESET).options("run"), "max_strain": MAX_STRAIN, "progress": progress}
    if rate_m_s is not None:
        run["rate_m_s"] = rate_m_s
    return RunSettings(**run)


def preset_test(protocol: str, model_dir: str | os.PathLike, run_dir: str | os.PathLike,
                settings: RunSettings, *, overwrite: bool = False) -> dict[str, Any]:
    """One test (a protocol of :mod:`hmadem.protocols.registry`) as a row: peak stress,
    ITS and ICS (IDT), the quasi-static figures, the plate speed and time step run."""
    res = get(protocol).run(model_dir, run_dir, settings, overwrite=overwrite)
    return {"protocol": protocol, "peak_stress_pa": res.peak_stress_pa, "its_pa": res.its_pa,
            "ics_pa": res.ics_pa, "strain_at_peak": res.strain_at_peak,
            "quasi_static": res.quasi_static, "imbalance_at_peak": res.imbalance_at_peak,
            "imbalance_instant_max": res.imbalance_instant_max,
            "rate_m_s": res.rate_m_s or settings.rate_m_s, "local_damping": settings.local_damping,
            "dt_s": res.dt_s, "steps": res.steps, "broken_bonds": dict(res.broken_bonds or {}),
            "warnings": list(res.warnings), "run_dir": res.run_dir}


def idt_section(options: ReproduceOptions) -> Section:
    """The IDT disk's seeded synthetic section: ``options.idt_diameter_m``, target
    fraction 0.59, Table 1's gradation from ``options.min_stone_m``, ``options.seed``."""
    return Section.synthetic(SynthParams(diameter_mm=options.idt_diameter_m / MM,
                                         target_fraction=IDT_TARGET_FRACTION, seed=options.seed,
                                         min_size_mm=options.min_stone_m / MM))


def _row(folder: ModelFolder, mixture: str, column: str, row: dict[str, Any]) -> dict[str, Any]:
    row.update(mixture=mixture, column=column, aggregate_fraction=float(folder.aggregate_fraction),
               n_disks=int(folder.counts["atoms_total"]), model_dir=str(folder.path))
    return row


def _compressions(out: Path, mixtures: Mapping[str, Any], sections: Mapping[str, Section],
                  options: ReproduceOptions, overwrite: bool, say) -> list[dict[str, Any]]:
    rows = []
    for name, mix in mixtures.items():
        root = out / "mixtures" / name / "preset"
        folder = preset_model(root / "model", sections[name], mix, options.radius_m, overwrite=overwrite)
        for column, rate in (("preset", None), ("quasi_static", options.quasi_static_rate_m_s)):
            settings = preset_settings(rate, options.progress)
            say(f"the paper's preset, {name}: compression at {settings.rate_m_s:g} m/s, local damping "
                f"{settings.local_damping:g} ({int(folder.counts['atoms_total']):,} disks, V_i = "
                f"{folder.aggregate_fraction:.3f})")
            row = _row(folder, name, column, preset_test("uniaxial", root / "model", root / column,
                                                         settings, overwrite=overwrite))
            rows.append(row)
            say(f"    S_i = {row['peak_stress_pa'] / MPA:.3f} MPa")
    return rows


def _idts(out: Path, mixtures: Mapping[str, Any], options: ReproduceOptions, overwrite: bool,
          say) -> list[dict[str, Any]]:
    rows = []
    section = idt_section(options)
    for name, mix in mixtures.items():
        root = out / "mixtures" / name / "idt"
        folder = preset_model(root / "model", section, mix, options.radius_m, disk=True,
                              overwrite=overwrite)
        settings = preset_settings(None, options.progress)
        say(f"the paper's preset, {name}: virtual IDT of a {options.idt_diameter_m / MM:g} mm disk "
            f"at {settings.rate_m_s:g} m/s ({int(folder.counts['atoms_total']):,} disks, V_i = "
            f"{folder.aggregate_fraction:.3f})")
        row = _row(folder, name, "idt", preset_test("idt", root / "model", root / "run", settings,
                                                    overwrite=overwrite))
        row["diameter_m"] = options.idt_diameter_m
        rows.append(row)
        say(f"    ICS = {(row['ics_pa'] or float('nan')) / MPA:.3f} MPa")
    return rows


def preset_strength_tests(out: Path, mixtures: Mapping[str, Any], sections: Mapping[str, Section],
                          options: ReproduceOptions, *, overwrite: bool = False,
                          say: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """The preset's tests of Table 5 (see the module docstring): rows with ``mixture``,
    ``column`` ("preset", "quasi_static", "idt"), the model's ``aggregate_fraction``
    and the test's results; none without ``options.strength_tests``, no compressions
    without ``options.preset_tests``, no IDT without ``options.idt_tests``."""
    rows: list[dict[str, Any]] = []
    if not options.strength_tests:
        return rows
    if options.preset_tests:
        rows += _compressions(out, mixtures, sections, options, overwrite, say)
    if options.idt_tests:
        rows += _idts(out, mixtures, options, overwrite, say)
    return rows
