"""Bond cost: bond_style hmadem/pfc (the plugin) beside bpm/rotational, one run.

The paper-size model of ../shared/bench/in.reference (25 x 50 mm, hex lattice of disks
R = 0.127 mm, ~22,400 disks, ~66,600 bonds, granular hooke pair, plates pressed at
0.05 m/s) run for the same steps with each bond style, serial, then the speed unit U
(../shared/bench/unit) in the same script run. Prints, per style: Bond time per
bond-step (LAMMPS's timing breakdown), whole loop time per step, the Pair / Bond /
Neigh / Modify shares of the loop, and the ratios.

    python benchmarks/bond_speed.py [--steps 500] [--repeat 2] [--before main]
                                    [--damping 0 0.1] [--no-bpm] [--json]

``--before REF`` also runs the plugin as it was at git commit REF (its sources,
SOURCES and HEADERS of hmadem.lmp.plugin.cache, compiled by this package's build with
this machine's flags, in a temporary cache), so a change to the style is measured before
and after under the same load.

The pfc run uses contact bonds with the reference deck's stiffness and strengths
(kn = 5e10, ks = 2e10 N/m, Sn = 2337, Ss = 4674 N, mu = 0.6), the bpm run the reference
deck's own bond_coeff. ``--damping ZETA ...`` runs the pfc variants once per damping
ratio: zeta = 0 no dashpots (the default), zeta > 0 the dashpots hmadem's models give a
contact bond (hmadem.lmp.coeffs: gamma_n = 2 zeta sqrt(m_eff kn), gamma_s = 2 zeta
sqrt(m_eff ks), gamma_r = 0, m_eff = m / 2 of the deck's disks; the default models have
zeta = 0.1). The machine is shared: ratios are meaningful within one run only; the load
average is printed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from unittest import mock

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "src"))

from hmadem.lmp.plugin import cache  # noqa: E402
from hmadem.lmp.plugin import ensure_plugin, plugin_load_command  # noqa: E402

BENCH = ROOT.parent / "shared" / "bench"

DECK = """\
{load}
variable        nsteps index 2000
units           si
dimension       2
boundary        f f p
atom_style      bpm/sphere
newton          on off
comm_modify     vel yes cutoff 3.0e-4
special_bonds   lj 0 1 1 coul 0 1 1
lattice         hex 0.254e-3
region          simbox block -0.005 0.030 -0.002 0.052 -0.5e-3 0.5e-3 units box
create_box      1 simbox bond/types 1 extra/bond/per/atom 6 extra/special/per/atom 24
region          sample block 0.0 0.025 0.0 0.050 -0.5e-3 0.5e-3 units box
create_atoms    1 region sample
set             type 1 diameter 0.254e-3
set             type 1 density/disc 2700
variable        ytop equal bound(all,ymax)
region          botreg block INF INF INF 0.1e-3 INF INF units box
region          topreg block INF INF $(v_ytop-0.1e-3) INF INF INF units box
group           bottom region botreg
group           top region topreg
group           plates union bottom top
group           mobile subtract all plates
pair_style      granular
pair_coeff      * * hooke 5e10 0.0 tangential linear_history 2e10 0.0 0.6 damping mass_velocity
neighbor        2.5e-5 bin
neigh_modify    every 1 delay 0 check yes
bond_style      zero
bond_coeff      1
create_bonds    many all all 1 0.0 2.57e-4
special_bonds   lj 0 1 1 coul 1 1 1
{bond}
fix             1 mobile nve/bpm/sphere disc
fix             2 all enforce2d
velocity        bottom set 0 0 0
fix             3 bottom setforce 0 0 0
fix             4 top move linear 0 -0.05 0 units box
timestep        5e-9
{count}
thermo_style    custom step atoms ke v_nbonds f_3[2] cpu
thermo_modify   norm no
thermo          500
run             ${{nsteps}}
print           "NBONDS $(v_nbonds)"
"""

BONDS = {
    "bpm/rotational": "bond_style      bpm/rotational\n"
                      "bond_coeff      1 5e10 2e10 0 0 2337 4674 1 1 0 0 0 0",
    "hmadem/pfc": "bond_style      hmadem/pfc thickness 1.0\n"
                  "bond_coeff      1 5e10 2e10 2337 4674 0.6 0 0 0 0 0 {gn!r} {gs!r} 0",
}
#: the deck's disks: R = 0.127 mm, density/disc 2700 (unit thickness)
DISK_MASS = 2700.0 * math.pi * 0.127e-3 ** 2


def dashpots(zeta: float) -> dict:
    """gamma_n, gamma_s of a contact bond between two of the deck's disks at damping
    ratio zeta, as hmadem.lmp.coeffs gives them (m_eff = m / 2)."""
    meff = DISK_MASS / 2.0
    return {"gn": 2.0 * zeta * math.sqrt(meff * 5e10), "gs": 2.0 * zeta * math.sqrt(meff * 2e10)}

# intact bonds: bpm/rotational zeroes a broken bond's type; hmadem/pfc keeps it and counts
COUNT = {
    "bpm/rotational": "compute         nb all nbond/atom\n"
                      "compute         nbsum all reduce sum c_nb\n"
                      "variable        nbonds equal c_nbsum/2",
    "hmadem/pfc": "compute         brk all hmadem/pfc/breaks\n"
                  "variable        nbonds equal c_brk[1]",
}


SECTIONS = ("Pair", "Bond", "Neigh", "Comm", "Output", "Modify", "Other")


def parse_log(text: str) -> dict:
    loop = re.findall(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                      text, re.M)[-1]
    sec = {}
    for name in SECTIONS:
        m = re.findall(rf"^{name}\s+\|\s*([0-9.eE+-]+)?\s*\|\s*([0-9.eE+-]+)", text, re.M)
        if m:
            sec[name] = float(m[-1][1])
    nb = re.findall(r"^NBONDS ([0-9.]+)", text, re.M)
    builds = re.findall(r"^Neighbor list builds = (\d+)", text, re.M)
    return {"loop_s": float(loop[0]), "procs": int(loop[1]), "steps": int(loop[2]),
            "atoms": int(loop[3]), "nbonds_end": float(nb[-1]) if nb else float("nan"),
            "neighbor_builds": int(builds[-1]) if builds else None, "sections_s": sec}


def build_before(ref: str, work: Path) -> Path:
    """The plugin as it was at git commit ``ref`` (today's SOURCES and HEADERS, as they
    were there), compiled by this package's build, with this machine's flags, into a
    private cache under ``work``."""
    d = work / "before"
    d.mkdir(exist_ok=True, mode=0o700)
    for name in cache.SOURCES + cache.HEADERS:
        src = subprocess.run(["git", "-C", str(ROOT), "show", f"{ref}:src/hmadem/lmp/plugin/{name}"],
                             capture_output=True, text=True, check=True).stdout
        (d / name).write_text(src)
    with mock.patch.object(cache, "source_dir", lambda: d), \
            mock.patch.dict(os.environ, {"HMADEM_CACHE": str(d)}):
        return ensure_plugin()


def run_style(lmp: str, style: str, steps: int, work: Path, so: Path | None = None,
              zeta: float = 0.0) -> dict:
    """One serial run of the deck with ``style`` (a key of BONDS); ``so``: the plugin
    file; ``zeta``: the pfc bonds' damping ratio (:func:`dashpots`)."""
    load = plugin_load_command(so) if style == "hmadem/pfc" else ""
    tag = (style + (f"_{so.stem}" if so else "") + f"_z{zeta:g}").replace("/", "_")
    deck = work / f"in.{tag}"
    deck.write_text(DECK.format(load=load, bond=BONDS[style].format(**dashpots(zeta)),
                                count=COUNT[style]))
    log = work / f"log.{tag}"
    subprocess.run([lmp, "-in", str(deck), "-var", "nsteps", str(steps), "-log", str(log),
                    "-screen", "none", "-nocite"], check=True, cwd=work)
    return parse_log(log.read_text())


def unit(lmp: str) -> float:
    out = subprocess.run([str(BENCH / "unit"), lmp], capture_output=True, text=True, check=True).stdout
    return float(re.search(r"U = ([0-9.]+) s", out).group(1))


def measure(a) -> dict:
    """Every variant ``a.repeat`` times, interleaved; the fastest run of each is kept."""
    res = {}
    with tempfile.TemporaryDirectory() as d:
        variants = [] if a.no_bpm else [("bpm/rotational", "bpm/rotational", None, 0.0)]
        so_now = ensure_plugin()
        so_before = build_before(a.before, Path(d)) if a.before else None
        for zeta in a.damping:
            z = f" zeta={zeta:g}" if len(a.damping) > 1 or zeta else ""
            if so_before:
                variants.append((f"hmadem/pfc@{a.before}{z}", "hmadem/pfc", so_before, zeta))
            variants.append((f"hmadem/pfc{z}", "hmadem/pfc", so_now, zeta))
        for _ in range(a.repeat):
            for name, style, so, zeta in variants:
                r = run_style(a.lmp, style, a.steps, Path(d), so, zeta)
                if name not in res or r["loop_s"] < res[name]["loop_s"]:
                    res[name] = r
    for r in res.values():
        sec, nb = r["sections_s"], r["nbonds_end"]
        r["bond_ns_per_bond_step"] = 1e9 * sec.get("Bond", float("nan")) / (nb * r["steps"])
        r["loop_ms_per_step"] = 1e3 * r["loop_s"] / r["steps"]
        r["shares_pct"] = {k: 100 * v / r["loop_s"] for k, v in sec.items()}
    return res


def print_table(summary: dict) -> None:
    res, U = summary["styles"], summary["U_s"]
    p = next(r for name, r in res.items() if name != "bpm/rotational")
    print(f"{p['atoms']} disks, {p['nbonds_end']:.0f} bonds, {summary['steps']} steps, serial, "
          f"fastest of {summary['repeat']} interleaved runs per variant"
          + (f", U = {U:.1f} s" if U else "") + f"; load average {summary['load_before']:.2f} "
          f"before, {summary['load_after']:.2f} after; neighbour builds {p['neighbor_builds']}")
    print(f"{'variant':<30} {'Bond ns/bond-step':>18} {'loop s':>8} {'loop/U':>8} {'ms/step':>8} "
          + " ".join(f"{k + ' %':>8}" for k in ("Pair", "Bond", "Neigh", "Modify", "Other")))
    for name, r in res.items():
        sh = r["shares_pct"]
        print(f"{name:<30} {r['bond_ns_per_bond_step']:18.1f} {r['loop_s']:8.2f} "
              f"{(r['loop_s'] / U) if U else float('nan'):8.3f} {r['loop_ms_per_step']:8.3f} "
              + " ".join(f"{sh.get(k, 0.0):8.1f}" for k in ("Pair", "Bond", "Neigh", "Modify", "Other")))
    for name, rat in summary["ratios"].items():
        print(f"{name}: Bond time per bond-step pfc / bpm {rat['bond_time_ratio_pfc_over_bpm']:.3f} "
              f"(target <= 0.2), whole step bpm / pfc {rat['whole_step_speedup_bpm_over_pfc']:.2f}x "
              "(target >= 3)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--lmp", default=str(Path(sys.executable).parent / "lmp"))
    ap.add_argument("--repeat", type=int, default=2,
                    help="runs per variant, interleaved; the fastest of each is reported")
    ap.add_argument("--before", metavar="REF", help="also run the plugin of git commit REF")
    ap.add_argument("--no-unit", action="store_true", help="skip measuring U")
    ap.add_argument("--damping", type=float, nargs="+", default=[0.0], metavar="ZETA",
                    help="damping ratios of the pfc bonds' dashpots, one variant each (0: none)")
    ap.add_argument("--no-bpm", action="store_true", help="skip the bpm/rotational run (no ratios)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    load_before = os.getloadavg()[0]
    res = measure(a)
    U = None if a.no_unit else unit(a.lmp)
    b = res.get("bpm/rotational")
    ratios = {name: {"bond_time_ratio_pfc_over_bpm": r["bond_ns_per_bond_step"] / b["bond_ns_per_bond_step"],
                     "whole_step_speedup_bpm_over_pfc": b["loop_s"] / r["loop_s"]}
              for name, r in res.items() if b and name != "bpm/rotational"}
    p = next(r for name, r in res.items() if name != "bpm/rotational")
    summary = {"U_s": U, "steps": a.steps, "repeat": a.repeat, "damping": a.damping,
               "load_before": load_before, "load_after": os.getloadavg()[0], "atoms": p["atoms"],
               "bonds": p["nbonds_end"],
               "styles": res, "ratios": ratios}
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        print_table(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
