"""bond_style hmadem/pfc (the plugin) against closed form, on real LAMMPS.

Kinematics and laws as docs/pfc-bond.md states them; every expected value below is
computed from those equations, independently of the C++ code.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hmadem.errors import EngineError
from hmadem.lmp import plugin as pfc
from hmadem.lmp.engine import Engine

pytestmark = pytest.mark.lammps

R = 0.5e-3           # m
RHO = 2000.0         # kg/m^3, given as the equivalent sphere density (mass irrelevant here)
KN, KS = 1.0e6, 4.0e5
SN, SS = 10.0, 5.0
MU = 0.5
LAM, KPN, KPS = 1.0, 1.0e12, 4.0e11
SPT, TPO = 2.0e6, 1.5e6
T = 1.0

CONTACT = dict(kn=KN, ks=KS, sn=SN, ss=SS, mu=MU, lam=0.0, kpn=0.0, kps=0.0, sigma_pt=0.0, tau_po=0.0)
PARALLEL = dict(kn=KN, ks=KS, sn=0.0, ss=0.0, mu=MU, lam=LAM, kpn=KPN, kps=KPS, sigma_pt=SPT, tau_po=TPO)

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def so() -> Path:
    return pfc.ensure_plugin()


# --------------------------------------------------------------------------- helpers

def write_data(path: Path, xy, radii, bonds, box, btypes=2) -> None:
    box = [float(b) for b in box]
    lines = ["hmadem pfc test", "", f"{len(xy)} atoms", "1 atom types", f"{len(bonds)} bonds",
             f"{btypes} bond types", "", f"{box[0]!r} {box[1]!r} xlo xhi", f"{box[2]!r} {box[3]!r} ylo yhi",
             "-0.001 0.001 zlo zhi", "", "Atoms # bpm/sphere", ""]
    for i, ((x, y), r) in enumerate(zip(xy, radii), start=1):
        lines.append(f"{i} 1 1 {float(2 * r)!r} {RHO} {float(x)!r} {float(y)!r} 0")
    lines += ["", "Bonds", ""]
    for k, (bt, i, j) in enumerate(bonds, start=1):
        lines.append(f"{k} {bt} {i} {j}")
    path.write_text("\n".join(lines) + "\n")


def hex_lattice(nx: int, ny: int, r: float = R):
    """nx x ny disks of radius r touching in a hex lattice; bonds between touching disks."""
    xy = []
    for j in range(ny):
        for i in range(nx):
            xy.append((2 * r * i + (r if j % 2 else 0.0), math.sqrt(3) * r * j))
    xy = np.array(xy)
    bonds = []
    for a in range(len(xy)):
        for b in range(a + 1, len(xy)):
            if abs(np.hypot(*(xy[b] - xy[a])) - 2 * r) < 1e-9 * r:
                bonds.append((a + 1, b + 1))
    return xy, bonds


def header(so: Path, data: Path, breaks: Path | None = None, periodic: bool = False) -> list[str]:
    return [f"plugin load {so}", "units si", "dimension 2",
            "boundary p p p" if periodic else "boundary f f p",
            # a periodic x or y boundary needs newton_bond on (the style refuses off)
            "atom_style bpm/sphere", "newton on" if periodic else "newton on off",
            "special_bonds lj 0 1 1 coul 1 1 1",
            f"read_data {data}", "comm_modify vel yes", "pair_style zero 0.0012", "pair_coeff * *",
            pfc.bond_style_command(T, breaks),
            "compute brk all hmadem/pfc/breaks"]


def two_disks(tmp_path: Path, so: Path, c1=CONTACT, c2=PARALLEL, rb: float = R, extra=(), btype: int = 1):
    data = tmp_path / "two.data"
    write_data(data, [(0.0, 0.0), (R + rb, 0.0)], [R, rb], [(btype, 1, 2)], (-0.01, 0.01, -0.01, 0.01))
    e = Engine()
    e.commands(header(so, data, tmp_path / "breaks.txt") +
               [pfc.bond_coeff_line(1, c1), pfc.bond_coeff_line(2, c2), *extra, "run 0 post no"])
    return e


def state(e: Engine):
    lmp = e.lmp
    ids = lmp.numpy.extract_atom("id")
    o = np.argsort(ids)
    f = lmp.numpy.extract_atom("f")[o][:, :2].copy()
    tq = lmp.numpy.extract_atom("torque")[o][:, 2].copy()
    return f, tq


def place(e: Engine, xb: float, yb: float, thb: float = 0.0, tha: float = 0.0) -> None:
    e.command(f"set atom 2 x {xb!r} y {yb!r}")
    e.command(f"set atom 2 quat 0 0 1 {math.degrees(thb)!r}")
    e.command(f"set atom 1 quat 0 0 1 {math.degrees(tha)!r}")
    e.command("run 0 post no")


def counts(e: Engine) -> np.ndarray:
    return np.array(e.lmp.numpy.extract_compute("brk", 0, 1)).copy()


def closed_form(c, xb, yb, thb, tha=0.0, ra=R, rb=R):
    """Forces on a, torques on a and b, from docs/pfc-bond.md (intact bond)."""
    L0 = ra + rb
    L = math.hypot(xb, yb)
    phi = math.atan2(yb, xb)
    aa, ab = tha - phi, thb - phi
    da, db = L0 * ra / (ra + rb), L0 * rb / (ra + rb)
    un, us, dth = L - L0, -(da * aa + db * ab), ab - aa
    n, t = np.array([xb, yb]) / L, np.array([-yb, xb]) / L
    if c["lam"] == 0.0:
        tt, s, m = c["kn"] * un, c["ks"] * us, 0.0
    else:
        rp = c["lam"] * min(ra, rb)
        area, inertia = 2 * rp * T, 2 * rp ** 3 * T / 3
        tt, s, m = c["kpn"] * area * un, c["kps"] * area * us, c["kpn"] * inertia * dth
        if L < ra + rb:                       # compression-only contact spring
            tt += c["kn"] * (L - (ra + rb))
            # the contact's shear (incremental from the reference, stick): ks Us
            s += max(-c["mu"] * abs(c["kn"] * (L - ra - rb)), min(c["mu"] * abs(c["kn"] * (L - ra - rb)), c["ks"] * us))
    fa = tt * n + s * (L0 / L) * t
    return fa, da * s + m, db * s - m, (tt, s, m)


def close(a, b, rel=1e-9):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.max(np.abs(b)), 1e-300)
    return np.max(np.abs(a - b)) <= rel * scale


# --------------------------------------------------------------------------- build

def test_plugin_is_cached_and_load_command_is_safe(so):
    assert so.is_file() and so == pfc.ensure_plugin()
    assert pfc.lammps_version() in so.name and so.suffix == ".so"
    assert pfc.plugin_load_command(so) == f"plugin load {so.resolve()}"
    with pytest.raises(Exception, match="plugin path"):
        pfc.plugin_load_command("/tmp/a b.so")


def test_missing_compiler_is_one_clear_line(tmp_path, monkeypatch):
    monkeypatch.setenv("HMADEM_CACHE", str(tmp_path))
    monkeypatch.setenv("HMADEM_MPICXX", str(tmp_path / "no-mpicxx"))
    monkeypatch.setattr(pfc.sys, "executable", str(tmp_path / "python"))
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(EngineError, match=r"no MPI C\+\+ compiler \(mpicxx\)"):
        pfc.ensure_plugin()
    assert not list(tmp_path.glob("*.so"))


def test_coeff_line_order_and_checks():
    line = pfc.bond_coeff_line(3, PARALLEL)
    words = line.split()
    assert words[:2] == ["bond_coeff", "3"] and len(words) == 2 + 13
    assert [float(w) for w in words[2:]] == [float(PARALLEL.get(k, 0.0)) for k in pfc.BOND_ARGS]
    with pytest.raises(ValueError, match="kpn"):
        pfc.bond_coeff_line(1, {k: v for k, v in PARALLEL.items() if k != "kpn"})


# --------------------------------------------------------------------------- closed form

CASES = {
    "pull": (2 * R + 2e-7, 0.0, 0.0, 0.0),
    "shear": (2 * R, 3e-7, 0.0, 0.0),
    "bend": (2 * R, 0.0, 2e-4, -1e-4),
    "combined": (2 * R + 1e-7, -2e-7, 3e-4, 1e-4),
    "compress": (2 * R - 1e-7, 1e-7, -1e-4, 0.0),
}


@pytest.mark.parametrize("kind", ["contact", "parallel"])
def test_force_and_moment_equal_stiffness_times_displacement(tmp_path, so, kind):
    c = CONTACT if kind == "contact" else PARALLEL
    # strengths out of reach: elastic response only
    c = dict(c, sn=0.0, ss=0.0, sigma_pt=0.0, tau_po=0.0)
    e = two_disks(tmp_path, so, c, c)
    for name, (xb, yb, thb, tha) in CASES.items():
        place(e, xb, yb, thb, tha)
        f, tq = state(e)
        fa, ta, tb, _ = closed_form(c, xb, yb, thb, tha)
        assert close(f[0], fa), (name, f[0], fa)
        assert close(f[1], -fa), name
        scale = max(np.max(np.abs([ta, tb])), np.max(np.abs(fa)) * R)
        assert np.max(np.abs(tq - [ta, tb])) <= 1e-9 * scale, (name, tq, ta, tb)
    e.close()


def test_unequal_radii_closed_form(tmp_path, so):
    rb = 0.3e-3
    c = dict(PARALLEL, sigma_pt=0.0, tau_po=0.0)
    e = two_disks(tmp_path, so, c, c, rb=rb)
    for xb, yb, thb, tha in [(R + rb + 1e-7, 2e-7, 1e-4, -2e-4)]:
        place(e, xb, yb, thb, tha)
        f, tq = state(e)
        fa, ta, tb, _ = closed_form(c, xb, yb, thb, tha, rb=rb)
        assert close(f[0], fa) and close(tq, [ta, tb])
    e.close()


# --------------------------------------------------------------------------- breaks

def _ramp(e, path, n=200):
    """Apply path(s) for s = 1..n (s/100 of the break load); return the first s at
    which the compute counts a break, with the counts."""
    for s in range(1, n + 1):
        place(e, *path(s / 100.0))
        cnt = counts(e)
        if cnt[[1, 2, 3, 5, 6, 7]].sum() > 0:
            return s, cnt
    return None, counts(e)


BREAKS = {
    # name: (bond type, path(fraction of the critical displacement), mode index, critical s)
    "contact_tension": (1, lambda q: (2 * R + q * SN / KN, 0.0, 0.0, 0.0), 1),
    "contact_shear": (1, lambda q: (2 * R, 2 * R * math.tan(q * SS / KS / (2 * R)), 0.0, 0.0), 2),
    "parallel_tension": (2, lambda q: (2 * R + q * SPT / KPN, 0.0, 0.0, 0.0), 1),
    # both disks turned by theta: Us = -2 R theta, no relative rotation
    "parallel_shear": (2, lambda q: (2 * R, 0.0, q * TPO / (KPS * 2 * R), q * TPO / (KPS * 2 * R)), 2),
    # relative rotation dtheta, Us = 0: sigma = kpn R_p dtheta
    "parallel_bending": (2, lambda q: (2 * R, 0.0, 0.5 * q * SPT / (KPN * R), -0.5 * q * SPT / (KPN * R)), 3),
}


@pytest.mark.parametrize("name", list(BREAKS))
def test_breaks_at_strength_within_one_increment(tmp_path, so, name):
    btype, path, mode = BREAKS[name]
    e = two_disks(tmp_path, so, CONTACT, PARALLEL, btype=btype)
    s, cnt = _ramp(e, path)
    # the check: the closed-form ratio reaches 1 at s = 100 (s/100 of the strength)
    assert s in (100, 101), (name, s)
    k = 4 * (btype - 1)
    assert cnt[k + mode] == 1 and cnt[k] == 0 and cnt.sum() == 1
    e.close()
    df = pfc.read_breaks(tmp_path / "breaks.txt")
    assert len(df) == 1 and df["mode"][0] == pfc.BREAK_MODES[mode - 1]
    assert list(df[["type", "id1", "id2"]].iloc[0]) == [btype, 1, 2]


def test_tension_and_shear_at_06_do_not_break_but_do_under_bpm_rotational(tmp_path, so):
    phi = 0.6 * SS / KS / (2 * R)
    L = 2 * R + 0.6 * SN / KN
    xb, yb = L * math.cos(phi), L * math.sin(phi)
    e = two_disks(tmp_path, so, CONTACT, CONTACT)
    place(e, xb, yb, 0.0, 0.0)
    _, _, _, (tt, s, _) = closed_form(CONTACT, xb, yb, 0.0)
    assert math.isclose(tt, 0.6 * SN, rel_tol=1e-6) and math.isclose(s, 0.6 * SS, rel_tol=1e-6)
    assert counts(e)[:4].tolist() == [1, 0, 0, 0]
    e.close()
    # the same pair, the same strengths, bpm/rotational's linear sum (smooth no)
    data = tmp_path / "two.data"
    b = Engine()
    b.commands(["units si", "dimension 2", "boundary f f p", "atom_style bpm/sphere", "newton on off",
                "special_bonds lj 0 1 1 coul 1 1 1", f"read_data {data}", "comm_modify vel yes",
                "pair_style zero 0.0012", "pair_coeff * *", "bond_style bpm/rotational smooth no",
                f"bond_coeff * {KN} {KS} 1 1 {SN} {SS} 1e12 1e12 0 0 0 0",
                "compute nb all nbond/atom", "compute nbs all reduce sum c_nb", "run 0 post no"])
    assert b.scalar("c_nbs") == 2.0
    b.command(f"set atom 2 x {xb!r} y {yb!r}")
    b.command("run 1 post no")                     # breaking is checked in steps, not setup
    assert b.scalar("c_nbs") == 0.0
    b.close()


def test_after_a_break_the_contact_slides_at_mu_fn(tmp_path, so):
    e = two_disks(tmp_path, so, CONTACT, CONTACT)
    dn = 2e-6                                           # overlap: Fn = kn dn = 2 N
    fn = KN * dn
    broke_at = None
    for k in range(1, 80):
        ys = k * 0.2e-6                                 # ks Us passes Ss = 5 N near k = 63
        place(e, 2 * R - dn, ys)
        if broke_at is None and counts(e)[2] == 1:
            broke_at = k
        f, _ = state(e)
        if broke_at is not None:
            L = math.hypot(2 * R - dn, ys)
            n = np.array([2 * R - dn, ys]) / L
            t = np.array([-n[1], n[0]])
            fs = f[0] @ t                               # the shear force as applied
            assert math.isclose(abs(fs), MU * KN * (2 * R - L), rel_tol=1e-9), (k, fs)
            assert math.isclose(f[0] @ n, -KN * (2 * R - L), rel_tol=1e-9)
    assert broke_at is not None and abs(fn) > 0
    df = pfc.read_breaks(tmp_path / "breaks.txt")
    assert df["mode"].tolist() == ["shear"]
    # moving back: sticks (elastic unloading by ks), then slides the other way at mu Fn
    place(e, 2 * R - dn, 78 * 0.2e-6)
    f, _ = state(e)
    L = math.hypot(2 * R - dn, 78 * 0.2e-6)
    n = np.array([2 * R - dn, 78 * 0.2e-6]) / L
    t = np.array([-n[1], n[0]])
    assert abs(f[0] @ t) < MU * KN * (2 * R - L)
    e.close()


# --------------------------------------------------------------------------- dynamics

def lattice_deck(so: Path, data: Path, out: Path, steps: int, *, damping=True, restart_at=None,
                 read_restart: Path | None = None, procs: str = "* * 1") -> str:
    g = "0.5" if damping else "0"
    coeffs = [pfc.bond_coeff_line(1, dict(CONTACT, sn=0.3, ss=0.3, gamma_n=float(g), gamma_s=float(g))),
              pfc.bond_coeff_line(2, dict(PARALLEL, kpn=1e9, kps=4e8, sigma_pt=2e3, tau_po=2e3, gamma_n=float(g)))]
    lines = [f"plugin load {so}"]
    if read_restart is None:
        lines += ["units si", "dimension 2", "boundary f f p", "atom_style bpm/sphere", "newton on off",
                  f"processors {procs}", "special_bonds lj 0 1 1 coul 1 1 1", f"read_data {data}",
                  f"bond_style hmadem/pfc thickness 1.0 breaks {out}/breaks.txt", *coeffs,
                  "velocity all set 0 0 0",
                  "variable vy atom 2.0*(y-0.004)/0.004", "velocity all set NULL v_vy NULL",
                  "variable vx atom 0.5*sin(x*3000)", "velocity all set v_vx NULL NULL sum yes"]
    else:
        lines += [f"read_restart {read_restart}"]
    lines += ["comm_modify vel yes", "pair_style granular", "pair_coeff * * hooke 1e6 0.5 tangential linear_history 4e5 1 0.5",
              "neighbor 1e-4 bin", "fix nve all nve/bpm/sphere disc", "fix plane all enforce2d",
              "timestep 1e-7", "compute brk all hmadem/pfc/breaks",
              "thermo_style custom step pe ke c_brk[2] c_brk[3] c_brk[6] c_brk[7] c_brk[8]",
              "thermo_modify format float %.17g", "thermo 500"]
    if restart_at:
        lines += [f"run {restart_at}", f"write_restart {out}/r.bin", f"run {steps - restart_at}"]
    else:
        lines += [f"run {steps}"]
    lines += [f"write_dump all custom {out}/final.dump id x y vx vy omegaz fx fy tqz "
              "modify sort id format float %.17g"]
    return "\n".join(lines) + "\n"


def _lattice_data(tmp_path: Path) -> Path:
    xy, bonds = hex_lattice(12, 10)
    # a band of parallel bonds across the middle, the rest contact bonds
    ymid = xy[:, 1].mean()
    typed = [(2 if abs(0.5 * (xy[a - 1, 1] + xy[b - 1, 1]) - ymid) < 1.2 * R else 1, a, b) for a, b in bonds]
    data = tmp_path / "lat.data"
    write_data(data, xy, [R] * len(xy), typed, (-0.002, 0.014, -0.002, 0.012))
    return data


def _run_lmp(deck: Path, np_: int, cwd: Path) -> str:
    cmd = ([str(BIN / "mpirun"), "-np", str(np_)] if np_ > 1 else []) + [str(BIN / "lmp"), "-in", str(deck), "-log", "none", "-nocite"]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return res.stdout


def _dump(path: Path) -> np.ndarray:
    return np.loadtxt(path, skiprows=9)


def _same_state(a: np.ndarray, b: np.ndarray) -> None:
    """x, y, vx, vy, omega_z to 1e-10 of each column's largest value; fx, fy, torque
    to 1e-7: a net force is the small difference of bond forces ~1e4 x larger, so the
    last-bit differences of a different summation order show there first."""
    assert np.array_equal(a[:, 0], b[:, 0])
    for col in range(1, a.shape[1]):
        assert close(b[:, col], a[:, col], 1e-10 if col <= 5 else 1e-7), col


def test_one_and_two_mpi_ranks_agree(tmp_path, so):
    data = _lattice_data(tmp_path)
    res = {}
    for n in (1, 2):
        out = tmp_path / f"np{n}"
        out.mkdir()
        deck = out / "in.lat"
        deck.write_text(lattice_deck(so, data, out, 600, procs="2 1 1" if n == 2 else "1 1 1"))
        log = _run_lmp(deck, n, out)
        res[n] = (_dump(out / "final.dump"), pfc.read_breaks(out / "breaks.txt"), log)
    _same_state(res[1][0], res[2][0])
    assert len(res[1][1]) > 0, "the test should break bonds"
    pd_cols = ["step", "type", "id1", "id2", "mode"]
    assert res[1][1][pd_cols].equals(res[2][1][pd_cols])


def test_restart_continues_as_the_uninterrupted_run(tmp_path, so):
    data = _lattice_data(tmp_path)
    full = tmp_path / "full"
    full.mkdir()
    (full / "in.lat").write_text(lattice_deck(so, data, full, 600, restart_at=9))
    _run_lmp(full / "in.lat", 1, full)
    brk_full = pfc.read_breaks(full / "breaks.txt")
    res = tmp_path / "res"
    res.mkdir()
    (res / "in.lat").write_text(lattice_deck(so, data, res, 591, read_restart=full / "r.bin"))
    _run_lmp(res / "in.lat", 1, res)
    a, b = _dump(full / "final.dump"), _dump(res / "final.dump")
    _same_state(a, b)
    assert (brk_full["step"] > 9).sum() > 0, "the test should break bonds after the restart"
    # the resumed run writes to the file named in the restart: at its setup the records
    # after the restart's step 9 (the uninterrupted run's) were dropped and computed
    # again, so the file holds each break once, the same ones as before
    cols = ["step", "type", "id1", "id2", "mode"]
    again = pfc.read_breaks(full / "breaks.txt")
    assert again[cols].equals(brk_full[cols])
    assert not again.duplicated(["id1", "id2"]).any()


def test_energy_drift_without_damping(tmp_path, so):
    xy, bonds = hex_lattice(4, 4)
    typed = [(1 + (k % 2), a, b) for k, (a, b) in enumerate(bonds)]
    data = tmp_path / "small.data"
    write_data(data, xy, [R] * len(xy), typed, (-0.002, 0.006, -0.002, 0.006))
    m = RHO * 4 / 3 * math.pi * R ** 3
    w = math.sqrt(2 * 6 * KN / m)
    dt = 0.002 / w
    c1 = dict(CONTACT, sn=0.0, ss=0.0)
    c2 = dict(PARALLEL, kn=0.0, ks=0.0, kpn=1e9, kps=4e8, sigma_pt=0.0, tau_po=0.0)   # beam only: conservative
    e = Engine()
    e.commands(header(so, data) + [pfc.bond_coeff_line(1, c1), pfc.bond_coeff_line(2, c2),
               "velocity all create 1e18 4928459 dist gaussian", "velocity all set NULL NULL 0",
               "fix nve all nve/bpm/sphere disc", "fix plane all enforce2d", f"timestep {dt!r}",
               "compute erot all erotate/sphere", "thermo_style custom step pe ke c_erot",
               "variable etot equal pe+ke+1.25*c_erot", "variable pot equal pe",
               "variable kin equal ke", "run 0 post no"])
    e0 = e.scalar("v_etot")
    ke0 = e.scalar("v_kin")
    assert ke0 > 0
    e.command("run 100000 post no")
    e1 = e.scalar("v_etot")
    assert e.scalar("v_pot") > 1e-3 * e0
    assert abs(e1 - e0) <= 1e-6 * e0, (e0, e1)
    e.close()


def test_hex_lattice_E_and_nu(tmp_path, so):
    nx, ny = 6, 6
    xy, _ = hex_lattice(nx, ny)
    lx, ly = 2 * R * nx, math.sqrt(3) * R * ny
    # periodic neighbours (minimum image)
    bonds = []
    for a in range(len(xy)):
        for b in range(a + 1, len(xy)):
            d = xy[b] - xy[a]
            d -= np.round(d / [lx, ly]) * [lx, ly]
            if abs(np.hypot(*d) - 2 * R) < 1e-9 * R:
                bonds.append((1, a + 1, b + 1))
    assert len(bonds) == 3 * nx * ny
    data = tmp_path / "per.data"
    x0, y0 = -0.5 * R, -0.25 * math.sqrt(3) * R
    write_data(data, xy, [R] * len(xy), bonds, (x0, x0 + lx, y0, y0 + ly), btypes=1)
    c = dict(CONTACT, sn=0.0, ss=0.0)
    e = Engine()
    e.commands(header(so, data, periodic=True) + [pfc.bond_coeff_line(1, c), "compute p all pressure NULL virial",
                       "variable pxx equal c_p[1]", "variable pyy equal c_p[2]",
                       "thermo_style custom step c_p[1] c_p[2]", "run 0 post no"])
    eps = 1e-6
    C = np.zeros((2, 2))
    for k, ax in enumerate("xy"):
        e.command(f"change_box all {ax} scale {1 + eps!r} remap")
        e.command("run 0 post no")
        C[0, k] = -e.scalar("v_pxx") / eps
        C[1, k] = -e.scalar("v_pyy") / eps
        e.command(f"change_box all {ax} scale {1 / (1 + eps)!r} remap")
    e.close()
    E = (C[0, 0] - C[0, 1] * C[1, 0] / C[1, 1]) / T
    nu = C[0, 1] / C[1, 1]
    E_th = 2 * math.sqrt(3) * KN * (KN + KS) / (T * (3 * KN + KS))
    nu_th = (KN - KS) / (3 * KN + KS)
    assert abs(E / E_th - 1) < 0.01, (E, E_th)
    assert abs(nu / nu_th - 1) < 0.01, (nu, nu_th)


def test_self_check_for_doctor(so):
    res = pfc.self_check()
    assert res["ok"] and res["breaks_in_tension"] and res["pull_rel_err"] <= 1e-9
    assert res["plugin"] == str(so)
