"""Issue 25, the remaining probe findings: a hand-edited model folder, a sweep killed
after its last checkpoint, a coefficient file with a ``shell`` line on the plain-deck
route, a damaged point in ``sweep status``'s totals, and TIFF orientation.

Every refusal is one line (``hmadem CMD: error: ...``, exit 1) naming the file and what
to do; nothing is executed, nothing half-written. Real code on tiny inputs (the 48-disk
model of conftest.py, a 2-chunk sweep point, 40 x 20 px images)."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from hmadem.cli import main
from hmadem.errors import InputError

from datafiles import DRY_PROBE_SPEC
from probes import fast, one_line_error

pytestmark = pytest.mark.robustness


# ================================================================ 1. a hand-edited model
def _edit_json(model: Path, fn) -> None:
    js = model / "model.json"
    d = json.loads(js.read_text())
    fn(d)
    js.write_text(json.dumps(d, indent=2))


def _edit_data(model: Path, column: int, factor: float) -> None:
    """Multiply one column of every Atoms line of model.data (4 diameter, 5 density)."""
    f = model / "model.data"
    lines = f.read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("Atoms"))
    for i in range(start + 1, len(lines)):
        w = lines[i].split()
        if not w:
            if i > start + 1:
                break
            continue
        w[column - 1] = repr(float(w[column - 1]) * factor)
        lines[i] = " ".join(w)
    f.write_text("\n".join(lines) + "\n")


def _other_radius_coeffs(tmp_path: Path) -> Path:
    """coeffs.in of the same lattice built with R = 0.5 mm."""
    import sys

    sys.path.insert(0, str(Path(__file__).parents[1] / "integration"))
    import vt_models

    r0 = vt_models.R
    try:
        vt_models.R = 0.5e-3
        other = vt_models.lattice_model(tmp_path / "other_r", 0.006, 0.006)
    finally:
        vt_models.R = r0
    return other / "coeffs.in"


EDITS = {
    "thickness 2 m": ("model.json", lambda m, t: _edit_json(m, lambda d: d.update(thickness_m=2.0))),
    "densities x 10": ("model.data", lambda m, t: _edit_data(m, 5, 10.0)),
    "diameters x 0.9": ("model.data", lambda m, t: _edit_data(m, 4, 0.9)),
    "coeffs.in of another radius": (
        "coeffs.in", lambda m, t: shutil.copy(_other_radius_coeffs(t), m / "coeffs.in")),
    "model.json densities x 10": ("model.json", lambda m, t: _edit_json(
        m, lambda d: d.update(density_kg_m3={k: 10 * v for k, v in d["density_kg_m3"].items()}))),
}


@pytest.mark.parametrize("edit", list(EDITS))
def test_a_hand_edited_model_is_refused_by_run(model_copy, tmp_path, capsys, edit):
    name, apply = EDITS[edit]
    apply(model_copy, tmp_path)
    out = tmp_path / "run"
    assert main(["run", "uniaxial", str(model_copy), "-o", str(out), "--no-progress"]) == 1
    line = one_line_error(capsys, "run")
    assert f"{name} changed since the model was built" in line, line
    assert "build the model again" in line
    if name == "coeffs.in":  # the supported route for other coefficients is named
        assert "--coeffs FILE" in line
    assert not out.exists()  # nothing started, nothing written


def test_the_untouched_model_verifies_and_records_its_own_digest(tiny_model):
    from hmadem.lmp.folder import ModelFolder, sidecar_digest

    m = ModelFolder(tiny_model)
    assert set(m.recorded_hashes) == {"model.data", "coeffs.in", "model.json"}
    assert m.recorded_hashes["model.json"] == sidecar_digest(m.meta)
    assert m.verify().verified is True


def test_a_coefficient_file_of_another_radius_is_refused_as_override(tiny_model, tmp_path,
                                                                    capsys):
    """--coeffs FILE is the supported route for other coefficients, and it is checked
    as strictly: its header's R must be the model's."""
    other = _other_radius_coeffs(tmp_path)
    out = tmp_path / "run"
    assert main(["run", "uniaxial", str(tiny_model), "-o", str(out), "--no-progress",
                 "--coeffs", str(other)]) == 1
    line = one_line_error(capsys, "run")
    assert "was written for R = 0.0005 m" in line and "R = 0.00025 m" in line
    assert not out.exists()


def test_a_thickness_edit_is_caught_without_the_sidecar_digest(model_copy, tmp_path):
    """A model built before model.json recorded its own digest: the thickness edit is
    caught by coeffs.in's header (hashed, t = 1 m) against model.json's t."""
    from hmadem.lmp.driver import run_protocol

    _edit_json(model_copy, lambda d: (d["sha256"].pop("model.json"), d.update(thickness_m=2.0)))
    with pytest.raises(InputError, match=r"written for t = 1 m, the model .* has t = 2 m"):
        run_protocol("uniaxial", model_copy, tmp_path / "run", fast())
    assert not (tmp_path / "run").exists()


@pytest.mark.lammps
def test_other_coefficients_run_through_the_override(tiny_model, tmp_path):
    """The supported route: the model folder untouched, another coefficient file of the
    same R and t (here the model's own with a comment) given to the run."""
    from hmadem.lmp.driver import run_protocol

    own = tmp_path / "own.in"
    own.write_text("# my own coefficients\n" + (tiny_model / "coeffs.in").read_text())
    rec = run_protocol("uniaxial", tiny_model, tmp_path / "run", fast(max_chunks=2), coeffs=own)
    assert rec.info["steps"] > 0
    rj = json.loads((tmp_path / "run" / "run.json").read_text())
    assert rj["coeffs_override"] == str(own.resolve())


@pytest.mark.lammps
def test_a_model_without_hashes_runs_with_one_warning(model_copy, tmp_path, capsys):
    from hmadem.lmp.driver import run_protocol

    _edit_json(model_copy, lambda d: d.pop("sha256"))
    run_protocol("uniaxial", model_copy, tmp_path / "run", fast(max_chunks=1))
    err = [ln for ln in capsys.readouterr().err.splitlines() if "records no file hashes" in ln]
    assert len(err) == 1 and "not verified" in err[0]


# ================================================================ 2. killed after the last checkpoint
def _spec(tmp_path: Path) -> Path:
    """The one-point probe sweep (a 3 mm synthetic section, modulus) cut to 2 chunks,
    a restart after each: its last checkpoint is its last step."""
    text = DRY_PROBE_SPEC.read_text().replace(
        "[base.section]", "[base.run]\nmax_chunks = 2\nrestart_every_chunks = 1\n[base.section]")
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    return spec


def _killed_after_last_checkpoint(run_dir: Path) -> None:
    """What kill -9 leaves when it lands after the last restart was published and
    before the run concluded: run.json still 'running', no timeseries.csv or
    results.json."""
    rj = json.loads((run_dir / "run.json").read_text())
    rj["status"] = "running"
    rj.pop("info", None)
    (run_dir / "run.json").write_text(json.dumps(rj))
    for name in ("timeseries.csv", "results.json"):
        (run_dir / name).unlink(missing_ok=True)


@pytest.mark.lammps
def test_a_run_resumed_at_its_last_checkpoint_concludes(full_run, tiny_model, tmp_path):
    """The driver: a resume from the restart at the last chunk has no chunk to run; it
    concludes (it failed with LAMMPS's 'Variable bonds_1 ... before initialization')
    with the uninterrupted run's result."""
    from hmadem.lmp.driver import run_protocol
    from hmadem.lmp.runfolder import latest_restart

    run = tmp_path / "run"
    shutil.copytree(full_run, run)
    done = json.loads((run / "run.json").read_text())["info"]
    assert latest_restart(run)[1] == done["steps"]  # the last checkpoint is the last step
    series = (run / "timeseries.txt").read_text()
    _killed_after_last_checkpoint(run)
    rec = run_protocol("uniaxial", tiny_model, run, fast(), resume=True)
    assert rec.info["resumed_from_step"] == done["steps"] == rec.info["steps"]
    assert rec.info["broken_bonds_end"] == done["broken_bonds_end"]
    assert rec.info["stopped_by"] == done["stopped_by"]
    assert json.loads((run / "run.json").read_text())["status"] == "done"
    data = lambda t: [ln for ln in t.splitlines() if ln.strip() and not ln.startswith("#")]  # noqa: E731
    assert data((run / "timeseries.txt").read_text()) == data(series)  # no row added


@pytest.mark.lammps
def test_a_sweep_point_killed_after_its_last_checkpoint_reruns(tmp_path):
    from hmadem.sweep import point
    from hmadem.sweep.spec import load_spec

    config = load_spec(_spec(tmp_path)).points[0]
    work = tmp_path / "work"
    first = point.run_point(config, work)
    out = work / "outputs"
    peak = json.loads((out / "results.json").read_text())["peak_stress_pa"]
    _killed_after_last_checkpoint(out)
    for _ in range(2):  # every rerun, not only the first
        plan = point.prepare_point(config, work)
        assert plan["resume"] is True
        record = point.execute_plan(config, plan)
        assert "resume_failed" not in plan, plan.get("resume_failed")
        summary = point.finish_point(config, plan, record)
        assert summary["resumed"] is True and summary["v_i"] == first["v_i"]
        assert json.loads((out / "results.json").read_text())["peak_stress_pa"] == \
            pytest.approx(peak, rel=1e-12)
        _killed_after_last_checkpoint(out)


def test_a_resume_failing_in_lammps_starts_over(tmp_path, monkeypatch):
    """Whatever a resumed run raises (LAMMPS raises bare Exceptions), the sweep runs
    the point again from the start and records why."""
    from hmadem.sweep import point
    from hmadem.sweep.spec import load_spec

    config = load_spec(_spec(tmp_path)).points[0]
    calls = []

    from hmadem.lmp.driver import RunSettings

    class FakeProtocol:
        options = RunSettings

        @staticmethod
        def run(model_dir, run_dir, settings, *, resume, overwrite):
            calls.append(resume)
            if resume:
                raise Exception("ERROR: Variable bonds_1: Variable formula compute cannot be "
                                "invoked before initialization by a run")
            return "fresh"

    monkeypatch.setattr(point.registry, "get", lambda name: FakeProtocol)
    (tmp_path / "run").mkdir()
    plan = {"run_dir": str(tmp_path / "run"), "model_dir": "m", "resume": True, "section": {}}
    assert point.execute_plan(config, plan) == "fresh"
    assert calls == [True, False]
    assert "before initialization" in plan["resume_failed"]


# ================================================================ 3. a shell line in coeffs.in
def _shell_coeffs(tiny_model: Path, tmp_path: Path) -> tuple[Path, Path]:
    marker = tmp_path / "pwned"
    evil = tmp_path / "evil.in"
    evil.write_text((tiny_model / "coeffs.in").read_text() + f"shell touch {marker}\n")
    return evil, marker


@pytest.mark.lammps
def test_a_shell_line_in_a_given_coeffs_is_refused_by_run(tiny_model, tmp_path, capsys):
    evil, marker = _shell_coeffs(tiny_model, tmp_path)
    out = tmp_path / "run"
    assert main(["run", "uniaxial", str(tiny_model), "-o", str(out), "--no-progress",
                 "--coeffs", str(evil)]) == 1
    line = one_line_error(capsys, "run")
    assert "evil.in, line" in line and "'shell' is not a pair_coeff or bond_coeff line" in line
    assert not marker.exists() and not out.exists()


@pytest.mark.lammps
def test_a_shell_line_in_the_models_coeffs_is_refused_by_run(model_copy, tmp_path, capsys):
    marker = tmp_path / "pwned"
    with open(model_copy / "coeffs.in", "a") as fh:
        fh.write(f"shell touch {marker}\n")
    out = tmp_path / "run"
    assert main(["run", "uniaxial", str(model_copy), "-o", str(out), "--no-progress"]) == 1
    assert "coeffs.in changed since the model was built" in one_line_error(capsys, "run")
    assert not marker.exists() and not out.exists()


@pytest.mark.lammps
def test_a_newline_in_the_coefficient_files_name_stays_a_comment(tiny_model, tmp_path,
                                                                   monkeypatch):
    """The checked copy names its source in a comment: a newline in that name must not
    start a command of its own in coeffs.checked.in (it ran `shell` before)."""
    from hmadem.lmp.driver import run_protocol

    monkeypatch.chdir(tmp_path)  # LAMMPS's shell would run here
    marker = tmp_path / "pwned"
    name = tmp_path / "c\nshell touch pwned\n#.in"
    shutil.copy(tiny_model / "coeffs.in", name)
    run_protocol("uniaxial", tiny_model, tmp_path / "run", fast(max_chunks=1), coeffs=name)
    assert not marker.exists()
    checked = (tmp_path / "run" / "coeffs.checked.in").read_text().splitlines()
    assert all(ln.startswith(("#", "pair_coeff ", "bond_coeff ")) for ln in checked)


def test_hmadem_coeffs_checks_and_writes_the_checked_copy(tiny_model, tmp_path, capsys):
    from hmadem.lmp.coeffcheck import read_coefficient_file

    out = tmp_path / "checked.in"
    assert main(["coeffs", str(tiny_model / "coeffs.in"), "-o", str(out),
                 "--model", str(tiny_model)]) == 0
    said = capsys.readouterr().out
    assert "checked: 15 pair_coeff and 3 bond_coeff lines, bond model bpm" in said
    cs = read_coefficient_file(out)  # the copy is itself a valid coefficient file
    orig = read_coefficient_file(tiny_model / "coeffs.in")
    assert cs.commands() == orig.commands()
    assert (cs.radius_m, cs.thickness_m) == (orig.radius_m, orig.thickness_m) == (0.00025, 1.0)
    assert main(["coeffs", str(tiny_model / "coeffs.in"), "-o", str(out)]) == 1
    assert "exists" in one_line_error(capsys, "coeffs")


def test_hmadem_coeffs_refuses_a_shell_line_and_writes_nothing(tiny_model, tmp_path, capsys):
    evil, marker = _shell_coeffs(tiny_model, tmp_path)
    out = tmp_path / "checked.in"
    assert main(["coeffs", str(evil), "-o", str(out)]) == 1
    line = one_line_error(capsys, "coeffs")
    assert "evil.in, line" in line and "shell" in line
    assert not out.exists() and not marker.exists()


def test_hmadem_coeffs_with_model_refuses_another_radius(tiny_model, tmp_path, capsys):
    other = _other_radius_coeffs(tmp_path)
    assert main(["coeffs", str(other), "--model", str(tiny_model)]) == 1
    assert "was written for R = 0.0005 m" in one_line_error(capsys, "coeffs")


def test_the_plain_decks_say_their_coeffs_is_trusted_input():
    decks = Path(__file__).parents[2] / "lammps_inputs"
    for name in ("in.uniaxial", "in.modulus", "in.idt", "in.tension"):
        head = (decks / name).read_text().split("# ====", 2)[1]
        assert "TRUSTED INPUT" in head and "hmadem coeffs MODEL/coeffs.in -o" in head, name
        assert "-var coeffs OUTDIR/coeffs.checked.in" in head, name
    assert "TRUSTED INPUT" in (decks / "common.in").read_text()


# ================================================================ 4. sweep status
def test_sweep_status_counts_a_damaged_point_as_damaged(tmp_path, capsys):
    from hmadem.sweep.store import status

    sw = tmp_path / "sw"
    assert main(["sweep", "run", str(DRY_PROBE_SPEC), "-o", str(sw), "--dry-run",
                 "--no-progress"]) == 0
    (pdir,) = (sw / "points").iterdir()
    (pdir / "result" / "done.json").write_text('{"id": "x", "runner": "hmadem.sw')  # torn
    rep = status(sw)
    assert rep.counts["done"] == 0 and rep.counts["damaged"] == 1 and rep.total == 1
    assert not rep.complete
    assert rep.table.iloc[0]["state"] == "damaged"
    capsys.readouterr()
    assert main(["sweep", "status", str(sw)]) == 0
    text = capsys.readouterr().out
    assert "1 points: 0 done, 1 damaged," in text and "done.json is damaged" in text


# ================================================================ 5. TIFF orientation
def _shown(a: np.ndarray, o: int) -> np.ndarray:
    """What a viewer shows of stored pixels ``a`` with orientation tag ``o`` (TIFF 6.0)."""
    t = lambda x: np.swapaxes(x, 0, 1)  # noqa: E731
    return {1: a, 2: a[:, ::-1], 3: a[::-1, ::-1], 4: a[::-1], 5: t(a), 6: t(a[::-1]),
            7: t(a[::-1, ::-1]), 8: t(a[:, ::-1])}[o]


IMAGES = {
    "grey": lambda g: g.integers(0, 255, (20, 40), dtype=np.uint8),
    "rgb": lambda g: g.integers(0, 255, (20, 40, 3), dtype=np.uint8),
    "16 bit": lambda g: g.integers(0, 65535, (20, 40), dtype=np.uint16),
}


@pytest.mark.parametrize("kind", list(IMAGES))
@pytest.mark.parametrize("compression", [None, "tiff_lzw"])
def test_tiff_orientation_is_honoured(tmp_path, kind, compression):
    from PIL import Image

    from hmadem.image.io import read_section

    a = IMAGES[kind](np.random.default_rng(1))
    for o in range(1, 9):
        f = tmp_path / f"o{o}.tif"
        Image.fromarray(a).save(f, tiffinfo={274: o},
                                **({"compression": compression} if compression else {}))
        got = read_section(f)
        assert got.shape == _shown(a, o).shape and np.array_equal(got, _shown(a, o)), o


def test_orient_is_what_opencv_does_where_it_turns_tiffs(monkeypatch, tmp_path):
    """hmadem's own turn (used where OpenCV reads a TIFF as stored) gives the same
    pixels; and with an OpenCV that does not turn, read_section turns them itself."""
    import cv2
    from PIL import Image

    from hmadem.image import io

    a = np.random.default_rng(2).integers(0, 255, (20, 40), dtype=np.uint8)
    for o in range(1, 9):
        assert np.array_equal(io.orient(a, o), _shown(a, o)), o
    f = tmp_path / "o6.tif"
    Image.fromarray(a).save(f, tiffinfo={274: 6})
    assert io.tiff_orientation(f.read_bytes()) == 6
    if io.opencv_orients_tiff():  # fake an OpenCV that reads the stored pixels only
        real = cv2.imdecode
        monkeypatch.setattr(cv2, "imdecode", lambda buf, flags: _stored(real, buf, flags))
        monkeypatch.setattr(io, "opencv_orients_tiff", lambda: False)
    assert np.array_equal(io.read_section(f), _shown(a, 6))


def _stored(decode, buf, flags):
    """The stored pixels of a TIFF whatever the orientation tag (the tag set to 1)."""
    from hmadem.image.io import _tiff_tags

    data = bytes(buf)
    tags = _tiff_tags(data)
    if not tags or tags.get(274, 1) == 1:
        return decode(buf, flags)
    order = "little" if data[:2] == b"II" else "big"
    ifd = int.from_bytes(data[4:8], order)
    n = int.from_bytes(data[ifd:ifd + 2], order)
    out = bytearray(data)
    for i in range(n):
        e = ifd + 2 + 12 * i
        if int.from_bytes(data[e:e + 2], order) == 274:
            out[e + 8:e + 10] = (1).to_bytes(2, order)
    return decode(np.frombuffer(bytes(out), np.uint8), flags)
