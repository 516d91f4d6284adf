"""hmadem.image.gradation: Table 1, interpolation, user tables and their errors."""

from __future__ import annotations

import pandas as pd
import pytest

from hmadem.errors import InputError
from hmadem.image.gradation import TABLE1_AM, TABLE1_HMA, Gradation
from hmadem.units import MM


def test_table1_hma_values():
    assert TABLE1_HMA.sieves_mm == pytest.approx((19, 12.5, 9.5, 4.75, 2.0, 0.425, 0.18, 0.075))
    assert TABLE1_HMA.percent_passing == (100, 92, 85, 62, 41, 21, 13, 2)
    assert "9.5" in TABLE1_HMA.note and "6.25" in TABLE1_HMA.note
    assert TABLE1_AM.sieves_mm == pytest.approx((2.0, 0.425, 0.18, 0.075))
    assert TABLE1_AM.percent_passing == (100, 51.2, 31.7, 4.9)


def test_passing_at_sieves_and_between():
    g = TABLE1_HMA
    for s, p in zip(g.sieves_m, g.percent_passing):
        assert g.passing_at(s) == pytest.approx(p)
    assert g.passing_at(25 * MM) == 100
    mid = (4.75 * 9.5) ** 0.5 * MM  # geometric middle: half way in log size
    assert g.passing_at(mid) == pytest.approx((62 + 85) / 2)


def test_coarse_intervals_are_the_retained_shares():
    iv = TABLE1_HMA.coarse_intervals(2.0 * MM)
    assert [lo / MM for lo, _, _ in iv] == pytest.approx([12.5, 9.5, 4.75, 2.0])
    assert [hi / MM for _, hi, _ in iv] == pytest.approx([19, 12.5, 9.5, 4.75])
    assert [sh for *_, sh in iv] == pytest.approx([8 / 59, 7 / 59, 23 / 59, 21 / 59])
    assert sum(sh for *_, sh in iv) == pytest.approx(1.0)


def test_coarse_renormalises():
    c = TABLE1_HMA.coarse(2.0 * MM)
    assert c.sieves_mm == pytest.approx((19, 12.5, 9.5, 4.75, 2.0))
    assert c.percent_passing == pytest.approx((100, 51 / 59 * 100, 44 / 59 * 100, 21 / 59 * 100, 0))


def test_from_csv_unsorted(tmp_path):
    path = tmp_path / "g.csv"
    path.write_text("sieve_mm,percent_passing\n4.75,60\n19,100\n0.075,3\n12.5,90\n")
    g = Gradation.from_table(path)
    assert g.sieves_mm == pytest.approx((19, 12.5, 4.75, 0.075))
    assert g.percent_passing == (100, 90, 60, 3)
    assert g.name == "g"


def test_from_toml_arrays_and_tables(tmp_path):
    a = tmp_path / "a.toml"
    a.write_text("[gradation]\nsieve_mm = [19, 9.5, 2.0]\npercent_passing = [100, 70, 30]\n")
    b = tmp_path / "b.toml"
    b.write_text("[[sieve]]\nsieve_mm = 19\npercent_passing = 100\n"
                 "[[sieve]]\nsieve_mm = 2.0\npercent_passing = 25\n")
    assert Gradation.from_table(a).percent_passing == (100, 70, 30)
    assert Gradation.from_table(b).sieves_mm == pytest.approx((19, 2.0))


def test_from_dataframe():
    df = pd.DataFrame({"Sieve_mm": [19, 4.75], "Percent_Passing": [100, 50]})
    assert Gradation.from_table(df).percent_passing == (100, 50)


def test_not_monotone_names_the_row(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("sieve_mm,percent_passing\n19,100\n12.5,80\n9.5,85\n4.75,60\n")
    with pytest.raises(InputError, match=r"sieve 9\.5 mm\): percent passing 85 is more than 80"):
        Gradation.from_table(path)


def test_top_sieve_not_100(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("sieve_mm,percent_passing\n19,98\n4.75,60\n")
    with pytest.raises(InputError, match=r"top sieve 19 mm.*must be 100.*got 98"):
        Gradation.from_table(path)


@pytest.mark.parametrize("value", [-1, 101])
def test_percent_out_of_range(value):
    with pytest.raises(InputError, match=r"sieve 4\.75 mm\): percent passing must be within 0-100"):
        Gradation((19 * MM, 4.75 * MM), (100, value))


def test_missing_column_and_bad_cells(tmp_path):
    path = tmp_path / "cols.csv"
    path.write_text("size,passing\n19,100\n")
    with pytest.raises(InputError, match="missing column.*sieve_mm, percent_passing"):
        Gradation.from_table(path)
    path.write_text("sieve_mm,percent_passing\n19,100\n4.75,lots\n")
    with pytest.raises(InputError, match=r"row 2: .*'lots'.*not both numbers"):
        Gradation.from_table(path)
    path.write_text("sieve_mm,percent_passing\n19,100\n4.75,50\n4.75,40\n")
    with pytest.raises(InputError, match="4.75 mm appears twice"):
        Gradation.from_table(path)


def test_missing_or_unknown_file(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        Gradation.from_table(tmp_path / "none.csv")
    other = tmp_path / "g.xlsx"
    other.write_bytes(b"x")
    with pytest.raises(InputError, match="unknown file type"):
        Gradation.from_table(other)


def test_to_dict_round_trip():
    d = TABLE1_HMA.to_dict()
    g = Gradation.from_table(pd.DataFrame({"sieve_mm": d["sieve_mm"], "percent_passing": d["percent_passing"]}))
    assert g.sieves_m == pytest.approx(TABLE1_HMA.sieves_m)
    assert g.percent_passing == TABLE1_HMA.percent_passing
