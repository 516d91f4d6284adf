"""hmadem.reproduce without LAMMPS: the package's shape, and its tables as pure
functions of run rows (the end-to-end route is tests/integration/test_reproduce.py)."""

from __future__ import annotations

import ast
import importlib
import math
import pkgutil
from pathlib import Path

import pytest

import hmadem.lab
import hmadem.reproduce
from hmadem.reproduce import (ReproduceOptions, default_matrix_moduli, table4_rows, table5_rows,
                              targets)
from hmadem.reproduce.tables import fits, own_modulus_c, own_strength_c
from hmadem.materials import load_library
from paper_tables import TABLE4, TABLE5


def _modules(pkg):
    yield pkg.__name__, Path(pkg.__file__)
    for info in pkgutil.iter_modules(pkg.__path__):
        mod = importlib.import_module(f"{pkg.__name__}.{info.name}")
        yield mod.__name__, Path(mod.__file__)


@pytest.mark.parametrize("pkg", [hmadem.reproduce, hmadem.lab], ids=["reproduce", "lab"])
def test_package_shape(pkg):
    """Every module has an __all__ of names it defines, imports the package's own
    modules at module level, and stays small (functions <= 100 lines, modules <= 700)."""
    for name, path in _modules(pkg):
        mod = importlib.import_module(name)
        assert mod.__all__ and all(hasattr(mod, n) for n in mod.__all__), name
        text = path.read_text()
        assert len(text.splitlines()) <= 700, name
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                assert node.end_lineno - node.lineno < 100, f"{name}.{node.name}"
                for inner in ast.walk(node):
                    if isinstance(inner, ast.ImportFrom):
                        assert not (inner.level or (inner.module or "").startswith("hmadem")), \
                            f"{name}.{node.name} imports {inner.module} inside a function"


def _run(mix, f, v_i, e_i, source, **kw):
    e_am = default_matrix_moduli(load_library(), [mix], [f])[mix][f]
    return {"mixture": mix, "frequency_hz": f, "aggregate_fraction": v_i, "modulus_pa": e_i,
            "matrix_modulus_pa": e_am[0], "matrix_modulus_source": e_am[1] if source is None else source,
            "elastic": True, "quasi_static": True, **kw}


def test_table4_sources_rejections_and_both_corrections():
    runs = [_run("ac5_neat", 1.0, 0.50, 1500e6, None), _run("ac5_neat", 25.0, 0.50, 3500e6, None),
            _run("ac5_cnf1_5", 1.0, 0.50, 2000e6, None, elastic=False, broken_bonds={"total": 2})]
    rows = table4_rows(runs, own_c={1.0: (5.0, "test")})
    one, quarter, broken = rows
    assert (one["e_am_source"], quarter["e_am_source"]) == ("measured", "back-calculated")
    e_c = 1500 * math.exp(3.909 * 0.09)
    assert one["ours_ec_mpa"] == pytest.approx(e_c)
    assert one["ours_ec_own_c_mpa"] == pytest.approx(1500 * math.exp(5.0 * 0.09))
    assert one["ours_vs_measured_percent"] == pytest.approx(100 * (e_c / TABLE4[("ac5_neat", 1)][0] - 1))
    assert quarter["own_c"] is None and quarter["ours_ec_own_c_mpa"] is None
    # a run with a broken bond gives no E_i* (its value is kept aside)
    assert broken["ours_ei_mpa"] is None and broken["ours_ei_rejected_mpa"] == pytest.approx(2000)
    t = targets([], rows, [], 10.0)["modulus_mean_abs_difference"]
    # the headline: the measured-input rows only; the back-calculated one beside it
    assert t["n"] == 1 and t["value_percent"] == pytest.approx(abs(one["ours_vs_measured_percent"]))
    assert t["comparison_with_paper_dem"]["n"] == 1 and t["rejected_rows"] == ["ac5_cnf1_5 1 Hz"]
    assert t["met"] == (t["value_percent"] <= 15)


def test_own_constants_come_from_the_sweep_and_enter_tables_4_and_5():
    opts = ReproduceOptions.quick(fraction_sweep=(0.4, 0.6), fraction_sweep_frequencies_hz=(25.0,))
    main = [_run("ac5_neat", 25.0, 0.5, 3000e6, None)]
    sweep = [_run("ac5_neat", 25.0, 0.4, 3000e6 * math.exp(-0.45), None),
             _run("ac5_neat", 25.0, 0.6, 3000e6 * math.exp(0.45), None),
             _run("ac5_neat", 25.0, 0.7, 9e9, None, quasi_static=False)]  # not used
    s_main = [{"mixture": "ac5_neat", "aggregate_fraction": 0.5, "peak_stress_pa": 5e6}]
    s_sweep = [{"mixture": "ac5_neat", "aggregate_fraction": 0.4, "peak_stress_pa": 5e6 * 0.8 ** 0.5}]
    fit = fits(main, sweep, s_main, s_sweep, opts)
    assert fit["exponent_c_per_frequency"]["25"]["c"] == pytest.approx(4.5) and \
        fit["exponent_c_per_frequency"]["25"]["n"] == 3
    assert fit["strength_exponent_c"]["c"] == pytest.approx(0.5)
    c = own_modulus_c(fit, (25.0,))
    assert c[25.0][0] == pytest.approx(4.5) and "3 sections" in c[25.0][1]
    (row,) = table5_rows(s_main, own_c=own_strength_c(fit))
    assert row["ours_sc_own_c_kpa"] == pytest.approx(5e3 * (0.59 / 0.5) ** 0.5)
    assert row["ours_sc_kpa"] == pytest.approx(5e3 * (0.59 / 0.5) ** 0.655)
    assert row["measured_ics_kpa"] == TABLE5["ac5_neat"][0]
