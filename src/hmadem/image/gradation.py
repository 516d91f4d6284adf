"""Aggregate gradations (sieve sizes and percent passing) and the paper's Table 1.

A :class:`Gradation` holds sieve openings in metres, largest first, and the percent of
aggregate mass passing each one. In a 2D section the mass retained between two sieves
is taken as the aggregate *area* retained (same density, isotropic section), which is
how :mod:`hmadem.image.synth` sizes its stones and how :mod:`hmadem.image.measure`
reports an image's size distribution.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..units import MM

__all__ = ["Gradation", "TABLE1_HMA", "TABLE1_AM", "TABLE1_SIEVES_M"]


@dataclass(frozen=True)
class Gradation:
    """A sieve table: ``sieves_m`` (openings, m, strictly decreasing) and
    ``percent_passing`` (0-100, non-increasing as the sieve gets smaller, 100 at the
    top sieve). ``name`` is a label for reports."""

    sieves_m: tuple[float, ...]
    percent_passing: tuple[float, ...]
    name: str = "gradation"
    note: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        sieves = tuple(float(s) for s in self.sieves_m)
        passing = tuple(float(p) for p in self.percent_passing)
        object.__setattr__(self, "sieves_m", sieves)
        object.__setattr__(self, "percent_passing", passing)
        if len(sieves) != len(passing):
            raise InputError(
                f"Gradation(): sieves_m and percent_passing must have the same length, "
                f"got {len(sieves)} and {len(passing)}"
            )
        if len(sieves) < 2:
            raise InputError(f"Gradation(): need at least 2 sieves, got {len(sieves)}")
        for i, (s, p) in enumerate(zip(sieves, passing), start=1):
            where = f"row {i} (sieve {s / MM:g} mm)"
            if not math.isfinite(s) or s <= 0:
                raise InputError(f"Gradation(): {where}: sieve size must be a positive number")
            if not math.isfinite(p) or p < 0 or p > 100:
                raise InputError(
                    f"Gradation(): {where}: percent passing must be within 0-100, got {p:g}"
                )
        for i in range(1, len(sieves)):
            if sieves[i] >= sieves[i - 1]:
                raise InputError(
                    f"Gradation(): row {i + 1} (sieve {sieves[i] / MM:g} mm): sieve sizes "
                    f"must strictly decrease, previous row is {sieves[i - 1] / MM:g} mm"
                )
            if passing[i] > passing[i - 1] + 1e-9:
                raise InputError(
                    f"Gradation(): row {i + 1} (sieve {sieves[i] / MM:g} mm): percent passing "
                    f"{passing[i]:g} is more than {passing[i - 1]:g} at the larger sieve "
                    f"{sieves[i - 1] / MM:g} mm; percent passing must not increase as the "
                    "sieve gets smaller"
                )
        if abs(passing[0] - 100.0) > 1e-6:
            raise InputError(
                f"Gradation(): row 1 (top sieve {sieves[0] / MM:g} mm): percent passing must "
                f"be 100 at the top sieve, got {passing[0]:g}"
            )

    # ------------------------------------------------------------------ accessors
    @property
    def sieves_mm(self) -> tuple[float, ...]:
        """Sieve openings in mm."""
        return tuple(s / MM for s in self.sieves_m)

    @property
    def max_size_m(self) -> float:
        """The top sieve (all aggregate passes it), m."""
        return self.sieves_m[0]

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "name": self.name,
            "sieve_mm": list(self.sieves_mm),
            "percent_passing": list(self.percent_passing),
        }
        if self.note:
            out["note"] = self.note
        return out

    def to_frame(self):
        """The table as a DataFrame with columns ``sieve_mm``, ``percent_passing``."""
        import pandas as pd

        return pd.DataFrame({"sieve_mm": self.sieves_mm,
                             "percent_passing": self.percent_passing})

    def passing_at(self, size_m: float) -> float:
        """Percent passing an opening of ``size_m`` (m), interpolated linearly in
        log(size) between sieves; 100 above the top sieve, and below the smallest sieve
        extrapolated linearly in size towards 0 % at zero size."""
        size_m = float(size_m)
        s, p = self.sieves_m, self.percent_passing
        if size_m >= s[0]:
            return 100.0
        if size_m <= s[-1]:
            return p[-1] * max(size_m, 0.0) / s[-1]
        for i in range(1, len(s)):
            if size_m >= s[i]:
                t = math.log(size_m / s[i]) / math.log(s[i - 1] / s[i])
                return p[i] + t * (p[i - 1] - p[i])
        raise AssertionError("unreachable")  # pragma: no cover

    def coarse_intervals(self, min_size_m: float) -> list[tuple[float, float, float]]:
        """Size intervals above ``min_size_m`` (m), largest first, as
        ``(lower_m, upper_m, share)`` where ``share`` is the interval's fraction of the
        aggregate mass (area) coarser than ``min_size_m``; the shares sum to 1.

        Raises :class:`InputError` if nothing is retained above ``min_size_m``."""
        min_size_m = float(min_size_m)
        if not (min_size_m > 0):
            raise InputError(f"coarse_intervals(): min_size_m must be > 0, got {min_size_m}")
        if min_size_m >= self.sieves_m[0]:
            raise InputError(
                f"coarse_intervals(): minimum size {min_size_m / MM:g} mm is not below the top "
                f"sieve {self.sieves_m[0] / MM:g} mm of gradation {self.name!r}"
            )
        bounds = [s for s in self.sieves_m if s > min_size_m] + [min_size_m]
        passing = [self.passing_at(b) for b in bounds]
        coarse_total = 100.0 - passing[-1]
        if coarse_total <= 1e-9:
            raise InputError(
                f"coarse_intervals(): gradation {self.name!r} retains nothing above "
                f"{min_size_m / MM:g} mm"
            )
        out = []
        for i in range(1, len(bounds)):
            share = (passing[i - 1] - passing[i]) / coarse_total
            if share > 0:
                out.append((bounds[i], bounds[i - 1], share))
        return out

    def coarse(self, min_size_m: float) -> "Gradation":
        """This gradation restricted to particles coarser than ``min_size_m`` (m) and
        renormalised to 100 %: what an image that ignores the fines should measure."""
        bounds = [s for s in self.sieves_m if s > min_size_m] + [float(min_size_m)]
        passing = [self.passing_at(b) for b in bounds]
        base = passing[-1]
        if 100.0 - base <= 1e-9:
            raise InputError(
                f"coarse(): gradation {self.name!r} retains nothing above {min_size_m / MM:g} mm"
            )
        scaled = [max(0.0, (p - base) / (100.0 - base) * 100.0) for p in passing]
        scaled[0] = 100.0
        return Gradation(tuple(bounds), tuple(scaled), name=f"{self.name} (> {min_size_m / MM:g} mm)")

    # ------------------------------------------------------------------ readers
    @classmethod
    def from_table(cls, table: "str | os.PathLike | Any", *, name: str | None = None) -> "Gradation":
        """Read a sieve table from a CSV or TOML file, or a pandas DataFrame.

        Columns (case-insensitive): ``sieve_mm`` and ``percent_passing``; rows in any
        order (they are sorted largest sieve first). TOML may hold either two arrays
        ``sieve_mm = [...]``, ``percent_passing = [...]`` (optionally under a
        ``[gradation]`` table) or an array of tables ``[[sieve]]`` with those keys.
        Errors name the file and the offending row.
        """
        import pandas as pd

        source = "table"
        if isinstance(table, pd.DataFrame):
            df = table.copy()
        else:
            path = Path(table)
            source = str(path)
            if not path.is_file():
                raise InputError(f"gradation table {path} does not exist")
            suffix = path.suffix.lower()
            if suffix == ".toml":
                df = _read_toml_table(path)
            elif suffix in (".csv", ".txt", ""):
                try:
                    df = pd.read_csv(path, comment="#", skipinitialspace=True)
                except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
                    raise InputError(f"gradation table {path}: cannot read as CSV: {exc}") from None
            else:
                raise InputError(
                    f"gradation table {path}: unknown file type {suffix!r}; use .csv or .toml"
                )
            if name is None:
                name = path.stem
        cols = {str(c).strip().lower(): c for c in df.columns}
        missing = [c for c in ("sieve_mm", "percent_passing") if c not in cols]
        if missing:
            raise InputError(
                f"gradation {source}: missing column(s) {', '.join(missing)}; found "
                f"{', '.join(map(str, df.columns)) or 'none'} (need sieve_mm, percent_passing)"
            )
        if len(df) == 0:
            raise InputError(f"gradation {source}: the table has no rows")
        sieves, passing = [], []
        for i, (s, p) in enumerate(zip(df[cols["sieve_mm"]], df[cols["percent_passing"]]), start=1):
            try:
                s_f, p_f = float(s), float(p)
            except (TypeError, ValueError):
                raise InputError(
                    f"gradation {source}: row {i}: sieve_mm={s!r}, percent_passing={p!r} "
                    "are not both numbers"
                ) from None
            if not (math.isfinite(s_f) and math.isfinite(p_f)):
                raise InputError(
                    f"gradation {source}: row {i}: sieve_mm={s!r}, percent_passing={p!r} "
                    "are not both numbers"
                )
            sieves.append(s_f)
            passing.append(p_f)
        order = sorted(range(len(sieves)), key=lambda k: -sieves[k])
        for a, b in zip(order, order[1:]):
            if sieves[a] == sieves[b]:
                raise InputError(
                    f"gradation {source}: rows {a + 1} and {b + 1}: sieve {sieves[a]:g} mm "
                    "appears twice"
                )
        try:
            return cls(
                tuple(sieves[k] * MM for k in order),
                tuple(passing[k] for k in order),
                name=name or "gradation",
            )
        except InputError as exc:
            # re-word the row numbers of the sorted table in terms of the file's rows
            msg = str(exc).replace("Gradation(): ", f"gradation {source}: ")
            raise InputError(msg + " (rows counted after sorting by sieve size, largest first)") from None


def _read_toml_table(path: Path):
    import tomllib

    import pandas as pd

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"gradation table {path}: not valid TOML: {exc}") from None
    if "gradation" in data and isinstance(data["gradation"], dict):
        data = data["gradation"]
    for key in ("sieve", "sieves", "rows"):
        if isinstance(data.get(key), list) and data[key] and isinstance(data[key][0], dict):
            return pd.DataFrame(data[key])
    if "sieve_mm" in data and "percent_passing" in data:
        s, p = data["sieve_mm"], data["percent_passing"]
        if not isinstance(s, list) or not isinstance(p, list) or len(s) != len(p):
            raise InputError(
                f"gradation table {path}: sieve_mm and percent_passing must be arrays of "
                "the same length"
            )
        return pd.DataFrame({"sieve_mm": s, "percent_passing": p})
    raise InputError(
        f"gradation table {path}: expected arrays sieve_mm and percent_passing, or an "
        f"array of tables [[sieve]]; found keys {', '.join(data) or 'none'}"
    )


#: Table 1 sieves (m). The paper's table prints 6.25 mm under the "3/8 in" sieve, but a
#: 3/8 in sieve opening is 9.5 mm (ASTM E11; 3/8 x 25.4 = 9.525), the standard
#: Superpave sieve between 12.5 and 4.75 mm. The misprint is corrected to 9.5 mm here.
TABLE1_SIEVES_M: tuple[float, ...] = tuple(
    s * MM for s in (19.0, 12.5, 9.5, 4.75, 2.0, 0.425, 0.18, 0.075)
)

#: Table 1, HMA mixture gradation (19 mm nominal maximum aggregate size).
TABLE1_HMA = Gradation(
    TABLE1_SIEVES_M,
    (100.0, 92.0, 85.0, 62.0, 41.0, 21.0, 13.0, 2.0),
    name="Table 1 HMA",
    note=("3/8 in sieve taken as 9.5 mm (the real opening); the paper's table prints "
          "6.25 mm for it"),
)

#: Table 1, asphalt matrix (AM) fine aggregate: the HMA fines passing the 2.0 mm
#: (No. 10) sieve, renormalised.
TABLE1_AM = Gradation(
    tuple(s * MM for s in (2.0, 0.425, 0.18, 0.075)),
    (100.0, 51.2, 31.7, 4.9),
    name="Table 1 AM",
)
