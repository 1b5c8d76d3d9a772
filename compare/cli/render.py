"""``crackscale render``: synthetic micrograph of a DEM state, with ground truth beside it."""

from __future__ import annotations

HELP = "synthetic micrograph of a DEM state (16-bit TIFF + IMAGE.truth.json)"
DESCRIPTION = """\
Draw a brightfield-like micrograph of a DEM state (a state.npz from
'crackscale simulate --out DIR') and write it as a 16-bit TIFF whose metadata carry
the pixel size (OME PhysicalSizeX and the TIFF resolution tags). Beside IMAGE.tif it
writes IMAGE.truth.json: pixel size, bead radius as drawn, packing radius as imaged,
the true crack length (interior, boundary and total L_c), the true cluster count, the
DEM's u and N_u, and N_crack (the cluster size the true crack length gives, what
crackvision's N estimates when given the truth's area_fraction). The same state and
seed give the same image, bit for bit.

examples:
  crackscale render run/state.npz -o run/image.tif
  crackscale render run/state.npz --px-per-radius 4 --wet-radius-um 59 --labels -o img.tif
"""


def add_arguments(p):
    p.add_argument("state", metavar="STATE", help="state.npz written by 'crackscale simulate'")
    p.add_argument("-o", "--output", metavar="IMAGE", required=True,
                   help="output TIFF (.tif/.tiff); IMAGE.truth.json goes beside it")
    p.add_argument("--px-per-radius", type=float, default=8.0, metavar="F",
                   help="pixels per mean bead radius as drawn (default 8)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--bead-radius-um", type=float, default=None, metavar="F",
                      help="mean bead radius as drawn [um] (default 25 unless --wet-radius-um)")
    size.add_argument("--wet-radius-um", type=float, default=None, metavar="F",
                      help="R_wet [um], the state's length unit (drawn radius = dry radius)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="noise seed (default 0)")
    p.add_argument("--photons", type=float, default=2000.0, metavar="E",
                   help="photo-electrons per background pixel; fewer = noisier (default 2000)")
    p.add_argument("--blur-px", type=float, default=0.8, metavar="PX",
                   help="Gaussian blur sigma [px] (default 0.8)")
    p.add_argument("--labels", action="store_true",
                   help="also write IMAGE.labels.tif, the true clusters (0 = no bead)")
    p.add_argument("--truth-cracks", action="store_true",
                   help="also write IMAGE.truth_cracks.tif, the truth's interior crack network "
                        "one pixel wide (1 on it), to overlay on the image or compare with an "
                        "analysis's skeleton")
    p.add_argument("--json", action="store_true", help="print the truth as one JSON line")


def run(args) -> int:
    from compare._cliutil import print_json
    from dem.rendering import render, truth_path

    bead_radius = args.bead_radius_um
    if bead_radius is None and args.wet_radius_um is None:
        bead_radius = 25.0
    rendering = render(args.state, px_per_radius=args.px_per_radius, bead_radius_um=bead_radius,
                       wet_radius_um=args.wet_radius_um, seed=args.seed, photons=args.photons,
                       blur_px=args.blur_px, labels=args.labels,
                       truth_cracks=args.truth_cracks)
    path = rendering.save(args.output)
    t = rendering.truth
    if args.json:
        print_json({"image": str(path), "truth": str(truth_path(path)),
                    **{k: v for k, v in t.items() if k not in ("cluster_sizes", "params")}})
    else:
        print(f"{path}: {t['image_shape'][1]}x{t['image_shape'][0]} px at "
              f"{t['pixel_size_um']:.4g} um/px; L_c = {t['crack_length_um']:.6g} um "
              f"(interior {t['interior_crack_length_um']:.6g}, boundary "
              f"{t['boundary_length_um']:.6g}); {t['n_clusters']} clusters; "
              f"u = {t['u']}, N_u = {t['N_u'] if t['N_u'] is None else round(t['N_u'], 3)}, "
              f"N_open = {t['N_open'] if t['N_open'] is None else round(t['N_open'], 3)}, "
              f"N_crack = {t['N_crack'] if t['N_crack'] is None else round(t['N_crack'], 3)} "
              f"(area fraction {t['area_fraction']:.3f})")
    return 0
