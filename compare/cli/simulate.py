"""``crackscale simulate``: one DEM drying run (``dem.simulate``)."""

from __future__ import annotations

import argparse
import json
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


def add_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("physics (dimensionless groups)")
    g.add_argument("--phi", type=float, required=True, metavar="F",
                   help="shrinkability Phi = R_wet^3/R_dry^3 (>= 1)")
    g.add_argument("--delta-hat", type=float, required=True, metavar="F",
                   help="wet compression delta_wet/R_wet, in (0, 1)")
    g.add_argument("--friction", type=float, required=True, metavar="F",
                   help="substrate friction threshold F_fr/(2 pi gamma R_wet) (>= 0)")
    g.add_argument("--m", type=float, default=9 / 4, metavar="F",
                   help="stiffening exponent, K ~ R^(-3m) (default 9/4)")
    g = p.add_argument_group("packing")
    size = g.add_mutually_exclusive_group(required=True)
    size.add_argument("--beads", type=int, metavar="M",
                      help="bead count (ordered: nearest lattice disk; disordered: exact)")
    size.add_argument("--disk-radius", type=float, metavar="R",
                      help="packing radius in lattice spacings (5, 13, 15 -> 91, 613, 823)")
    g.add_argument("--disordered", action="store_true",
                   help="disordered polydisperse packing instead of the triangular lattice")
    g.add_argument("--seed", type=int, default=0, metavar="S",
                   help="random seed of the disordered packing (default 0)")
    g.add_argument("--polydispersity", type=float, default=0.1, metavar="P",
                   help="disordered radii uniform in [1-P, 1+P] (default 0.1)")
    g = p.add_argument_group("drying, events and solver")
    g.add_argument("--schedule", choices=("volume", "radius"), default="volume",
                   help="bead volume (default) or radius linear in the increment count")
    g.add_argument("--n-steps", type=int, default=100, metavar="N",
                   help="base increments from wet to dry (default 100)")
    g.add_argument("--max-overlap-step", type=float, default=0.1, metavar="F",
                   help="adaptive cap: overlap change per increment as a fraction of "
                        "delta_eq (default 0.1)")
    g.add_argument("--events", choices=("one", "batch", "bisection"), default="one",
                   help="break the most overstretched bond and re-relax (default), all "
                        "at once, or bisect the load of the first break")
    g.add_argument("--criterion", choices=("contact_loss", "max_tension"),
                   default="contact_loss",
                   help="break at delta <= 0 (default) or delta < delta_eq/3")
    g.add_argument("--solver", choices=("fista", "proximal"), default="fista",
                   help="accelerated (default) or plain proximal gradient")
    g.add_argument("--tol", type=float, default=1e-8, metavar="F",
                   help="gradient-mapping tolerance in force units (default 1e-8)")
    g.add_argument("--max-iter", type=int, default=200_000, metavar="N",
                   help="iteration cap per relaxation (default 200000)")
    g = p.add_argument_group("output")
    g.add_argument("--out", metavar="DIR",
                   help="write DIR/state.npz (final state) and DIR/summary.json")
    g.add_argument("--json", action="store_true", help="print the summary as one JSON line")
    g.add_argument("--trajectory", metavar="FILE.gsd",
                   help="write the drying frames to a HOOMD-schema GSD file (needs gsd; "
                        "opens in OVITO)")
    g.add_argument("--trajectory-every", type=int, default=1, metavar="K",
                   help="keep every K-th drying increment in --trajectory (default 1)")
    g.add_argument("--progress", choices=("auto", "on", "off"), default="auto",
                   help="progress bar on stderr (auto: when stderr is a terminal and the "
                        "run is long)")


def _params(args):
    from dem import Params

    return Params(
        phi=args.phi, delta_hat=args.delta_hat, friction=args.friction, m=args.m,
        beads=args.beads, disk_radius=args.disk_radius, disordered=args.disordered,
        seed=args.seed, polydispersity=args.polydispersity, schedule=args.schedule,
        n_steps=args.n_steps, max_overlap_step=args.max_overlap_step, events=args.events,
        criterion=args.criterion, solver=args.solver, tol=args.tol, max_iter=args.max_iter,
    )


def _long_run(params) -> bool:
    """Rough guess whether a run takes more than a few seconds (for ``--progress auto``)."""
    from dem.drying import drying_schedule

    beads = params.beads or 3.63 * (params.disk_radius or 0) ** 2
    return beads * len(drying_schedule(params)) > 2e5


def run(args) -> int:
    import dem
    from compare._cliutil import print_json, to_jsonable, write_text_atomic

    params = _params(args)
    if args.progress == "auto":
        progress = sys.stderr.isatty() and _long_run(params)
    else:
        progress = args.progress == "on"
    if args.trajectory:
        from dem.trajectory import TrajectoryWriter

        with TrajectoryWriter(args.trajectory, every=args.trajectory_every) as traj:
            result = dem.simulate(params, progress=progress, observer=traj)
    else:
        result = dem.simulate(params, progress=progress)
    summary = result.summary()
    if args.out:
        from pathlib import Path

        out = Path(args.out)
        result.save(out / "state.npz")
        write_text_atomic(out / "summary.json",
                          json.dumps(to_jsonable(summary), indent=2) + "\n")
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
    return 0
