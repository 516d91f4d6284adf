"""The model folder: writing, reading back (typed access, LAMMPS, the readers), checks,
and the one build function."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hmadem.assembly.build import assemble, density_from_micro
from hmadem.assembly.figures import plot_assembly
from hmadem.assembly.build import AssembleOptions
from hmadem.cli import main
from hmadem.errors import InputError, UnsafeStringError
from hmadem.lmp.build import BuildOptions, Section, SinglePhase, build_model
from hmadem.lmp.coeffs import CoeffOptions
from hmadem.lmp.folder import ModelFolder, write_model
from hmadem.materials import load_library
from hmadem.micro import MicroOptions, mixture_micro, scaled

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


# ----------------------------------------------------------------------------- reading
@pytest.fixture(scope="module")
def folder(model, tmp_path_factory):
    mix, micro, asm = model
    path = tmp_path_factory.mktemp("folder") / "m"
    prov = {"calibration": {"aggregate": [0.7, 1.0, 1.0], "matrix": [0.8, 0.9, 0.5]}}
    return ModelFolder.write(path, asm, micro, prov, mixture=mix, figure=False,
                             coeff_options=CoeffOptions(damping_ratio=0.2, plate_friction=0.3))


def test_folder_reads_back_what_was_written(model, folder):
    _, micro, asm = model
    assert folder.radius_m == 0.5 * MM and folder.thickness_m == 1.0
    assert dict(folder.counts) == asm.counts()
    assert folder.bond_model == "bpm" and folder.aggregate == "bonded" and folder.shape == "rect"
    assert folder.mixture_name == "ac5_neat"
    assert folder.aggregate_fraction == pytest.approx(6 / 61)
    assert folder.calibration == {"aggregate": (0.7, 1.0, 1.0), "matrix": (0.8, 0.9, 0.5)}
    assert folder.micro_options == micro.options
    assert folder.coeff_options == CoeffOptions(damping_ratio=0.2, plate_friction=0.3)
    assert folder.density_by_type == {int(k): float(v) for k, v in asm.density.items()}
    assert folder.geometry["width_m"] == pytest.approx(asm.meta["width_m"])
    with pytest.raises(TypeError):
        folder.meta["radius_m"] = 1.0  # read-only
    # the readers: the data file's disks and the coefficient file's springs
    arrays = folder.arrays()
    np.testing.assert_array_equal(arrays.positions, asm.positions)
    np.testing.assert_array_equal(arrays.types, asm.types)
    rho = np.array([asm.density[t] for t in asm.types])
    np.testing.assert_allclose(arrays.masses, rho * math.pi * asm.radii ** 2, rtol=1e-14)
    springs = folder.springs()
    line = next(b for b in folder.meta["coefficients"]["bond"] if b["type"] == 2)
    assert springs.bond[2]["kr"] == line["kr"]
    checked = folder.checked_coefficients()
    assert checked.bond_model == "bpm" and checked.bond[2]["kr"] == line["kr"]
    assert folder.verify() is folder


@pytest.mark.lammps
def test_lammps_reads_the_folder(model, folder):
    from hmadem.lmp.engine import Engine

    _, _, asm = model
    # the deck from what the folder says it expects before its files are read
    ex = folder.meta["lammps"]["expects"]
    deck = [f"{k} {ex[k]}" for k in ("units", "dimension", "atom_style", "newton", "comm_modify",
                                     "special_bonds")]
    deck[2:2] = ["boundary f f p"]
    deck += [f"read_data {folder.data_path}", f"pair_style {ex['pair_style']}",
             f"bond_style {ex['bond_style']}", f"include {folder.coeff_path}"]
    with Engine() as e:
        e.commands("\n".join(deck))
        lmp = e.lmp
        assert lmp.get_natoms() == folder.counts["atoms_total"] == asm.n_atoms
        assert lmp.extract_global("nbonds") == folder.counts["bonds_total"]
        ids = lmp.numpy.extract_atom("id").copy()
        x = lmp.numpy.extract_atom("x")[np.argsort(ids)][:, :2]
    np.testing.assert_array_equal(x, folder.arrays().positions)


def test_verify_and_open_refuse_bad_folders(folder, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(folder.path, copy)
    with open(copy / "coeffs.in", "a") as fh:
        fh.write("# edited\n")
    with pytest.raises(InputError, match="coeffs.in changed"):
        ModelFolder(copy).verify()
    side = json.loads((copy / "model.json").read_text())
    side["thickness_m"] = "abc"
    (copy / "model.json").write_text(json.dumps(side))
    with pytest.raises(InputError, match="thickness_m must be a positive number"):
        ModelFolder(copy)
    side["thickness_m"], side["bond_model"] = 1.0, "spring"
    (copy / "model.json").write_text(json.dumps(side))
    with pytest.raises(InputError, match="bond_model must be one of"):
        ModelFolder(copy).bond_model
    (copy / "model.json").write_text("[1, 2]")
    with pytest.raises(InputError, match="JSON object"):
        ModelFolder(copy)
    (copy / "model.json").unlink()
    bare = ModelFolder(copy)  # no sidecar: R from the data file, t from its header
    assert bare.radius_m == folder.radius_m and bare.thickness_m == 1.0 and not bare.has_sidecar
    assert bare.calibration is None and bare.bond_model == "bpm"
    (copy / "coeffs.in").unlink()
    with pytest.raises(InputError, match="coefficient file .* is missing"):
        ModelFolder(copy)
    assert ModelFolder(copy, need_coeffs=False).data_path.is_file()


# ----------------------------------------------------------------------------- build_model
@pytest.fixture(scope="module")
def mix():
    return load_library().mixture("ac5_neat")


def test_build_model_section_with_calibration(mix, tmp_path):
    labels = np.loadtxt(BLOCK_6X10, dtype=np.uint8)
    scales = {"aggregate": (0.5, 2.0), "matrix": (0.8, 1.0, 0.5)}
    opts = BuildOptions.of(radius_m=0.5 * MM, figure=False, bond_model="pfc")
    f = build_model(tmp_path / "m", Section(labels, 1 * MM, provenance={"input": {"kind": "t"}}),
                    mix, opts, calibration=scales, provenance={"tag": 1})
    assert f.calibration == {"aggregate": (0.5, 2.0), "matrix": (0.8, 1.0, 0.5)}
    assert f.provenance["input"] == {"kind": "t"} and f.provenance["tag"] == 1
    assert f.provenance["mixture"] == "ac5_neat" and f.bond_model == "pfc"
    # the same as the chain written out by hand
    micro = scaled(mixture_micro(mix, MicroOptions(radius=0.5 * MM)), aggregate=(0.5, 2.0),
                   matrix=(0.8, 1.0, 0.5))
    asm = assemble(labels, 1 * MM, radius=0.5 * MM, density=density_from_micro(micro))
    side = write_model(tmp_path / "hand", asm, micro, mixture=mix, figure=False,
                       coeff_options=CoeffOptions(bond_model="pfc"))
    assert (f.path / "model.data").read_bytes() == (tmp_path / "hand" / "model.data").read_bytes()
    assert (f.path / "coeffs.in").read_bytes() == (tmp_path / "hand" / "coeffs.in").read_bytes()
    assert f.meta["micro"] == side["micro"]


def test_build_model_single_phase_and_bundled_calibration(mix, tmp_path):
    from hmadem.calibration import calibrated_scales, load_calibrations

    opts = BuildOptions(assembly=AssembleOptions(radius=0.5 * MM, shape="disk"), figure=False)
    f = build_model(tmp_path / "d", SinglePhase("matrix", diameter_m=20 * MM), mix, opts,
                    calibration="bundled")
    assert f.shape == "disk" and f.geometry["diameter_m"] == pytest.approx(20 * MM)
    assert f.counts["atoms_aggregate"] == 0 and f.counts["atoms_plate_top"] > 0
    want = calibrated_scales(load_calibrations("bundled"), mix)
    assert f.calibration == {k: tuple(v) for k, v in want.items()}
    g = build_model(tmp_path / "r", SinglePhase("aggregate", width_m=5 * MM, height_m=10 * MM),
                    mix, BuildOptions.of(radius_m=0.5 * MM, plates=False, figure=False))
    assert g.counts["atoms_plate_top"] == 0 and g.counts["atoms_aggregate"] == g.counts["atoms_total"]


def test_build_model_bad_inputs_write_nothing(mix, tmp_path):
    labels = np.loadtxt(BLOCK_6X10, dtype=np.uint8)
    sec = Section(labels, 1 * MM)
    with pytest.raises(InputError, match="unknown option"):
        BuildOptions.of(radius_m=0.5 * MM, colour="red")
    with pytest.raises(InputError, match="friction_method"):
        BuildOptions(friction_method="guess")
    with pytest.raises(InputError, match="phase must be"):
        SinglePhase("binder")
    with pytest.raises(InputError, match="scales must be"):
        build_model(tmp_path / "a", sec, mix, BuildOptions.of(radius_m=0.5 * MM),
                    calibration={"aggregate": (1.0,), "matrix": (1.0, 1.0)})
    with pytest.raises(InputError, match="source must be"):
        build_model(tmp_path / "b", labels, mix, BuildOptions.of(radius_m=0.5 * MM))
    with pytest.raises(InputError, match="mixture must be"):
        build_model(tmp_path / "c", sec, "ac5_neat")
    assert not list(tmp_path.iterdir())
