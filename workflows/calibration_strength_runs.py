#!/usr/bin/env python
"""One strength run of a bundled calibration's specimen at a chosen plate speed and bond
strength scale: how the bundled strengths of 16 Dec 2026 were made.

    python workflows/calibration_strength_runs.py OUTDIR MATERIAL S [--rate-m-s 0.0049]

Builds the specimen exactly as hmadem.calibrate does (build_model of a SinglePhase with the
bundled calibration's n_particles, radius and aspect; its stiffness scale; Sn and Ss
times S), compresses it to failure with protocols.uniaxial at --rate-m-s, and prints the
run as a calibration iteration (S, sigma_c, error, rate, quasi-static figures, bonds
broken at the peak), appended to OUTDIR/MATERIAL/iterations.jsonl. S is chosen by hand
from the runs before (sigma_c ~ linear in S where the splitting of the bonds sets it;
docs/reproduction.md, "Calibration at the models' size"), which saves the runs that
hmadem calibrate's regula falsi from S x 1 would make.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hmadem import protocols
from hmadem.assembly.build import AssembleOptions, default_density
from hmadem.calibrate import load_calibrations, single_phase_mixture
from hmadem.lmp.build import BuildOptions, SinglePhase, build_model
from hmadem.lmp.coeffs import CoeffOptions
from hmadem.materials import load_library
from hmadem.micro import MicroOptions, mixture_micro, scaled


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[1])
    ap.add_argument("outdir")
    ap.add_argument("material")
    ap.add_argument("strength_scale", type=float, help="S, on Sn and Ss")
    ap.add_argument("--rate-m-s", type=float, default=0.0049)
    args = ap.parse_args(argv)
    mat = load_library().material(args.material)
    cal = load_calibrations("bundled")[args.material]
    o, k, s = cal.options, cal.stiffness_scale, args.strength_scale
    mix = single_phase_mixture(mat)
    micro = scaled(mixture_micro(mix, MicroOptions(radius=o["radius_m"])), stiffness=k,
                   matrix=(1.0, s, 1.0), aggregate=(1.0, s, 1.0))
    source = SinglePhase(mat.kind, count=o["n_particles"], aspect=o["aspect"])
    build = BuildOptions(assembly=AssembleOptions(radius=o["radius_m"], density=default_density()),
                         coefficients=CoeffOptions(bond_model="bpm"), figure=False, overwrite=True)
    root = Path(args.outdir) / mat.name
    tag = f"s{s:g}-v{args.rate_m_s:g}"
    build_model(root / f"model-{tag}", source, mix, build, micro=micro, provenance={"calibration": True})
    u = protocols.uniaxial(root / f"model-{tag}", root / f"run-{tag}", overwrite=True, progress=False,
                           rate_m_s=args.rate_m_s)
    it = {"target": "compressive_strength", "stiffness_scale": k, "strength_scale": s,
          "shear_strength_scale": 1.0, "lever": "strength", "strength_pa": u.peak_stress_pa,
          "error": u.peak_stress_pa / mat.compressive_strength - 1.0, "strain_at_peak": u.strain_at_peak,
          "quasi_static": u.quasi_static, "imbalance_at_peak": u.imbalance_at_peak,
          "imbalance_instant_max": u.imbalance_instant_max, "rate_m_s": u.rate_m_s,
          "rejected_runs": [], "rejected": u.quasi_static is False,
          "broken_bonds_at_peak": dict(u.broken_bonds_at_peak or {}), "steps": u.steps,
          "run_time_s": u.run_time_s}
    print(json.dumps(it, default=float))
    with open(root / "iterations.jsonl", "a") as fh:
        fh.write(json.dumps(it, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
