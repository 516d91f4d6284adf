import json

import numpy as np
import pytest

from hmadem.assembly.build import assemble, density_from_micro
from hmadem.assembly.figures import plot_assembly
from hmadem.assembly.writer import write_model
from hmadem.cli import main
from hmadem.errors import InputError, UnsafeStringError
from hmadem.materials import load_library
from hmadem.micro import MicroOptions, mixture_micro

from datafiles import BLOCK_6X10
MM = 1e-3
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def model():
    mix = load_library().mixture("ac5_neat")
    micro = mixture_micro(mix, MicroOptions(radius=0.5 * MM))
    labels = np.loadtxt(BLOCK_6X10, dtype=np.uint8)
    asm = assemble(labels, 1 * MM, radius=0.5 * MM, density=density_from_micro(micro))
    return mix, micro, asm


def test_plot_assembly(model, tmp_path):
    _, _, asm = model
    out = plot_assembly(asm, tmp_path / "a.png", show_bonds=True)
    assert (tmp_path / "a.png").read_bytes()[:8] == PNG
    assert out["width_px"] > 500 and out["height_px"] > 500


def test_write_model_folder(model, tmp_path):
    mix, micro, asm = model
    prov = {"input": {"kind": "test", "sha256": "0" * 64}, "segmentation": {"threshold": 0.5}}
    side = write_model(tmp_path / "m1", asm, micro, prov, mixture=mix)
    folder = tmp_path / "m1"
    assert sorted(p.name for p in folder.iterdir()) == ["coeffs.in", "model.data", "model.json",
                                                        "model.png"]
    loaded = json.loads((folder / "model.json").read_text())
    assert loaded["counts"] == asm.counts() == side["counts"]
    assert loaded["counts"]["bonds_interface"] == 18
    assert loaded["radius_m"] == 0.5 * MM and loaded["thickness_m"] == 1.0
    assert loaded["aggregate_fraction"] == pytest.approx(6 / 61)
    assert loaded["provenance"]["segmentation"] == {"threshold": 0.5}
    assert loaded["materials"]["aggregate"]["elastic_modulus_pa"] == 50e9
    assert loaded["micro"]["matrix"]["kn_n_per_m"] == pytest.approx(782e6)
    assert [b["type"] for b in loaded["coefficients"]["bond"]] == [1, 2, 3]
    assert loaded["coefficients"]["expects"]["bond_style"] == "bpm/rotational smooth no"
    assert len(loaded["sha256"]["model.data"]) == 64
    text = (folder / "model.data").read_text()
    assert f"{asm.n_atoms} atoms" in text and "Atoms # bpm/sphere" in text
    with pytest.raises(InputError, match="exists"):
        write_model(folder, asm, micro, prov)


@pytest.mark.parametrize("bad", ["with space", "semi;colon", "dollar$x", "hash#x"])
def test_unsafe_model_folder_refused(model, tmp_path, bad):
    _, micro, asm = model
    with pytest.raises(UnsafeStringError):
        write_model(tmp_path / bad, asm, micro)
    assert not list(tmp_path.iterdir())


def test_failed_write_leaves_nothing(model, tmp_path):
    _, _, asm = model
    other = mixture_micro(load_library().mixture("ac5_neat"), MicroOptions(radius=0.127 * MM))
    with pytest.raises(InputError, match="differ"):
        write_model(tmp_path / "m2", asm, other)
    assert not list(tmp_path.iterdir())


def test_cli_single_phase(tmp_path, capsys):
    out = tmp_path / "calib"
    rc = main(["build", "--single-phase", "ac5_neat", "--count", "300", "-o", str(out),
               "--no-figure", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["radius_m"] == pytest.approx(0.25 * MM)
    assert summary["counts"]["atoms_matrix"] == summary["counts"]["atoms_total"] - \
        summary["counts"]["atoms_plate_bottom"] - summary["counts"]["atoms_plate_top"]
    assert abs(summary["counts"]["atoms_matrix"] - 300) < 15
    assert summary["aggregate_fraction"] == 0.0
    assert (out / "model.data").exists() and not (out / "model.png").exists()


def test_cli_errors(tmp_path, capsys):
    assert main(["build", "--single-phase", "ac5_cnf1_5", "-o", str(tmp_path / "x")]) == 1
    assert "not in mixture" in capsys.readouterr().err
    assert main(["build", "--synthetic", "-o", str(tmp_path / "bad dir")]) == 1
    assert "model folder" in capsys.readouterr().err
    assert main(["build", "--single-phase", "limestone", "--window", "0", "0", "1", "1",
                 "-o", str(tmp_path / "y")]) == 1
    assert not list(tmp_path.iterdir())


def test_cli_synthetic_and_image(tmp_path, capsys):
    synth = pytest.importorskip("hmadem.image.synth")
    pytest.importorskip("hmadem.image.io")
    rc = main(["build", "--synthetic", "--fraction", "0.4", "--seed", "3", "--width-mm", "8",
               "--height-mm", "16", "--radius-mm", "0.25", "-o", str(tmp_path / "syn"), "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    side = json.loads((tmp_path / "syn" / "model.json").read_text())
    assert s["aggregate_fraction"] == pytest.approx(side["provenance"]["input"]["true_aggregate_fraction"],
                                                    abs=0.05)
    from hmadem.image.io import write_png

    sec = synth.synthesize(synth.SynthParams(width_mm=10, height_mm=18, target_fraction=0.4, seed=4))
    write_png(tmp_path / "sec.png", sec.image)
    rc = main(["build", "--image", str(tmp_path / "sec.png"), "--mm-per-px", "0.1", "--window", "1",
               "1", "8", "16", "--specimen-mask", "none", "--radius-mm", "0.25",
               "-o", str(tmp_path / "img"), "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    side = json.loads((tmp_path / "img" / "model.json").read_text())
    assert side["provenance"]["input"]["sha256"] and side["provenance"]["window_mm"] == [1, 1, 8, 16]
    assert side["geometry"]["width_m"] == pytest.approx(8 * MM)
    assert 0.25 < s["aggregate_fraction"] < 0.55
