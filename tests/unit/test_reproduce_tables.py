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


# ------------------------------------------------- Table 5's four columns (issue 22)

_MIXES = ("ac5_neat", "ac5_cnf1_5", "ac5_cnf6_5")  # lab ICS 5022 / 6561 / 4424 kPa


def _preset_rows(preset, qs, ics):
    rows = []
    for m, s, q, p in zip(_MIXES, preset, qs, ics):
        rows += [{"mixture": m, "column": "preset", "aggregate_fraction": 0.498, "peak_stress_pa": s,
                  "rate_m_s": 0.05, "quasi_static": False},
                 {"mixture": m, "column": "quasi_static", "aggregate_fraction": 0.498,
                  "peak_stress_pa": q, "rate_m_s": 0.005, "quasi_static": True},
                 {"mixture": m, "column": "idt", "aggregate_fraction": 0.61, "ics_pa": p,
                  "its_pa": p / 3, "diameter_m": 0.15, "rate_m_s": 0.05, "quasi_static": True}]
    return rows


def test_table5_four_columns_eq22_errors_ranks_and_ranking():
    from hmadem.reproduce.tables import _T5_COLUMNS_CSV, TABLE5_MEANINGS, table5_ranking

    ours = [{"mixture": m, "aggregate_fraction": 0.5, "peak_stress_pa": s}
            for m, s in zip(_MIXES, (2.0e6, 3.0e6, 1.5e6))]
    preset = _preset_rows((2.2e6, 3.7e6, 2.4e6), (1.7e6, 2.6e6, 1.5e6), (3.0e6, 4.0e6, 3.5e6))
    rows = table5_rows(ours, preset_rows=preset)
    assert [r["mixture"] for r in rows] == list(_MIXES)
    neat = rows[0]
    lab = TABLE5["ac5_neat"][0]
    # Eq. 22 at the preset model's own V_i, S_c = (0.59 / V_i)^0.655 S_i, kPa
    cf = (0.59 / 0.498) ** 0.655
    assert neat["preset_si_kpa"] == pytest.approx(2200, rel=1e-12)
    assert neat["preset_sc_kpa"] == pytest.approx(cf * 2200, rel=1e-12)
    assert neat["qs_sc_kpa"] == pytest.approx(cf * 1700, rel=1e-12)
    assert neat["preset_vs_measured_percent"] == pytest.approx(100 * (cf * 2200 / lab - 1), rel=1e-12)
    assert neat["qs_vs_measured_percent"] == pytest.approx(100 * (cf * 1700 / lab - 1), rel=1e-12)
    # the IDT's ICS as run (Eq. 3, no Eq. 22), its ITS, disk and V_i
    assert (neat["idt_ics_kpa"], neat["idt_its_kpa"]) == (pytest.approx(3000), pytest.approx(1000))
    assert neat["idt_vs_measured_percent"] == pytest.approx(100 * (3000 / lab - 1), rel=1e-12)
    assert (neat["idt_diameter_mm"], neat["idt_aggregate_fraction"]) == (pytest.approx(150), 0.61)
    assert (neat["qs_rate_m_s"], neat["qs_quasi_static"], neat["preset_quasi_static"]) == (0.005, True, False)
    # the existing columns are unchanged
    assert neat["ours_sc_kpa"] == pytest.approx(2000 * (0.59 / 0.5) ** 0.655, rel=1e-12)
    # ranks (1 = strongest): the lab cnf1_5 > neat > cnf6_5
    rank = {r["mixture"]: (r["measured_ics_rank"], r["ours_sc_rank"], r["preset_sc_rank"],
                           r["qs_sc_rank"], r["idt_ics_rank"], r["paper_dem_sc_rank"]) for r in rows}
    assert rank == {"ac5_neat": (2, 2, 3, 2, 3, 2), "ac5_cnf1_5": (1, 1, 1, 1, 1, 1),
                    "ac5_cnf6_5": (3, 3, 2, 3, 2, 3)}
    ranking = table5_ranking(rows)
    assert ranking["lab_order"] == ["ac5_cnf1_5", "ac5_neat", "ac5_cnf6_5"]
    cols = ranking["columns"]
    assert set(cols) == set(TABLE5_MEANINGS) - {"measured_ics_kpa"}
    assert {k: v["matches_lab"] for k, v in cols.items()} == {
        "preset_sc_kpa": False, "qs_sc_kpa": True, "idt_ics_kpa": False, "ours_sc_kpa": True,
        "paper_dem_sc_kpa": True}
    assert cols["preset_sc_kpa"]["order"] == ["ac5_cnf1_5", "ac5_cnf6_5", "ac5_neat"]
    assert cols["idt_ics_kpa"]["n"] == 3
    # every CSV column is a field of the rows
    assert set(_T5_COLUMNS_CSV) <= set(neat)


def test_table5_columns_not_run_are_none():
    from hmadem.reproduce.tables import table5_ranking

    ours = [{"mixture": "ac5_neat", "aggregate_fraction": 0.5, "peak_stress_pa": 2e6}]
    (row,) = table5_rows(ours)
    for p in ("preset", "qs", "idt"):
        assert row[f"{p}_vs_measured_percent"] is None and row[f"{p}_aggregate_fraction"] is None
    assert row["preset_sc_kpa"] is row["qs_sc_kpa"] is row["idt_ics_kpa"] is row["idt_its_kpa"] is None
    assert row["preset_sc_rank"] is None and row["ours_sc_rank"] == row["measured_ics_rank"] == 1
    # one mixture: no ranking to check; a column without values has no order
    cols = table5_ranking([row])["columns"]
    assert cols["ours_sc_kpa"] == {"order": ["ac5_neat"], "n": 1, "matches_lab": None}
    assert cols["idt_ics_kpa"] == {"order": [], "n": 0, "matches_lab": None}
    # the IDT alone (no compressions): its row is there, ours None
    idt = [r for r in _preset_rows((1e6,) * 3, (1e6,) * 3, (3e6, 4e6, 2e6)) if r["column"] == "idt"]
    rows = table5_rows([], preset_rows=idt)
    assert [r["ours_sc_kpa"] for r in rows] == [None] * 3 and rows[1]["idt_ics_rank"] == 1
    assert table5_ranking(rows)["columns"]["idt_ics_kpa"]["matches_lab"] is True


@pytest.mark.parametrize("change, message", [
    ({"quasi_static_rate_m_s": 0}, r"quasi_static_rate_m_s must be a positive number"),
    ({"idt_diameter_m": 150}, r"idt_diameter_m is in metres"),
    ({"idt_diameter_m": 5e-3}, r"idt_diameter_m 0.005 m is under 20 disk radii"),
    ({"idt_tests": "yes"}, r"idt_tests must be True or False"),
    ({"preset_tests": 1}, r"preset_tests must be True or False"),
])
def test_table5_options_are_checked(change, message):
    from hmadem.errors import InputError

    with pytest.raises(InputError, match=message) as exc:
        ReproduceOptions(**change)
    assert "\n" not in str(exc.value) and "ReproduceOptions()" in str(exc.value)


def test_table5_options_from_the_command_line():
    import argparse

    from hmadem.commands.reproduce import add_arguments, options_from_args

    p = argparse.ArgumentParser()
    add_arguments(p)
    o = options_from_args(p.parse_args(["out"]))
    assert (o.preset_tests, o.idt_tests, o.quasi_static_rate_m_s, o.idt_diameter_m) == (True, True, 0.005, 0.15)
    o = options_from_args(p.parse_args(["out", "--no-idt-tests", "--no-preset-tests",
                                        "--quasi-static-rate", "0.0025", "--idt-diameter-mm", "30"]))
    assert (o.preset_tests, o.idt_tests, o.quasi_static_rate_m_s) == (False, False, 0.0025)
    assert o.idt_diameter_m == pytest.approx(0.03)
    assert options_from_args(p.parse_args(["out", "--quick"])).idt_diameter_m == pytest.approx(0.02)
