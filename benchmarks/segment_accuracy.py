"""Segmentation accuracy by kind of scan, over 40 seeds, against the known truth.

For each kind of :data:`hmadem.image.synth.SCAN_KINDS` prints the V_i error (r.m.s.
and worst), the phase-map error (share of specimen pixels labelled wrong, outline
included; mean and worst), the void-fraction error where there are voids, and the
confidence figure (mean and lowest) and how many seeds were warned about. These are
the rows of the table in docs/segmentation.md. Run:
``python benchmarks/segment_accuracy.py [--seeds 40] [--kind KIND] [--verbose]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    from hmadem.image.segment import LOW_CONFIDENCE, SegmentParams, segment
    from hmadem.image.synth import SCAN_KINDS, synthetic_scan

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--kind", choices=list(SCAN_KINDS), action="append")
    ap.add_argument("--verbose", action="store_true", help="one line per seed")
    args = ap.parse_args()
    print("| kind | method | V_i rms | V_i worst | map error mean | map error worst | "
          "void error rms | confidence mean | confidence lowest | warned | s per image |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for kind in args.kind or list(SCAN_KINDS):
        params = SegmentParams(phases=3) if kind == "grey_voids" else SegmentParams()
        rows, methods, t_seg = [], set(), 0.0
        for seed in range(args.seeds):
            img, truth = synthetic_scan(kind, seed)
            t0 = time.perf_counter()
            pm = segment(img, truth.m_per_px, params)
            t_seg += time.perf_counter() - t0
            methods.add(pm.method)
            spec = truth.labels > 0
            row = (pm.aggregate_fraction - truth.true_fraction,
                   np.count_nonzero(pm.labels != truth.labels) / np.count_nonzero(spec),
                   pm.void_fraction - truth.void_fraction, pm.confidence["figure"])
            rows.append(row)
            if args.verbose:
                print(f"  {kind} seed {seed}: dV_i {row[0]:+.4f} map {row[1]:.4f} dvoid {row[2]:+.4f} "
                      f"confidence {row[3]:.2f} spread {pm.confidence['vi_spread']:.3f} "
                      f"D {pm.confidence['separation_d']:.2f}")
        a = np.array(rows)
        void = f"{np.sqrt(np.mean(a[:, 2] ** 2)):.4f}" if kind == "grey_voids" else "-"
        print(f"| {kind} | {'/'.join(sorted(methods))} | {np.sqrt(np.mean(a[:, 0] ** 2)):.4f} | "
              f"{np.abs(a[:, 0]).max():.4f} | {a[:, 1].mean():.4f} | {a[:, 1].max():.4f} | {void} | "
              f"{a[:, 3].mean():.2f} | {a[:, 3].min():.2f} | {int((a[:, 3] < LOW_CONFIDENCE).sum())}/"
              f"{len(a)} | {t_seg / len(a):.2f} |", flush=True)


if __name__ == "__main__":
    main()
