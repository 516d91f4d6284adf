"""Write a small *real* LAMMPS run folder: a hex lattice of bonded disks between plates.

This is test and benchmark tooling for :mod:`hmadem.post`, not a virtual-test protocol
(that is :mod:`hmadem.protocols`): it exists so that the post-processing reads files
that LAMMPS itself wrote. It uses only :class:`hmadem.lmp.engine.Engine`.

The folder it writes (the layout :mod:`hmadem.post.run` assumes, see docs/post.md)::

    OUT/
      model/model.data   atom_style bpm/sphere data file with Bonds (written here, .17g)
      model/model.json   sidecar: counts per type, radius_m, thickness_m, fractions
      run.json           run choices (protocol, dt_s, plate speed, dump interval, ...)
      results.json       headline numbers with unit-carrying keys
      timeseries.csv     step,time_s,strain,stress_top_pa,stress_bottom_pa,
                         broken_bonds_aggregate,broken_bonds_matrix,
                         broken_bonds_interface,ke_j
      dump.particles     dump custom: id type x y z vx vy vz fx fy fz radius
      dump.bonds         dump local: id1 id2 type dist_m force_normal_n r0_m fx_n fy_n
                         (intact bonds; bond/local dist force b1 b5 b6, as the runner's
                         output.in: force_normal_n is LAMMPS's F x r, fx_n fy_n in N)
      dump.broken        dump local: step id1 id2 x_m y_m (bonds broken since last frame)
      dump.contacts      dump local: id1 id2 dist_m force_n fx_n fy_n (neighbour pairs)
      expected_positions.npz  x, y (frames, atoms) in id order, from lmp.numpy at each
                         dump step (an independent record for the reader test)

Regenerate the shipped tiny run with::

    python tests/data/post/make_lattice_run.py tests/data/post/tiny_run
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np


def _fmt(v: float) -> str:
    return format(float(v), ".17g")


def lattice_model(nx: int, ny: int, radius: float, *, seed: int = 0,
                  aggregate_fraction: float = 0.4):
    """Positions (N, 2) m, types (N,), bonds (M, 3: type, id1, id2) of a hex lattice.

    Row 0 is the bottom plate (type 4), row ny-1 the top plate (type 5). Aggregates
    (type 1) are a few round clusters placed with ``seed``; matrix disks touching one
    are interface disks (type 3). Bonds join touching specimen disks: 1 aggregate-
    aggregate, 3 aggregate-interface, 2 otherwise. Plates carry no bonds.
    """
    rng = np.random.default_rng(seed)
    d = 2 * radius
    jj, ii = np.mgrid[0:ny, 0:nx]
    x = ii * d + (jj % 2) * radius
    y = jj * d * math.sqrt(3) / 2
    pos = np.column_stack([x.ravel(), y.ravel()]).astype(float)
    row = jj.ravel()
    types = np.full(len(pos), 2)
    types[row == 0] = 4
    types[row == ny - 1] = 5
    spec = (row > 0) & (row < ny - 1)
    width, height = nx * d, (ny - 1) * d * math.sqrt(3) / 2
    # aggregates: disks of random radius until the aggregate fraction is reached
    target = aggregate_fraction * spec.sum()
    for _ in range(200):
        if np.sum(types == 1) >= target:
            break
        c = rng.uniform([0.1 * width, 0.1 * height], [0.9 * width, 0.9 * height])
        rr = rng.uniform(1.5, 4.0) * d
        inside = spec & (np.hypot(pos[:, 0] - c[0], pos[:, 1] - c[1]) < rr)
        types[inside] = 1
    from scipy.spatial import cKDTree

    pairs = cKDTree(pos).query_pairs(1.01 * d, output_type="ndarray")
    pairs = pairs[np.argsort(pairs[:, 0] * len(pos) + pairs[:, 1])]
    touch_agg = np.zeros(len(pos), bool)
    for a, b in pairs:
        if types[a] == 1 and types[b] == 2:
            touch_agg[b] = True
        if types[b] == 1 and types[a] == 2:
            touch_agg[a] = True
    types[touch_agg] = 3
    ta, tb = np.sort(types[pairs], axis=1).T
    keep = (ta < 4) & (tb < 4)
    btype = np.where((ta == 1) & (tb == 1), 1, np.where(ta == 1, 3, 2))
    bonds = np.column_stack([btype, pairs + 1])[keep]
    return pos, types, bonds, (width, height)


def write_data_file(path: Path, pos, types, bonds, radius: float, density: float,
                    box: tuple[float, float, float, float]) -> None:
    """atom_style bpm/sphere data file: id mol type diameter density x y z; Bonds."""
    lines = ["hmadem.post test lattice (make_lattice_run.py)", "",
             f"{len(pos)} atoms", "5 atom types", f"{len(bonds)} bonds", "3 bond types", "",
             f"{_fmt(box[0])} {_fmt(box[1])} xlo xhi", f"{_fmt(box[2])} {_fmt(box[3])} ylo yhi",
             f"{_fmt(-radius)} {_fmt(radius)} zlo zhi", "", "Atoms # bpm/sphere", ""]
    mol = np.where(types == 4, 2, np.where(types == 5, 3, 1))  # as hmadem.lmp.datafile
    lines += [f"{k + 1} {m} {t} {_fmt(2 * radius)} {_fmt(density)} {_fmt(p[0])} {_fmt(p[1])} 0"
              for k, (p, t, m) in enumerate(zip(pos, types, mol))]
    lines += ["", "Bonds", ""]
    lines += [f"{i + 1} {bt} {a} {b}" for i, (bt, a, b) in enumerate(bonds)]
    path.write_text("\n".join(lines) + "\n")


def write_lattice_run(out: str | Path, *, nx: int = 7, ny: int = 9, radius: float = 1.27e-4,
                      n_frames: int = 3, steps: int = 3000, series_every: int = 50,
                      plate_speed: float = 0.2, dt: float = 1e-7, seed: int = 0,
                      float_format: str = "%.17g", contacts: bool = True,
                      record_positions: bool = True, strength_n: float = 8.0,
                      bond_damping: float = 20.0) -> Path:
    """Run a plate-compression of a bonded hex lattice with LAMMPS and write a run folder.

    nx, ny: disks per row and rows (rows 0 and ny-1 are plates); radius: disk radius, m;
    n_frames: particle/bond dump frames (at steps 0, steps/(n_frames-1), ..., steps);
    series_every: time-series interval, steps; plate_speed: top plate speed, m/s;
    dt: time step, s; strength_n: matrix bond strength (N; interface half, aggregate
    unbreakable). Returns the run folder.
    """
    from hmadem.lmp.engine import Engine

    out = Path(out)
    (out / "model").mkdir(parents=True, exist_ok=True)
    pos, types, bonds, (width, height) = lattice_model(nx, ny, radius, seed=seed)
    density = 2400.0
    thickness = 1.0
    pad = 4 * radius
    box = (-pad, width + pad, -pad, height + pad)
    write_data_file(out / "model" / "model.data", pos, types, bonds, radius, density, box)
    counts = {f"atoms_{n}": int(np.sum(types == t)) for t, n in
              ((1, "aggregate"), (2, "matrix"), (3, "interface"), (4, "plate_bottom"), (5, "plate_top"))}
    counts.update({f"bonds_{n}": int(np.sum(bonds[:, 0] == t)) for t, n in
                   ((1, "aggregate"), (2, "matrix"), (3, "interface"))})
    n_spec = int(np.sum(types < 4))
    kr = {1: 1e8, 2: 3e7, 3: 3e7}  # bond normal stiffness per bond type, N/m
    # the shape of hmadem.lmp.folder.model_sidecar, trimmed to what post reads
    model = {
        "sidecar_version": 1,
        "geometry": {"builder": "make_lattice_run", "shape": "rectangle", "kind": "uniaxial",
                     "width_m": width, "height_m": height},
        "radius_m": radius, "thickness_m": thickness,
        "aggregate_fraction": float(np.sum(types == 1) / n_spec),
        "aggregate_fraction_definition": "aggregate disks / specimen disks (aggregate + matrix + interface)",
        "counts": counts,
        "atom_types": {"1": "aggregate", "2": "matrix", "3": "interface", "4": "plate_bottom",
                       "5": "plate_top"},
        "bond_types": {"1": "aggregate", "2": "matrix", "3": "interface"},
        "materials": {
            "mixture": "lattice_test",
            "aggregate": {"name": "limestone", "kind": "aggregate", "elastic_modulus_pa": 5e10,
                          "poisson_ratio": 0.2, "cnf_percent": 0.0},
            "matrix": {"name": "ac5_neat", "kind": "matrix", "elastic_modulus_pa": 3.91e8,
                       "poisson_ratio": 0.5, "cnf_percent": 0.0},
        },
        "provenance": {"source": "tests/data/post/make_lattice_run.py", "seed": seed},
        "lammps": {"expects": {"atom_style": "bpm/sphere", "bond_style": "bpm/rotational smooth no"}},
        "coefficients": {"bond_kr_n_per_m": {str(t): kr[t] for t in (1, 2, 3)},
                         "bond_ks_n_per_m": {str(t): 0.5 * kr[t] for t in (1, 2, 3)}},
    }
    (out / "model" / "model.json").write_text(json.dumps(model, indent=2) + "\n")

    every = steps // (n_frames - 1)
    ff = float_format
    # bond_coeff: Kr Ks Kt Kb Fr_c Fs_c Tb_c Tt_c gamma_r gamma_s gamma_t gamma_b
    fc = {1: 1e30, 2: strength_n, 3: 0.5 * strength_n}
    h0 = float(pos[types == 5, 1].mean() - pos[types == 4, 1].mean())
    rows = []
    frames_xy = []
    with Engine(log=out / "log.lammps") as e:
        e.commands(f"""
            units si
            dimension 2
            boundary f f p
            atom_style bpm/sphere
            newton on off
            comm_modify vel yes
            read_data {out / 'model' / 'model.data'} extra/bond/per/atom 8 extra/special/per/atom 16
            set group all density/disc {density}
            group plate_bottom type 4
            group plate_top type 5
            group specimen type 1 2 3
            pair_style granular
            pair_coeff * * hooke 3e7 0.2 tangential linear_history 1.5e7 0 0.5 damping mass_velocity
            bond_style bpm/rotational smooth no store/local brk {every} time id1 id2 x y
        """)
        for t in (1, 2, 3):
            e.command(f"bond_coeff {t} {kr[t]!r} {0.5 * kr[t]!r} 0 0 {fc[t]!r} {fc[t]!r} 1e30 1e30 "
                      f"{bond_damping!r} {bond_damping!r} 0 0")
        e.commands(f"""
            special_bonds lj 0 1 1 coul 1 1 1
            compute bl all bond/local dist force b1 b5 b6
            compute bp all property/local batom1 batom2 btype
            compute pl all pair/local dist force p1 p2
            compute pp all property/local patom1 patom2
            compute ftop plate_top reduce sum fy
            compute fbot plate_bottom reduce sum fy
            compute kes specimen ke
            fix integrate specimen nve/bpm/sphere disc
            fix hold plate_bottom move linear 0 0 0 units box
            fix push plate_top move linear 0 {-plate_speed!r} 0 units box
            fix plane all enforce2d
            fix damp specimen viscous 1e-3
            timestep {dt!r}
            thermo_modify lost error
            dump d1 all custom {every} {out / 'dump.particles'} id type x y z vx vy vz fx fy fz radius
            dump_modify d1 format float {ff} sort id
            dump d2 all local {every} {out / 'dump.bonds'} c_bp[1] c_bp[2] c_bp[3] c_bl[1] c_bl[2] c_bl[3] c_bl[4] c_bl[5]
            dump_modify d2 colname 1 id1 colname 2 id2 colname 3 type colname 4 dist_m colname 5 force_normal_n colname 6 r0_m colname 7 fx_n colname 8 fy_n format float {ff}
            dump d3 all local {every} {out / 'dump.broken'} f_brk[1] f_brk[2] f_brk[3] f_brk[4] f_brk[5]
            dump_modify d3 colname 1 step colname 2 id1 colname 3 id2 colname 4 x_m colname 5 y_m format float {ff}
        """)
        if contacts:
            e.commands(f"""
                dump d4 all local {every} {out / 'dump.contacts'} c_pp[1] c_pp[2] c_pl[1] c_pl[2] c_pl[3] c_pl[4]
                dump_modify d4 colname 1 id1 colname 2 id2 colname 3 dist_m colname 4 force_n colname 5 fn_n colname 6 ft_n format float {ff}
            """)
        big = len(pos) + 1
        bond_key = np.minimum(bonds[:, 1], bonds[:, 2]) * big + np.maximum(bonds[:, 1], bonds[:, 2])

        def broken_by_type() -> dict[int, int]:
            """Count of the initial bonds of each type no longer present (lmp.numpy)."""
            bl = np.asarray(e.lmp.numpy.gather_bonds()).reshape(-1, 3)  # type, id1, id2
            bl = bl[bl[:, 0] > 0]
            have = np.minimum(bl[:, 1], bl[:, 2]) * big + np.maximum(bl[:, 1], bl[:, 2])
            lost = ~np.isin(bond_key, have)
            return {t: int(np.sum(lost & (bonds[:, 0] == t))) for t in (1, 2, 3)}

        def record(step: int) -> None:
            ftop = e.scalar("c_ftop")
            fbot = e.scalar("c_fbot")
            lost = broken_by_type()
            rows.append({
                "step": step, "time_s": step * dt,
                "strain": plate_speed * step * dt / h0,
                "stress_top_pa": ftop / (width * thickness),
                "stress_bottom_pa": fbot / (width * thickness),
                "broken_bonds_aggregate": lost[1], "broken_bonds_matrix": lost[2],
                "broken_bonds_interface": lost[3], "ke_j": e.scalar("c_kes"),
            })

        def snapshot() -> None:
            ids = e.lmp.numpy.extract_atom("id")[: e.natoms()].copy()
            x = e.lmp.numpy.extract_atom("x")[: e.natoms()].copy()
            o = np.argsort(ids)
            frames_xy.append(x[o, :2])

        e.command("run 0 post no")
        record(0)
        snapshot()
        step = 0
        while step < steps:
            e.command(f"run {series_every} pre no post no")
            step += series_every
            record(step)
            if step % every == 0:
                snapshot()
    xy = np.array(frames_xy)
    if record_positions:
        np.savez_compressed(out / "expected_positions.npz", x=xy[..., 0], y=xy[..., 1],
                            steps=np.arange(len(xy)) * every)
    import pandas as pd

    ts = pd.DataFrame(rows)
    ts.to_csv(out / "timeseries.csv", index=False, float_format="%.17g")
    stress = ts["stress_top_pa"].to_numpy()  # the specimen pushes the top plate up: > 0
    k = int(np.argmax(stress))
    run = {
        "protocol": "uniaxial", "model_dir": "model", "dt_s": dt, "steps": steps,
        "plate_speed_m_per_s": plate_speed, "damping_viscous_kg_per_s": 1e-3,
        "dump_every_steps": every, "series_every_steps": series_every,
        "specimen_height_m": h0, "specimen_width_m": width, "thickness_m": thickness,
        "generator": "tests/data/post/make_lattice_run.py",
    }
    (out / "run.json").write_text(json.dumps(run, indent=2) + "\n")
    results = {
        "peak_stress_pa": float(stress[k]), "strain_at_peak": float(ts["strain"][k]),
        "imbalance_at_peak": float(2 * abs(ts["stress_top_pa"][k] + ts["stress_bottom_pa"][k])
                                   / (abs(ts["stress_top_pa"][k]) + abs(ts["stress_bottom_pa"][k]))),
        "n_atoms": int(len(pos)), "n_bonds": int(len(bonds)),
    }
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    return out


if __name__ == "__main__":  # pragma: no cover
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "tiny_run")
    write_lattice_run(target)
    (target / "log.lammps").unlink(missing_ok=True)  # log.lammps is git-ignored anyway
    print(f"wrote {target}")
