"""``crackscale timeseries``: a time-lapse's crack evolution beside a DEM drying trajectory."""

from __future__ import annotations

HELP = "draw a stack's L_c, N and clusters beside a DEM trajectory's u, N_u and clusters"

DESCRIPTION = """\
Draw crack evolution through drying on shared axes: the time-series table of a stack
(crackscale analyze STACK --out DIR writes DIR/<stem>_timeseries.csv: L_c, N, clusters
per frame) and a DEM trajectory (crackscale simulate ... --trajectory run.gsd: u = 3M - B,
N_u = 12 M^2/u^2 and the cluster count at every recorded increment). Either may be given
alone.

Both run against drying progress in [0, 1]: the experiment from its first to its last
frame (by the metadata times, else the frame index), the DEM by the fraction of bead
volume lost, (1 - rho^3)/(1 - rho_end^3), which runs linearly in time under steady
evaporation. The model has no time scale, so only the end points are matched.

--table writes the DEM trajectory as a table (CSV or Parquet): step, rho, progress, M,
u, N_u, events, bonds_intact, n_clusters.

examples:
  crackscale simulate --phi 2 --delta-hat 0.1 --friction 0.05 --disk-radius 10 \\
      --trajectory run.gsd
  crackscale timeseries --stack-table out/drying_timeseries.csv --trajectory run.gsd \\
      -o evolution.png
"""


def add_arguments(p) -> None:
    p.add_argument("--stack-table", metavar="CSV",
                   help="time-series table of a stack (<stem>_timeseries.csv)")
    p.add_argument("--trajectory", metavar="FILE.gsd",
                   help="DEM drying trajectory (crackscale simulate --trajectory)")
    p.add_argument("-o", "--output", metavar="FIGURE", required=True,
                   help="figure file (.png, .pdf, .svg)")
    p.add_argument("--table", metavar="FILE",
                   help="also write the trajectory's table here (.csv or .parquet)")
    p.add_argument("--label", default="experiment", help="legend label of the stack")


def run(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from compare.timeseries import read_stack_table, save_side_by_side, trajectory_table

    if not (args.stack_table or args.trajectory):
        raise ValueError("give --stack-table, --trajectory, or both")
    if args.table and not args.trajectory:
        raise ValueError("--table writes the trajectory's table: give --trajectory")
    stack = read_stack_table(args.stack_table) if args.stack_table else None
    traj = trajectory_table(args.trajectory) if args.trajectory else None
    if args.table:
        from compare.tables import write_table

        write_table(traj, args.table, schema=False)
    path = save_side_by_side(args.output, stack, traj, stack_label=args.label)
    print(f"wrote {path}" + (f" and {args.table}" if args.table else ""))
    return 0
