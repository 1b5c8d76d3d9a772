"""``crackscale sweep``: many DEM runs from a TOML configuration, in parallel, resumable."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "many DEM runs in parallel (local pool or Dask cluster), resumable"
DESCRIPTION = """\
Run the Cartesian product of the [sweep] lists of CONFIG.toml ([fixed] holds single
values; keys are dem.Params fields: phi, delta_hat, friction, disk_radius or beads,
disordered, seed, solver options). Example: examples/sweep_fig2d.toml.

Each run is written atomically to its own directory OUT/<hash of its parameters>
(params.json, summary.json, state.npz; error.json for a failed run). Finished runs are
skipped, so running the same command again completes an interrupted sweep. OUT/runs.csv
(and runs.parquet with pyarrow) is rebuilt from all finished runs in OUT.

Exit status: 0 when every run finished, 1 when some run failed (the others still run),
2 for a bad configuration (nothing runs).
"""


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def add_arguments(p) -> None:
    p.add_argument("config", metavar="CONFIG.toml", help="sweep configuration (TOML)")
    p.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="local worker processes (default: all available cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (tcp://host:8786): run on that cluster "
                        "(its workers need crackscale installed, and OUT must be on a "
                        "filesystem they share)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="sweep directory (default: ./<config name>)")
    p.add_argument("--trajectory-every", type=_positive_int, default=None, metavar="K",
                   help="also write OUT/<run>/trajectory.gsd with every K-th increment")
    p.add_argument("--no-progress", dest="progress", action="store_false", default=None,
                   help="no progress bar (it is shown when stderr is a terminal)")
    p.add_argument("--json", action="store_true",
                   help="print the closing summary as one JSON object")


def run(args) -> int:
    from compare._cliutil import print_json
    from compare.sweep import load_config, run_sweep

    config = Path(args.config)
    runs = load_config(config)  # a bad configuration stops here, before any run
    out = Path(args.out) if args.out else Path.cwd() / config.stem
    summary = run_sweep(runs, out, workers=args.workers, scheduler=args.scheduler,
                        progress=args.progress, trajectory_every=args.trajectory_every)
    if args.json:
        print_json(summary.to_dict())
    else:
        print(summary.line())
    for key, message in summary.failures.items():
        print(f"failed: {key}: {message} (see {out / key / 'error.json'})", file=sys.stderr)
    return 0 if summary.ok else 1
