"""Reproduce the paper end to end: Tables 3-5 and Figs. 7-12 next to the paper's.

For each mixture of the bundled library (``ac5_neat``, ``ac5_cnf1_5``, ``ac5_cnf6_5``):

1. a section: the seeded synthetic one (:mod:`hmadem.image.synth`, the paper's 25 x 50
   mm window) or a user scan (segmented by :mod:`hmadem.image.segment`);
2. calibrated phases: the single-phase calibrations of :mod:`hmadem.calibrate` (cached
   by hash) give per-phase stiffness and strength scales of Eqs. 9-17;
3. the quasi-elastic E*(f) at 25, 5 and 1 Hz: the 150 microstrain modulus test with the
   matrix modulus replaced by E*_AM(f) (:mod:`hmadem.protocols.quasi_elastic`);
4. a compression to failure (:func:`hmadem.protocols.uniaxial`);
5. Eqs. 19-22 correct both for the section's aggregate fraction V_i;

then tables side by side with the paper's Tables 3, 4 and 5 (measured, the paper's DEM,
ours, differences in %), the figures of Figs. 6-12, one self-contained HTML report, the
targets of issue 7 with their outcome, and the wall time.

E*_AM per frequency (:func:`default_matrix_moduli`): 1 Hz is Table 2 (the bundled
library, CNF values as corrected in docs/paper-consistency.md). The paper gives no
E*_AM at 5 and 25 Hz; they are back-calculated from Eq. 18 so that Eq. 18 at the
mixture's actual aggregate fraction V_o = 0.59 returns Table 4's DEM E_c* at that
frequency (:func:`back_calculated_matrix_modulus`). Since Eq. 20 corrects every image
to V_o, E_c* = CF(V_i) E_i* = 1.983 E_am^0.787 exp(3.909 V_o) whatever V_i was, so

    E*_AM(f) [MPa] = ( E_c,DEM*(f) [MPa] / (1.983 exp(3.909 x 0.59)) )^(1 / 0.787).

Any of them can be replaced by the user (a TOML/JSON file, :func:`load_matrix_moduli`,
or :attr:`ReproduceOptions.matrix_moduli_pa`). Everything is SI inside; tables carry
their units in the column names. docs/reproduction.md describes the workflow and its
results.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from .errors import InputError
from .validate import positive_number as _positive
from .paper import MIXTURE_LABELS, TABLE3, TABLE4, TABLE4_SPREAD, TABLE5, TABLE5_SPREAD
from .units import KPA, MM, MPA

#: the paper's three mixtures (names of the bundled library)
PAPER_MIXTURES = ("ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5")
#: the frequencies of Table 4, Hz
PAPER_FREQUENCIES_HZ = (25.0, 5.0, 1.0)
#: Eq. 18's coefficients (E in MPa)
EQ18 = {"a": 1.983, "b": 0.787, "c": 3.909}
#: the real mixtures' aggregate volume fraction (Eqs. 19-22)
V_O = 0.59
#: the issue's targets
TARGET_CAL_MODULUS = 0.02
TARGET_CAL_STRENGTH = 0.05
TARGET_MODULUS_MEAN_ABS = 0.15
TARGET_STRENGTH = 0.05
TARGET_WALL_TIME_S = 1800.0

_SRC_TABLE2 = "Table 2: E* at 1 Hz (bundled library; CNF values corrected, docs/paper-consistency.md)"
_SRC_EQ18 = "back-calculated: Eq. 18 at V_o = 0.59 equals Table 4's DEM E_c* at this frequency"
_SRC_USER = "user input"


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

    def __post_init__(self) -> None:
        from .safety import check_token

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
                     "compression_rate_m_s"):
            _positive(getattr(self, name), f"ReproduceOptions(): {name}")
        if self.radius_m > 5 * MM:
            raise InputError(f"ReproduceOptions(): radius_m is in metres; {self.radius_m!r} m "
                             "is a disk larger than 5 mm (did you mean mm?)")
        if self.width_m > 1.0 or self.height_m > 1.0:
            raise InputError("ReproduceOptions(): width_m and height_m are in metres "
                             f"(got {self.width_m!r}, {self.height_m!r})")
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
            _positive(self.scan_m_per_px if self.scan_m_per_px is not None else self.scan_dpi,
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
        stiffness-only calibrations of 150 disks, no fraction sweep."""
        base = dict(mixtures=("ac5_neat",), frequencies_hz=(25.0,), width_m=6 * MM,
                    height_m=12 * MM, min_stone_m=1.0 * MM, seed=3, radius_m=0.5 * MM,
                    calibration_source=None, calibration_particles=150,
                    calibration_max_iterations=2,
                    calibrate_strength_kinds=(), fraction_sweep=(), dump_every=500,
                    figures_dpi=60, progress=False)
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
    return _positive(f, f"{what}: frequency (Hz)")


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
            e = _positive(v, f"{where}: E*_AM of {mix} at {hz:g} Hz")
            out[mix][hz] = e * factor
    return out


# --------------------------------------------------------- E*_AM per frequency


def back_calculated_matrix_modulus(dem_modulus_pa: float, v: float = V_O, *,
                                   a: float = EQ18["a"], b: float = EQ18["b"],
                                   c: float = EQ18["c"]) -> float:
    """E*_AM (Pa) for which Eq. 18 at aggregate fraction ``v`` returns ``dem_modulus_pa``.

    Eq. 18 inverted: E_am [MPa] = (E [MPa] / (a exp(c v)))^(1/b). With ``v`` = V_o and
    Table 4's corrected DEM E_c* this is the E*_AM the paper's DEM must have used."""
    e = _positive(dem_modulus_pa, "back_calculated_matrix_modulus(): dem_modulus_pa")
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
                per[f] = (float(mix.matrix.elastic_modulus), _SRC_TABLE2)
            elif f.is_integer() and (name, int(f)) in TABLE4:
                per[f] = (back_calculated_matrix_modulus(TABLE4[(name, int(f))][1] * MPA), _SRC_EQ18)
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
    import tomllib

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
            per[float(f)] = (float(v), _SRC_USER)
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


# --------------------------------------------------------------- pure helpers


def percent_difference(ours: float | None, reference: float | None) -> float | None:
    """100 (ours / reference - 1), or None when either is missing or reference is 0."""
    if ours is None or reference is None:
        return None
    try:
        ours, reference = float(ours), float(reference)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(ours) and math.isfinite(reference)) or reference == 0:
        return None
    return 100.0 * (ours / reference - 1.0)


def _mean_abs(values: Iterable[float | None]) -> float | None:
    v = [abs(x) for x in values if x is not None]
    return sum(v) / len(v) if v else None


def table3_rows(mixtures, micro_as_run: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """Table 3 long: one row per (parameter, phase or interface): the paper's value,
    ours by Eqs. 9-17 at the paper's R = 0.127 mm, their % difference, and (when
    ``micro_as_run``: mixture name -> MixtureMicro) the value the runs used (our R,
    calibrated). Values in Table 3's units (named in ``unit``)."""
    from .micro import TABLE3_ROWS, table3

    ours = table3(mixtures)
    units = {key: label for key, label, _ in TABLE3_ROWS}
    factor = {key: f for key, _, f in TABLE3_ROWS}
    as_run: dict[str, dict[str, float]] = {}
    for m in (micro_as_run or {}).values():
        for part in (m.aggregate, m.matrix, m.interface):
            as_run.setdefault(part.name, {k: getattr(part, k) * factor[k]
                                          for k in factor if hasattr(part, k)})
    rows = []
    for column in ours.columns:
        for key, label, _ in TABLE3_ROWS:
            v = ours.at[label, column]
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue
            paper = TABLE3.get(column, {}).get(key)
            rows.append({"parameter": key, "unit": label, "column": column,
                         "paper_value": paper, "ours_value": float(v),
                         "ours_vs_paper_percent": percent_difference(v, paper),
                         "as_run_value": as_run.get(column, {}).get(key)})
    return rows


def e_am_source(source: str | None) -> str:
    """Where a row's E*_AM came from, in one word: "measured" (Table 2, 1 Hz),
    "back-calculated" (Eq. 18 inverted on the paper's DEM E_c*) or "user input"."""
    if source == _SRC_TABLE2:
        return "measured"
    if source == _SRC_EQ18:
        return "back-calculated"
    return "user input"


def table4_rows(modulus_rows: Sequence[Mapping[str, Any]],
                own_c: Mapping[float, tuple[float, str]] | None = None) -> list[dict[str, Any]]:
    """Table 4 side by side: each (mixture, frequency) run with E_i*, E_c* by Eq. 20 with
    the paper's c = 3.909 and with ``own_c`` (frequency -> (c, where it came from): the
    exponent our DEM fits on its own V_i sweep), the measured E*, the paper's DEM E_c*,
    Eq. 18 at our V_i, and the % differences. ``e_am_source`` says whether the row's
    E*_AM is measured (an independent prediction) or back-calculated from the paper's
    DEM (a comparison with the paper's DEM). A run in which a bond broke (``elastic``
    False) or that failed the quasi-static check gives no E_i* here (its value stays in
    ``ours_ei_rejected_mpa``)."""
    from .correction import corrected_modulus, modulus_eq18

    out = []
    for r in modulus_rows:
        mix, f, v_i = r["mixture"], float(r["frequency_hz"]), float(r["aggregate_fraction"])
        raw = r["modulus_pa"]
        elastic = r.get("elastic", True) is not False
        qs = r.get("quasi_static", True) is not False
        e_i = raw if (raw and elastic and qs) else None
        e_c = float(corrected_modulus(e_i, v_i)) if e_i else None
        c_own, c_src = (own_c or {}).get(f, (None, None))
        e_c_own = float(corrected_modulus(e_i, v_i, c=c_own)) if (e_i and c_own) else None
        key = (mix, int(f)) if f.is_integer() else None
        measured, paper = TABLE4.get(key, (None, None))
        spread = TABLE4_SPREAD.get(key)
        src = e_am_source(r.get("matrix_modulus_source"))
        out.append({
            "mixture": mix, "frequency_hz": f,
            "matrix_modulus_mpa": r["matrix_modulus_pa"] / MPA,
            "e_am_source": src,
            "matrix_modulus_source": r.get("matrix_modulus_source"),
            "aggregate_fraction": v_i,
            "ours_ei_mpa": e_i / MPA if e_i else None,
            "ours_ec_mpa": e_c / MPA if e_c else None,
            "own_c": c_own, "own_c_from": c_src,
            "ours_ec_own_c_mpa": e_c_own / MPA if e_c_own else None,
            "measured_e_mpa": measured, "measured_sd_mpa": spread[0] if spread else None,
            "paper_dem_ec_mpa": paper,
            "paper_printed_difference_percent": spread[4] if spread else None,
            "paper_eq18_at_our_vi_mpa": float(modulus_eq18(r["matrix_modulus_pa"], v_i)) / MPA,
            "ours_vs_measured_percent": percent_difference(e_c, measured * MPA if measured else None),
            "ours_own_c_vs_measured_percent": percent_difference(e_c_own, measured * MPA if measured else None),
            "paper_vs_measured_percent": percent_difference(paper, measured),
            "ours_vs_paper_percent": percent_difference(e_c, paper * MPA if paper else None),
            "ours_own_c_vs_paper_percent": percent_difference(e_c_own, paper * MPA if paper else None),
            "quasi_static": r.get("quasi_static"),
            "elastic": r.get("elastic"),
            "broken_bonds": r.get("broken_bonds"),
            "ours_ei_rejected_mpa": (raw / MPA) if (raw and e_i is None) else None,
            "static_difference_percent": r.get("static_difference_percent"),
            "imbalance_instant_max": r.get("imbalance_instant_max"),
        })
    return out


def table5_rows(strength_rows: Sequence[Mapping[str, Any]],
                own_c: tuple[float, str] | None = None) -> list[dict[str, Any]]:
    """Table 5 side by side: S_i, S_c (Eq. 22 with the paper's c = 0.655, and with
    ``own_c`` = (c, where from): the exponent our DEM fits on its own V_i sweep), the
    measured ICS, the paper's DEM S_c, Eq. 21 at our V_i, and the % differences (kPa,
    as Table 5)."""
    from .correction import corrected_strength, strength_eq21

    out = []
    for r in strength_rows:
        mix, v_i, s_i = r["mixture"], float(r["aggregate_fraction"]), r["peak_stress_pa"]
        s_c = float(corrected_strength(s_i, v_i)) if s_i and s_i > 0 else None
        c_own, c_src = own_c or (None, None)
        s_c_own = float(corrected_strength(s_i, v_i, c=c_own)) if (s_i and s_i > 0 and c_own) else None
        measured, paper = TABLE5.get(mix, (None, None))
        spread = TABLE5_SPREAD.get(mix)
        eq21 = None
        if r.get("matrix_modulus_pa") and r.get("cnf_percent") is not None:
            eq21 = float(strength_eq21(r["matrix_modulus_pa"], v_i, r["cnf_percent"])) / KPA
        out.append({
            "mixture": mix, "aggregate_fraction": v_i,
            "ours_si_kpa": s_i / KPA if s_i else None,
            "ours_sc_kpa": s_c / KPA if s_c else None,
            "own_c": c_own, "own_c_from": c_src,
            "ours_sc_own_c_kpa": s_c_own / KPA if s_c_own else None,
            "ours_own_c_vs_measured_percent": percent_difference(
                s_c_own, measured * KPA if measured else None),
            "measured_ics_kpa": measured, "measured_sd_kpa": spread[0] if spread else None,
            "paper_dem_sc_kpa": paper,
            "paper_printed_difference_percent": spread[4] if spread else None,
            "paper_eq21_at_our_vi_kpa": eq21,
            "ours_vs_measured_percent": percent_difference(s_c, measured * KPA if measured else None),
            "paper_vs_measured_percent": percent_difference(paper, measured),
            "ours_vs_paper_percent": percent_difference(s_c, paper * KPA if paper else None),
            "strain_at_peak": r.get("strain_at_peak"),
            "quasi_static": r.get("quasi_static"),
        })
    return out


def matrix_moduli_rows(moduli: Mapping[str, Mapping[float, tuple[float, str]]], library) -> list[dict[str, Any]]:
    """Where each E*_AM comes from, with Eq. 18 at V_o put next to Table 4's DEM E_c*
    (equal for the back-calculated ones) and the back-calculated value next to Table 2
    at 1 Hz (a consistency check of the back-calculation)."""
    from .correction import modulus_eq18

    rows = []
    for mix, per in moduli.items():
        for f, (e, src) in per.items():
            key = (mix, int(f)) if float(f).is_integer() else None
            paper = TABLE4.get(key, (None, None))[1]
            back = back_calculated_matrix_modulus(paper * MPA) / MPA if paper else None
            e18 = float(modulus_eq18(e, V_O)) / MPA
            rows.append({"mixture": mix, "frequency_hz": float(f), "matrix_modulus_mpa": e / MPA,
                         "source": src, "eq18_at_vo_mpa": e18, "paper_dem_ec_mpa": paper,
                         "eq18_vs_paper_dem_percent": percent_difference(e18, paper),
                         "back_calculated_mpa": back,
                         "table2_1hz_mpa": library.mixture(mix).matrix.elastic_modulus / MPA
                         if f == 1.0 else None})
    return rows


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


def targets(cal_rows: Sequence[Mapping[str, Any]], t4: Sequence[Mapping[str, Any]],
            t5: Sequence[Mapping[str, Any]], wall_time_s: float | None) -> dict[str, Any]:
    """The issue's targets with their outcome (None: not measured in this run)."""
    mod_ok = [r["modulus_within_2_percent"] for r in cal_rows]
    str_ok = [r["strength_within_5_percent"] for r in cal_rows if r["strength_within_5_percent"] is not None]
    meas = [r for r in t4 if r.get("e_am_source") == "measured" and r["ours_vs_measured_percent"] is not None]
    back = [r for r in t4 if r.get("e_am_source") != "measured" and r["ours_ec_mpa"] is not None]
    d4 = [r["ours_vs_measured_percent"] for r in meas]
    p4 = [r["paper_vs_measured_percent"] for r in meas]
    o4 = [r["ours_own_c_vs_measured_percent"] for r in meas]
    d5 = [r["ours_vs_measured_percent"] for r in t5 if r["ours_vs_measured_percent"] is not None]
    mean4 = _mean_abs(d4)
    rejected = [f"{r['mixture']} {r['frequency_hz']:g} Hz" for r in t4 if r["ours_ei_mpa"] is None]
    return {
        "calibration_modulus_within_2_percent": {
            "target": "every calibrated phase's E within 2 % of the lab value",
            "values_percent": {r["material"]: r["modulus_error_percent"] for r in cal_rows},
            "met": all(mod_ok) if mod_ok else None},
        "calibration_strength_within_5_percent": {
            "target": "every strength-calibrated phase's sigma_c within 5 % of the lab value",
            "values_percent": {r["material"]: r["strength_error_percent"] for r in cal_rows
                               if r["strength_error_percent"] is not None},
            "met": all(str_ok) if str_ok else None},
        "modulus_mean_abs_difference": {
            "target": "mean |E_c* - measured E*| / measured E* <= 15 % over the rows whose "
                      "E*_AM is measured (Table 2, 1 Hz): the independent predictions",
            "value_percent": mean4, "paper_dem_value_percent": _mean_abs(p4), "n": len(d4),
            "value_own_c_percent": _mean_abs(o4),
            "rows": [f"{r['mixture']} {r['frequency_hz']:g} Hz" for r in meas],
            "rejected_rows": rejected,
            "comparison_with_paper_dem": {
                "what": "rows whose E*_AM is back-calculated from the paper's DEM (Eq. 18 "
                        "inverted on Table 4): a comparison with the paper's DEM, not a "
                        "prediction of the measured E*",
                "n": len(back),
                "ours_vs_paper_dem_mean_abs_percent": _mean_abs(r["ours_vs_paper_percent"] for r in back),
                "ours_own_c_vs_paper_dem_mean_abs_percent": _mean_abs(
                    r["ours_own_c_vs_paper_percent"] for r in back),
                "ours_vs_measured_mean_abs_percent": _mean_abs(r["ours_vs_measured_percent"] for r in back),
                "paper_vs_measured_mean_abs_percent": _mean_abs(r["paper_vs_measured_percent"] for r in back)},
            "met": (mean4 <= 100 * TARGET_MODULUS_MEAN_ABS) if mean4 is not None else None},
        "strength_within_5_percent": {
            "target": "every S_c within 5 % of Table 5's measured ICS",
            "values_percent": {r["mixture"]: r["ours_vs_measured_percent"] for r in t5
                               if r["ours_vs_measured_percent"] is not None},
            "met": all(abs(d) <= 100 * TARGET_STRENGTH for d in d5) if d5 else None},
        "wall_time": {"target": "the whole reproduction <= 30 minutes on 2 cores",
                      "value_s": wall_time_s,
                      "calibrations_from_cache": sum(bool(r.get("from_cache")) for r in cal_rows),
                      "met": (wall_time_s <= TARGET_WALL_TIME_S) if wall_time_s is not None else None},
    }


# ------------------------------------------------------------------ the run


@dataclass
class _Section:
    labels: Any
    m_per_px: float
    window: tuple[float, float, float, float] | None
    provenance: dict[str, Any]


def run_reproduction(outdir: str | os.PathLike, options: ReproduceOptions = ReproduceOptions(), *,
                     overwrite: bool = False, say: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the reproduction into ``outdir`` and return what reproduce.json holds.

    Writes ``reproduce.json`` (everything, SI and unit-carrying keys), ``tables.csv``
    (Tables 4 and 5 in one long table, MPa), ``table3.csv``, ``table4.csv``,
    ``table5.csv``, ``calibration.csv``, ``matrix_moduli.csv``, ``figures/*.png`` and
    the self-contained ``report.html``; the models and runs go to
    ``mixtures/<mixture>/`` and ``fraction_sweep/``, the calibrations to
    ``calibration/`` (or ``options.calibration_dir``). All input is checked before
    the first run. ``overwrite`` replaces the runs of an earlier reproduction in
    ``outdir`` (cached calibrations are kept)."""
    from .materials import load_library
    from .safety import check_path

    t0 = time.perf_counter()
    if not isinstance(options, ReproduceOptions):
        raise InputError(f"run_reproduction(): options must be ReproduceOptions, got {type(options).__name__}")
    out = Path(check_path(str(Path(outdir).resolve()), "reproduction output folder"))
    if out.exists() and not out.is_dir():
        raise InputError(f"run_reproduction(): {out} exists and is not a folder")
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise InputError(f"run_reproduction(): {out} exists and is not empty; choose another "
                         "folder or overwrite (--overwrite)")
    cal_dir = Path(check_path(str(Path(options.calibration_dir or out / "calibration").resolve()),
                              "calibration folder"))
    try:
        lib = load_library(*options.materials_files)
        mixtures = {name: lib.mixture(name) for name in options.mixtures}
        sweep_mix = lib.mixture(options.fraction_sweep_mixture) if options.fraction_sweep else None
    except InputError as exc:
        raise InputError(f"run_reproduction(): {exc}") from None
    finished = _finished_calibrations(options) if options.calibrate else None
    if finished is not None:
        need = {getattr(m, role).name for m in list(mixtures.values()) + ([sweep_mix] if sweep_mix else [])
                for role in ("aggregate", "matrix")}
        missing = sorted(need - set(finished))
        if missing:
            raise InputError(f"run_reproduction(): the calibrations {options.calibration_source!r} "
                             f"have none for {missing} (they have {sorted(finished)})")
    overrides: dict[str, dict[float, float]] = {}
    if options.matrix_moduli_file:
        for m, per in load_matrix_moduli(options.matrix_moduli_file).items():
            overrides.setdefault(m, {}).update(per)
    for m, per in options.matrix_moduli_pa.items():
        overrides.setdefault(m, {}).update(per)
    freqs = {name: list(options.frequencies_hz) + [1.0] for name in options.mixtures}
    if sweep_mix is not None:
        freqs.setdefault(sweep_mix.name, [1.0])
        freqs[sweep_mix.name] = freqs[sweep_mix.name] + list(options.fraction_sweep_frequencies_hz)
    # 1 Hz is always resolved: the model's own coefficients and Eq. 21 use E*_AM(1 Hz)
    moduli = resolve_matrix_moduli(lib, list(freqs), freqs, overrides)
    for mix, path in options.scans.items():
        p = Path(path)
        if not p.is_file():
            raise InputError(f"run_reproduction(): the scan of {mix} ({p}) does not exist")

    out.mkdir(parents=True, exist_ok=True)
    stages: dict[str, float] = {}

    def stage(name: str, t: float) -> None:
        stages[name] = time.perf_counter() - t

    n_mix = len(mixtures)
    say(f"hmadem reproduction of the paper: {n_mix} mixture(s) {', '.join(mixtures)}, "
        f"f = {', '.join(f'{f:g}' for f in options.frequencies_hz)} Hz, "
        f"R = {options.radius_m / MM:g} mm -> {out}")

    # 1. calibrations ------------------------------------------------------------------
    t = time.perf_counter()
    cal_rows, scales = _calibrations(list(mixtures.values()) + ([sweep_mix] if sweep_mix else []),
                                     cal_dir, options, say, finished)
    stage("calibration_s", t)

    # 2. sections and models -----------------------------------------------------------
    t = time.perf_counter()
    synthetic = None
    models: dict[str, dict[str, Any]] = {}
    micro_as_run: dict[str, Any] = {}
    for name, mix in mixtures.items():
        if name in options.scans:
            sec = _scan_section(options.scans[name], options)
        else:
            if synthetic is None:
                synthetic = _synthetic_section(options, options.fraction)
            sec = synthetic
        model_dir = out / "mixtures" / name / "model"
        side, micro = _write_model(model_dir, sec, mix, scales.get(name), options, overwrite)
        micro_as_run[name] = micro
        models[name] = {"model_dir": str(model_dir), "aggregate_fraction": float(side["aggregate_fraction"]),
                        "pixel_aggregate_fraction": side.get("pixel_aggregate_fraction"),
                        "n_disks": int(side["counts"]["atoms_total"]),
                        "n_bonds": int(side["counts"]["bonds_total"]),
                        "section": sec.provenance}
        say(f"model {name}: {models[name]['n_disks']:,} disks, V_i = "
            f"{models[name]['aggregate_fraction']:.3f} ({sec.provenance['kind']})")
    stage("models_s", t)

    # 3. quasi-elastic moduli -------------------------------------------------------------
    t = time.perf_counter()
    modulus_rows: list[dict[str, Any]] = []
    for name, mix in mixtures.items():
        mod = {f: moduli[name][f][0] for f in options.frequencies_hz}
        say(f"quasi-elastic modulus tests of {name} at "
            f"{', '.join(f'{f:g} Hz (E*_AM = {e / MPA:.0f} MPa)' for f, e in mod.items())}")
        rows = _modulus_runs(Path(models[name]["model_dir"]), out / "mixtures" / name / "modulus",
                             mix, mod, options, overwrite)
        for r in rows:
            r.update(mixture=name, aggregate_fraction=models[name]["aggregate_fraction"],
                     matrix_modulus_source=moduli[name][r["frequency_hz"]][1])
            say(f"    {r['frequency_hz']:g} Hz: E_i = {r['modulus_pa'] / MPA:.0f} MPa")
        modulus_rows += rows
    stage("modulus_tests_s", t)

    # 4. compressions to failure -----------------------------------------------------------
    t = time.perf_counter()
    strength_rows: list[dict[str, Any]] = []
    if options.strength_tests:
        from . import protocols

        for name, mix in mixtures.items():
            say(f"uniaxial compression to failure of {name}")
            res = protocols.uniaxial(models[name]["model_dir"], out / "mixtures" / name / "uniaxial",
                                     overwrite=overwrite, progress=options.progress,
                                     rate_m_s=options.compression_rate_m_s,
                                     dump_every=options.dump_every,
                                     bond_dump_every=options.dump_every)
            strength_rows.append({
                "mixture": name, "aggregate_fraction": models[name]["aggregate_fraction"],
                "peak_stress_pa": float(res.peak_stress_pa), "strain_at_peak": res.strain_at_peak,
                "quasi_static": res.quasi_static, "imbalance_at_peak": res.imbalance_at_peak,
                "broken_bonds": dict(res.broken_bonds or {}),
                "matrix_modulus_pa": moduli[name][1.0][0], "cnf_percent": mix.matrix.cnf_percent,
                "run_dir": res.run_dir})
            say(f"    S_i = {res.peak_stress_pa / MPA:.3f} MPa at strain {100 * res.strain_at_peak:.3g} %")
    stage("strength_tests_s", t)

    # 5. fraction sweep (Fig. 9) --------------------------------------------------------------
    t = time.perf_counter()
    sweep_rows: list[dict[str, Any]] = []
    sweep_strength_rows: list[dict[str, Any]] = []
    if sweep_mix is not None:
        name = sweep_mix.name
        mod = {f: moduli[name][f][0] for f in options.fraction_sweep_frequencies_hz}
        for v in options.fraction_sweep:
            tag = f"v{v:.2f}"
            sec = _synthetic_section(options, v)
            model_dir = out / "fraction_sweep" / tag / "model"
            side, _ = _write_model(model_dir, sec, sweep_mix, scales.get(name), options, overwrite)
            vi = float(side["aggregate_fraction"])
            say(f"fraction sweep {name}: target {v:g}, V_i = {vi:.3f}, "
                f"{side['counts']['atoms_total']:,} disks")
            rows = _modulus_runs(model_dir, out / "fraction_sweep" / tag / "modulus", sweep_mix,
                                 mod, options, overwrite)
            for r in rows:
                r.update(mixture=name, aggregate_fraction=vi, target_fraction=v,
                         matrix_modulus_source=moduli[name][r["frequency_hz"]][1])
                say(f"    {r['frequency_hz']:g} Hz: E_i = {r['modulus_pa'] / MPA:.0f} MPa")
            sweep_rows += rows
            if options.strength_tests and options.fraction_sweep_strength:
                from . import protocols

                res = protocols.uniaxial(model_dir, out / "fraction_sweep" / tag / "uniaxial",
                                         overwrite=overwrite, progress=options.progress,
                                         rate_m_s=options.compression_rate_m_s)
                sweep_strength_rows.append({
                    "mixture": name, "aggregate_fraction": vi, "target_fraction": v,
                    "peak_stress_pa": float(res.peak_stress_pa), "strain_at_peak": res.strain_at_peak,
                    "quasi_static": res.quasi_static, "imbalance_at_peak": res.imbalance_at_peak,
                    "imbalance_instant_max": res.imbalance_instant_max,
                    "broken_bonds": dict(res.broken_bonds or {}), "run_dir": res.run_dir})
                say(f"    S_i = {res.peak_stress_pa / MPA:.3f} MPa")
    stage("fraction_sweep_s", t)

    # 6. tables, figures, report ----------------------------------------------------------------
    t = time.perf_counter()
    t3 = table3_rows(list(mixtures.values()), micro_as_run)
    fit = _eq18_fits(modulus_rows, sweep_rows, options)
    fit.update(_eq22_fit(strength_rows, sweep_strength_rows, options))
    t4 = table4_rows(modulus_rows, own_c=_own_modulus_c(fit, options.frequencies_hz))
    t5 = table5_rows(strength_rows, own_c=_own_strength_c(fit))
    mm = matrix_moduli_rows({m: moduli[m] for m in moduli}, lib)
    result: dict[str, Any] = {
        "what": "hmadem reproduction of the paper's Tables 3-5 and Figs. 7-12",
        "options": options.to_dict(), "output_folder": str(out),
        "calibration_folder": str(cal_dir),
        "calibration": cal_rows, "models": models,
        "matrix_moduli": mm, "modulus_runs": modulus_rows, "strength_runs": strength_rows,
        "fraction_sweep_runs": sweep_rows, "fraction_sweep_strength_runs": sweep_strength_rows,
        "eq18_fit": fit,
        "table3": t3, "table4": t4, "table5": t5,
    }
    _write_tables(out, result)
    figs = _figures(out, result, options)
    stage("tables_and_figures_s", t)
    wall = time.perf_counter() - t0
    result["stage_times_s"] = stages
    result["wall_time_s"] = wall
    result["targets"] = targets(cal_rows, t4, t5, wall)
    result["differences"] = _differences(result, options)
    t = time.perf_counter()
    report = _write_report(out / "report.html", result, figs, options)
    stages["report_s"] = time.perf_counter() - t
    result["report"] = str(report)
    result["wall_time_s"] = time.perf_counter() - t0
    result["targets"]["wall_time"]["value_s"] = result["wall_time_s"]
    result["targets"]["wall_time"]["met"] = result["wall_time_s"] <= TARGET_WALL_TIME_S
    from .io import write_json

    write_json(out / "reproduce.json", result)
    say(f"done in {result['wall_time_s']:.0f} s: {report}")
    return result


# ------------------------------------------------------------------ stages


def _finished_calibrations(options: ReproduceOptions):
    """The finished calibrations of ``options.calibration_source`` (None: none)."""
    if not options.calibration_source:
        return None
    from .calibrate import load_calibrations

    try:
        return load_calibrations(options.calibration_source)
    except (OSError, ValueError, KeyError) as exc:
        if isinstance(exc, InputError):
            raise InputError(f"run_reproduction(): {exc}") from None
        raise InputError(f"run_reproduction(): cannot read the calibrations "
                         f"{options.calibration_source!r}: {exc}") from None


def _calibrations(mixes, cal_dir: Path, options: ReproduceOptions, say,
                  finished=None) -> tuple[list[dict], dict]:
    """Calibrate every phase of ``mixes`` (or take them from ``finished``, name ->
    Calibration); (rows per material, {mixture: scales})."""
    if not options.calibrate:
        say("calibration: off (Eqs. 9-17 as they are)")
        return [], {}
    from .calibrate import CalibrationOptions, calibrate, calibration_key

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


def _synthetic_section(options: ReproduceOptions, fraction: float) -> _Section:
    from .image.synth import SynthParams, synthesize

    p = SynthParams(width_mm=options.width_m / MM, height_mm=options.height_m / MM,
                    target_fraction=fraction, seed=options.seed, min_size_mm=options.min_stone_m / MM)
    sec = synthesize(p)
    return _Section(sec.labels, sec.m_per_px, None,
                    {"kind": "synthetic", "seed": options.seed, "target_fraction": fraction,
                     "true_pixel_fraction": float(sec.true_fraction), "n_stones": int(len(sec.polygons)),
                     "width_m": options.width_m, "height_m": options.height_m,
                     "min_stone_m": options.min_stone_m})


def _scan_section(path: str, options: ReproduceOptions) -> _Section:
    from .image.io import file_sha256, read_section, resolve_scale
    from .image.segment import SegmentParams, segment

    image = read_section(path)
    m_per_px = resolve_scale(image.shape, mm_per_px=None if options.scan_m_per_px is None
                             else options.scan_m_per_px / MM, dpi=options.scan_dpi)
    params = SegmentParams(polarity=options.scan_polarity, specimen_mask=options.scan_specimen_mask,
                           min_aggregate_size_mm=options.scan_min_aggregate_m / MM)
    pm = segment(image, m_per_px, params)
    return _Section(pm.labels, m_per_px, options.scan_window_m,
                    {"kind": "scan", "path": str(Path(path).resolve()), "sha256": file_sha256(path),
                     "shape_px": list(image.shape), "m_per_px": m_per_px,
                     "window_m": list(options.scan_window_m) if options.scan_window_m else None,
                     "segmentation": params.to_dict()})


def _micro(mixture, scales: Mapping[str, tuple[float, float]] | None, radius: float):
    from .micro import MicroOptions, mixture_micro, scaled

    micro = mixture_micro(mixture, MicroOptions(radius=radius))
    if scales:
        micro = scaled(micro, aggregate=scales["aggregate"], matrix=scales["matrix"])
    return micro


def _write_model(model_dir: Path, sec: _Section, mixture, scales, options: ReproduceOptions,
                 overwrite: bool):
    from .assembly.build import assemble, density_from_micro
    from .assembly.writer import write_model

    micro = _micro(mixture, scales, options.radius_m)
    asm = assemble(sec.labels, sec.m_per_px, radius=options.radius_m, shape="rect",
                   window=sec.window, density=density_from_micro(micro))
    prov = {"source": "hmadem reproduce", "section": sec.provenance, "mixture": mixture.name,
            "calibration": {k: list(v) for k, v in scales.items()} if scales else None}
    side = write_model(model_dir, asm, micro, prov, mixture=mixture, overwrite=overwrite)
    return side, micro


def _modulus_runs(model_dir: Path, run_root: Path, mixture, moduli: Mapping[float, float],
                  options: ReproduceOptions, overwrite: bool) -> list[dict[str, Any]]:
    """The quasi-elastic E*(f) of a model (:func:`hmadem.protocols.quasi_elastic`, which
    applies the calibration factors recorded in the model's model.json again)."""
    from . import protocols

    qe = protocols.quasi_elastic(model_dir, run_root, dict(moduli), mixture=mixture,
                                 overwrite=overwrite, progress=options.progress)
    return [dict(r) for r in qe.rows]


def _usable(r: Mapping[str, Any]) -> bool:
    """A modulus run that may enter a fit or a table: a modulus, no bond broken,
    quasi-static."""
    return bool(r.get("modulus_pa")) and r.get("elastic") is not False and r.get("quasi_static") is not False


def _eq18_fits(modulus_rows, sweep_rows, options: ReproduceOptions) -> dict[str, Any]:
    """Our DEM against Eq. 18's form: exp(c V) per frequency of the sweep mixture, and
    the full refit ln E = ln a + b ln E_am + c V over all modulus runs."""
    import numpy as np

    from .correction import fit_modulus_relation

    out: dict[str, Any] = {"paper": dict(EQ18)}
    name = options.fraction_sweep_mixture
    per_f = {}
    for f in options.fraction_sweep_frequencies_hz:
        pts = [(r["aggregate_fraction"], r["modulus_pa"]) for r in list(modulus_rows) + list(sweep_rows)
               if r["mixture"] == name and r["frequency_hz"] == f and _usable(r)]
        if len({round(v, 6) for v, _ in pts}) >= 2:
            v, e = np.array(pts).T
            c, ln_a = np.polyfit(v, np.log(e), 1)
            per_f[f"{f:g}"] = {"c": float(c), "n": len(pts)}
    out["exponent_c_per_frequency"] = per_f
    rows = [r for r in list(modulus_rows) + list(sweep_rows) if _usable(r)]
    try:
        fit = fit_modulus_relation({"e_am_pa": [r["matrix_modulus_pa"] for r in rows],
                                    "v_i": [r["aggregate_fraction"] for r in rows],
                                    "modulus_pa": [r["modulus_pa"] for r in rows]})
        out["refit"] = fit.to_dict()
    except InputError as exc:
        out["refit"] = None
        out["refit_note"] = str(exc)
    return out


def _own_modulus_c(fit: Mapping[str, Any], frequencies: Sequence[float]) -> dict[float, tuple[float, str]]:
    """Eq. 20's exponent c per frequency as our DEM fits it: the sweep's exp(c V_i) at
    that frequency; at a frequency the sweep did not test, the c of the refit of Eq. 18
    over every modulus run."""
    out: dict[float, tuple[float, str]] = {}
    per = fit.get("exponent_c_per_frequency") or {}
    refit = ((fit.get("refit") or {}).get("coefficients") or {}).get("c")
    for f in frequencies:
        v = per.get(f"{f:g}")
        if v:
            out[float(f)] = (float(v["c"]), f"our V_i sweep at {f:g} Hz ({v['n']} sections)")
        elif refit is not None:
            out[float(f)] = (float(refit), "refit of Eq. 18 over all our modulus runs")
    return out


def _eq22_fit(strength_rows, sweep_rows, options: ReproduceOptions) -> dict[str, Any]:
    """Our DEM's S_i against V_i^c (Eq. 21's form) over the sweep mixture's sections."""
    import numpy as np

    name = options.fraction_sweep_mixture
    pts = [(r["aggregate_fraction"], r["peak_stress_pa"]) for r in list(strength_rows) + list(sweep_rows)
           if r["mixture"] == name and r.get("peak_stress_pa") and r.get("quasi_static") is not False]
    if len({round(v, 6) for v, _ in pts}) < 2:
        return {"strength_exponent_c": None}
    v, sv = np.array(pts).T
    c, _ = np.polyfit(np.log(v), np.log(sv), 1)
    return {"strength_exponent_c": {"c": float(c), "n": len(pts), "paper": 0.655}}


def _own_strength_c(fit: Mapping[str, Any]) -> tuple[float, str] | None:
    v = fit.get("strength_exponent_c")
    if not v:
        return None
    return float(v["c"]), f"our V_i sweep ({v['n']} sections)"


def _differences(result: Mapping[str, Any], options: ReproduceOptions) -> list[str]:
    """What differs from the paper and why, with this run's numbers."""
    notes = []
    for r in result["calibration"]:
        if r.get("uncalibrated_modulus_error_percent") is not None:
            notes.append(
                f"{r['material']}: Eqs. 9-17 on the regular hexagonal lattice give E = "
                f"{r['uncalibrated_modulus_mpa']:.4g} MPa ({r['uncalibrated_modulus_error_percent']:+.1f} % "
                f"off the target {r['target_modulus_mpa']:.4g} MPa); the calibration scales kn, ks by "
                f"{r['stiffness_scale']:.4g} ({r['modulus_error_percent']:+.2f} % left).")
        if r["strength_runs"]:
            hist = ", ".join(f"S x {a:.3g} / Ss x {b:.3g} -> {v:.3g} MPa"
                             for a, b, v in r["strength_history"])
            met = r["strength_within_5_percent"]
            notes.append(
                f"{r['material']}: the compressive strength calibration {'met' if met else 'did NOT meet'} "
                f"5 % in {r['strength_runs']} run(s) (target sigma_c = {r['target_strength_mpa']:.3g} MPa; "
                f"{hist}). Its levers are the scale S of both bond strengths Sn, Ss and the "
                "scale Ss of the shear strength alone (LAMMPS's bpm/rotational breaks a bond on "
                "a linear sum of signed normal and shear forces over their strengths, so which "
                "one moves sigma_c depends on how the lattice fails); where neither moves it "
                "within the runs allowed, sigma_c stays where the lattice geometry puts it. The "
                f"best tested run (S x {r['strength_scale']:.4g}, Ss x {r['shear_strength_scale']:.4g}: "
                f"{r['strength_error_percent']:+.1f} %) is applied.")
        if r["target_poisson_ratio"] and r["poisson_ratio"] is not None \
                and r["target_poisson_ratio"] > r["poisson_ratio"] + 0.02:
            notes.append(f"{r['material']}: Poisson's ratio {r['poisson_ratio']:.3f} on the lattice "
                         f"vs {r['target_poisson_ratio']:g} (a hexagonal lattice with ks = kn/3 gives "
                         "0.2 and can never exceed 1/3).")
    if not options.calibrate:
        notes.append("no calibration: Eqs. 9-17 as they are; the lattice is ~1.35-1.4x stiffer "
                     "than its phases' target moduli.")
    other_r = sorted({r["calibration_radius_m"] for r in result["calibration"]
                      if r.get("calibration_radius_m") and abs(r["calibration_radius_m"] - options.radius_m)
                      > 1e-9 * options.radius_m})
    if other_r:
        notes.append(f"the calibrations applied were made at R = {', '.join(f'{r / MM:g}' for r in other_r)} "
                     f"mm and are applied at R = {options.radius_m / MM:g} mm: the stiffness scale is a "
                     "property of the lattice geometry (R-independent), the strength scales need not be.")
    notes.append("the interface has no calibration of its own: it takes the matrix's stiffness and "
                 "common strength factors, untested (no virtual bond test yet).")
    runs = list(result.get("modulus_runs", [])) + list(result.get("fraction_sweep_runs", []))
    if runs:
        past = [r.get("static_bonds_past_threshold_breakable") or {} for r in runs]
        tot = [p.get("total", 0) for p in past if p]
        diffs = [r["static_difference_percent"] for r in runs if r.get("static_difference_percent") is not None]
        notes.append(
            "modulus runs: bonds that cannot break (the lab's cyclic test is non-destructive; "
            + (f"with breakable bonds the static solution puts {min(tot)}-{max(tot)} bonds past their "
               "threshold at 150 microstrain" if tot else "")
            + "); "
            + (f"DEM vs static solution {min(diffs):+.2f} to {max(diffs):+.2f} %" if diffs else "")
            + f"; {sum(1 for r in runs if r.get('elastic') is False)} run(s) with a broken bond, "
            f"{sum(1 for r in runs if r.get('quasi_static') is False)} not quasi-static.")
    notes.append(f"resolution: R = {options.radius_m / MM:g} mm disks (the paper's 0.127 mm: "
                 f"{(options.radius_m / (0.127 * MM)) ** 2:.0f}x fewer disks), one section per "
                 "mixture (the paper: 2 images of 3 specimens each); the paper's SDs are not "
                 "reproduced.")
    notes.append("test type: the measured E* is a dynamic (IDT) modulus and the ICS an indirect "
                 "compressive strength; the DEM runs (ours and the paper's) are uniaxial "
                 "compressions of a 2D section (the paper names both as causes of its differences).")
    one = [percent_difference(r["back_calculated_mpa"], r["table2_1hz_mpa"])
           for r in result["matrix_moduli"] if r["table2_1hz_mpa"] and r["back_calculated_mpa"]]
    notes.append("E*_AM at 5 and 25 Hz are not in the paper: back-calculated from Eq. 18 and "
                 "Table 4's DEM E_c* (see the matrix-moduli table)"
                 + (f"; at 1 Hz the same back-calculation gives "
                    f"{', '.join(f'{d:+.1f} %' for d in one)} against Table 2, the scatter of "
                    "the paper's own regression" if one else "") + ".")
    for r in result.get("strength_runs", []):
        bb = r.get("broken_bonds") or {}
        if bb.get("total"):
            notes.append(
                f"{r['mixture']}: of the {bb['total']} bonds broken in the compression, "
                f"{bb.get('interface', 0)} ({100 * bb.get('interface', 0) / bb['total']:.0f} %) are "
                f"interface bonds, {bb.get('matrix', 0)} matrix, {bb.get('aggregate', 0)} aggregate: "
                "the HMA fails at the aggregate-matrix interface, whose parallel bonds (Table 2's "
                "bond strengths) are not calibrated, and under LAMMPS's linear-sum rule fail "
                "earlier under combined loading than PFC's separate checks would let them.")
    fit = result.get("eq18_fit") or {}
    if fit.get("exponent_c_per_frequency"):
        cs = ", ".join(f"{f} Hz: c = {v['c']:.3g}" for f, v in fit["exponent_c_per_frequency"].items())
        notes.append(f"aggregate-fraction dependence of our DEM (Fig. 9): {cs} (Eq. 18: 3.909); "
                     "Eqs. 20 and 22 are applied both with the paper's exponents and with these "
                     "(Table 4's and Table 5's 'own c' columns), as the paper fitted its constants "
                     "to its own DEM.")
    return notes


# ------------------------------------------------------------------ outputs


def _csv(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> None:
    import pandas as pd

    from .io import atomic_file

    df = pd.DataFrame(list(rows), columns=columns)
    with atomic_file(path) as fh:
        df.to_csv(fh, index=False, float_format="%.6g")


def _write_tables(out: Path, result: Mapping[str, Any]) -> None:
    _csv(out / "table3.csv", result["table3"],
         ["parameter", "unit", "column", "paper_value", "ours_value", "ours_vs_paper_percent",
          "as_run_value"])
    _csv(out / "table4.csv", result["table4"], list(_T4_COLUMNS_CSV))
    _csv(out / "table5.csv", result["table5"], list(_T5_COLUMNS_CSV))
    cal = [{k: v for k, v in r.items() if k not in ("notes", "strength_history", "calibration_options",
                                                   "scales_reported_by_calibrate")}
           for r in result["calibration"]]
    _csv(out / "calibration.csv", cal)
    _csv(out / "matrix_moduli.csv", result["matrix_moduli"])
    long = []
    for r in result["table4"]:
        long.append({"table": "Table 4", "quantity": "dynamic modulus E*", "e_am_source": r["e_am_source"],
                     "mixture": r["mixture"],
                     "frequency_hz": r["frequency_hz"], "aggregate_fraction": r["aggregate_fraction"],
                     "measured_mpa": r["measured_e_mpa"], "paper_dem_mpa": r["paper_dem_ec_mpa"],
                     "ours_raw_mpa": r["ours_ei_mpa"], "ours_corrected_mpa": r["ours_ec_mpa"],
                     "ours_vs_measured_percent": r["ours_vs_measured_percent"],
                     "paper_vs_measured_percent": r["paper_vs_measured_percent"],
                     "ours_vs_paper_percent": r["ours_vs_paper_percent"]})
    for r in result["table5"]:
        k = lambda v: None if v is None else v * KPA / MPA  # noqa: E731
        long.append({"table": "Table 5", "quantity": "compressive strength", "mixture": r["mixture"],
                     "frequency_hz": None, "aggregate_fraction": r["aggregate_fraction"],
                     "measured_mpa": k(r["measured_ics_kpa"]), "paper_dem_mpa": k(r["paper_dem_sc_kpa"]),
                     "ours_raw_mpa": k(r["ours_si_kpa"]), "ours_corrected_mpa": k(r["ours_sc_kpa"]),
                     "ours_vs_measured_percent": r["ours_vs_measured_percent"],
                     "paper_vs_measured_percent": r["paper_vs_measured_percent"],
                     "ours_vs_paper_percent": r["ours_vs_paper_percent"]})
    _csv(out / "tables.csv", long,
         ["table", "quantity", "e_am_source", "mixture", "frequency_hz", "aggregate_fraction", "measured_mpa",
          "paper_dem_mpa", "ours_raw_mpa", "ours_corrected_mpa", "ours_vs_measured_percent",
          "paper_vs_measured_percent", "ours_vs_paper_percent"])


_T4_COLUMNS_CSV = ("mixture", "frequency_hz", "matrix_modulus_mpa", "e_am_source",
                   "matrix_modulus_source",
                   "aggregate_fraction", "ours_ei_mpa", "ours_ec_mpa", "own_c", "ours_ec_own_c_mpa",
                   "measured_e_mpa",
                   "measured_sd_mpa", "paper_dem_ec_mpa", "paper_printed_difference_percent",
                   "paper_eq18_at_our_vi_mpa", "ours_vs_measured_percent",
                   "ours_own_c_vs_measured_percent",
                   "paper_vs_measured_percent", "ours_vs_paper_percent", "ours_own_c_vs_paper_percent",
                   "quasi_static", "imbalance_instant_max", "elastic", "ours_ei_rejected_mpa",
                   "static_difference_percent")
_T5_COLUMNS_CSV = ("mixture", "aggregate_fraction", "ours_si_kpa", "ours_sc_kpa", "measured_ics_kpa",
                   "measured_sd_kpa", "paper_dem_sc_kpa", "paper_printed_difference_percent",
                   "paper_eq21_at_our_vi_kpa", "ours_vs_measured_percent", "own_c",
                   "ours_sc_own_c_kpa", "ours_own_c_vs_measured_percent",
                   "paper_vs_measured_percent", "ours_vs_paper_percent", "strain_at_peak",
                   "quasi_static")


def _label(mix: str) -> str:
    return MIXTURE_LABELS.get(mix, mix)


def _figures(out: Path, result: Mapping[str, Any], options: ReproduceOptions) -> dict[str, tuple[Any, str]]:
    """name -> (matplotlib Figure, caption); each also saved as figures/<name>.png."""
    import numpy as np

    from .correction import modulus_eq18
    from .materials import load_library
    from .post import figures as F
    from .post.run import open_run
    from .post.summary import run_figures, theoretical_bounds

    lib = load_library(*options.materials_files)
    figs: dict[str, tuple[Any, str]] = {}
    t4, t5 = result["table4"], result["table5"]
    runs = {r["mixture"]: r["run_dir"] for r in result["strength_runs"]}
    curves = {}
    for mix, path in runs.items():
        try:
            curves[mix] = open_run(path).curve()
        except InputError:
            pass
    first = next(iter(result["models"]))
    if first in curves:
        figs["fig7_stress_strain"] = (
            F.stress_strain({f"{_label(first)} (DEM, ours)": curves[first]},
                            title=f"{_label(first)}: uniaxial compression"),
            "Cf. Fig. 7: stress-strain response of the DEM compression of the first mixture "
            "(the paper's laboratory curve is not available as data and is not drawn).")
    rows = [r for r in t4 if r["mixture"] == first and r["ours_ec_mpa"]]
    if rows:
        mix = lib.mixture(first)
        e_am = np.array([r["matrix_modulus_mpa"] for r in rows]) * MPA
        grid = np.linspace(0.5 * e_am.min(), 1.5 * e_am.max(), 60)
        b = theoretical_bounds(grid, mix.aggregate.elastic_modulus, V_O,
                               nu_am=mix.matrix.poisson_ratio, nu_agg=mix.aggregate.poisson_ratio)
        meas = [(r["matrix_modulus_mpa"] * MPA, r["measured_e_mpa"] * MPA) for r in rows if r["measured_e_mpa"]]
        fig = F.bounds(grid, b, predicted=(e_am, np.array([r["ours_ec_mpa"] for r in rows]) * MPA),
                       measured=tuple(np.array(v) for v in zip(*meas)) if meas else None,
                       title=f"{_label(first)}: E* vs E*_AM within bounds (V = {V_O:g})")
        pap = [(r["matrix_modulus_mpa"], r["paper_dem_ec_mpa"]) for r in rows if r["paper_dem_ec_mpa"]]
        if pap:
            ax = fig.axes[0]
            x, y = zip(*pap)
            ax.plot(x, y, "^", ms=6, mfc="none", color="C2", label="paper's DEM (Table 4)")
            ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        figs["fig8_bounds"] = (fig, "Cf. Fig. 8: our corrected E_c* (dots), the measured E* and the "
                               "paper's DEM E_c* (Table 4) against E*_AM, between the Voigt-Reuss "
                               "and Hashin-Shtrikman bounds at V = 0.59.")
    sweep_name = options.fraction_sweep_mixture
    pts = [r for r in list(result["modulus_runs"]) + list(result["fraction_sweep_runs"])
           if r["mixture"] == sweep_name and r.get("modulus_pa")
           and (not result["fraction_sweep_runs"] or r["frequency_hz"] in options.fraction_sweep_frequencies_hz)]
    if pts:
        fig = F.modulus_vs_fraction([r["aggregate_fraction"] for r in pts], [r["modulus_pa"] for r in pts],
                                    groups=[f"ours, {r['frequency_hz']:g} Hz" for r in pts],
                                    title=f"{_label(sweep_name)}: DEM E_i* vs V_i")
        ax = fig.axes[0]
        vv = np.linspace(min(r["aggregate_fraction"] for r in pts) - 0.05,
                         max(r["aggregate_fraction"] for r in pts) + 0.05, 40)
        for f in sorted({r["frequency_hz"] for r in pts}, reverse=True):
            e_am = next(r["matrix_modulus_pa"] for r in pts if r["frequency_hz"] == f)
            ax.plot(vv, np.asarray(modulus_eq18(e_am, vv)) / MPA, "--", lw=1,
                    label=f"Eq. 18 (paper), {f:g} Hz")
        ax.legend(fontsize="small")
        figs["fig9_modulus_vs_fraction"] = (fig, "Cf. Fig. 9: our DEM modulus E_i* against the "
                                            "section's aggregate fraction V_i with exponential fits, "
                                            "and the paper's Eq. 18 (dashed) at the same E*_AM.")
    rows = [r for r in t4 if r["measured_e_mpa"] and r["ours_ec_mpa"]]
    if rows:
        m = [r["measured_e_mpa"] * MPA for r in rows] + [r["measured_e_mpa"] * MPA for r in rows]
        p = [r["ours_ec_mpa"] * MPA for r in rows] + [r["paper_dem_ec_mpa"] * MPA for r in rows]
        g = [f"ours, {_label(r['mixture'])}" for r in rows] + ["paper's DEM"] * len(rows)
        figs["fig10_measured_vs_predicted_modulus"] = (
            F.measured_vs_predicted(m, p, groups=g, quantity="E*", unit="MPa", band=0.15,
                                    title="measured vs DEM E* (Table 4)"),
            "Cf. Fig. 10: measured E* against our corrected E_c* (per mixture) and the paper's "
            "DEM E_c* (Table 4), with the line of equality and +/-15 %.")
    if curves:
        figs["fig11_stress_strain_mixtures"] = (
            F.stress_strain({_label(k): v for k, v in curves.items()},
                            title="uniaxial compression of the mixtures (DEM, ours)"),
            "Cf. Fig. 11: stress-strain curves of the DEM compressions of each mixture.")
    rows = [r for r in t5 if r["measured_ics_kpa"] and r["ours_sc_kpa"]]
    if rows:
        m = [r["measured_ics_kpa"] * KPA for r in rows] * 2
        p = [r["ours_sc_kpa"] * KPA for r in rows] + [r["paper_dem_sc_kpa"] * KPA for r in rows]
        g = [f"ours, {_label(r['mixture'])}" for r in rows] + ["paper's DEM"] * len(rows)
        figs["fig12_measured_vs_predicted_strength"] = (
            F.measured_vs_predicted(m, p, groups=g, quantity="compressive strength", unit="kPa",
                                    band=0.05, title="measured ICS vs DEM S_c (Table 5)"),
            "Cf. Fig. 12: measured ICS against our corrected S_c and the paper's DEM S_c "
            "(Table 5), with the line of equality and +/-5 %.")
    if first in runs:
        try:
            rf = run_figures(open_run(runs[first]))
        except InputError:
            rf = {}
        caps = {"force_chains": "Cf. Fig. 6a-b: force chains of the first mixture's compression "
                                "at the frame nearest the peak (black compression, red tension).",
                "cracks": "Cf. Fig. 6c: where the bonds of the first mixture's compression broke, "
                          "by bond type (aggregate, matrix, interface).",
                "broken": "Broken bonds per bond type against strain (first mixture)."}
        for k, cap in caps.items():
            if k in rf:
                figs[f"fig6_{k}"] = (rf.pop(k), cap)
        for f in rf.values():
            f.clear()
    fdir = out / "figures"
    for name, (fig, _) in figs.items():
        F.save_figure(fig, fdir / f"{name}.png", dpi=options.figures_dpi)
    return figs


def _write_report(path: Path, result: Mapping[str, Any], figs: Mapping[str, tuple[Any, str]],
                  options: ReproduceOptions) -> Path:
    """The self-contained HTML report. Uses hmadem.post.report's private _page (the
    page shell and its CSS) and _img (a Figure as an embedded base64 PNG)."""
    import base64
    import html
    import platform

    from . import __version__
    from .io import atomic_file
    from .post.report import _img, _page  # private helpers, used as they are

    e = lambda v: html.escape(str(v), quote=True)  # noqa: E731

    def num(v, fmt=".4g"):
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            return "<td class='num na'>-</td>"
        if isinstance(v, bool):
            return f"<td>{v}</td>"
        if isinstance(v, (int, float)):
            return f"<td class='num'>{format(v, fmt)}</td>"
        return f"<td>{e(v)}</td>"

    def pct(v):
        if v is None:
            return "<td class='num na'>-</td>"
        return f"<td class='num'>{v:+.1f}</td>"

    def table(rows, cols):
        head = "".join(f"<th>{e(lbl)}</th>" for _, lbl, _ in cols)
        body = []
        for r in rows:
            cells = []
            for key, _, fmt in cols:
                v = r.get(key)
                cells.append(pct(v) if fmt == "pct" else num(v, fmt) if fmt else f"<td>{e(v if v is not None else '-')}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        return f"<div class='wide'><table><tr>{head}</tr>{''.join(body)}</table></div>"

    def verdict(met):
        return ("<td class='pass'>MET</td>" if met else "<td class='fail'>NOT MET</td>"
                if met is False else "<td class='na'>not measured</td>")

    tg = result["targets"]
    trows = []
    for key, t in tg.items():
        if "values_percent" in t:
            val = ", ".join(f"{k}: {v:+.1f} %" for k, v in t["values_percent"].items()) or "-"
        elif key == "wall_time":
            val = f"{t['value_s']:.0f} s ({t['value_s'] / 60:.1f} min)" if t["value_s"] else "-"
            if t.get("calibrations_from_cache"):
                val += (f"; {t['calibrations_from_cache']} of {len(result['calibration'])} "
                        "calibrations read from the cache (not timed)")
        else:
            val = (f"{t['value_percent']:.1f} % over the {t['n']} rows with measured E*_AM (the "
                   f"paper's DEM: {t['paper_dem_value_percent']:.1f} %)" if t["value_percent"] is not None else "-")
            if t.get("value_own_c_percent") is not None:
                val += f"; with our own c: {t['value_own_c_percent']:.1f} %"
            cmp_ = t.get("comparison_with_paper_dem") or {}
            if cmp_.get("n"):
                val += (f". Beside it, {cmp_['n']} rows with back-calculated E*_AM (a comparison with "
                        f"the paper's DEM): ours vs paper DEM {cmp_['ours_vs_paper_dem_mean_abs_percent']:.1f} %")
            if t.get("rejected_rows"):
                val += f". Rejected (bond broken or not quasi-static): {', '.join(t['rejected_rows'])}"
        trows.append(f"<tr><td>{e(t['target'])}</td><td>{e(val)}</td>{verdict(t['met'])}</tr>")
    t3 = [dict(r, column=r["column"], unit=r["unit"]) for r in result["table3"]]
    fig_html = "\n".join(
        f"<figure id='{e(n)}'>{_img(f, dpi=options.figures_dpi)}<figcaption>{e(c)}</figcaption></figure>"
        for n, (f, c) in figs.items()) or "<p class='na'>no figures</p>"
    models = []
    for name, m in result["models"].items():
        png = Path(m["model_dir"]) / "model.png"
        img = ""
        if png.is_file():
            data = base64.b64encode(png.read_bytes()).decode("ascii")
            img = f"<img alt='model {e(name)}' src='data:image/png;base64,{data}'>"
        models.append(f"<figure>{img}<figcaption>{e(_label(name))}: {m['n_disks']:,} disks, "
                      f"{m['n_bonds']:,} bonds, V_i = {m['aggregate_fraction']:.3f} "
                      f"({e(m['section']['kind'])} section). Cf. Fig. 5.</figcaption></figure>")
    fit = result.get("eq18_fit") or {}
    refit = fit.get("refit")
    fit_html = ""
    if refit:
        c = refit["coefficients"]
        fit_html = (f"<p>Refit of Eq. 18 over our {refit['n']} modulus runs: a = {c['a']:.4g}, "
                    f"b = {c['b']:.4g}, c = {c['c']:.4g} (R<sup>2</sup> = {refit['r2']:.3f}); "
                    f"the paper: a = 1.983, b = 0.787, c = 3.909.</p>")
    elif fit.get("refit_note"):
        fit_html = f"<p class='na'>No refit of Eq. 18: {e(fit['refit_note'])}</p>"
    for f, v in (fit.get("exponent_c_per_frequency") or {}).items():
        fit_html += f"<p>Exponent c of E_i* = A exp(c V_i) at {e(f)} Hz: {v['c']:.4g} ({v['n']} sections; Eq. 18: 3.909).</p>"
    st = result.get("stage_times_s", {})
    body = f"""
<h1>hmadem: reproduction of the paper's Tables 3-5 and Figs. 7-12</h1>
<p class="sub">{len(result['models'])} mixture(s), R = {options.radius_m / MM:g} mm,
frequencies {', '.join(f'{f:g}' for f in options.frequencies_hz)} Hz,
{'calibrated phases' if options.calibrate else 'uncalibrated (Eqs. 9-17 as they are)'};
wall time {result['wall_time_s']:.0f} s ({result['wall_time_s'] / 60:.1f} min) on {os.cpu_count()} cores;
{e(result['output_folder'])}</p>
<h2>Targets (issue 7)</h2>
<table><tr><th>target</th><th>this run</th><th>outcome</th></tr>{''.join(trows)}</table>
<h2>Table 4: dynamic modulus E* (MPa)</h2>
<p>E_i*: our DEM modulus of the section (150 microstrain load-unload, quasi-elastic: matrix
modulus E*_AM(f), bonds that cannot break); E_c* = exp(c (0.59 - V_i)) E_i* (Eqs. 19-20) with the
paper's c = 3.909 and with our own c (fitted on our V_i sweep). Rows whose E*_AM is
"back-calculated" (from the paper's DEM E_c*) compare our DEM with the paper's; only the
"measured" rows are independent predictions of the measured E*. A run in which a bond broke
or that failed the quasi-static check gives no E_i*. Differences: 100 (x / reference - 1).</p>
{table(result['table4'], [("mixture", "mix", None), ("frequency_hz", "f (Hz)", "g"),
                          ("e_am_source", "E*_AM source", None),
                          ("matrix_modulus_mpa", "E*_AM (MPa)", ".4g"), ("aggregate_fraction", "V_i", ".3f"),
                          ("measured_e_mpa", "measured E*", ".4g"), ("paper_dem_ec_mpa", "paper DEM E_c*", ".4g"),
                          ("ours_ei_mpa", "ours E_i*", ".4g"), ("ours_ec_mpa", "ours E_c*", ".4g"),
                          ("ours_vs_measured_percent", "ours vs measured (%)", "pct"),
                          ("paper_vs_measured_percent", "paper vs measured (%)", "pct"),
                          ("ours_vs_paper_percent", "ours vs paper DEM (%)", "pct"),
                          ("own_c", "own c", ".3g"), ("ours_ec_own_c_mpa", "ours E_c* (own c)", ".4g"),
                          ("ours_own_c_vs_measured_percent", "own c vs measured (%)", "pct"),
                          ("paper_eq18_at_our_vi_mpa", "Eq. 18 at our V_i", ".4g"),
                          ("static_difference_percent", "DEM vs static (%)", "pct"),
                          ("imbalance_instant_max", "max inst. imbalance", ".2g"),
                          ("elastic", "elastic", None),
                          ("quasi_static", "quasi-static", None)])}
<h2>Table 5: compressive strength (kPa)</h2>
<p>S_i: peak stress of our DEM compression; S_c = (0.59 / V_i)^0.655 S_i (Eq. 22).</p>
{table(result['table5'], [("mixture", "mix", None), ("aggregate_fraction", "V_i", ".3f"),
                          ("measured_ics_kpa", "measured ICS", ".4g"), ("paper_dem_sc_kpa", "paper DEM S_c", ".4g"),
                          ("ours_si_kpa", "ours S_i", ".4g"), ("ours_sc_kpa", "ours S_c", ".4g"),
                          ("ours_vs_measured_percent", "ours vs measured (%)", "pct"),
                          ("paper_vs_measured_percent", "paper vs measured (%)", "pct"),
                          ("ours_vs_paper_percent", "ours vs paper DEM (%)", "pct"),
                          ("own_c", "own c", ".3g"), ("ours_sc_own_c_kpa", "ours S_c (own c)", ".4g"),
                          ("ours_own_c_vs_measured_percent", "own c vs measured (%)", "pct"),
                          ("paper_eq21_at_our_vi_kpa", "Eq. 21 at our V_i", ".4g"),
                          ("strain_at_peak", "strain at peak", ".3g"), ("quasi_static", "quasi-static", None)])}
<h2>Table 3: micro parameters</h2>
<p>Ours: Eqs. 9-17 at the paper's R = 0.127 mm; as run: at R = {options.radius_m / MM:g} mm with
the calibration scales.</p>
{table(t3, [("column", "phase / interface", None), ("unit", "parameter (unit)", None),
            ("paper_value", "paper", ".5g"), ("ours_value", "ours (Eqs. 9-17)", ".5g"),
            ("ours_vs_paper_percent", "ours vs paper (%)", "pct"), ("as_run_value", "as run", ".5g")])}
<h2>Calibration of the single phases</h2>
{table(result['calibration'], [("material", "material", None), ("target_modulus_mpa", "target E (MPa)", ".5g"),
        ("uncalibrated_modulus_mpa", "E, Eqs. 9-17 (MPa)", ".5g"),
        ("stiffness_scale", "stiffness scale", ".4g"), ("modulus_mpa", "E, calibrated (MPa)", ".5g"),
        ("modulus_error_percent", "E error (%)", "pct"), ("target_strength_mpa", "target sigma_c (MPa)", ".4g"),
        ("strength_scale", "S scale (Sn, Ss)", ".4g"), ("shear_strength_scale", "Ss scale", ".4g"),
        ("strength_mpa", "sigma_c (MPa)", ".4g"),
        ("strength_error_percent", "sigma_c error (%)", "pct"), ("strength_runs", "strength runs", "d"),
        ("poisson_ratio", "nu lattice", ".3f"), ("target_poisson_ratio", "nu target", ".3g"),
        ("shear_modulus_mpa", "G lattice (MPa)", ".4g"), ("target_shear_modulus_mpa", "G = E/(2(1+nu)), Table 2 (MPa)", ".4g"),
        ("matched", "matched", None)])
 if result['calibration'] else "<p class='na'>calibration off</p>"}
<h2>Matrix moduli E*_AM per frequency</h2>
<p>1 Hz: Table 2. 5 and 25 Hz: not in the paper; back-calculated so that Eq. 18 at V_o = 0.59
returns Table 4's DEM E_c*: E*_AM = (E_c* / (1.983 exp(3.909 x 0.59)))^(1/0.787), MPa.
A --matrix-moduli file replaces any of them.</p>
{table(result['matrix_moduli'], [("mixture", "mix", None), ("frequency_hz", "f (Hz)", "g"),
        ("matrix_modulus_mpa", "E*_AM used (MPa)", ".5g"), ("source", "source", None),
        ("eq18_at_vo_mpa", "Eq. 18 at V_o (MPa)", ".5g"), ("paper_dem_ec_mpa", "Table 4 DEM E_c*", ".5g"),
        ("back_calculated_mpa", "back-calculated (MPa)", ".5g"), ("table2_1hz_mpa", "Table 2 (MPa)", ".5g")])}
<h2>Eq. 18 against our DEM</h2>
{fit_html or "<p class='na'>not enough distinct V_i and E*_AM for a refit</p>"}
<h2>What differs from the paper, and why</h2>
<ul class="notes">{''.join(f'<li>{e(n)}</li>' for n in result['differences'])}</ul>
<h2>Figures</h2>
{fig_html}
<h2>Models</h2>
{''.join(models)}
<h2>Run facts</h2>
<table><tr><th>stage</th><th>s</th></tr>{''.join(f"<tr><td>{e(k)}</td>{num(v, '.1f')}</tr>" for k, v in st.items())}</table>
<details><summary>options</summary><pre>{e(json.dumps(result['options'], indent=1, default=str))}</pre></details>
<table><tr><th>hmadem</th><td>{e(__version__)}</td></tr><tr><th>python</th><td>{e(platform.python_version())}</td></tr>
<tr><th>host cores</th><td>{os.cpu_count()}</td></tr></table>
"""
    text = _page("hmadem reproduction of the paper", body)
    with atomic_file(path) as fh:
        fh.write(text)
    for f, _ in figs.values():
        f.clear()
    return path


__all__ = ["PAPER_FREQUENCIES_HZ", "PAPER_MIXTURES", "ReproduceOptions", "applied_calibration",
           "back_calculated_matrix_modulus", "default_matrix_moduli", "load_matrix_moduli",
           "matrix_moduli_rows", "percent_difference", "resolve_matrix_moduli", "run_reproduction",
           "table3_rows", "table4_rows", "table5_rows", "targets"]
