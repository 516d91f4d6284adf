"""bond_style hmadem/pfc on resume and when bonds go missing (issue 25, item 7).

- The breaks file: at the setup of the first run after the style opened it, the records
  of steps after the current one (and a torn last line) are dropped, so a run resumed from
  a restart at step S does not repeat the breaks the interrupted run wrote after S
  (test_pfc_bond's restart test checks a real resume; here the rule itself).
- `thermo_modify lost/bond ignore` (the decks say it for broken pairs flying apart)
  must not hide an INTACT bond whose partner left the ghost cutoff: that is an error at
  the re-neighbouring that finds it; a broken pair flying apart is not.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hmadem.lmp import plugin as pfc

sys.path.insert(0, str(Path(__file__).parent))    # the deck helpers of test_pfc_bond
from test_pfc_bond import BIN, CONTACT, R, write_data  # noqa: E402

pytestmark = pytest.mark.lammps

HDR = "# hmadem/pfc breaks: step type id1 id2 mode x_m y_m Fn_N Fs_N M_Nm\n"


@pytest.fixture(scope="module")
def so() -> Path:
    return pfc.ensure_plugin()


def _deck(so: Path, data: Path, breaks: Path, coeff: dict, *, procs: str = "1 1 1",
          extra=(), run: int = 0) -> str:
    return "\n".join([
        f"plugin load {so}", "units si", "dimension 2", "boundary f f p", "atom_style bpm/sphere",
        "newton on off", f"processors {procs}", "special_bonds lj 0 1 1 coul 1 1 1",
        f"read_data {data}", f"bond_style hmadem/pfc thickness 1.0 breaks {breaks}",
        pfc.bond_coeff_line(1, coeff), pfc.bond_coeff_line(2, coeff), "comm_modify vel yes",
        "pair_style zero 0.0012", "pair_coeff * *", "neighbor 1e-4 bin",
        "neigh_modify every 1 delay 0 check yes", "fix nve all nve/bpm/sphere disc",
        "fix plane all enforce2d", "timestep 1e-7", "thermo_style custom step atoms",
        "thermo_modify lost warn lost/bond ignore", *extra, f"run {run}"]) + "\n"


def _two_disks(tmp_path: Path) -> Path:
    data = tmp_path / "two.data"
    write_data(data, [(-R, 0.0), (R, 0.0)], [R, R], [(1, 1, 2)], (-0.004, 0.004, -0.002, 0.002))
    return data


def _lmp(deck: Path, np_: int) -> subprocess.CompletedProcess:
    cmd = ([str(BIN / "mpirun"), "-np", str(np_)] if np_ > 1 else []) + [
        str(BIN / "lmp"), "-in", str(deck), "-log", "none", "-nocite"]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=deck.parent, timeout=120)


def test_breaks_file_is_cut_back_to_the_step_the_run_starts_from(tmp_path, so):
    data = _two_disks(tmp_path)
    breaks = tmp_path / "breaks.txt"
    rec = "{} 1 1 2 tension 0 0 1 0 0\n"
    breaks.write_text(HDR + rec.format(5) + rec.format(10) + "\n" + rec.format(11) + rec.format(20)
                      + "20 1 3 4 sh")    # the last line torn (a run killed mid-write)
    deck = tmp_path / "in.cut"
    deck.write_text(_deck(so, data, breaks, dict(CONTACT, sn=0.0, ss=0.0), extra=["reset_timestep 10"]))
    res = _lmp(deck, 1)
    assert res.returncode == 0, res.stdout[-2000:]
    assert breaks.read_text() == HDR + rec.format(5) + rec.format(10) + "\n"
    assert "3 break record(s) after step 10 dropped" in res.stdout
    # a second run in the same LAMMPS session leaves the file alone (only the first cuts)
    deck.write_text(_deck(so, data, breaks, dict(CONTACT, sn=0.0, ss=0.0),
                          extra=["reset_timestep 10", "run 0", "reset_timestep 0"]))
    breaks.write_text(HDR + rec.format(5))
    res = _lmp(deck, 1)
    assert res.returncode == 0, res.stdout[-2000:]
    assert breaks.read_text() == HDR + rec.format(5)


def _fly_apart(coeff: dict) -> list[str]:
    # the two disks sit on either side of the 2-rank split (x = 0) and fly apart at
    # 20 m/s each: 4 mm apart after 1000 steps, beyond the ghost cutoff (1.3 mm)
    return ["velocity all set 0 0 0", "variable vx atom 20.0*x/abs(x)", "velocity all set v_vx NULL NULL"]


def test_an_intact_bond_lost_beyond_the_ghost_cutoff_is_an_error(tmp_path, so):
    data = _two_disks(tmp_path)
    deck = tmp_path / "in.lost"
    # no springs and no strength: the bond stays intact however far apart its disks are
    coeff = dict(CONTACT, kn=0.0, ks=0.0, sn=0.0, ss=0.0)
    deck.write_text(_deck(so, data, tmp_path / "breaks.txt", coeff, procs="2 1 1",
                          extra=_fly_apart(coeff), run=1000))
    res = _lmp(deck, 2)
    out = res.stdout + res.stderr
    assert res.returncode != 0, out[-2000:]
    assert "1 intact bond(s) lost at step" in out and "the bond of atoms 1 and 2" in out, out[-2000:]


def test_a_broken_pair_flying_apart_is_not_an_error(tmp_path, so):
    data = _two_disks(tmp_path)
    deck = tmp_path / "in.broken"
    coeff = dict(CONTACT, kn=1.0, ks=0.0, sn=1e-9, ss=0.0)    # breaks in tension at once
    deck.write_text(_deck(so, data, tmp_path / "breaks.txt", coeff, procs="2 1 1",
                          extra=_fly_apart(coeff), run=1000))
    res = _lmp(deck, 2)
    assert res.returncode == 0, (res.stdout + res.stderr)[-2000:]
    brk = pfc.read_breaks(tmp_path / "breaks.txt")
    assert list(brk["mode"]) == ["tension"]
