"""``hmadem synth``: a synthetic section with a known aggregate fraction."""

from __future__ import annotations

import argparse

from ..errors import InputError
from ..image.gradation import TABLE1_HMA, Gradation
from ..image.io import write_png
from ..image.synth import SynthParams, make_scan_like, render_kind, synthesize
from ..io import atomic_dir, check_output_dir, write_json
from ._common import emit_json

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "synth",
        help="make a synthetic section (ground truth for segmentation)",
        description=(
            "Pack random convex stones, sized by a gradation, into a rectangle or a disk "
            "until an aggregate area fraction is reached. Writes section.png (grey "
            "rendering: light stones, dark matrix), labels.png (0 outside, 1 matrix, "
            "2 aggregate), truth.json, and with --scan-like scan.png (a noisy colour "
            "rendering for testing segmentation)."
        ),
    )
    shape = p.add_argument_group("shape (a rectangle, default 25 x 50 mm, or a disk)")
    shape.add_argument("--width-mm", type=float, help="rectangle width, mm (default 25)")
    shape.add_argument("--height-mm", type=float, help="rectangle height, mm (default 50)")
    shape.add_argument("--diameter-mm", type=float, help="disk diameter, mm (instead of width/height)")
    p.add_argument("--fraction", type=float, default=0.5,
                   help="target aggregate area fraction (0-0.75; default 0.5)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--px-per-mm", type=float, default=10.0, help="resolution, px per mm (default 10)")
    p.add_argument("--gradation", metavar="FILE",
                   help="sieve table (CSV or TOML: sieve_mm, percent_passing); default Table 1 HMA")
    p.add_argument("--min-size-mm", type=float, default=2.0,
                   help="smallest stone, equivalent diameter in mm (default 2.0; finer is matrix)")
    p.add_argument("--gap-mm", type=float, default=0.2, help="least gap between stones, mm (default 0.2)")
    p.add_argument("--noise", type=float, default=0.0, help="Gaussian noise std on section.png, grey levels")
    p.add_argument("--scan-like", action="store_true",
                   help="also write scan.png, a realistic noisy colour rendering")
    p.add_argument("--kind", choices=("scan", "binary_speckle", "colour_uneven", "grey_voids"),
                   help="with --scan-like: the kind of scan (default scan; see "
                        "hmadem.image.synth.SCAN_KINDS); grey_voids also cuts air voids "
                        "(label 3) into labels.png")
    p.add_argument("--background", choices=("dark", "light"), default="dark",
                   help="background of scan.png around a disk (default dark)")
    p.add_argument("-o", "--out", required=True, metavar="OUTDIR", help="output folder (must not exist)")
    p.add_argument("--overwrite", action="store_true", help="replace OUTDIR if it exists")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run)


_OWN = ("section.png", "labels.png", "truth.json", "scan.png")


def run(args: argparse.Namespace) -> int:
    check_output_dir(args.out, overwrite=args.overwrite, owned=_OWN, inputs=[args.gradation])
    gradation = Gradation.from_table(args.gradation) if args.gradation else TABLE1_HMA
    params = SynthParams(
        width_mm=args.width_mm, height_mm=args.height_mm, diameter_mm=args.diameter_mm,
        target_fraction=args.fraction, gradation=gradation, min_size_mm=args.min_size_mm,
        gap_mm=args.gap_mm, px_per_mm=args.px_per_mm, noise_grey=args.noise, seed=args.seed,
    )
    if args.kind is not None and not args.scan_like:
        raise InputError("--kind needs --scan-like")
    section = synthesize(params)
    scan = None
    if args.scan_like and args.kind not in (None, "scan"):
        scan, section = render_kind(section, args.kind, seed=args.seed)
    elif args.scan_like:
        scan = make_scan_like(section, seed=args.seed, background=args.background)
    truth = section.to_dict(polygons=True)
    files = ["section.png", "labels.png", "truth.json"] + (["scan.png"] if scan is not None else [])
    with atomic_dir(args.out, overwrite=args.overwrite, owned=_OWN, inputs=[args.gradation]) as tmp:
        write_png(tmp / "section.png", section.image)
        write_png(tmp / "labels.png", section.labels)
        if scan is not None:
            write_png(tmp / "scan.png", scan)
        write_json(tmp / "truth.json", truth)
    if args.json:
        emit_json({
            "true_aggregate_fraction": section.true_fraction,
            "true_void_fraction": section.void_fraction,
            "target_aggregate_fraction": params.target_fraction,
            "n_aggregates": section.n_stones,
            "mm_per_px": section.mm_per_px,
            "width_px": int(section.labels.shape[1]),
            "height_px": int(section.labels.shape[0]),
            "seed": params.seed,
            "outdir": str(args.out),
            "files": files,
        })
    else:
        print(f"wrote {args.out}: {section.n_stones} stones, aggregate fraction "
              f"{section.true_fraction:.4f} (target {params.target_fraction:g})")
    return 0
