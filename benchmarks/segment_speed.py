"""Segmentation speed on binary-speckle scans at 16 px/mm (the real core scan's kind).

Prints the seconds to segment (a) a 25 x 50 mm window (the paper's) and (b) a whole
150 mm core, best of ``--repeat`` runs, after one warm-up (imports, caches). Issue 12
targets: <= 2 s and <= 15 s. Run: ``python benchmarks/segment_speed.py``.
"""

from __future__ import annotations

import argparse
import time


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    from hmadem.image.segment import segment
    from hmadem.image.synth import SynthParams, render_binary_speckle, synthesize

    cases = {
        "window 25 x 50 mm": SynthParams(width_mm=25, height_mm=50, target_fraction=0.47,
                                         px_per_mm=16, seed=args.seed),
        "core 150 mm": SynthParams(diameter_mm=150, target_fraction=0.47, px_per_mm=16,
                                   cut_edges=True, margin_mm=3.0, seed=args.seed),
    }
    for name, params in cases.items():
        t0 = time.perf_counter()
        sec = synthesize(params)
        img = render_binary_speckle(sec, seed=args.seed)
        t_make = time.perf_counter() - t0
        pm = segment(img, sec.m_per_px)  # warm-up
        t = _best(lambda: segment(img, sec.m_per_px), args.repeat)
        h, w = img.shape
        print(f"{name}: {w} x {h} px ({w * h / 1e6:.2f} Mpx), segment {t:.2f} s (best of "
              f"{args.repeat}); method {pm.method}, scale {pm.scale['feature_scale_mm']:.3f} mm, "
              f"V_i {pm.aggregate_fraction:.4f} (truth {sec.true_fraction:.4f}), confidence "
              f"{pm.confidence['figure']:.2f}; image made in {t_make:.1f} s")


if __name__ == "__main__":
    main()
