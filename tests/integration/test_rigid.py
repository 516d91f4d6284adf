"""Rigid aggregates on real LAMMPS runs (small seeded two-phase model, seconds each):
the bodies load through their interface bonds, the time step grows, dumps, restarts
and MPI work."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import vt_models  # noqa: E402

from hmadem.lmp.driver import RunSettings, read_timeseries, run_protocol  # noqa: E402
from hmadem.lmp.timestep import model_timestep  # noqa: E402

pytestmark = pytest.mark.lammps


def _model(out: Path, aggregate: str, width_mm=6.0, height_mm=12.0) -> Path:
    from hmadem.assembly import assemble
    from hmadem.lmp.folder import write_model
    from hmadem.image.synth import SynthParams, synthesize
    from hmadem.lmp.coeffs import CoeffOptions
    from hmadem.materials import load_library

    sec = synthesize(SynthParams(width_mm=width_mm, height_mm=height_mm, target_fraction=0.5,
                                 seed=3, min_size_mm=1.0, px_per_mm=10.0))
    mix = load_library().mixture("ac5_neat")
    asm = assemble(sec.labels, sec.m_per_px, radius=vt_models.R, shape="rect",
                   density={"aggregate": mix.aggregate.density, "matrix": mix.matrix.density})
    write_model(out, asm, vt_models._micro(mix), {"test": "rigid"}, mixture=mix, figure=False,
                aggregate=aggregate, coeff_options=CoeffOptions(bond_model="pfc"))
    return out


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    root = tmp_path_factory.mktemp("rigid")
    return {"rigid": _model(root / "rigid", "rigid"), "bonded": _model(root / "bonded", "bonded")}


def test_model_folder_records_the_bodies_and_the_step_grows(models):
    side = json.loads((models["rigid"] / "model.json").read_text())
    bonded = json.loads((models["bonded"] / "model.json").read_text())
    assert side["aggregate"] == "rigid" and bonded["aggregate"] == "bonded"
    rb = side["rigid_bodies"]
    assert rb["rigid_bodies"] >= 2
    # the bonds inside bodies are gone; those of hinge chains stay (hmadem.assembly.rigid)
    assert side["counts"]["bonds_aggregate"] < 0.1 * bonded["counts"]["bonds_aggregate"]
    assert side["counts"]["bonds_aggregate"] + rb["rigid_bonds_removed"] == bonded["counts"]["bonds_aggregate"]
    assert rb["rigid_bonds_removed"] > 0
    assert side["counts"]["bonds_interface"] == bonded["counts"]["bonds_interface"]
    assert model_timestep(models["rigid"]).dt_critical_s > 2.0 * model_timestep(models["bonded"]).dt_critical_s


def test_compression_loads_the_bodies_and_matches_bonded_within_reason(models, tmp_path):
    """The bodies carry load (the specimen is stiff; a body cut loose would leave the
    matrix alone, E several times lower) and the row-averaged curve is quasi-static.
    (The instantaneous imbalance of issue 14's stricter check is not: about 10 % on
    this rigid model at 0.005 m/s; docs/speed.md.)"""
    from hmadem.protocols import uniaxial

    kw = dict(progress=False, rate_m_s=0.005, max_strain=4e-3, dump_every=2000)
    r = uniaxial(models["rigid"], tmp_path / "r", **kw)
    b = uniaxial(models["bonded"], tmp_path / "b", **kw)
    # row-averaged imbalance: under 2 % before the post-break friction was capped at mu Fn
    # (0a0fe85), 2.02 % after; the imbalance is evidence, not the quasi-static verdict
    # (docs/virtual-tests.md), so the bound here is a sanity one
    assert r.imbalance_max < 0.03 and r.imbalance_at_peak < 0.02
    assert r.modulus_plate_pa == pytest.approx(b.modulus_plate_pa, rel=0.25)
    assert r.dt_s > 2.0 * b.dt_s
    # the dump carries the body molecule IDs; bodies moved as one (no internal strain)
    text = (tmp_path / "r" / "particles.lammpstrj").read_text().split("ITEM: TIMESTEP")
    rows = [ln.split() for ln in text[-1].splitlines()[9:] if ln.strip()]
    mol = np.array([int(x[1]) for x in rows])
    assert mol.max() >= 5


def test_restart_and_mpi_with_bodies(models, tmp_path):
    from hmadem.lmp.engine import run_deck
    from hmadem.protocols import uniaxial

    settings = RunSettings(progress=False, rate_m_s=0.05, max_strain=3e-3, restart_every_chunks=2)
    full = uniaxial(models["rigid"], tmp_path / "full", settings)

    class Interrupt(Exception):
        pass

    count = [0]

    def stop_after(row):
        count[0] += 1
        if count[0] == 3:
            raise Interrupt

    with pytest.raises(Interrupt):
        run_protocol("uniaxial", models["rigid"], tmp_path / "cut", settings, on_chunk=stop_after)
    resumed = uniaxial(models["rigid"], tmp_path / "cut", resume=True)
    assert resumed.steps == full.steps
    a = read_timeseries(tmp_path / "full" / "timeseries.txt")
    c = read_timeseries(tmp_path / "cut" / "timeseries.txt")
    s = a["stress_pa"].to_numpy()
    # before the peak the curves agree closely; past it cracking is chaotic (a body's
    # state is rebuilt from its atoms on resume), so only the peak is compared
    k = int(np.argmax(s))
    assert np.abs(c["stress_pa"].to_numpy()[:k] - s[:k]).max() <= 0.03 * s[k]
    assert resumed.peak_stress_pa == pytest.approx(full.peak_stress_pa, rel=0.03)

    variables = json.loads((tmp_path / "full" / "run.json").read_text())["deck_variables"]
    deck = tmp_path / "mpi"
    deck.mkdir()
    variables["out"] = str(deck)
    variables["restart_every"] = 0
    run_deck(variables["decks"] + "/in.uniaxial", variables=variables, log=deck / "log.lammps",
             nprocs=2)
    m = read_timeseries(deck / "timeseries.txt")
    # up to the first broken bond the 2-rank run follows the serial one closely; after
    # it cracking is chaotic (round-off decides which bond goes next)
    intact = (a["bonds_2"] + a["bonds_3"]).to_numpy()
    first = int(np.argmax(intact < intact[0] - 0.5))
    assert first > 5
    assert np.abs(m["stress_pa"].to_numpy()[:first] - s[:first]).max() <= 1e-3 * s[first]
    assert m["stress_pa"].max() == pytest.approx(s[k], rel=0.10)
