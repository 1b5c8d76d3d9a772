"""``crackscale beads``: the crack network of a drying time lapse, from its tracked beads."""

from __future__ import annotations

HELP = "crack network and N of a drying time lapse, read from its tracked beads"

DESCRIPTION = """\
Read a time-lapse stack of a drying packing (multi-page, ImageJ or OME TIFF; wet frame
first, dried frame last) the way the simulation defines its crack network: find the
beads in every frame and follow them, take the contacts of the wet frame as the
capillary bonds and those still touching in the dried frame as the intact ones, and
apply the simulation's crack rule (dem.crack_size) to the dried beads. N is the rule's
N_cells.

One micrograph of a dried packing cannot show which neighbours were bonded, and on
disordered packings that moves N by a median 22% (benchmarks/results/
observable_truth.md); 'crackscale analyze' reads one image, this reads the drying.

Needs: beads resolved (8 px per dried bead radius or more), brightfield contrast (gaps
brighter than beads; --polarity dark otherwise), a camera that does not move, and
frames often enough that a bead moves under --max-step radii (0.7) between them.

The bead radius of the first (wet) frame is given in pixels (--bead-radius-px) or in
um (--bead-radius, with the pixel size from the stack's metadata or --pixel-size;
resolution tags of 72 or 96 dpi are an image editor's default and are ignored unless
--trust-resolution-tags is given, as in 'crackscale analyze').
With --out DIR it writes DIR/<stem>_beads.json and DIR/<stem>_beads.png (the dried
frame with the intact bonds green and the broken ones red).

examples:
  crackscale simulate --phi 2 --delta-hat 0.1 --friction 0.01 --disk-radius 13 \\
      --time-lapse lapse.tif
  crackscale beads lapse.tif --bead-radius-px 10 --out results/
  crackscale beads drying.tif --bead-radius 60 --frames 0:400:2 --json
"""


def add_arguments(p) -> None:
    p.add_argument("stack", metavar="STACK", help="time-lapse TIFF, wet frame first")
    g = p.add_argument_group("scale")
    size = g.add_mutually_exclusive_group(required=True)
    size.add_argument("--bead-radius-px", type=float, metavar="PX",
                      help="bead radius in the first (wet) frame [px]")
    size.add_argument("--bead-radius", type=float, metavar="UM",
                      help="bead radius in the first (wet) frame [um]; needs a pixel size")
    g.add_argument("--pixel-size", type=float, metavar="UM",
                   help="pixel size in um (overrides the stack's metadata)")
    g.add_argument("--trust-resolution-tags", action="store_true",
                   help="take 72 or 96 dpi TIFF resolution tags as the scale (by default "
                        "they are an image editor's default and ignored)")
    g = p.add_argument_group("reading")
    g.add_argument("--frames", metavar="SPEC",
                   help="frames to read, e.g. 0:400:2 or 0,5,10 (default all)")
    g.add_argument("--stack-axis", metavar="AXIS",
                   help="the frame axis, for a stack whose axes are not a time series")
    g.add_argument("--polarity", choices=("bright", "dark"), default="bright",
                   help="gaps brighter (brightfield, default) or darker than the beads")
    g.add_argument("--max-step", type=float, default=None, metavar="R",
                   help="largest move of a bead between frames [bead radii] (default 0.7)")
    g.add_argument("--gap-rise", type=float, default=None, metavar="F",
                   help="a pair is open where the light between its two rims rises above "
                        "them by this share of the beads' level and twice the image's "
                        "noise (default 0.05): a gap of 1-2 px passes too little light "
                        "through the blur to brighten it, but shows as a bright line")
    g.add_argument("--no-gap-rise", action="store_true",
                   help="judge contacts by the light across the gap alone")
    g.add_argument("--no-rim-fit", action="store_true",
                   help="keep the ring template's centres in the dried frame (by default "
                        "they are fitted to the beads' rims, clear of their neighbours)")
    g.add_argument("--track-px", type=float, default=None, metavar="PX",
                   help="search the frames between the first and the last shrunk to about "
                        "this bead radius (default 8; 0: every frame at full size, slower)")
    g = p.add_argument_group("output")
    g.add_argument("--out", metavar="DIR", help="write DIR/<stem>_beads.json and _beads.png")
    g.add_argument("--json", action="store_true", help="print the result as one JSON line")
    g.add_argument("--progress", choices=("auto", "on", "off"), default="auto",
                   help="progress bar on stderr (auto: when stderr is a terminal)")


def run(args) -> int:
    import sys
    from pathlib import Path

    from compare._cliutil import print_json
    from compare.drying_reading import MAX_STEP, TRACK_PX, draw_reading, read_drying
    from crackvision import io as _io
    from crackvision import stack as _stack
    from crackvision.beads import GAP_RISE
    from crackvision.timelapse import stack_scale

    path = Path(args.stack)
    if not path.is_file():
        raise FileNotFoundError(f"no such stack file: {path}")
    layout, size, _source, notes = stack_scale(
        path, stack_axis=args.stack_axis, trust_resolution_tags=args.trust_resolution_tags)
    if args.pixel_size is not None:
        pixel_um, notes = _io.check_pixel_size(args.pixel_size), ()
    else:
        pixel_um = size
    for note in notes:
        print(f"warning: {path.name}: {note}", file=sys.stderr)
    if args.bead_radius is not None:
        if pixel_um is None:
            raise ValueError(f"--bead-radius is in um but {path.name} has no pixel size "
                             "(give --pixel-size UM or --bead-radius-px)")
        radius_px = args.bead_radius / pixel_um
    else:
        radius_px = args.bead_radius_px
    frames = _stack.parse_frames(args.frames) if args.frames else None
    chosen = _stack.select_frames(frames, layout.n_frames, name=path.name)
    progress = sys.stderr.isatty() if args.progress == "auto" else args.progress == "on"
    last = {}

    def frames_read():
        for _, pixels in _stack.iter_frames(path, chosen, axis=args.stack_axis):
            last["image"] = pixels
            yield pixels

    if args.no_gap_rise and args.gap_rise is not None:
        raise ValueError("give --gap-rise or --no-gap-rise, not both")
    if args.gap_rise is not None and not (args.gap_rise >= 0 and args.gap_rise < float("inf")):
        raise ValueError(f"--gap-rise must be a non-negative share of the beads' level, "
                         f"got {args.gap_rise!r}")
    rise = None if args.no_gap_rise else (GAP_RISE if args.gap_rise is None
                                          else args.gap_rise)
    reading = read_drying(frames_read(), radius_px, pixel_um=pixel_um,
                          contact_rise=rise, refine=not args.no_rim_fit,
                          max_step=MAX_STEP if args.max_step is None else args.max_step,
                          polarity=args.polarity, progress=progress,
                          track_px=TRACK_PX if args.track_px is None
                          else (None if args.track_px == 0 else args.track_px))
    summary = {"stack": str(path), **reading.summary()}
    for warning in reading.warnings:
        print(f"warning: {path.name}: {warning}", file=sys.stderr)
    if args.out:
        import matplotlib.image

        from _crackscale_io import atomic_output, write_json_atomic

        out = Path(args.out)
        write_json_atomic(out / f"{path.stem}_beads.json", summary, indent=1)
        with atomic_output(out / f"{path.stem}_beads.png") as tmp:
            matplotlib.image.imsave(tmp, draw_reading(reading, last["image"]))
    if args.json:
        print_json(summary)
    else:
        s = summary
        length = (f"L_c = {s['crack_length_um']:.6g} um" if "crack_length_um" in s
                  else f"L_c = {s['crack_length_px']:.6g} px")
        print(f"{path.name}: {s['frames']} frames, {s['beads']} beads followed "
              f"({s['beads_lost']} lost), bonds {s['bonds_intact']}/{s['bonds']} intact; "
              f"{s['n_clusters']} clusters; {length}; N = {s['N']:.4g}")
        if args.out:
            print(f"wrote {args.out}/{path.stem}_beads.json and _beads.png")
    return 0
