"""What sets the HMA compressive strength: one lever at a time on the calibrated model.

    python workflows/pfc_strength_study.py CALIBRATED_DIR OUT [--mixture ac5_neat]
        [--variants as_calibrated interface_unbreakable ...]

CALIBRATED_DIR is the OUT of ``workflows/pfc_strength.py`` (its pfc_strength.json gives
the calibrated factors). Each variant changes ONE thing of the calibrated HMA model and
compresses it to failure; none is a calibration (Table 5 stays a prediction). The table
says which bonds broke by the peak, by type and mode, and the peak stress.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from hmadem.assembly.build import assemble
from hmadem.image.synth import SynthParams, synthesize
from hmadem.materials import load_library
from hmadem.micro import MicroOptions, mixture_micro, scaled

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pfc_strength import COMPRESSION_RATE, MM, Runner  # noqa: E402

BIG = 1e6  #: strength multiplier that no load reaches


def _itf(m, **kw):
    return replace(m, interface=replace(m.interface, **kw))


def _mat(m, **kw):
    return replace(m, matrix=replace(m.matrix, **kw))


VARIANTS = {
    "as_calibrated": (lambda m: m, {}),
    "interface_unbreakable": (lambda m: _itf(m, sigma_pt=m.interface.sigma_pt * BIG,
                                             tau_po=m.interface.tau_po * BIG), {}),
    "interface_half_width_beam": (lambda m: _itf(m, radius_multiplier=0.5), {}),
    "matrix_unbreakable": (lambda m: _mat(m, sn=m.matrix.sn * BIG, ss=m.matrix.ss * BIG), {}),
    "friction_x2": (lambda m: _mat(_itf(m, mu=2 * m.interface.mu), mu=2 * m.matrix.mu), {}),
    "rate_0.05_m_s": (lambda m: m, {"rate_m_s": 0.05}),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("calibrated")
    ap.add_argument("out")
    ap.add_argument("--mixture", default="ac5_neat")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = ap.parse_args(argv)
    rows = {r["mixture"]: r for r in
            json.loads((Path(args.calibrated) / "pfc_strength.json").read_text())["rows"]}
    cal = rows[args.mixture]
    r = cal["radius_m"]
    mix = load_library().mixture(args.mixture)
    micro = scaled(mixture_micro(mix, MicroOptions(radius=r)),
                   matrix=(cal["stiffness_scale"], cal["strength_scale"], cal["shear_strength_scale"]),
                   aggregate=(cal["aggregate_stiffness_scale"], 1, 1),
                   interface_strength=cal["interface_strength_scale"])
    sec = synthesize(SynthParams(width_mm=25, height_mm=50, target_fraction=0.5, seed=1,
                                 min_size_mm=2.0))
    hma = assemble(sec.labels, sec.m_per_px, radius=r)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runner = Runner(out, r)
    table = []
    for name in args.variants:
        change, kw = VARIANTS[name]
        kw = {"rate_m_s": COMPRESSION_RATE, **kw}
        res = runner.run(f"{args.mixture}-{name}", hma, mix, change(micro), "uniaxial", **kw)
        table.append({"variant": name, "peak_stress_pa": res.peak_stress_pa,
                      "broken_at_peak": dict(res.broken_bonds_at_peak),
                      "broken_by_mode_end": res.extra.get("broken_bonds_by_mode"),
                      "quasi_static": res.quasi_static})
        (out / "study.json").write_text(json.dumps({"mixture": args.mixture, "rows": table},
                                                    indent=1))
    print(f"\n{'variant':28s} {'peak MPa':>9s} {'broken at peak (agg/mat/itf)':>30s}")
    for t in table:
        b = t["broken_at_peak"]
        print(f"{t['variant']:28s} {t['peak_stress_pa'] / 1e6:9.3f} "
              f"{b.get('aggregate', 0):>10d}/{b.get('matrix', 0)}/{b.get('interface', 0)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
