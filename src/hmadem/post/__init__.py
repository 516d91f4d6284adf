"""Run folders -> tables, figures and reports: takes what a virtual test wrote (dumps,
time series, results) and returns DataFrames, SI numbers, matplotlib figures and HTML.

- :mod:`.run`         the only file reader: :func:`open_run` / :class:`RunDir`
- :mod:`.quantities`  pure functions of arrays: moduli, peak, softening, IDT, Eqs. 19-22,
                      cracking, coordination, force statistics, quasi-static checks
- :mod:`.figures`     pure figure functions (Figs. 6-12), PNG/SVG
- :mod:`.summary`     a run (or many) -> headline numbers and figures
- :mod:`.report`      self-contained HTML reports

Importing this package loads none of pandas, MDAnalysis or matplotlib.
"""

from __future__ import annotations

_LAZY = {"open_run": ".run", "RunDir": ".run", "summarize_run": ".summary",
         "summarize_runs": ".summary", "write_report": ".report"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = sorted(_LAZY)
