"""Self-checks of the LAMMPS build, used by ``hmadem doctor``."""

from __future__ import annotations

from typing import Any

from .engine import Engine

__all__ = ["two_disk_bond_check"]


def two_disk_bond_check(*, kr: float = 1.0e8, radius: float = 1.0e-3, dx: float = 1.0e-6,
                        density: float = 2700.0, rtol: float = 1e-6) -> dict[str, Any]:
    """Pull one of two bonded disks by ``dx`` (m) and compare the bond force with Kr dx.

    Two disks of radius ``radius`` (m) touch, a ``bpm/rotational`` bond of normal
    stiffness ``kr`` (N/m) joins them; its reference length is fixed by a first
    ``run 0``; disk 2 is then moved by ``dx`` along the bond and the force LAMMPS
    reports on it (N) is compared with -kr dx. Also checks the disk mass is that of a
    disc (rho pi r^2 t), not a sphere.
    """
    import numpy as np

    with Engine() as e:
        e.commands(f"""
            units si
            dimension 2
            boundary f f p
            atom_style bpm/sphere
            newton on off
            comm_modify vel yes
            region box block -0.01 0.01 -0.01 0.01 -{radius} {radius} units box
            create_box 1 box bond/types 1 extra/bond/per/atom 2 extra/special/per/atom 2
            create_atoms 1 single 0 0 0 units box
            create_atoms 1 single {2 * radius!r} 0 0 units box
            set type 1 diameter {2 * radius!r}
            set type 1 density/disc {density!r}
            pair_style zero {4 * radius!r}
            pair_coeff * *
            bond_style bpm/rotational break no smooth no
            bond_coeff 1 {kr!r} {kr!r} 0 0 1e30 1e30 1e30 1e30 0 0 0 0
            special_bonds lj 0 1 1 coul 1 1 1
            create_bonds single/bond 1 1 2
            fix integrate all nve/bpm/sphere disc
            fix plane all enforce2d
            timestep 1e-12
            run 0
        """)
        e.command(f"set atom 2 x {2 * radius + dx!r}")
        e.command("run 0 post no")
        f = e.lmp.numpy.extract_atom("f")
        ids = e.lmp.numpy.extract_atom("id")
        mass = e.lmp.numpy.extract_atom("rmass")
        order = np.argsort(ids[:2])
        fx2 = float(f[order[1], 0])
        m = float(mass[order[0]])
    expected_force = -kr * dx
    expected_mass = density * np.pi * radius**2
    force_err = abs(fx2 - expected_force) / abs(expected_force)
    mass_err = abs(m - expected_mass) / expected_mass
    return {
        "bond_force_n": fx2,
        "expected_bond_force_n": expected_force,
        "bond_force_rel_error": force_err,
        "disk_mass_kg": m,
        "expected_disk_mass_kg": expected_mass,
        "disk_mass_rel_error": mass_err,
        "ok": bool(force_err <= rtol and mass_err <= rtol),
    }

