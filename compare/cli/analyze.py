"""``crackscale analyze``: crack network, L_c, clusters and N of micrographs (crackvision)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

#: crackvision.measure's PACKING_AREAS and DEFAULT_PACKING_AREA, spelled out so that
#: building the parser does not import crackvision (tests/test_vision_cli.py checks).
PACKING_AREAS = ("cells", "solid", "outline")
DEFAULT_PACKING_AREA = "cells"

HELP = "crack network, L_c, clusters and N of micrographs (crackvision)"

DESCRIPTION = """\
Find the packing and its crack network in each micrograph (TIFF, PNG, JPEG), measure
the total crack length L_c (packing boundary included), the clusters the network
encloses, and the characteristic cluster size (model.md section 6)

    N = 2 sqrt(3) pi eta Rp^4 / (L_c^2 R^2)

with its first-order uncertainty, also N from the mean cluster area. R and Rp are the
imaged bead and packing radii unless --wet-bead-radius / --packing-radius are given.

The pixel size comes from --pixel-size or the image metadata (OME-TIFF, ImageJ, TIFF
resolution tags). Without one, results are in pixels only; --bead-radius and
--packing-radius (micrometres) then need --pixel-size.

Many images are analysed in worker processes (--workers; default every core for more
than 3 images) with a progress bar; the results come in the order given. A file that
cannot be analysed is reported as 'error: FILE: message' on stderr, the others go on,
and the exit status is then 2.

Time-lapse stacks (multi-page TIFF, ImageJ hyperstack, OME-TIFF with a T axis) are
found by their metadata and analysed frame by frame; --stack forces that reading (a
single image is then a one-frame series). With --out they write
DIR/<stem>_timeseries.csv (frame, time_s from the metadata, L_c, clusters, N, solid
area), DIR/<stem>_timeseries.png (L_c, N and the cluster count against time) and
DIR/<stem>_contact_sheet.png (overlays of chosen frames). A stack along another axis
(a z-stack, channels) is refused unless that axis is named with --stack-axis.
'crackscale timeseries' draws such a table beside a DEM trajectory.

TIFF resolution tags of 72 or 96 dpi are an image editor's default, not a scale: they
are ignored (with a warning) unless --trust-resolution-tags is given.

Photographs with the apparatus in view (cell frame, clamps, background): a packing
found touching the frame edge, or with a large smooth part, is looked for again as a
compact packing amid the clutter; warnings on stderr say when the reading still
looks wrong. --roi, --packing-circle or --mask say where the packing is; the overlay
draws the region used in yellow.

examples:
  crackscale analyze packing.tif --bead-radius 40 --json
  crackscale analyze imgs/*.png --pixel-size 2.5 --bead-radius 59 --out results/
  crackscale analyze runs/*.tif --workers 8 --bead-radius 40 --out results/
  crackscale analyze drying.tif --bead-radius 40 --frames 0:200:10 --out results/
  crackscale analyze zstack.tif --stack-axis Z --bead-radius 40 --out results/
  crackscale analyze cell.png --bead-radius-px 6 --packing-circle 512,480,310
"""

#: Run-table columns written per image (architecture.md); unknown ones stay empty.
CSV_COLUMNS = ("source", "label", "Phi", "delta_hat", "H_eff", "m", "N", "N_err",
               "pixel_size_um", "L_c_um", "interior_crack_length_um", "boundary_length_um",
               "packing_area_um2", "packing_radius_um", "n_clusters", "N_area", "N_area_err",
               "L_c_px", "image")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("images", nargs="+", metavar="IMAGE", help="micrograph files")
    g = p.add_argument_group("scale and radii")
    g.add_argument("--pixel-size", type=float, metavar="UM",
                   help="pixel size in um (overrides the image metadata)")
    g.add_argument("--bead-radius", type=float, metavar="UM",
                   help="imaged bead radius in um: sets the scales and enters N")
    g.add_argument("--bead-radius-px", type=float, metavar="PX",
                   help="imaged bead radius in pixels (for images without a pixel size)")
    g.add_argument("--bead-radius-err", type=float, default=0.0, metavar="UM",
                   help="uncertainty of the bead radius (same unit)")
    g.add_argument("--wet-bead-radius", type=float, metavar="UM",
                   help="R_wet in um: N in the paper's frame (use with --packing-radius)")
    g.add_argument("--wet-bead-radius-err", type=float, default=0.0, metavar="UM")
    g.add_argument("--packing-radius", type=float, metavar="UM",
                   help="packing radius in um used in N instead of the imaged one")
    g.add_argument("--packing-radius-err", type=float, default=0.0, metavar="UM")
    g.add_argument("--packing-area", choices=PACKING_AREAS, default=DEFAULT_PACKING_AREA,
                   help="areas N takes from the image (default %(default)s): 'cells' the "
                        "bead count from the bead-covered area and the cell count from "
                        "the whole outlined area the crack network cuts into cells (the "
                        "DEM's N_cells; about one bead per cluster when shattered), "
                        "'solid' both from the bead-covered area with the crack gaps "
                        "left out (the DEM's N_crack; undercounts where cracks are "
                        "wide), 'outline' both from everything inside the packing "
                        "outline (counts opened cracks as beads)")
    g.add_argument("--packing-fraction", type=float, default=None, metavar="ETA",
                   help="bead area fraction eta (default close packing 0.9069)")
    g.add_argument("--packing-fraction-err", type=float, default=0.0, metavar="S")
    # (the default is crackvision.analysis.LENGTH_REL_ERR, not imported here so that
    # --help stays fast; tests/test_vision_cli.py checks that the two agree)
    g.add_argument("--length-rel-err", type=float, default=None, metavar="F",
                   help="relative standard uncertainty of L_c entering N_err (default "
                        "0.07: the method's accuracy on rendered packings, "
                        "benchmarks/results/loop.md; 0.02 for lines on a smooth background)")
    g = p.add_argument_group("method")
    g.add_argument("--cracks", choices=("auto", "bright", "dark"), default="auto",
                   help="cracks brighter or darker than the beads (default auto)")
    g.add_argument("--packing", choices=("auto", "full"), default="auto",
                   help="find the packing outline (default) or take the whole frame")
    g.add_argument("--threshold", type=float, default=0.5, metavar="F",
                   help="crack threshold, fraction from bead level to background (0.5)")
    g.add_argument("--denoise", type=float, default=None, metavar="PX",
                   help="Gaussian denoising in pixels (default: 1 px up to 8 px per bead "
                        "radius, bead radius / 8 above)")
    g = p.add_argument_group("region (photographs with the apparatus in view)")
    g.add_argument("--roi", type=_numbers(4, "R0,C0,R1,C1"), metavar="R0,C0,R1,C1",
                   help="analyse only rows R0:R1 and columns C0:C1 (pixels)")
    g.add_argument("--packing-circle", type=_numbers(3, "CX,CY,R"), metavar="CX,CY,R",
                   help="the packing is this disk: centre column, centre row, radius (pixels)")
    g.add_argument("--mask", metavar="FILE",
                   help="the packing is the nonzero region of this mask image (same size)")
    g.add_argument("--trust-resolution-tags", action="store_true",
                   help="take TIFF resolution tags of 72 or 96 dpi as the pixel size")
    g = p.add_argument_group("output")
    g.add_argument("--out", metavar="DIR",
                   help="write DIR/<image>_overlay.png per image and DIR/analyze.csv")
    g.add_argument("--json", action="store_true", help="print one JSON object per image")
    g.add_argument("--label", metavar="TEXT", help="run-table label (default: image stem)")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: 1 for up to 3 images or frames, else "
                        "every core)")
    g = p.add_argument_group("time-lapse stacks")
    g.add_argument("--stack", action="store_true",
                   help="read every TIFF as a stack, frame by frame (stacks with a time "
                        "axis are found without it)")
    g.add_argument("--stack-axis", metavar="AXIS",
                   help="the frame axis of a stack that is not a time series, e.g. Z "
                        "(implies --stack)")
    g.add_argument("--frames", metavar="LIST",
                   help="frames to analyse, e.g. 0,5,10 or 0:100:10 (default all; implies "
                        "--stack)")
    g.add_argument("--sheet-frames", metavar="LIST",
                   help="frames on the contact sheet (default up to 12 of the analysed "
                        "frames, evenly spread)")
    g.add_argument("--movie", action="store_true",
                   help="also write DIR/<stem>_overlay.gif, an overlay movie of the analysed "
                        "frames (up to 300, evenly spread), each labelled with its frame, "
                        "time, L_c and N (needs --out; implies --stack)")
    g.add_argument("--fps", type=float, default=4.0, metavar="F",
                   help="frames per second of the overlay movie (default 4)")


def _numbers(n: int, form: str):
    """argparse type: ``n`` comma-separated finite numbers."""
    def parse(text: str):
        try:
            vals = tuple(float(v) for v in text.split(","))
        except ValueError:
            vals = ()
        if len(vals) != n or not all(math.isfinite(v) for v in vals):
            raise argparse.ArgumentTypeError(f"expected {form} ({n} numbers), got {text!r}")
        return vals
    return parse


def _kwargs(args) -> dict:
    from crackvision.measure import HEX_PACKING_FRACTION

    return dict(spacing=args.pixel_size, bead_radius=args.bead_radius,
                bead_radius_px=args.bead_radius_px, bead_radius_err=args.bead_radius_err,
                wet_bead_radius=args.wet_bead_radius, wet_bead_radius_err=args.wet_bead_radius_err,
                packing_radius=args.packing_radius, packing_radius_err=args.packing_radius_err,
                packing_fraction=(args.packing_fraction if args.packing_fraction is not None
                                  else HEX_PACKING_FRACTION),
                packing_fraction_err=args.packing_fraction_err,
                packing_area=args.packing_area, cracks=args.cracks,
                packing=args.packing, threshold=args.threshold, denoise=args.denoise,
                roi=args.roi, packing_circle=args.packing_circle, mask=args.mask,
                trust_resolution_tags=args.trust_resolution_tags,
                **({} if args.length_rel_err is None else {"length_rel_err": args.length_rel_err}))


def _row(summary: dict, label: str) -> dict:
    nan = float("nan")
    row = {c: nan for c in CSV_COLUMNS}
    row.update(source="experiment", label=label, N=summary["N"], N_err=summary["N_err"],
               pixel_size_um=summary["pixel_size_um"], L_c_um=summary["crack_length_um"],
               interior_crack_length_um=summary["interior_crack_length_um"],
               boundary_length_um=summary["boundary_length_um"],
               packing_area_um2=summary["packing_area_um2"],
               packing_radius_um=summary["packing_radius_um"], n_clusters=summary["n_clusters"],
               N_area=summary["N_area"], N_area_err=summary["N_area_err"],
               L_c_px=summary["crack_length_px"], image=summary["image"])
    return {k: (nan if v is None else v) for k, v in row.items()}


def run(args) -> int:
    paths = [Path(p) for p in args.images]
    kwargs = _kwargs(args)
    if args.mask and not Path(args.mask).exists():
        raise FileNotFoundError(f"no such mask file: {args.mask}")
    out = Path(args.out) if args.out else None
    if args.movie and not out:
        raise ValueError("--movie writes DIR/<stem>_overlay.gif: give --out DIR")
    if not (args.fps > 0 and math.isfinite(args.fps)):
        raise ValueError(f"--fps must be a positive number, got {args.fps:g}")
    as_stack = bool(args.stack or args.stack_axis or args.frames or args.sheet_frames
                    or args.movie)
    kinds = {p: _kind(p, as_stack) for p in paths}
    images = [p for p in paths if kinds[p] == "image"]
    if len(paths) == 1 and images:
        return _run_single(paths[0], args, kwargs, out)
    failed = 0
    for p in paths:  # refused stacks first, each on its own line
        if kinds[p] not in ("image", "stack"):
            _error(p, kinds[p], single=len(paths) == 1)
            failed += 1
    if images:
        failed += _run_images(images, args, kwargs, out)
    for p in paths:
        if kinds[p] == "stack":
            failed += _run_stack(p, args, kwargs, out, single=len(paths) == 1)
    return 2 if failed else 0


def _kind(path: Path, as_stack: bool) -> str:
    """``"image"``, ``"stack"`` or the message refusing a stack."""
    from crackvision.stack import StackRefused, is_tiff, stack_layout

    if as_stack:
        return "stack"
    if not is_tiff(path):
        return "image"
    try:
        return "stack" if stack_layout(path).is_stack else "image"
    except StackRefused as exc:
        return " ".join(str(exc).split())
    except (ValueError, OSError):
        return "image"  # unreadable: analyze says why, on its own line


def _error(path, message: str, *, single: bool = False) -> None:
    if single:  # as the CLI frame words it for one input
        print(f"error: {message}", file=sys.stderr)
    else:
        print(f"error: {path}: {message}", file=sys.stderr)


def _bar_wanted() -> bool:
    return sys.stderr.isatty()


def _report(summary: dict, args, name: str) -> None:
    from compare._cliutil import print_json

    for warning in summary.get("warnings", []):
        print(f"warning: {name}: {warning}", file=sys.stderr)
    if args.json:
        print_json(summary)
    elif not args.out:
        print(_text(summary))


def _run_single(p: Path, args, kwargs, out) -> int:
    """One image, in this process; errors go to the CLI frame (one line, exit 2)."""
    import crackvision

    if not p.exists():
        raise FileNotFoundError(f"no such image file: {p}")
    res = crackvision.analyze(p, **kwargs)
    summary = res.summary()
    summary["image"] = str(p)
    _report(summary, args, p.name)
    if out:
        res.save_overlay(out / f"{p.stem}_overlay.png")
        _write_csv(out / "analyze.csv", [_row(summary, args.label or p.stem)])
    return 0


def _run_images(paths, args, kwargs, out) -> int:
    """Many images in worker processes; returns the number that failed."""
    from crackvision.batch import analyze_one, check_workers, error_text, run_tasks

    workers = check_workers(args.workers, len(paths))
    tasks = [(p, kwargs, out / f"{p.stem}_overlay.png" if out else None) for p in paths]

    def died(task, exc):
        return {"image": str(task[0]), "summary": None,
                "error": f"worker process died ({error_text(exc)})"}

    rows, failed = [], 0
    for p, r in zip(paths, run_tasks(analyze_one, tasks, workers=workers,
                                     progress=_bar_wanted(), on_error=died)):
        if r["error"] is not None:
            _error(p, r["error"])
            failed += 1
            continue
        _report(r["summary"], args, p.name)
        if out:
            rows.append(_row(r["summary"], args.label or p.stem))
    if out and rows:
        _write_csv(out / "analyze.csv", rows)
    return failed


def _run_stack(p: Path, args, kwargs, out, *, single: bool) -> int:
    """One stack frame by frame; returns 1 if it or any frame failed."""
    import crackvision
    from compare._cliutil import print_json
    from crackvision.stack import parse_frames

    frames = parse_frames(args.frames) if args.frames else None
    sheet = parse_frames(args.sheet_frames) if args.sheet_frames else None
    try:
        sa = crackvision.analyze_stack(p, frames=frames, stack_axis=args.stack_axis,
                                       workers=args.workers, progress=_bar_wanted(),
                                       sheet_frames=sheet, movie=args.movie, **kwargs)
    except (ValueError, OSError) as exc:
        if single:
            raise
        _error(p, " ".join(str(exc).split()))
        return 1
    failed = 0
    for row, summary in zip(sa.table.itertuples(index=False), sa.summaries):
        name = f"{p}[{row.frame}]"
        if summary is None:
            _error(name, row.error)
            failed = 1
            continue
        summary["image"] = name
        summary["frame"] = int(row.frame)
        summary["time_s"] = None if not math.isfinite(row.time_s) else float(row.time_s)
        for warning in summary.get("warnings", []):
            print(f"warning: {p.name}[{row.frame}]: {warning}", file=sys.stderr)
        if args.json:
            print_json(summary)
        elif not out:
            t = f" t = {row.time_s:.6g} s" if math.isfinite(row.time_s) else ""
            print(_text(summary).replace(f"{name}:", f"{name}{t}:", 1))
    if out:
        written = sa.save(out, stem=p.stem, fps=args.fps)
        if not args.json:
            print(f"{p}: {len(sa.table)} frames (axis {sa.layout.axis or '-'}, "
                  f"times {sa.layout.time_source}); wrote "
                  + ", ".join(str(w) for w in written))
    return failed


def _text(s: dict) -> str:
    if s["pixel_size_um"] is not None:
        L = f"L_c = {s['crack_length_um']:.6g} um (boundary {s['boundary_length_um']:.6g} um)"
    else:
        L = f"L_c = {s['crack_length_px']:.6g} px (boundary {s['boundary_length_px']:.6g} px; no pixel size)"
    N = f"N = {s['N']:.4g} +- {s['N_err']:.2g}" if s["N"] is not None else "N: needs --bead-radius"
    return f"{s['image']}: {L}, {s['n_clusters']} clusters, {N}"


def _write_csv(path: Path, rows) -> None:
    import pandas as pd

    from crackvision._fileio import atomic_output

    df = pd.DataFrame(rows, columns=list(CSV_COLUMNS))
    with atomic_output(path) as tmp:
        df.to_csv(tmp, index=False)
