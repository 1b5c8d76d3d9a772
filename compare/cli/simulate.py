"""``crackscale simulate``: one DEM drying run (``dem.simulate``)."""

from __future__ import annotations

import argparse
import re
import sys

HELP = "one DEM drying run of a bead packing (dem.simulate)"

DESCRIPTION = """\
Dry a 2D packing of shrinkable beads with capillary bonds and static substrate
friction, breaking overstretched bonds, and report the crack statistics.

Reduced units: length R_wet, force 2*pi*gamma*R_wet. The run is fixed by the
shrinkability Phi = (R_wet/R_dry)^3, the wet compression delta_hat = delta_wet/R_wet,
the friction f_fr = F_fr/(2*pi*gamma*R_wet) (H_eff = 1/f_fr) and the packing.

Output: M, bonds, u = 3M - B (missing bonds per monolayer), N_u = 12 M^2/u^2 (size of
hexagonal clusters tiling the packing), N_crack (the same from the state's geometric
crack length, as an image measures it: the one to compare with micrographs, and the
only meaningful one for disordered packings, whose N_u stays below ~12), the measured
cluster count and mean size, and the event count.

examples:
  crackscale simulate --phi 2 --delta-hat 0.1 --friction 0.05 --disk-radius 13
  crackscale simulate --phi 8.5 --delta-hat 0.2 --friction 0.02 --beads 823 \\
      --disordered --seed 3 --out runs/a --json
"""


#: Option groups of the Params fields, in --help order; fields not named here (any
#: added later too) go under the last group.
_GROUPS = (("physics (dimensionless groups)", ("phi", "delta_hat", "friction", "m")),
           ("packing", ("beads", "disk_radius", "disordered", "seed", "polydispersity",
                        "lattice_polydispersity", "site_jitter", "preparation")),
           ("drying, events and solver", ()))
_SIZE = ("beads", "disk_radius")  # exactly one, a mutually exclusive pair
_METAVARS = {"beads": "M", "disk_radius": "R", "seed": "S", "polydispersity": "P",
             "lattice_polydispersity": "P", "site_jitter": "J"}
_TYPES = {"float": float, "int": int, "str": str}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """One option per ``dem.Params`` field, with its default, choices and the first
    sentence of its docstring as help; then the output options."""
    import dataclasses

    from dem.params import CHOICES, Params, field_help

    helps = field_help()
    fields = {f.name: f for f in dataclasses.fields(Params)}
    grouped = {n for _, names in _GROUPS for n in names}
    for title, names in _GROUPS:
        if not names:  # the last group: every field not placed above
            names = tuple(n for n in fields if n not in grouped)
        g = p.add_argument_group(title)
        size = g.add_mutually_exclusive_group(required=True) if _SIZE[0] in names else None
        for name in names:
            _add_field(size if name in _SIZE else g, fields[name], helps.get(name, ""),
                       CHOICES.get(name))
    g = p.add_argument_group("output")
    g.add_argument("--out", metavar="DIR",
                   help="write DIR/state.npz (final state) and DIR/summary.json")
    g.add_argument("--checkpoint-every", type=int, metavar="K",
                   help="with --out: write the run state to DIR/checkpoint.npz (atomically) "
                        "every K drying increments; the same command resumes from it after "
                        "a kill, with the identical final state")
    g.add_argument("--threads", type=int, default=1, metavar="N",
                   help="numba threads for the solver loops of packings of 16384 beads or "
                        "more (default 1); results do not depend on it, bit for bit. On an "
                        "otherwise idle 2-core machine 2 threads ran 99,943 beads 1.74x "
                        "faster (151 s against 263 s; 10^6 beads took 43-50 min); beside "
                        "other jobs they wait on each other")
    g.add_argument("--json", action="store_true", help="print the summary as one JSON line")
    g.add_argument("--trajectory", metavar="FILE.gsd",
                   help="write the drying frames to a HOOMD-schema GSD file (needs gsd; "
                        "opens in OVITO)")
    g.add_argument("--trajectory-every", type=int, default=1, metavar="K",
                   help="keep every K-th drying increment in --trajectory (default 1)")
    g.add_argument("--time-lapse", metavar="FILE.tif",
                   help="also draw the drying as a time-lapse TIFF stack (one camera, wet "
                        "frame first; 'crackscale beads' reads it) with the last frame's "
                        "truth in FILE.truth.json")
    g.add_argument("--time-lapse-every", type=int, default=5, metavar="K",
                   help="a frame every K drying increments (default 5)")
    g.add_argument("--time-lapse-px", type=float, default=8.0, metavar="F",
                   help="pixels per dried bead radius in the time lapse (default 8; the wet "
                        "beads are Phi^(1/3) times larger; R_wet is drawn as 35 um)")
    g.add_argument("--progress", choices=("auto", "on", "off"), default="auto",
                   help="progress bar on stderr (auto: when stderr is a terminal and the "
                        "run is long)")


def _add_field(group, field, help_text: str, choices) -> None:
    """The option ``--field-name`` of one Params field (``field.type`` is its annotation
    as text, e.g. ``"float | None"``)."""
    import dataclasses

    flag = "--" + field.name.replace("_", "-")
    kind = field.type.split(" ")[0]
    help_text = help_text.replace("%", "%%")
    if field.default is dataclasses.MISSING:
        kw = {"required": True}
    else:
        kw = {"default": field.default}
        if field.default is not None and field.default is not False \
                and not re.search(r"\bdefault\b", help_text):
            help_text += " (default %(default)s)"
    if kind == "bool":
        action = argparse.BooleanOptionalAction if field.default else "store_true"
        group.add_argument(flag, action=action, help=help_text, **kw)
        return
    if choices:
        kw["choices"] = choices
    else:
        kw["metavar"] = _METAVARS.get(field.name, "F" if kind == "float" else "N")
    group.add_argument(flag, type=_TYPES[kind], help=help_text, **kw)


def _params(args):
    import dataclasses

    from dem import Params

    return Params(**{f.name: getattr(args, f.name) for f in dataclasses.fields(Params)})


def _long_run(params) -> bool:
    """Rough guess whether a run takes more than a few seconds (for ``--progress auto``)."""
    from dem.drying import drying_schedule

    beads = params.beads or 3.63 * (params.disk_radius or 0) ** 2
    return beads * len(drying_schedule(params)) > 2e5


def run(args) -> int:
    import dem
    from _crackscale_io import write_json_atomic
    from compare._cliutil import print_json

    params = _params(args)
    if args.progress == "auto":
        progress = sys.stderr.isatty() and _long_run(params)
    else:
        progress = args.progress == "on"
    kw = {"threads": args.threads}
    if args.checkpoint_every is not None:
        if not args.out:
            raise ValueError("--checkpoint-every needs --out DIR (the checkpoint is "
                             "DIR/checkpoint.npz)")
        if args.trajectory:
            raise ValueError("--checkpoint-every cannot be combined with --trajectory "
                             "(a resumed run would miss the frames before the checkpoint)")
        from pathlib import Path

        kw.update(checkpoint=Path(args.out) / "checkpoint.npz",
                  checkpoint_every=args.checkpoint_every)
    recorder = None
    if args.time_lapse:
        if args.checkpoint_every is not None:
            raise ValueError("--checkpoint-every cannot be combined with --time-lapse "
                             "(a resumed run would miss the frames before the checkpoint)")
        if not str(args.time_lapse).lower().endswith((".tif", ".tiff")):
            raise ValueError(f"--time-lapse must name a .tif file, got {args.time_lapse}")
        if not (args.time_lapse_px > 0):
            raise ValueError(f"--time-lapse-px must be > 0, got {args.time_lapse_px}")
        recorder = dem.FrameRecorder(every=args.time_lapse_every)
    if args.trajectory:
        from dem.trajectory import TrajectoryWriter

        with TrajectoryWriter(args.trajectory, every=args.trajectory_every) as traj:
            observer = traj if recorder is None else _both(traj, recorder)
            result = dem.simulate(params, progress=progress, observer=observer, **kw)
    else:
        result = dem.simulate(params, progress=progress, observer=recorder, **kw)
    if recorder is not None:
        lapse = dem.render_time_lapse(recorder.finish(),
                                      px_per_wet_radius=args.time_lapse_px * params.phi ** (1 / 3))
        lapse.save(args.time_lapse)
    summary = result.summary()
    if args.out:
        from pathlib import Path

        out = Path(args.out)
        result.save(out / "state.npz")
        write_json_atomic(out / "summary.json", summary, indent=2)
    if args.json:
        print_json(summary)
    else:
        s = summary
        print(f"M={s['M']} beads, bonds {s['bonds_intact']}/{s['bonds_initial']} intact, "
              f"{s['events']} broken")
        print(f"u = 3M - B = {s['u']}, N_u = 12 M^2/u^2 = {s['N_u']:.4g}")
        print(f"u_open = {s['u_open']} (hairline breaks counted as present), "
              f"N_open = {s['N_open']:.4g}")
        print(f"u_crack = {s['u_crack']:.4g} (crack length in bead radii, outline counted "
              f"half), N_crack = {s['N_crack']:.4g} (area fraction "
              f"{s['area_fraction']:.3f})")
        print(f"{s['n_clusters']} clusters, mean size {s['mean_cluster_size']:.4g} "
              f"(mass-weighted {s['mass_weighted_cluster_size']:.4g})")
        print(f"Phi={s['phi']:g}, delta_hat={s['delta_hat']:g}, f_fr={s['friction']:g} "
              f"(H_eff={s['H_eff']:g}), m={s['m']:g}; {s['iterations']} iterations, "
              f"{s['wall_s']:.2f} s" + ("" if s["converged"] else ", NOT all converged"))
        if args.out:
            print(f"wrote {args.out}/state.npz and {args.out}/summary.json")
        if recorder is not None:
            print(f"wrote {args.time_lapse} ({len(lapse.images)} frames at "
                  f"{lapse.pixel_um:.4g} um/px) and its truth JSON")
    return 0


def _both(first, second):
    """One observer that calls two."""
    def observe(frame):
        first(frame)
        second(frame)
    return observe
