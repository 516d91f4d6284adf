"""Pool shapes with the real runner: 2 workers x 1 rank and 1 worker x 2 MPI ranks
(``mpirun -np 2 python -m hmadem.sweep.worker``) give the same table."""

import pandas as pd
import pytest

from hmadem.sweep.execute import run_sweep
from hmadem.sweep.spec import parse_spec
from hmadem.sweep.store import collect

pytestmark = pytest.mark.lammps


def test_one_worker_two_ranks_matches_two_workers_one_rank(tmp_path):
    sweep = parse_spec({
        "name": "mpi",
        "base": {"protocol": "modulus", "mixture": "ac5_cnf1_5", "radius_mm": 0.25,
                 "section": {"source": "synthetic", "fraction": 0.4, "seed": 1,
                             "width_mm": 5, "height_mm": 10}},
        "axes": {"section.seed": [4, 5]},
    })
    a = run_sweep(sweep, tmp_path / "w2r1", workers=2, ranks_per_run=1, progress=False)
    b = run_sweep(sweep, tmp_path / "w1r2", workers=1, ranks_per_run=2, progress=False)
    assert a.status.complete and b.status.complete, (a.failed, b.failed)
    ta = collect(tmp_path / "w2r1").set_index("id").sort_index()
    tb = collect(tmp_path / "w1r2").set_index("id").sort_index()
    assert list(ta["nprocs"]) == [1, 1] and list(tb["nprocs"]) == [2, 2]
    pd.testing.assert_series_equal(ta["modulus_pa"], tb["modulus_pa"], rtol=1e-6)
    pd.testing.assert_series_equal(ta["peak_stress_pa"], tb["peak_stress_pa"], rtol=1e-6)
    # no handshake files left behind
    assert not list((tmp_path / "w1r2").glob("points/*/.mpi-*"))
