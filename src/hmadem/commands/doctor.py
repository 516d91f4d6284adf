"""``hmadem doctor``: is this LAMMPS able to run hmadem's models?"""

from __future__ import annotations

import argparse

from ..errors import EngineError
from ..lmp.checks import two_disk_bond_check
from ..lmp.engine import Engine, lmp_executable, preload_mpi
from ..lmp.plugin import plugin_record, self_check
from ._common import emit_json

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "doctor",
        help="check the LAMMPS engine: version, packages, MPI, OpenMP, styles, a bond check",
        description="Start LAMMPS through its Python module, list what it has, check every "
        "style hmadem needs and run a two-disk bond check (pull one bonded disk by a "
        "known distance, compare the bond force with Kr*dx); build (once, cached) and load "
        "hmadem's plugin (bond_style hmadem/pfc), verify its sha256 against the cache's "
        "record, run its two-disk checks, and print its path for the plain decks (-var "
        "plugin PATH) and its cache key (--json: the key's inputs). Exit code 1 if anything is wrong.",
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys

    report: dict = {"problems": []}
    try:
        report["mpi_library"] = preload_mpi()
        with Engine() as e:
            report.update(e.info())
        report["lmp_executable"] = lmp_executable()
        report["bond_check"] = two_disk_bond_check()
    except EngineError as exc:
        report["problems"].append(str(exc).splitlines()[0])
    try:
        report["plugin"] = {"loaded": True, **self_check(), **plugin_record()}
        pl = report["plugin"]
        if not pl["ok"]:
            report["problems"].append(
                "hmadem plugin two-disk checks failed: force errors "
                f"{pl['pull_rel_err']:.3g} (contact), {pl['parallel_pull_rel_err']:.3g} "
                f"(parallel), {pl['low_mode_rel_err']:.3g} (low-mode damping), breaks at Sn: "
                f"{pl['breaks_in_tension']}")
    except EngineError as exc:
        report["plugin"] = {"loaded": False, "error": str(exc).splitlines()[0]}
        report["problems"].append(str(exc).splitlines()[0])
    if report.get("missing_styles"):
        report["problems"].append("missing styles: " + ", ".join(report["missing_styles"]))
    bc = report.get("bond_check")
    if bc and not bc["ok"]:
        report["problems"].append(
            f"two-disk bond check failed: force error {bc['bond_force_rel_error']:.3g}, "
            f"mass error {bc['disk_mass_rel_error']:.3g}"
        )
    report["ok"] = not report["problems"]
    if args.json:
        emit_json(report)
    else:
        if "lammps_version" in report:
            print(f"LAMMPS version      {report['lammps_version']}")
            print(f"MPI support         {report['mpi_support']} (library {report['mpi_library']})")
            print(f"OpenMP package      {report['openmp']}")
            print(f"C++ exceptions      {report['exceptions']}")
            print(f"lmp executable      {report.get('lmp_executable')}")
            print(f"packages            {' '.join(report['packages'])}")
            print(f"missing styles      {', '.join(report['missing_styles']) or 'none'}")
        if bc:
            print(f"bond check          F = {bc['bond_force_n']:.6g} N, Kr*dx = "
                  f"{bc['expected_bond_force_n']:.6g} N (rel. error {bc['bond_force_rel_error']:.1e}); "
                  f"disk mass error {bc['disk_mass_rel_error']:.1e}")
        pl = report.get("plugin", {})
        if pl.get("loaded"):
            print(f"plugin              {pl['plugin']} (bond_style hmadem/pfc, fix "
                  "hmadem/low_mode; decks: -var plugin PATH)")
            print(f"plugin build        key {pl['key']}, sha256 {pl['sha256'][:16]}... verified; "
                  f"LAMMPS {pl['lammps_version']}, CPU features {', '.join(pl['cpu_features']) or 'none'}")
            print(f"plugin checks       forces rel. error {pl['pull_rel_err']:.1e} (contact), "
                  f"{pl['parallel_pull_rel_err']:.1e} (parallel), {pl['low_mode_rel_err']:.1e} "
                  f"(low-mode damping); breaks at Sn: {'yes' if pl['breaks_in_tension'] else 'NO'}")
        print("status              " + ("OK" if report["ok"] else "PROBLEMS"))
        for p in report["problems"]:
            print(f"  - {p}", file=sys.stderr)
    return 0 if report["ok"] else 1
