"""What sets the HMA compressive strength: one lever at a time on the calibrated model.

    python workflows/pfc_strength_study.py CALIBRATIONS OUT [--mixture ac5_neat]
        [--variants as_calibrated interface_unbreakable ...] [--radius-mm 0.5]

CALIBRATIONS: pfc calibrations, "bundled" (src/hmadem/data/calibrations_pfc.json) or a
cache folder (OUT/cache of ``workflows/pfc_strength.py``, or of ``hmadem calibrate
--bond-model pfc``). Each variant changes ONE thing of the calibrated HMA model and
compresses it to failure; none is a calibration (Table 5 stays a prediction). The table
says which bonds broke by the peak, by type and mode, and the peak stress.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from hmadem.calibrate_pfc import PfcRunner
from hmadem.lmp.build import BuildOptions, build_micro
from hmadem.materials import load_library

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pfc_strength import COMPRESSION_RATE, MM, predict  # noqa: E402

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
    ap.add_argument("calibrations")
    ap.add_argument("out")
    ap.add_argument("--mixture", default="ac5_neat")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--radius-mm", type=float, default=0.5)
    args = ap.parse_args(argv)
    r = args.radius_mm * MM
    lib = load_library()
    mix = lib.mixture(args.mixture)
    micro, _ = build_micro(mix, BuildOptions.of(radius_m=r, bond_model="pfc"),
                           calibration=args.calibrations)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runner = PfcRunner(out, say=print)
    table = []
    for name in args.variants:
        change, kw = VARIANTS[name]
        row = predict(args.mixture, lib, runner, None, r, kw.get("rate_m_s", COMPRESSION_RATE),
                      micro=change(micro), tag=name)
        table.append({"variant": name, "peak_stress_pa": row["s_i_pa"],
                      "broken_at_peak": row["hma_broken_bonds_at_peak"],
                      "broken_by_mode_end": row["hma_broken_by_mode"],
                      "quasi_static": row["hma_quasi_static"], "rate_m_s": row["hma_rate_m_s"]})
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
