"""``crackscale reproduce [--quick] [--out DIR] [--workers N]``: the main job."""

from __future__ import annotations

import argparse

HELP = "run the whole chain on the embedded sample data: images, DEM sweeps, collapse, report"
DESCRIPTION = """\
Analyse the micrographs in sample_data/ into an experiment table, simulate the DEM
parameters that match them, run the one-at-a-time sweeps of the paper's Fig. 2d-f
(H_eff, Phi, delta_hat; ordered and disordered packings) and a finite-size series,
collapse everything on the scaling law, and write tables, figures and report.md into
--out. DEM runs are kept in OUT/runs/, so an interrupted run resumes.

--quick: 613-bead packings, a lattice with 5% radius scatter and a random packing at
seeds 1 and 2, the runs matched to the images at seeds 1-4 (about 2 minutes on two
cores).
Default (full): ~3300-bead packings, three seeds, sizes up to ~7300 beads (about
13 minutes on two cores, every core used).
"""


def add_arguments(p) -> None:
    p.add_argument("--quick", action="store_true", help="small, fast version (README demo)")
    p.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)  # test suite
    p.add_argument("--out", default="crackscale-out/reproduce", metavar="DIR",
                   help="output folder (default ./crackscale-out/reproduce)")
    p.add_argument("--data", default=None, metavar="DIR",
                   help="sample-data folder (default: the repository's sample_data/)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes for the DEM runs (default: every core)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args) -> int:
    from compare.reproduce import reproduce

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    mode = "tiny" if args.tiny else "quick" if args.quick else "full"
    res = reproduce(args.out, mode=mode, data=args.data, workers=args.workers,
                    progress=False if args.no_progress else None)
    print(f"report: {res.out / 'report.md'}")
    return 0
