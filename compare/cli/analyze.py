"""``crackscale analyze``: crack network, L_c, clusters and N of micrographs (crackvision)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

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

examples:
  crackscale analyze packing.tif --bead-radius 40 --json
  crackscale analyze imgs/*.png --pixel-size 2.5 --bead-radius 59 --out results/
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
    g.add_argument("--packing-area", choices=("solid", "outline"), default="solid",
                   help="area the clusters tessellate in N, in the image's own frame: "
                        "'solid' (default) the bead-covered area with the crack gaps left "
                        "out, 'outline' everything inside the packing outline (counts "
                        "opened cracks as beads)")
    g.add_argument("--packing-fraction", type=float, default=None, metavar="ETA",
                   help="bead area fraction eta (default close packing 0.9069)")
    g.add_argument("--packing-fraction-err", type=float, default=0.0, metavar="S")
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
    g = p.add_argument_group("output")
    g.add_argument("--out", metavar="DIR",
                   help="write DIR/<image>_overlay.png per image and DIR/analyze.csv")
    g.add_argument("--json", action="store_true", help="print one JSON object per image")
    g.add_argument("--label", metavar="TEXT", help="run-table label (default: image stem)")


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
                packing=args.packing, threshold=args.threshold, denoise=args.denoise)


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
    import crackvision
    from compare._cliutil import print_json

    paths = [Path(p) for p in args.images]
    for p in paths:  # fail before any work on a path that cannot be read
        if not p.exists():
            raise FileNotFoundError(f"no such image file: {p}")
    kwargs = _kwargs(args)
    out = Path(args.out) if args.out else None
    rows = []
    iterator = paths
    if len(paths) > 1 and sys.stderr.isatty():
        from tqdm import tqdm

        iterator = tqdm(paths, desc="images", unit="img", file=sys.stderr)
    for p in iterator:
        res = crackvision.analyze(p, **kwargs)
        summary = res.summary()
        summary["image"] = str(p)
        for warning in summary.get("warnings", []):
            print(f"warning: {p.name}: {warning}", file=sys.stderr)
        if args.json:
            print_json(summary)
        elif not out:
            print(_text(summary))
        if out:
            res.save_overlay(out / f"{p.stem}_overlay.png")
            rows.append(_row(summary, args.label or p.stem))
    if out:
        _write_csv(out / "analyze.csv", rows)
    return 0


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
