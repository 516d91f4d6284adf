"""What the reproduction takes: its options, E*_AM per mixture and frequency, the
sections, the calibrations to apply, and :func:`section_model`, through which every
model of the reproduction is built (:func:`hmadem.lmp.build.build_model`).

Everything is SI inside (lengths m, moduli Pa); :class:`ReproduceOptions` checks all of
it when it is made, so a bad input fails before the first run.
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..calibrate import CalibrationOptions, calibrate, calibration_key, load_calibrations
from ..correction import V_O
from ..errors import InputError
from ..image.io import file_sha256, read_section, resolve_scale
from ..image.segment import SegmentParams, segment
from ..image.synth import SynthParams, synthesize
from ..lmp.build import BuildOptions, Section, build_micro, build_model
from ..lmp.folder import ModelFolder
from ..micro import MixtureMicro
from ..paper import TABLE4
from ..safety import check_token
from ..units import KPA, MM, MPA
from ..validate import positive_number

__all__ = ["EQ18", "PAPER_FREQUENCIES_HZ", "PAPER_MIXTURES", "ReproduceOptions", "SOURCE_EQ18",
           "SOURCE_TABLE2", "SOURCE_USER", "TARGET_CAL_MODULUS", "TARGET_CAL_STRENGTH",
           "TARGET_MODULUS_MEAN_ABS", "TARGET_STRENGTH", "TARGET_WALL_TIME_S",
           "applied_calibration", "back_calculated_matrix_modulus", "calibration_rows",
           "default_matrix_moduli", "e_am_source", "finished_calibrations", "load_matrix_moduli",
           "resolve_matrix_moduli", "scan_section", "section_model", "synthetic_section"]

#: the paper's three mixtures (names of the bundled library)
PAPER_MIXTURES = ("ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5")
#: the frequencies of Table 4, Hz
PAPER_FREQUENCIES_HZ = (25.0, 5.0, 1.0)
#: Eq. 18's coefficients (E in MPa)
EQ18 = {"a": 1.983, "b": 0.787, "c": 3.909}
#: the issue's targets
TARGET_CAL_MODULUS = 0.02
TARGET_CAL_STRENGTH = 0.05
TARGET_MODULUS_MEAN_ABS = 0.15
TARGET_STRENGTH = 0.05
TARGET_WALL_TIME_S = 1800.0

#: where an E*_AM came from (the source recorded with every modulus run)
SOURCE_TABLE2 = "Table 2: E* at 1 Hz (bundled library; CNF values corrected, docs/paper-consistency.md)"
SOURCE_EQ18 = "back-calculated: Eq. 18 at V_o = 0.59 equals Table 4's DEM E_c* at this frequency"
SOURCE_USER = "user input"

# ------------------------------------------------------------------------ options


def _tuple(v: Any) -> tuple:
    if isinstance(v, (str, bytes)):
        return (v,)
    return tuple(v)


@dataclass(frozen=True)
class ReproduceOptions:
    """What the reproduction runs (SI; lengths in m).

    mixtures: mixtures of the library. frequencies_hz: the quasi-elastic frequencies.
    matrix_moduli_file: a TOML/JSON file of E*_AM per mixture and frequency
    (:func:`load_matrix_moduli`); matrix_moduli_pa: {mixture: {frequency_hz: Pa}} on top
    of it; both override :func:`default_matrix_moduli`. materials_files: extra material
    TOML files for the library.

    Sections: synthetic width_m x height_m (the paper's 25 x 50 mm) with target
    aggregate ``fraction`` and ``seed`` (the same section for every mixture, so that
    the mixtures differ by their materials only), stones from ``min_stone_m``; or
    ``scans``: {mixture: image path}, segmented with scan_polarity,
    scan_specimen_mask and scan_min_aggregate_m (smaller stones are matrix), at
    scan_m_per_px or scan_dpi, cut to scan_window_m (x, y, width, height from the
    top-left corner; None: the whole image).

    radius_m: disk radius (paper 0.127 mm; 0.5 mm keeps the whole run near 20 minutes
    on 2 cores). calibrate: apply single-phase calibrations; calibration_source:
    "bundled" by default (hmadem's own, made by workflows/calibrate_presets.py at the
    models' R = 0.5 mm and about their disk count, 1,459: the strength of a regular
    lattice depends on its size in disks; the stiffness is iterated on the static solve
    and checked by one DEM run); None runs them here (cached in calibration_dir, default
    OUTDIR/calibration) with
    calibration_particles disks of radius_m (1,459: the default section's count at
    0.5 mm), at most calibration_max_iterations runs
    per target; "bundled" (hmadem's own, src/hmadem/data/calibrations.json) or a folder
    of finished calibrations (hmadem calibrate --cache DIR) applies those instead, as
    they are (whatever R they were made at); the strength is
    calibrated for the phases of calibrate_strength_kinds ("matrix", "aggregate") only
    (a limestone compression to failure costs minutes and the aggregate rarely breaks
    in an HMA compression). strength_tests: run the compressions to failure.
    fraction_sweep: extra sections of fraction_sweep_mixture at these target fractions,
    tested at fraction_sweep_frequencies_hz (Fig. 9, and our exponent c of Eq. 18) and,
    with fraction_sweep_strength (and strength_tests), compressed to failure (our
    exponent c of Eq. 22): Eqs. 20 and 22 are applied with the paper's constants and with
    these, the constants our DEM fits on its own sweep, as the paper fitted its own.
    compression_rate_m_s: plate speed of the compressions to failure (0.0125 m/s, as
    the demo: at the protocols' 0.02 m/s the calibrated AC5-neat model's plate forces
    were 2.15 % apart at the peak, over the 2 % limit). dump_every: particle and bond
    dump interval of the compressions (force chains, crack maps). figures_dpi: resolution of the embedded figures. progress: tqdm bars
    of the runs (None: when stderr is a terminal).

    Table 5's columns with the paper's protocol (:data:`hmadem.presets.PRESETS`
    "paper", :mod:`hmadem.reproduce.preset`; all with strength_tests only):
    preset_tests: each mixture's section as the preset's model (square lattice, pfc
    bonds, Eqs. 9-17 uncalibrated, at radius_m) compressed with the preset's settings
    (0.05 m/s, local damping 0.7) and again at quasi_static_rate_m_s (0.005 m/s: on the
    R = 0.5 mm square-lattice preset model, halving it to 0.0025 m/s moved S_i by
    -1.3 %, within the project's quasi-static criterion of <= 3 %). idt_tests: the
    virtual IDT (Eq. 3) of a disk of idt_diameter_m (the lab's 150 mm: 17,500 disks at
    R = 0.5 mm, about 15 minutes per mixture) of a seeded synthetic section at target
    fraction 0.59 with the preset's model at the preset's settings.
    """

    mixtures: tuple[str, ...] = PAPER_MIXTURES
    frequencies_hz: tuple[float, ...] = PAPER_FREQUENCIES_HZ
    matrix_moduli_file: str | None = None
    matrix_moduli_pa: Mapping[str, Mapping[float, float]] = field(default_factory=dict)
    materials_files: tuple[str, ...] = ()
    width_m: float = 25.0 * MM
    height_m: float = 50.0 * MM
    fraction: float = 0.5
    seed: int = 1
    min_stone_m: float = 2.0 * MM
    scans: Mapping[str, str] = field(default_factory=dict)
    scan_m_per_px: float | None = None
    scan_dpi: float | None = None
    scan_window_m: tuple[float, float, float, float] | None = None
    scan_polarity: str = "lighter"
    scan_specimen_mask: str = "auto"
    scan_min_aggregate_m: float = 2.0 * MM
    radius_m: float = 0.5 * MM
    calibrate: bool = True
    calibration_source: str | None = "bundled"
    calibration_dir: str | None = None
    calibration_particles: int = 1459
    calibration_max_iterations: int = 3
    calibrate_strength_kinds: tuple[str, ...] = ("matrix",)
    strength_tests: bool = True
    fraction_sweep: tuple[float, ...] = (0.4, 0.6)
    fraction_sweep_mixture: str = "ac5_neat"
    fraction_sweep_frequencies_hz: tuple[float, ...] = (25.0, 1.0)
    fraction_sweep_strength: bool = True
    compression_rate_m_s: float = 0.0125
    dump_every: int = 6000
    figures_dpi: int = 100
    progress: bool | None = None
    preset_tests: bool = True
    quasi_static_rate_m_s: float = 0.005
    idt_tests: bool = True
    idt_diameter_m: float = 150.0 * MM

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        for name in ("mixtures", "frequencies_hz", "materials_files", "calibrate_strength_kinds",
                     "fraction_sweep", "fraction_sweep_frequencies_hz"):
            try:
                set_(name, _tuple(getattr(self, name)))
            except TypeError:
                raise InputError(f"ReproduceOptions(): {name} must be a list, got "
                                 f"{getattr(self, name)!r}") from None
        if not self.mixtures:
            raise InputError("ReproduceOptions(): give at least one mixture")
        if len(set(self.mixtures)) != len(self.mixtures):
            raise InputError(f"ReproduceOptions(): mixtures repeat: {list(self.mixtures)}")
        for m in self.mixtures + (self.fraction_sweep_mixture,):
            check_token(m, "ReproduceOptions(): mixture name")
        if not self.frequencies_hz:
            raise InputError("ReproduceOptions(): give at least one frequency")
        set_("frequencies_hz", tuple(_frequency(f, "frequencies_hz") for f in self.frequencies_hz))
        set_("fraction_sweep_frequencies_hz", tuple(
            _frequency(f, "fraction_sweep_frequencies_hz") for f in self.fraction_sweep_frequencies_hz))
        for name in ("width_m", "height_m", "radius_m", "min_stone_m", "scan_min_aggregate_m",
                     "compression_rate_m_s", "quasi_static_rate_m_s", "idt_diameter_m"):
            positive_number(getattr(self, name), f"ReproduceOptions(): {name}")
        for name in ("strength_tests", "preset_tests", "idt_tests"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"ReproduceOptions(): {name} must be True or False, "
                                 f"got {getattr(self, name)!r}")
        if self.radius_m > 5 * MM:
            raise InputError(f"ReproduceOptions(): radius_m is in metres; {self.radius_m!r} m "
                             "is a disk larger than 5 mm (did you mean mm?)")
        if self.width_m > 1.0 or self.height_m > 1.0:
            raise InputError("ReproduceOptions(): width_m and height_m are in metres "
                             f"(got {self.width_m!r}, {self.height_m!r})")
        if self.idt_diameter_m > 1.0:
            raise InputError(f"ReproduceOptions(): idt_diameter_m is in metres; {self.idt_diameter_m!r} m "
                             "is a disk larger than 1 m (did you mean mm?)")
        if self.strength_tests and self.idt_tests and self.idt_diameter_m < 20 * self.radius_m:
            raise InputError(f"ReproduceOptions(): idt_diameter_m {self.idt_diameter_m:g} m is under "
                             f"20 disk radii ({20 * self.radius_m:g} m): its loading strips hold no disk")
        for v in (self.fraction,) + self.fraction_sweep:
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v <= 0.75):
                raise InputError(f"ReproduceOptions(): aggregate fractions must be in (0, 0.75], got {v!r}")
        if not (isinstance(self.seed, int) and not isinstance(self.seed, bool)):
            raise InputError(f"ReproduceOptions(): seed must be an integer, got {self.seed!r}")
        for name, lo in (("calibration_particles", 50), ("calibration_max_iterations", 1),
                         ("dump_every", 0), ("figures_dpi", 30)):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
                raise InputError(f"ReproduceOptions(): {name} must be an integer >= {lo}, got {v!r}")
        bad = set(self.calibrate_strength_kinds) - {"matrix", "aggregate"}
        if bad:
            raise InputError(f"ReproduceOptions(): calibrate_strength_kinds must be 'matrix' "
                             f"and/or 'aggregate', got {sorted(bad)}")
        if not isinstance(self.scans, Mapping):
            raise InputError(f"ReproduceOptions(): scans must map mixture -> image path, got {self.scans!r}")
        set_("scans", {str(k): str(v) for k, v in self.scans.items()})
        extra = sorted(set(self.scans) - set(self.mixtures))
        if extra:
            raise InputError(f"ReproduceOptions(): scans given for {extra}, which are not among "
                             f"the mixtures {list(self.mixtures)}")
        if self.scans:
            if (self.scan_m_per_px is None) == (self.scan_dpi is None):
                raise InputError("ReproduceOptions(): scans need their scale: give exactly one of "
                                 "scan_m_per_px (--scan-mm-per-px) or scan_dpi (--scan-dpi)")
            positive_number(self.scan_m_per_px if self.scan_m_per_px is not None else self.scan_dpi,
                      "ReproduceOptions(): scan scale")
        if self.scan_window_m is not None:
            w = _tuple(self.scan_window_m)
            if len(w) != 4 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in w) \
                    or w[2] <= 0 or w[3] <= 0 or w[0] < 0 or w[1] < 0:
                raise InputError("ReproduceOptions(): scan_window_m must be (x, y, width, height) in m, "
                                 f"x, y >= 0 and width, height > 0, got {self.scan_window_m!r}")
            set_("scan_window_m", tuple(float(v) for v in w))
        if not isinstance(self.matrix_moduli_pa, Mapping):
            raise InputError("ReproduceOptions(): matrix_moduli_pa must map mixture -> "
                             f"{{frequency_hz: Pa}}, got {self.matrix_moduli_pa!r}")
        set_("matrix_moduli_pa", _check_moduli(self.matrix_moduli_pa, "matrix_moduli_pa", 1.0))

    @classmethod
    def quick(cls, **changes: Any) -> "ReproduceOptions":
        """A tiny route for tests and smoke runs (well under a minute): one mixture, one
        frequency (25 Hz, a back-calculated E*_AM), a 6 x 12 mm window of 0.5 mm disks,
        stiffness-only calibrations of 150 disks, no fraction sweep, a 20 mm IDT disk."""
        base = dict(mixtures=("ac5_neat",), frequencies_hz=(25.0,), width_m=6 * MM,
                    height_m=12 * MM, min_stone_m=1.0 * MM, seed=3, radius_m=0.5 * MM,
                    calibration_source=None, calibration_particles=150,
                    calibration_max_iterations=2,
                    calibrate_strength_kinds=(), fraction_sweep=(), dump_every=500,
                    figures_dpi=60, progress=False, idt_diameter_m=20 * MM)
        base.update(changes)
        return cls(**base)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["matrix_moduli_pa"] = {m: {str(f): v for f, v in fs.items()}
                                 for m, fs in self.matrix_moduli_pa.items()}
        d["scans"] = dict(self.scans)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d


def _frequency(f: Any, what: str) -> float:
    if isinstance(f, str):
        try:
            f = float(f)
        except ValueError:
            raise InputError(f"{what}: a frequency must be a number (Hz), got {f!r}") from None
    return positive_number(f, f"{what}: frequency (Hz)")


def _check_moduli(moduli: Mapping[Any, Any], where: str, factor: float) -> dict[str, dict[float, float]]:
    """{mixture: {frequency_hz: value}} -> {mixture: {float Hz: Pa}} (value x factor)."""
    out: dict[str, dict[float, float]] = {}
    for mix, per_f in moduli.items():
        if not isinstance(mix, str):
            raise InputError(f"{where}: mixture names must be strings, got {mix!r}")
        if not isinstance(per_f, Mapping) or not per_f:
            raise InputError(f"{where}: {mix!r} must map frequency (Hz) -> E*_AM, got {per_f!r}")
        out[mix] = {}
        for f, v in per_f.items():
            hz = _frequency(f, f"{where}: {mix}")
            e = positive_number(v, f"{where}: E*_AM of {mix} at {hz:g} Hz")
            out[mix][hz] = e * factor
    return out

# --------------------------------------------------------- E*_AM per frequency


def back_calculated_matrix_modulus(dem_modulus_pa: float, v: float = V_O, *,
                                   a: float = EQ18["a"], b: float = EQ18["b"],
                                   c: float = EQ18["c"]) -> float:
    """E*_AM (Pa) for which Eq. 18 at aggregate fraction ``v`` returns ``dem_modulus_pa``.

    Eq. 18 inverted: E_am [MPa] = (E [MPa] / (a exp(c v)))^(1/b). With ``v`` = V_o and
    Table 4's corrected DEM E_c* this is the E*_AM the paper's DEM must have used."""
    e = positive_number(dem_modulus_pa, "back_calculated_matrix_modulus(): dem_modulus_pa")
    return (e / MPA / (a * math.exp(c * v))) ** (1.0 / b) * MPA


def default_matrix_moduli(library, mixtures: Iterable[str],
                          frequencies_hz: Iterable[float]) -> dict[str, dict[float, tuple[float, str]]]:
    """{mixture: {f: (E*_AM Pa, source)}} where a default exists: 1 Hz from the library
    (Table 2), the other frequencies of Table 4 (5, 25 Hz) back-calculated from Eq. 18
    and Table 4's DEM E_c* of the mixture."""
    out: dict[str, dict[float, tuple[float, str]]] = {}
    for name in mixtures:
        mix = library.mixture(name)
        per: dict[float, tuple[float, str]] = {}
        for f in frequencies_hz:
            f = float(f)
            if f == 1.0:
                per[f] = (float(mix.matrix.elastic_modulus), SOURCE_TABLE2)
            elif f.is_integer() and (name, int(f)) in TABLE4:
                per[f] = (back_calculated_matrix_modulus(TABLE4[(name, int(f))][1] * MPA), SOURCE_EQ18)
        out[name] = per
    return out


def load_matrix_moduli(path: str | os.PathLike) -> dict[str, dict[float, float]]:
    """E*_AM per mixture and frequency from a TOML or JSON file, in Pa.

    One top-level table, ``matrix_modulus_mpa`` (or ``_kpa``, ``_pa``, ``_gpa``), of
    mixtures, each mapping frequency in Hz (as a key: ``"25" = 1144.0``, ``"2.5" = ...``)
    to the matrix modulus in that unit::

        [matrix_modulus_mpa.ac5_neat]
        "25" = 1144
        "5" = 642
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"matrix-moduli file {p} does not exist")
    text = p.read_text("utf-8")
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        kind = "JSON" if p.suffix.lower() == ".json" else "TOML"
        raise InputError(f"matrix-moduli file {p} is not valid {kind}: {exc}") from None
    units = {"matrix_modulus_pa": 1.0, "matrix_modulus_kpa": KPA, "matrix_modulus_mpa": MPA,
             "matrix_modulus_gpa": 1e9}
    if not isinstance(data, Mapping) or not data or set(data) - set(units):
        got = sorted(data) if isinstance(data, Mapping) else type(data).__name__
        raise InputError(f"matrix-moduli file {p}: expected one top-level table "
                         f"{' or '.join(units)}, got {got}")
    out: dict[str, dict[float, float]] = {}
    for key, table in data.items():
        if not isinstance(table, Mapping):
            raise InputError(f"matrix-moduli file {p}: {key} must be a table of mixtures")
        for mix, per in _check_moduli(table, f"matrix-moduli file {p}", units[key]).items():
            out.setdefault(mix, {}).update(per)
    return out


def resolve_matrix_moduli(library, mixtures: Sequence[str], frequencies: Mapping[str, Iterable[float]],
                          overrides: Mapping[str, Mapping[float, float]] | None = None,
                          ) -> dict[str, dict[float, tuple[float, str]]]:
    """{mixture: {f: (Pa, source)}} for every mixture and its frequencies: the defaults,
    replaced by ``overrides`` ({mixture: {f: Pa}}); a frequency without either is an
    InputError naming it."""
    overrides = overrides or {}
    unknown = sorted(set(overrides) - set(library.mixtures))
    if unknown:
        raise InputError(f"matrix moduli given for unknown mixture(s) {unknown}; known: "
                         f"{', '.join(sorted(library.mixtures))}")
    out = {}
    for name in mixtures:
        fs = sorted(set(float(f) for f in frequencies[name]), reverse=True)
        per = default_matrix_moduli(library, [name], fs)[name]
        for f, v in (overrides.get(name) or {}).items():
            per[float(f)] = (float(v), SOURCE_USER)
        missing = [f for f in fs if f not in per]
        if missing:
            fl = ", ".join(f"{f:g} Hz" for f in missing)
            raise InputError(
                f"no matrix modulus E*_AM for mixture {name!r} at {fl}: the paper gives 1 Hz "
                "(Table 2) and hmadem back-calculates 5 and 25 Hz from Eq. 18 and Table 4 only; "
                f"give it with --matrix-modulus {name}:{missing[0]:g}=MPA or in a "
                "--matrix-moduli file")
        out[name] = {f: per[f] for f in fs}
    return out



def e_am_source(source: str | None) -> str:
    """Where a row's E*_AM came from, in one word: "measured" (Table 2, 1 Hz),
    "back-calculated" (Eq. 18 inverted on the paper's DEM E_c*) or "user input"."""
    if source == SOURCE_TABLE2:
        return "measured"
    if source == SOURCE_EQ18:
        return "back-calculated"
    return "user input"


# ------------------------------------------------------------- sections and models


def synthetic_section(width_m: float, height_m: float, fraction: float, seed: int,
                      min_stone_m: float) -> Section:
    """The seeded synthetic section (:func:`hmadem.image.synth.synthesize`) of
    ``width_m`` x ``height_m`` with target aggregate ``fraction``, stones from
    ``min_stone_m`` (m). Its provenance is {"section": {"kind": "synthetic", ...}}."""
    p = SynthParams(width_mm=width_m / MM, height_mm=height_m / MM, target_fraction=fraction,
                    seed=seed, min_size_mm=min_stone_m / MM)
    sec = synthesize(p)
    return Section(sec.labels, sec.m_per_px, None, {"section": {
        "kind": "synthetic", "seed": seed, "target_fraction": fraction,
        "true_pixel_fraction": float(sec.true_fraction), "n_stones": int(len(sec.polygons)),
        "width_m": width_m, "height_m": height_m, "min_stone_m": min_stone_m}})


def scan_section(path: str, options: ReproduceOptions) -> Section:
    """A scanned section, segmented with the options' scan settings and cut to their
    window. Its provenance is {"section": {"kind": "scan", ...}}."""
    image = read_section(path)
    m_per_px = resolve_scale(image.shape, mm_per_px=None if options.scan_m_per_px is None
                             else options.scan_m_per_px / MM, dpi=options.scan_dpi)
    params = SegmentParams(polarity=options.scan_polarity, specimen_mask=options.scan_specimen_mask,
                           min_aggregate_size_mm=options.scan_min_aggregate_m / MM)
    pm = segment(image, m_per_px, params)
    return Section(pm.labels, m_per_px, options.scan_window_m, {"section": {
        "kind": "scan", "path": str(Path(path).resolve()), "sha256": file_sha256(path),
        "shape_px": list(image.shape), "m_per_px": m_per_px,
        "window_m": list(options.scan_window_m) if options.scan_window_m else None,
        "segmentation": params.to_dict()}})


def section_model(model_dir: str | os.PathLike, section: Section, mixture, scales, radius_m: float, *,
                  overwrite: bool = False) -> tuple[ModelFolder, MixtureMicro]:
    """Every model of the reproduction: :func:`hmadem.lmp.build.build_model` of a
    rectangular ``section`` at ``radius_m`` with the calibration ``scales``
    ({"aggregate": (k, S, Ss), "matrix": (...)}, or None; recorded in model.json, so
    that :func:`hmadem.protocols.quasi_elastic` applies them again at every frequency).
    Returns the model folder and the micro parameters it was written with."""
    options = BuildOptions.of(radius_m=radius_m, shape="rect", overwrite=overwrite)
    folder = build_model(model_dir, section, mixture, options, calibration=scales,
                         provenance={"source": "hmadem reproduce"})
    micro, _ = build_micro(mixture, options, calibration=scales)
    return folder, micro


# ------------------------------------------------------------------ calibrations


def finished_calibrations(options: ReproduceOptions):
    """The finished calibrations of ``options.calibration_source`` (None: none)."""
    if not options.calibration_source:
        return None
    try:
        return load_calibrations(options.calibration_source)
    except (OSError, ValueError, KeyError) as exc:
        if isinstance(exc, InputError):
            raise InputError(f"run_reproduction(): {exc}") from None
        raise InputError(f"run_reproduction(): cannot read the calibrations "
                         f"{options.calibration_source!r}: {exc}") from None


def calibration_rows(mixes, cal_dir: Path, options: ReproduceOptions, say: Callable[[str], None],
                     finished=None) -> tuple[list[dict], dict]:
    """Calibrate every phase of ``mixes`` (or take them from ``finished``, name ->
    Calibration); (rows per material, {mixture: scales})."""
    if not options.calibrate:
        say("calibration: off (Eqs. 9-17 as they are)")
        return [], {}
    materials: dict[str, Any] = {}
    for mix in mixes:
        for role in ("aggregate", "matrix"):
            m = getattr(mix, role)
            materials.setdefault(m.name, m)
    rows: dict[str, dict[str, Any]] = {}
    if finished is not None:
        missing = sorted(set(materials) - set(finished))
        if missing:
            raise InputError(f"run_reproduction(): the calibrations {options.calibration_source!r} "
                             f"have none for {missing} (they have {sorted(finished)})")
        for name in materials:
            row = applied_calibration(finished[name])
            row.update(key=finished[name].key, from_cache=True, source=str(options.calibration_source))
            rows[name] = row
            say(f"calibration of {name}: from {options.calibration_source} (R = "
                f"{(row['calibration_radius_m'] or math.nan) / MM:g} mm, {row['calibration_particles']} disks): "
                f"stiffness x {row['stiffness_scale']:.4g}, S x {row['strength_scale']:.4g}, "
                f"Ss x {row['shear_strength_scale']:.4g}")
        materials = {}
    for name, material in materials.items():
        opts = CalibrationOptions(n_particles=options.calibration_particles, radius=options.radius_m,
                                  modulus_method="static",
                                  max_iterations=options.calibration_max_iterations,
                                  calibrate_strength=material.kind in options.calibrate_strength_kinds)
        cached = (cal_dir / f"{name}-{calibration_key(material, opts)}" / "calibration.json").is_file()
        say(f"calibration of {name} ({material.kind}): {options.calibration_particles} disks of "
            f"R = {options.radius_m / MM:g} mm, modulus{' and strength' if opts.calibrate_strength else ''}"
            + (f" (read from the cache {cal_dir})" if cached else f" (cache: {cal_dir})"))
        cal = calibrate(material, cal_dir, options=opts, progress=options.progress,
                        log=lambda s: say("    " + s))
        row = applied_calibration(cal)
        row["calibration_options"] = opts.to_dict()
        row["key"] = cal.key
        row["from_cache"] = cached
        rows[name] = row
        msg = (f"    applied: stiffness x {row['stiffness_scale']:.4g} (E {row['modulus_error_percent']:+.2f} %)")
        if row["strength_runs"]:
            msg += (f", bond strengths S x {row['strength_scale']:.4g}, shear Ss x "
                    f"{row['shear_strength_scale']:.4g} (sigma_c {row['strength_error_percent']:+.1f} %)")
        say(msg)
    def factors(name: str) -> tuple[float, float, float]:
        r = rows[name]
        return (r["stiffness_scale"], r["strength_scale"], r["shear_strength_scale"])

    scales = {mix.name: {"aggregate": factors(mix.aggregate.name), "matrix": factors(mix.matrix.name)}
              for mix in mixes}
    return list(rows.values()), scales


def applied_calibration(cal) -> dict[str, Any]:
    """The scales to apply from a :class:`~hmadem.calibrate.Calibration`: those of its
    best *tested* runs (least |error|), with the errors they gave.

    A calibration whose target did not converge may report the update after its last
    run (never tested) with the error of the run before; here scales and errors always
    belong to one run. The phase's factors for :func:`hmadem.micro.scaled` are
    (stiffness, strength, shear_strength): kn, ks; Sn and Ss; Ss alone (the two levers
    of sigma_c, hmadem.calibrate says why)."""
    # a failed run has no error; a rejected one (not quasi-static, or a bond broke in a
    # modulus run) is never applied
    its = [i for i in cal.iterations if "error" in i and not i.get("rejected")]
    mod_all = [i for i in its if i.get("target") == "modulus"]
    # a DEM modulus run (the check of a static calibration) reports what the runs give
    mod = [i for i in mod_all if i.get("method") != "static"] or mod_all
    strg = [i for i in its if i.get("target") == "compressive_strength"]
    bm = min(mod, key=lambda i: abs(i["error"])) if mod else None
    bs = min(strg, key=lambda i: abs(i["error"])) if strg else None
    first = mod_all[0] if mod_all else None  # Eqs. 9-17 as they are (scale 1)
    return {
        "material": cal.material, "kind": cal.kind,
        "stiffness_scale": float(bm["stiffness_scale"]) if bm else 1.0,
        "strength_scale": _sc(bs)[0] if bs else 1.0,
        "shear_strength_scale": _sc(bs)[1] if bs else 1.0,
        "target_modulus_mpa": cal.target_modulus_pa / MPA,
        "modulus_mpa": bm["modulus_pa"] / MPA if bm else None,
        "modulus_error_percent": 100 * bm["error"] if bm else None,
        "uncalibrated_modulus_mpa": first["modulus_pa"] / MPA if first else None,
        "uncalibrated_modulus_error_percent": 100 * first["error"] if first else None,
        "modulus_runs": len(mod),
        "target_strength_mpa": cal.target_strength_pa / MPA,
        "strength_mpa": bs["strength_pa"] / MPA if bs else None,
        "strength_error_percent": 100 * bs["error"] if bs else None,
        "strength_runs": len(strg),
        "strength_history": [(*_sc(i), i["strength_pa"] / MPA) for i in strg],
        "strength_converged": cal.strength_converged,
        "target_poisson_ratio": cal.target_poisson_ratio,
        "poisson_ratio": cal.poisson_ratio,
        # E and G: the lattice's nu is fixed by kn/ks, so matching E sets G
        "matched": (cal.options or {}).get("match", "E"),
        "target_shear_modulus_mpa": cal.target_modulus_pa / MPA / (2 * (1 + cal.target_poisson_ratio))
        if cal.target_poisson_ratio is not None else None,
        "shear_modulus_mpa": (bm["modulus_pa"] / MPA / (2 * (1 + bm["poisson_ratio"])))
        if bm and bm.get("poisson_ratio") is not None else None,
        "modulus_within_2_percent": bool(bm and abs(bm["error"]) <= TARGET_CAL_MODULUS),
        "strength_within_5_percent": (bool(abs(bs["error"]) <= TARGET_CAL_STRENGTH) if bs else None),
        "scales_reported_by_calibrate": list(cal.scales),
        "calibration_radius_m": (cal.options or {}).get("radius_m"),
        "calibration_particles": (cal.options or {}).get("n_particles"),
        "notes": list(cal.notes),
    }


def _sc(iteration: Mapping[str, Any]) -> tuple[float, float]:
    """(strength, shear_strength) scales of a strength run. Calibrations of earlier
    hmadem versions recorded only one of them: ``strength_scale`` (Sn and Ss) or
    ``shear_strength_scale`` (Ss alone); the other is 1."""
    return (float(iteration.get("strength_scale", 1.0)),
            float(iteration.get("shear_strength_scale", 1.0)))

