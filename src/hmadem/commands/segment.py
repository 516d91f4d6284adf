"""``hmadem segment``: a section image -> phase map, measurements and pictures."""

from __future__ import annotations

import argparse

from ..errors import InputError
from ..image.figures import phase_map_rgb, plot_phase_map
from ..image.gradation import TABLE1_HMA, Gradation
from ..image.io import Scale, crop_window, file_sha256, read_section, write_png
from ..image.measure import measure
from ..image.segment import SegmentParams, phase_map_from_mask, segment
from ..io import atomic_dir, check_output_dir, write_json
from ..units import MM
from ._common import emit_json

__all__ = ["register", "run"]


def _threshold(text: str):
    if text in ("auto", "otsu"):
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"threshold must be 'auto', 'otsu' or a number in (0, 1), got {text!r}") from None


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "segment",
        help="segment a section image into matrix and aggregate, and measure it",
        description=(
            "Segment a scanned section into outside (0), matrix (1), aggregate (2) and, with "
            "--phases 3, air voids (3), and measure it. The method (tone or texture) and its "
            "scale are chosen from the image unless given; the result reports why it took "
            "the phase it took for the aggregate (polarity_evidence) and a confidence figure "
            "(0-1, with a warning below 0.5). Writes phase_map.png (colour), labels.png "
            "(0/1/2/3), measurements.json, aggregates.csv, size_distribution.csv and overlay.png."
        ),
    )
    p.add_argument("image", help="section image (PNG, JPEG, TIFF; grey or colour, 8/16 bit)")
    scale = p.add_argument_group("scale (exactly one)")
    scale.add_argument("--mm-per-px", type=float, help="image scale, mm per pixel")
    scale.add_argument("--dpi", type=float, help="scan resolution, dots per inch")
    scale.add_argument("--width-mm", type=float, help="physical width of the whole image, mm")
    scale.add_argument("--height-mm", type=float, help="physical height of the whole image, mm")
    p.add_argument("--window", type=float, nargs=4, metavar=("X", "Y", "W", "H"),
                   help="analyse only this window, mm from the image's top-left corner "
                        "(e.g. the paper's 25 x 50 mm)")
    seg = p.add_argument_group(
        "segmentation (defaults: those of hmadem.image.segment.SegmentParams, which suit a "
        "sawn, scanned HMA face)")
    seg.add_argument("--method", choices=("auto", "tone", "texture"),
                     help="tone (threshold intensity), texture (local mean at a scale read off "
                          "the speckle: binary or speckled scans) or auto (default: from the "
                          "image's speckle share)")
    seg.add_argument("--scale-mm", type=float,
                     help="texture feature scale, Gaussian sigma in mm (default: from the image)")
    seg.add_argument("--phases", type=int, choices=(2, 3),
                     help="2 (matrix, aggregate; default) or 3 (also air voids, the darkest phase)")
    seg.add_argument("--min-void-mm", type=float,
                     help="smallest air void, equivalent diameter in mm (default 0.5)")
    seg.add_argument("--channel", choices=("gray", "L", "V", "R", "G", "B", "S"),
                     help="intensity to threshold (default gray)")
    seg.add_argument("--threshold", type=_threshold,
                     help="'auto' (default), 'otsu' or a fraction of the dynamic range")
    seg.add_argument("--polarity", choices=("lighter", "darker", "auto"),
                     help="aggregate lighter or darker than the matrix, or auto (default: "
                          "from the geometry: stones are compact blobs, the matrix the network)")
    seg.add_argument("--median-px", type=int, help="median filter aperture, px (odd; 0 off; default 3)")
    seg.add_argument("--no-flatten", dest="flatten", action="store_false", default=None,
                     help="no illumination (vignetting) correction")
    seg.add_argument("--flatten-degree", type=int, help="degree of the illumination fit (default 2)")
    seg.add_argument("--open-mm", type=float, help="opening radius, mm (default 0: off)")
    seg.add_argument("--close-mm", type=float, help="closing radius, mm (default 0: off)")
    seg.add_argument("--no-fill-holes", dest="fill_holes", action="store_false", default=None,
                     help="keep holes inside stones")
    seg.add_argument("--min-size-mm", type=float,
                     help="smallest aggregate, equivalent diameter in mm (default 2.0: finer is matrix)")
    seg.add_argument("--split-touching", action="store_true", default=None,
                     help="split touching stones (watershed)")
    seg.add_argument("--specimen", choices=("auto", "none", "circle", "hull"),
                     help="how to find the specimen's edge (default auto)")
    mask = p.add_argument_group("already segmented")
    mask.add_argument("--mask", action="store_true",
                      help="IMAGE is a mask (binary 0/1, 0/255 or labels 0/1/2): measure it as is")
    mask.add_argument("--aggregate-value", type=float, help="mask value of aggregate pixels")
    mask.add_argument("--outside-value", type=float, help="mask value of pixels outside the specimen")
    p.add_argument("--gradation", metavar="FILE",
                   help="sieve table (CSV/TOML) to compare the size distribution with; default Table 1 HMA")
    p.add_argument("--max-megapixels", type=float,
                   help="refuse images larger than this before decoding them (default 150, or "
                        "HMADEM_MAX_IMAGE_PIXELS)")
    p.add_argument("-o", "--out", required=True, metavar="OUTDIR", help="output folder (must not exist)")
    p.add_argument("--overwrite", action="store_true", help="replace OUTDIR if it exists")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    if (args.aggregate_value is not None or args.outside_value is not None) and not args.mask:
        raise InputError("--aggregate-value/--outside-value need --mask")
    image_path = Path(args.image)
    own = ("phase_map.png", "labels.png", "measurements.json", "aggregates.csv",
           "size_distribution.csv", "overlay.png")
    inputs = [image_path, args.gradation]
    check_output_dir(args.out, overwrite=args.overwrite, owned=own, inputs=inputs)
    if args.max_megapixels is not None and not args.max_megapixels > 0:
        raise InputError(f"--max-megapixels must be > 0, got {args.max_megapixels!r}")
    image = read_section(image_path, max_pixels=None if args.max_megapixels is None
                         else max(1, int(args.max_megapixels * 1e6)))
    scale = Scale.resolve(image.shape, mm_per_px=args.mm_per_px, dpi=args.dpi,
                          width_mm=args.width_mm, height_mm=args.height_mm)
    m_per_px = scale.m_per_px
    if args.window:
        image = crop_window(image, m_per_px, *args.window)
    gradation = Gradation.from_table(args.gradation) if args.gradation else TABLE1_HMA

    if args.mask:
        phase_map = phase_map_from_mask(image, m_per_px, aggregate_value=args.aggregate_value,
                                        outside_value=args.outside_value)
        min_size_m = (2.0 if args.min_size_mm is None else args.min_size_mm) * MM
    else:
        given = {
            "channel": args.channel, "median_px": args.median_px, "flatten": args.flatten,
            "flatten_degree": args.flatten_degree, "threshold": args.threshold,
            "polarity": args.polarity, "open_mm": args.open_mm, "close_mm": args.close_mm,
            "fill_holes": args.fill_holes, "min_aggregate_size_mm": args.min_size_mm,
            "split_touching": args.split_touching, "specimen_mask": args.specimen,
            "method": args.method, "scale_mm": args.scale_mm, "phases": args.phases,
            "min_void_size_mm": args.min_void_mm,
        }
        params = SegmentParams(**{k: v for k, v in given.items() if v is not None})
        phase_map = segment(image, m_per_px, params)
        min_size_m = None
    result = measure(phase_map, gradation=gradation, min_size_m=min_size_m)
    summary = result.to_dict()
    record = {
        "input": {
            "image": str(image_path),
            "sha256": file_sha256(image_path),
            "window_mm": dict(zip(("x", "y", "width", "height"), args.window)) if args.window else None,
            "width_px": int(phase_map.shape[1]),
            "height_px": int(phase_map.shape[0]),
            "scale": scale.to_dict(),
        },
        "segmentation": phase_map.to_dict(),
        "gradation": gradation.to_dict(),
        "measurements": summary,
    }
    files = list(own)
    with atomic_dir(args.out, overwrite=args.overwrite, owned=own, inputs=inputs) as tmp:
        write_png(tmp / "phase_map.png", phase_map_rgb(phase_map))
        write_png(tmp / "labels.png", phase_map.labels)
        write_json(tmp / "measurements.json", record)
        result.aggregates.to_csv(tmp / "aggregates.csv", index=False, float_format="%.6g")
        result.size_distribution.to_csv(tmp / "size_distribution.csv", index=False, float_format="%.6g")
        plot_phase_map(image if not args.mask else None, phase_map, tmp / "overlay.png",
                       title=image_path.name)
    conf = phase_map.confidence or {}
    for w in phase_map.warnings:
        print(f"hmadem segment: warning: {w}", file=sys.stderr)
    if args.json:
        emit_json({
            "aggregate_fraction": result.aggregate_fraction,
            "void_fraction": phase_map.void_fraction,
            "n_aggregates": result.n_aggregates,
            "specimen_area_mm2": summary["specimen_area_mm2"],
            "aggregate_area_mm2": summary["aggregate_area_mm2"],
            "mm_per_px": scale.mm_per_px,
            "method": phase_map.method,
            "scale": phase_map.scale,
            "feature_scale_mm": (phase_map.scale or {}).get("feature_scale_mm"),
            "threshold": phase_map.threshold,
            "polarity": phase_map.polarity,
            "polarity_evidence": phase_map.polarity_evidence,
            "confidence": conf.get("figure"),
            "confidence_details": conf or None,
            "warnings": list(phase_map.warnings),
            "outdir": str(args.out),
            "files": files,
        })
    else:
        extra = f", confidence {conf['figure']:.2f}" if conf else ""
        print(f"wrote {args.out}: aggregate fraction {result.aggregate_fraction:.4f}, "
              f"{result.n_aggregates} aggregates ({phase_map.method or 'mask'}{extra})")
    return 0
