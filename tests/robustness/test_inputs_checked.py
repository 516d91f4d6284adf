"""Issue 25, deliverable 4, "silently wrong", "tracebacks" and "memory and time": every
probe that a value was taken wrongly (a zero size turned into a default), passed
without a word (lab values in another unit, a damaged sweep record) or ended in a
traceback, a runaway memory or a hang, now gives one clear line (an error, or a
warning where the value may be genuine) or the correct result."""

import json
import os
import time

import numpy as np
import pytest

from hmadem.cli import main
from hmadem.errors import ImageError, InputError

from datafiles import DRY_PROBE_SPEC, TINY_SECTION
from probes import one_line_error

pytestmark = pytest.mark.robustness


# ---------------------------------------------------------------- zero is not "default"
@pytest.mark.parametrize("args, names", [
    (["--synthetic", "--width-mm", "0"], "width_mm"),
    (["--synthetic", "--height-mm", "0"], "height_mm"),
    (["--synthetic", "--diameter-mm", "0"], "diameter_mm"),
    (["--single-phase", "limestone", "--diameter-mm", "0"], "diameter_m"),
    (["--single-phase", "limestone", "--width-mm", "0", "--height-mm", "3"], "width_m"),
])
def test_build_zero_size_is_refused_not_a_default(capsys, tmp_path, args, names):
    out = tmp_path / "m"
    assert main(["build", *args, "--radius-mm", "0.5", "--no-figure", "-o", str(out)]) == 1
    err = one_line_error(capsys, "build")
    assert names in err and "positive" in err
    assert not out.exists()


@pytest.mark.parametrize("bond_model", ["bpm", "pfc"])
def test_calibrate_zero_iterations_is_refused(capsys, tmp_path, bond_model):
    cache = tmp_path / "cache"
    rc = main(["calibrate", "limestone", "--bond-model", bond_model, "--max-iterations", "0",
               "--cache", str(cache)])
    assert rc == 1
    assert "max_iterations" in one_line_error(capsys, "calibrate")
    assert not cache.exists() or not any(cache.rglob("*.json"))


# ---------------------------------------------------------------- plot --dpi
@pytest.mark.parametrize("dpi", ["0", "-5", "100000"])
def test_plot_dpi_out_of_range_is_one_line(capsys, tmp_path, dpi):
    out = tmp_path / "c.png"
    assert main(["plot", "curve", str(tmp_path / "no-run"), "-o", str(out), "--dpi", dpi]) == 1
    err = one_line_error(capsys, "plot")
    assert "--dpi" in err and "10 to 1200" in err and dpi in err
    assert not out.exists()


def test_save_figure_refuses_an_unbounded_dpi(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hmadem.post.figures import save_figure

    fig = plt.figure()
    try:
        with pytest.raises(InputError, match="dpi"):
            save_figure(fig, tmp_path / "f.png", dpi=100000)
        assert save_figure(fig, tmp_path / "f.png", dpi=50).is_file()
    finally:
        plt.close(fig)


# ---------------------------------------------------------------- lab curve and measured values
def _csv(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("body, what", [
    ("strain,stress_mpa\n0,0\n0.001,abc\n0.002,2\n", "'abc' in data row 2"),
    ("strain,stress_mpa\n0,0\n0.001,nan\n0.002,2\n", "data row 2"),
    ("strain,stress_mpa\n0,0\n,1\n0.002,2\n", "data row 2"),
])
def test_lab_curve_with_text_or_nan_is_refused(tmp_path, body, what):
    from hmadem.post.labdata import read_lab_curve

    with pytest.raises(InputError, match="finite numbers") as exc:
        read_lab_curve(_csv(tmp_path / "lab.csv", body))
    assert what in str(exc.value)


@pytest.mark.parametrize("body, what", [
    ("run,modulus_mpa\nr1,abc\n", "finite numbers"),
    ("run,modulus_mpa\nr1,-2000\n", "must be positive"),
    ("run,modulus_mpa\nr1,2000\nr1,2100\n", "two rows"),
    ("run,strength_kpa\nr1,0\n", "must be positive"),
])
def test_measured_values_checked(tmp_path, body, what):
    from hmadem.post.labdata import read_measured

    with pytest.raises(InputError, match=what):
        read_measured(_csv(tmp_path / "m.csv", body))


def test_measured_empty_cell_is_not_measured(tmp_path):
    from hmadem.post.labdata import read_measured

    got = read_measured(_csv(tmp_path / "m.csv", "run,modulus_mpa,strength_kpa\nr1,2000,\n"))
    assert got == {"r1": {"measured_modulus_pa": 2000e6}}


@pytest.mark.lammps
@pytest.mark.parametrize("command", ["report", "plot"])
def test_report_and_plot_with_a_text_stress_are_one_line(capsys, full_run, tmp_path, command):
    lab = _csv(tmp_path / "lab.csv", "strain,stress_mpa\n0,0\n0.001,abc\n")
    args = ["report", str(full_run)] if command == "report" else \
        ["plot", "curve", str(full_run), "-o", str(tmp_path / "c.png")]
    assert main([*args, "--lab", str(lab)]) == 1
    assert "'abc'" in one_line_error(capsys, command)


@pytest.mark.lammps
def test_measured_names_that_match_no_run(capsys, full_run, tmp_path):
    none = _csv(tmp_path / "none.csv", "run,modulus_mpa\nother,2000\n")
    assert main(["report", str(full_run), "--json", "--measured", str(none)]) == 1
    assert "none of its run names" in one_line_error(capsys, "report")
    some = _csv(tmp_path / "some.csv", f"run,modulus_mpa\n{full_run.name},2000\nother,9\n")
    assert main(["report", str(full_run), "--json", "--measured", str(some)]) == 0
    cap = capsys.readouterr()
    assert "warning" in cap.err and "other" in cap.err
    row = json.loads(cap.out)
    row = row[0] if isinstance(row, list) else row
    assert "2000000000" in json.dumps(row) or "2e+09" in json.dumps(row)


# ---------------------------------------------------------------- lab values in another unit
def test_its_with_lengths_in_metres_warns(capsys):
    assert main(["lab", "its", "--load-kn", "10", "--diameter-mm", "0.15",
                 "--thickness-mm", "0.032", "--json"]) == 0
    cap = capsys.readouterr()
    warnings = [ln for ln in cap.err.splitlines() if ln.startswith("hmadem lab: warning: ")]
    assert any("diameter" in w and "in m typed where mm" in w for w in warnings)
    assert any("strength" in w and "too large" in w for w in warnings)
    assert json.loads(cap.out)["warnings"]


def test_idt_modulus_with_microns_as_mm_warns(capsys):
    assert main(["lab", "idt-modulus", "--load-kn", "0.75", "--dv-mm", "8.8", "--dh-mm", "4.55",
                 "--thickness-mm", "32"]) == 0
    err = capsys.readouterr().err
    assert "dv_amplitude" in err and "microns typed as mm" in err


def test_plausible_lab_values_pass_without_a_warning(capsys):
    assert main(["lab", "its", "--load-kn", "10", "--diameter-mm", "150",
                 "--thickness-mm", "32"]) == 0
    assert main(["lab", "idt-modulus", "--load-kn", "0.75", "--dv-mm", "0.0088",
                 "--dh-mm", "0.00455", "--thickness-mm", "32"]) == 0
    assert "warning" not in capsys.readouterr().err


# ---------------------------------------------------------------- sweep records
@pytest.fixture
def dry_sweep(tmp_path, capsys):
    out = tmp_path / "sw"
    assert main(["sweep", "run", str(DRY_PROBE_SPEC), "-o", str(out), "--dry-run",
                 "--no-progress"]) == 0
    capsys.readouterr()
    return out


def _result(sweep):
    (pdir,) = (sweep / "points").iterdir()
    return pdir, pdir / "result"


def test_refit_of_a_results_json_holding_text_is_one_line(capsys, dry_sweep):
    pdir, res = _result(dry_sweep)
    rj = json.loads((res / "results.json").read_text())
    rj["modulus_pa"] = "not a number"
    (res / "results.json").write_text(json.dumps(rj))
    assert main(["sweep", "refit", str(dry_sweep), "--no-figure"]) == 1
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert pdir.name in err and "not a number" in err


def test_a_damaged_done_json_is_not_collected_as_a_result(capsys, dry_sweep):
    from hmadem.sweep.store import collect

    pdir, res = _result(dry_sweep)
    (res / "done.json").write_text('{"id": "x", "runner": "hmadem.sw')  # torn
    table = collect(dry_sweep, write=False)
    row = table.iloc[0]
    assert row["state"] == "damaged" and "done.json is damaged" in row["error"]
    assert "modulus_pa" not in table.columns or not np.isfinite(float(row["modulus_pa"]))
    # a real run into the folder says which point is damaged (it skipped it before)
    rc = main(["sweep", "run", str(DRY_PROBE_SPEC), "-o", str(dry_sweep), "--no-progress"])
    assert rc == 1
    assert "damaged" in capsys.readouterr().err


# ---------------------------------------------------------------- the data file
def _atoms_line(lines):
    start = next(i for i, ln in enumerate(lines) if ln.startswith("Atoms"))
    return next(i for i in range(start + 1, len(lines)) if lines[i].strip())


@pytest.mark.parametrize("damage", ["appended", "nan_x", "inf_y", "text_id"])
def test_a_damaged_model_data_is_one_line(capsys, model_copy, tmp_path, damage):
    f = model_copy / "model.data"
    lines = f.read_text().splitlines()
    if damage == "appended":
        lines.append("garbage line 1 2 3")
    else:
        i = _atoms_line(lines)
        w = lines[i].split()
        col, val = {"nan_x": (5, "nan"), "inf_y": (6, "inf"), "text_id": (0, "one")}[damage]
        w[col] = val
        lines[i] = " ".join(w)
    f.write_text("\n".join(lines) + "\n")
    run = tmp_path / "run"
    assert main(["run", "uniaxial", str(model_copy), "-o", str(run), "--no-progress"]) == 1
    err = one_line_error(capsys, "run")
    assert "model.data changed since the model was built" in err  # model.json's hash
    assert not run.exists()
    from hmadem.lmp.folder import ModelFolder

    with pytest.raises(InputError, match=r"model\.data, line \d+"):  # the reader names the line
        ModelFolder(model_copy).arrays()


# ---------------------------------------------------------------- images
def _exif_jpeg(path, orientation):
    from PIL import Image

    a = np.zeros((20, 40), np.uint8)
    a[:, :10] = 255  # a bright band at the left
    ex = Image.Exif()
    ex[0x0112] = orientation
    Image.fromarray(a).save(path, exif=ex.tobytes(), quality=95)
    return path


def test_jpeg_exif_rotation_is_honoured(tmp_path):
    from hmadem.image.io import read_section

    img = read_section(_exif_jpeg(tmp_path / "r.jpg", 6))  # 6: turn 90 degrees clockwise
    assert img.shape == (40, 20)
    assert img[:10].mean() > 200 and img[-10:].mean() < 50  # the band is now on top
    plain = read_section(_exif_jpeg(tmp_path / "p.jpg", 1))
    assert plain.shape == (20, 40)


def test_segment_of_a_huge_sparse_png_is_refused_fast(capsys, tmp_path):
    import cv2

    big = tmp_path / "big.png"
    a = np.zeros((12000, 12000), np.uint8)
    a[2000:6000, 3000:9000] = 200
    cv2.imwrite(str(big), a)
    del a
    assert big.stat().st_size < 2_000_000  # a small file of 144 Mpx, under the read limit
    t0 = time.perf_counter()
    assert main(["segment", str(big), "--mm-per-px", "0.01", "-o", str(tmp_path / "o")]) == 1
    assert time.perf_counter() - t0 < 30
    err = one_line_error(capsys, "segment")
    assert "144 Mpx" in err and "GB" in err and "--window" in err
    assert not (tmp_path / "o").exists()


def test_segment_pixel_limit_is_settable(tmp_path, monkeypatch):
    from hmadem.image.io import read_section
    from hmadem.image.segment import segment

    monkeypatch.setenv("HMADEM_MAX_SEGMENT_PIXELS", "1000")
    with pytest.raises(ImageError, match="HMADEM_MAX_SEGMENT_PIXELS"):
        segment(read_section(TINY_SECTION), 0.25e-3)
    monkeypatch.setenv("HMADEM_MAX_SEGMENT_PIXELS", "10000")
    assert segment(read_section(TINY_SECTION), 0.25e-3).labels.shape == (48, 64)


def test_median_larger_than_the_image_is_refused_fast(capsys, tmp_path):
    import cv2

    img = tmp_path / "small.png"
    a = np.zeros((100, 200), np.uint8)
    a[20:60, 30:90] = 200
    cv2.imwrite(str(img), a)
    t0 = time.perf_counter()
    rc = main(["segment", str(img), "--mm-per-px", "0.25", "--median-px", "100001",
               "-o", str(tmp_path / "o")])
    assert rc == 1 and time.perf_counter() - t0 < 20
    err = one_line_error(capsys, "segment")
    assert "median_px" in err and "100 x 200" in err


def test_synthetic_scan_zero_resolution_is_refused_not_a_default():
    from hmadem.image.synth.kinds import synthetic_scan

    with pytest.raises(InputError, match="px_per_mm"):
        synthetic_scan("scan", px_per_mm=0)
