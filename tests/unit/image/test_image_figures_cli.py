"""hmadem.image.figures and the ``hmadem synth`` / ``hmadem segment`` commands."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from hmadem.cli import main
from hmadem.errors import ImageError
from hmadem.image.figures import PHASE_COLOURS, phase_map_rgb, plot_phase_map
from hmadem.image.io import read_section
from hmadem.image.segment import phase_map_from_mask
from hmadem.units import MM


def test_import_does_not_load_opencv():
    code = "import hmadem.image, sys; assert 'cv2' not in sys.modules; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"


def test_package_names_are_the_functions():
    import hmadem.image as image
    import hmadem.image.measure  # noqa: F401  (importing a submodule must not rebind)

    assert callable(image.segment) and callable(image.measure)


def test_phase_map_rgb_and_plot(tmp_path, disk_section, disk_scan):
    pm = disk_section.phase_map()
    rgb = phase_map_rgb(pm)
    assert rgb.shape == pm.shape + (3,)
    np.testing.assert_array_equal(rgb[0, 0], PHASE_COLOURS[0])
    plot_phase_map(disk_scan, pm, tmp_path / "o.png", title="t")
    out = read_section(tmp_path / "o.png")
    assert out.ndim == 3 and min(out.shape[:2]) > 300
    with pytest.raises(ImageError, match="px but the phase map is"):
        plot_phase_map(disk_scan[:10], pm, tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


def test_plot_labels_only(tmp_path):
    labels = np.ones((40, 120), np.uint8)
    labels[10:30, 20:60] = 2
    plot_phase_map(None, phase_map_from_mask(labels, 0.5 * MM), tmp_path / "l.png")
    assert (tmp_path / "l.png").stat().st_size > 1000


# ---------------------------------------------------------------------- CLI
def test_cli_synth_then_segment(tmp_path, capsys):
    out = tmp_path / "syn"
    rc = main(["synth", "--diameter-mm", "50", "--fraction", "0.45", "--seed", "7", "--scan-like",
               "-o", str(out), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["mm_per_px"] == pytest.approx(0.1)
    assert abs(summary["true_aggregate_fraction"] - 0.45) < 0.005
    assert sorted(p.name for p in out.iterdir()) == ["labels.png", "scan.png", "section.png", "truth.json"]
    truth = json.loads((out / "truth.json").read_text())
    assert truth["true_aggregate_fraction"] == summary["true_aggregate_fraction"]
    labels = read_section(out / "labels.png")
    assert np.mean(labels[labels > 0] == 2) == pytest.approx(truth["true_aggregate_fraction"])

    seg = tmp_path / "seg"
    rc = main(["segment", str(out / "scan.png"), "--mm-per-px", "0.1", "-o", str(seg), "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert abs(res["aggregate_fraction"] - truth["true_aggregate_fraction"]) < 0.03
    assert sorted(p.name for p in seg.iterdir()) == sorted(
        ["phase_map.png", "labels.png", "measurements.json", "aggregates.csv",
         "size_distribution.csv", "overlay.png"])
    rec = json.loads((seg / "measurements.json").read_text())
    assert len(rec["input"]["sha256"]) == 64
    assert rec["measurements"]["aggregate_fraction"] == pytest.approx(res["aggregate_fraction"])
    assert rec["segmentation"]["params"]["min_aggregate_size_mm"] == 2.0

    # the paper's 25 x 50 mm window, scale from the dpi, measured as a mask too
    win = tmp_path / "win"
    assert main(["segment", str(out / "labels.png"), "--dpi", "254", "--mask",
                 "--window", "12", "5", "25", "40", "-o", str(win)]) == 0
    rec = json.loads((win / "measurements.json").read_text())
    assert rec["input"]["width_px"] == 250 and rec["input"]["height_px"] == 400
    assert rec["segmentation"]["source"] == "mask"


@pytest.mark.parametrize("argv,message", [
    (["synth", "--fraction", "0.9"], "not reachable"),
    (["synth", "--width-mm", "20", "--height-mm", "20", "--fraction", "0.6", "--gap-mm", "2"],
     "could not pack"),
    (["synth", "--diameter-mm", "50", "--width-mm", "20"], "either diameter_mm"),
])
def test_cli_synth_failures_leave_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    assert main(argv + ["-o", str(out)]) == 1
    assert message in capsys.readouterr().err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_cli_synth_output_that_cannot_be_made_is_one_line(capsys):
    """Issue 13: ``-o /proc/x/out`` was a FileNotFoundError traceback."""
    assert main(["synth", "--width-mm", "5", "--height-mm", "5", "--min-size-mm", "1",
                 "-o", "/proc/hmadem-no-such/out"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["hmadem synth: error: /proc/hmadem-no-such: No such file or directory"]


@pytest.fixture()
def small_scan(tmp_path_factory):
    d = tmp_path_factory.mktemp("scan")
    assert main(["synth", "--width-mm", "20", "--height-mm", "20", "--seed", "2", "-o", str(d / "s")]) == 0
    return d / "s" / "section.png"


def test_cli_segment_failures_leave_nothing(tmp_path, capsys, small_scan):
    bad = tmp_path / "inputs"
    bad.mkdir()
    data = small_scan.read_bytes()
    (bad / "cut.png").write_bytes(data[: len(data) // 2])
    (bad / "text.png").write_text("not an image")
    flat = np.full((50, 50), 90, np.uint8)
    import cv2

    cv2.imwrite(str(bad / "flat.png"), flat)
    cases = [
        ([str(bad / "cut.png"), "--mm-per-px", "0.1"], "truncated PNG"),
        ([str(bad / "text.png"), "--mm-per-px", "0.1"], "not a readable image"),
        ([str(bad / "missing.png"), "--mm-per-px", "0.1"], "does not exist"),
        ([str(small_scan)], "scale missing"),
        ([str(small_scan), "--mm-per-px", "0.1", "--dpi", "300"], "conflicting image scale"),
        ([str(small_scan), "--mm-per-px", "0.1", "--window", "10", "10", "25", "5"], "outside the image"),
        ([str(bad / "flat.png"), "--mm-per-px", "0.1"], "uniform"),
        ([str(small_scan), "--mm-per-px", "0.1", "--min-size-mm", "30"], "no aggregate found"),
    ]
    out = tmp_path / "out"
    for args, message in cases:
        assert main(["segment", *args, "-o", str(out)]) == 1, args
        err = capsys.readouterr().err
        assert message in err, (args, err)
        assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["inputs"]


def test_cli_failure_while_writing_rolls_back(tmp_path, capsys, small_scan, monkeypatch):
    def broken(*args, **kwargs):
        raise ImageError("plotting failed on purpose")

    monkeypatch.setattr("hmadem.commands.segment.plot_phase_map", broken)
    out = tmp_path / "out"
    assert main(["segment", str(small_scan), "--mm-per-px", "0.1", "-o", str(out)]) == 1
    assert "plotting failed on purpose" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # neither OUTDIR nor its temporary folder


def test_cli_refuses_existing_outdir(tmp_path, capsys, small_scan):
    out = tmp_path / "out"
    out.mkdir()
    assert main(["segment", str(small_scan), "--mm-per-px", "0.1", "-o", str(out)]) == 1
    assert "exists" in capsys.readouterr().err
    assert main(["segment", str(small_scan), "--mm-per-px", "0.1", "-o", str(out), "--overwrite"]) == 0
    assert (out / "labels.png").exists()
