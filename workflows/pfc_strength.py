"""Calibrate the phases and the interface of each paper mixture with hmadem's PFC bonds
(bond_model "pfc") against the LAB's single-phase tests, then PREDICT the HMA
compressive strength of Table 5 (nothing here is fitted to Tables 4 or 5).

    python workflows/pfc_strength.py OUT [--radius-mm 0.5] [--mixtures ac5_neat ...]

At the radius the mixture models use (default R = 0.5 mm), per mixture:

1. matrix stiffness: the hexagonal lattice's closed form (E_lattice = 2 sqrt(3) Kn (Kn + Ks)
   / (t (3 Kn + Ks)), Kn = E t, Ks = G t from Eqs. 9-12), checked by a 150-microstrain
   modulus run of a 25 x 50 mm matrix specimen and corrected once if it is off by > 2 %;
2. matrix tensile strength sigma_t (Table 2): a direct-tension dogbone (Sect. 3.4.2,
   Eq. 4) moves the common strength factor (Sn and Ss);
3. matrix compressive strength sigma_c (Table 2): the 25 x 50 mm specimen in compression
   moves Ss alone;
4. interface bond strength sigma_b (Table 2): the dogbone with a limestone block across
   its neck moves the interface's sigma_pt and tau_po;
5. the HMA model (the reproduction's seeded 25 x 50 mm section) compressed to failure:
   S_i, and S_c by Eq. 22, beside the measured ICS, with the broken bonds by type and
   mode at the peak.

Writes OUT/pfc_strength.json and prints a table. SI inside; kPa/MPa in the printout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from hmadem import protocols
from hmadem.assembly import single_phase
from hmadem.lmp.folder import write_model
from hmadem.assembly.build import assemble, density_from_micro
from hmadem.assembly.tension import dogbone
from hmadem.calibrate import single_phase_mixture
from hmadem.correction import corrected_strength
from hmadem.image.synth import SynthParams, synthesize
from hmadem.lmp.coeffs import CoeffOptions
from hmadem.materials import load_library
from hmadem.micro import MicroOptions, mixture_micro, scaled

MM = 1e-3
#: Table 5's measured ICS, Pa (what the model predicts; never an input)
MEASURED_ICS_PA = {"ac5_neat": 5022e3, "ac5_cnf1_5": 6561e3, "ac5_cnf6_5": 4424e3}
COMPRESSION_RATE = 0.0125  # m/s, the reproduction's
MODULUS_RATE = 0.0025  # m/s: half the default, whose imbalance is near the 2 % limit here
PFC = CoeffOptions(bond_model="pfc")


def lattice_stiffness_scale(material) -> float:
    """E / E_lattice of a hexagonal lattice of Eq. 11's springs (contact bonds only)."""
    e, g = material.elastic_modulus, material.elastic_modulus / (2 * (1 + material.poisson_ratio))
    return 1.0 / (2 * math.sqrt(3) * (e + g) / (3 * e + g))


class Runner:
    def __init__(self, out: Path, radius: float):
        self.out, self.r, self.n = out, radius, 0
        self.log: list[dict] = []

    def run(self, tag: str, asm, mixture, micro, protocol: str, **kw):
        self.n += 1
        d = self.out / f"{self.n:02d}-{tag}"
        from dataclasses import replace

        asm = replace(asm, density=density_from_micro(micro))
        write_model(d / "model", asm, micro, {"workflow": "pfc_strength", "tag": tag},
                    mixture=mixture, coeff_options=PFC, figure=False, overwrite=True)
        t0 = time.perf_counter()
        res = getattr(protocols, protocol)(d / "model", d / "run", overwrite=True,
                                           progress=False, **kw)
        rec = {"tag": tag, "protocol": protocol, "wall_s": time.perf_counter() - t0,
               "peak_stress_pa": res.peak_stress_pa, "modulus_pa": res.modulus_pa,
               "quasi_static": res.quasi_static, "imbalance_at_peak": res.imbalance_at_peak,
               "broken_bonds": dict(res.broken_bonds),
               "broken_bonds_at_peak": dict(res.broken_bonds_at_peak),
               "broken_by_mode": res.extra.get("broken_bonds_by_mode"), "run_dir": str(d / "run")}
        self.log.append(rec)
        print(f"  {tag}: peak {(res.peak_stress_pa or 0) / 1e3:.1f} kPa, E "
              f"{(res.modulus_pa or 0) / 1e6:.1f} MPa, qs {res.quasi_static}, "
              f"{rec['wall_s']:.0f} s", flush=True)
        return res


def calibrate_mixture(name: str, lib, runner: Runner, width: float, height: float) -> dict:
    mix = lib.mixture(name)
    r = runner.r
    mat, agg = mix.matrix, mix.aggregate
    one = single_phase_mixture(mat)
    micro1 = mixture_micro(one, MicroOptions(radius=r))
    rect = single_phase("matrix", width, height, r)
    bone = dogbone(25 * MM, r)

    # 1. stiffness
    k = lattice_stiffness_scale(mat)
    res = runner.run(f"{name}-modulus", rect, one, scaled(micro1, matrix=(k, 1, 1), aggregate=(k, 1, 1)),
                     "modulus", rate_m_s=MODULUS_RATE)
    e_err = res.modulus_pa / mat.elastic_modulus - 1
    if abs(e_err) > 0.02:
        k /= 1 + e_err
        res = runner.run(f"{name}-modulus-2", rect, one,
                         scaled(micro1, matrix=(k, 1, 1), aggregate=(k, 1, 1)), "modulus",
                         rate_m_s=MODULUS_RATE)
        e_err = res.modulus_pa / mat.elastic_modulus - 1

    # 2. tensile strength: the common strength factor a
    a, b = 1.0, 1.0
    for it in range(3):
        res = runner.run(f"{name}-tension-{it + 1}", bone, one,
                         scaled(micro1, matrix=(k, a, b), aggregate=(k, a, b)), "tension")
        t_err = res.peak_stress_pa / mat.tensile_strength - 1
        if abs(t_err) <= 0.05 or it == 2:  # the factor kept is always a tested one
            break
        a /= 1 + t_err
    # 3. compressive strength: Ss alone (log secant)
    hist = []
    for it in range(4):
        res = runner.run(f"{name}-compression-{it + 1}", rect, one,
                         scaled(micro1, matrix=(k, a, b), aggregate=(k, a, b)), "uniaxial",
                         rate_m_s=COMPRESSION_RATE)
        c_err = res.peak_stress_pa / mat.compressive_strength - 1
        hist.append((b, res.peak_stress_pa))
        if abs(c_err) <= 0.05:
            break
        if it == 3 or (len(hist) >= 2 and hist[-1][1] == hist[-2][1]):
            # not matched, or Ss does not move sigma_c (a tension-governed lattice):
            # keep the closest tested factor
            b, s_best = min(hist, key=lambda h: abs(h[1] / mat.compressive_strength - 1))
            c_err = s_best / mat.compressive_strength - 1
            break
        if len(hist) >= 2 and hist[-1][1] != hist[-2][1] and hist[-1][0] != hist[-2][0]:
            (b1, s1), (b2, s2) = hist[-2], hist[-1]
            slope = math.log(s2 / s1) / math.log(b2 / b1)
            slope = min(max(slope, 0.2), 2.0)
        else:
            slope = 1.0
        b *= (mat.compressive_strength / res.peak_stress_pa) ** (1 / slope)
        b = min(max(b, 0.05), 20.0)

    # 4. interface: its own strength factor c against the bond test
    micro2 = mixture_micro(mix, MicroOptions(radius=r))
    ka = lattice_stiffness_scale(agg)
    block = dogbone(25 * MM, r, insert=True)
    target_b = mix.interface.bond_strength
    c = 1.0
    for it in range(3):
        res = runner.run(f"{name}-bond-{it + 1}", block, mix,
                         scaled(micro2, matrix=(k, a, b), aggregate=(ka, 1, 1), interface_strength=c),
                         "tension")
        i_err = res.peak_stress_pa / target_b - 1
        if abs(i_err) <= 0.05 or it == 2:
            break
        c /= 1 + i_err

    # 5. the HMA prediction
    sec = synthesize(SynthParams(width_mm=width / MM, height_mm=height / MM, target_fraction=0.5,
                                 seed=1, min_size_mm=2.0))
    hma = assemble(sec.labels, sec.m_per_px, radius=r)
    res = runner.run(f"{name}-hma", hma, mix,
                     scaled(micro2, matrix=(k, a, b), aggregate=(ka, 1, 1), interface_strength=c),
                     "uniaxial", rate_m_s=COMPRESSION_RATE)
    v_i = hma.meta["aggregate_fraction"]
    s_c = float(corrected_strength(res.peak_stress_pa, v_i))
    return {"mixture": name, "radius_m": r, "stiffness_scale": k, "modulus_error": e_err,
            "strength_scale": a, "tension_error": t_err, "shear_strength_scale": b,
            "compression_error": c_err, "aggregate_stiffness_scale": ka,
            "interface_strength_scale": c, "bond_error": i_err, "v_i": v_i,
            "s_i_pa": res.peak_stress_pa, "s_c_pa": s_c,
            "measured_ics_pa": MEASURED_ICS_PA[name],
            "s_c_vs_measured": s_c / MEASURED_ICS_PA[name] - 1,
            "hma_quasi_static": res.quasi_static, "hma_imbalance_at_peak": res.imbalance_at_peak,
            "hma_broken_at_peak": dict(res.broken_bonds_at_peak),
            "hma_broken_by_mode_end": res.extra.get("broken_bonds_by_mode")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--radius-mm", type=float, default=0.5)
    ap.add_argument("--mixtures", nargs="+", default=list(MEASURED_ICS_PA))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lib = load_library()
    runner = Runner(out, args.radius_mm * MM)
    rows = []
    t0 = time.perf_counter()
    for name in args.mixtures:
        print(f"{name}:", flush=True)
        rows.append(calibrate_mixture(name, lib, runner, 25 * MM, 50 * MM))
        (out / "pfc_strength.json").write_text(json.dumps(
            {"rows": rows, "runs": runner.log, "wall_s": time.perf_counter() - t0}, indent=1,
            default=str))
    print(f"\n{'mixture':12s} {'E err':>7s} {'st err':>7s} {'sc err':>7s} {'sb err':>7s} "
          f"{'S_i kPa':>8s} {'S_c kPa':>8s} {'ICS kPa':>8s} {'diff':>7s}")
    for r in rows:
        print(f"{r['mixture']:12s} {100 * r['modulus_error']:+6.1f}% {100 * r['tension_error']:+6.1f}% "
              f"{100 * r['compression_error']:+6.1f}% {100 * r['bond_error']:+6.1f}% "
              f"{r['s_i_pa'] / 1e3:8.0f} {r['s_c_pa'] / 1e3:8.0f} {r['measured_ics_pa'] / 1e3:8.0f} "
              f"{100 * r['s_c_vs_measured']:+6.1f}%")
    print(f"wall {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
