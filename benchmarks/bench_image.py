"""Time the image stage: synthesise, render as a scan, segment, measure.

Two cases: the paper's 25 x 50 mm window (its DEM disks have R = 0.127 mm, so the
window is imaged at 20 px/mm here, 0.05 mm/px) and a whole 150 mm gyratory slice at
10 px/mm. Prints wall times and the segmentation's fraction error; nothing else.

    python benchmarks/bench_image.py [--repeat N]
"""

from __future__ import annotations

import argparse
import dataclasses
import time


def _timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per case (best time shown)")
    args = parser.parse_args()

    from hmadem.image import SynthParams, make_scan_like, measure, segment, synthesize

    cases = [
        ("25 x 50 mm window, 20 px/mm", SynthParams(width_mm=25, height_mm=50, px_per_mm=20)),
        ("150 mm disk, 10 px/mm", SynthParams(diameter_mm=150, px_per_mm=10)),
    ]
    print(f"{'case':30s} {'pixels':>10s} {'stones':>6s} {'synth':>7s} {'scan':>7s} "
          f"{'segment':>8s} {'measure':>8s} {'total':>7s}  {'truth':>6s} {'found':>6s} {'error':>7s}")
    for name, base in cases:
        best = None
        for k in range(args.repeat):
            p = dataclasses.replace(base, seed=k)
            section, t_syn = _timed(synthesize, p)
            scan, t_scan = _timed(make_scan_like, section, seed=k)
            pm, t_seg = _timed(segment, scan, section.m_per_px)
            res, t_mea = _timed(measure, pm)
            row = (t_syn, t_scan, t_seg, t_mea, section, res)
            if best is None or sum(row[:4]) < sum(best[:4]):
                best = row
        t_syn, t_scan, t_seg, t_mea, section, res = best
        err = res.aggregate_fraction - section.true_fraction
        print(f"{name:30s} {section.labels.size:>10,d} {section.n_stones:>6d} {t_syn:7.2f} {t_scan:7.2f} "
              f"{t_seg:8.2f} {t_mea:8.2f} {t_syn + t_seg + t_mea:7.2f}  {section.true_fraction:6.3f} "
              f"{res.aggregate_fraction:6.3f} {err:+7.4f}")
    print("times in s (best of runs); total = synth + segment + measure (scan rendering excluded)")


if __name__ == "__main__":
    main()
