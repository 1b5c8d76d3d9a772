"""``crackscale collapse TABLE... [-o FIGURE] [--json]``: the scaling-law fit over run tables."""

from __future__ import annotations

from compare.law import LAW_TEXT, M_DEFAULT

HELP = "fit the scaling law to run tables and draw the collapse"
DESCRIPTION = f"""\
Fit N = C * {LAW_TEXT} (Cho & Datta 2019, eq. 5)
to the rows of one or more run tables (CSV or Parquet, architecture.md schema): C for
the theory exponents with its confidence interval, the collapse quality r2 (R^2 of ln N about the
collapse line), and a free fit of the three exponents with bootstrap intervals.

With --json, one JSON object on stdout (keys C, r2, n_points, exponents, theory, ...);
otherwise a short text summary. -o FIGURE writes the collapse plot (PNG and PDF).
Rows with a false 'fitted' column are drawn but not fitted unless --all-rows.

--dem-size picks the DEM observable used as the simulations' N: N_u (default, the
table's N), N_open, N_crack or N_cells (from the crack length, as images measure N;
the ones to use when disordered packings are pooled, whose N_u stays below about 12).
N_crack counts the cells in the beads' solid area, N_cells in the whole outlined area
the crack network cuts (the frames of crackvision's --packing-area solid and cells;
N_cells stays at about one bead or more when a packing fragments). The JSON
(dem_size, C_definition), the text summary and the figure name it. A 'fitted' column
is kept as written (reproduce sets it from N_u).
"""


def add_arguments(p) -> None:
    p.add_argument("tables", nargs="+", metavar="TABLE", help="run tables (.csv, .parquet)")
    p.add_argument("-o", "--output", metavar="FIGURE",
                   help="write the collapse figure here (PNG, plus a PDF beside it)")
    p.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    p.add_argument("--m", type=float, default=M_DEFAULT, help="stiffening exponent (default 9/4)")
    p.add_argument("--source", choices=("all", "simulation", "experiment"), default="all",
                   help="fit only these rows (all rows are drawn; default all)")
    p.add_argument("--all-rows", action="store_true",
                   help="also fit rows whose 'fitted' column is false (reproduce marks "
                        "fully cracked and finite-size dominated runs so)")
    p.add_argument("--bootstrap", type=int, default=2000, metavar="N",
                   help="bootstrap resamples for the free-fit intervals (default 2000)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument("--dem-size", choices=("N_u", "N_open", "N_crack", "N_cells"), default="N_u",
                   help="DEM observable taken as the simulations' N: N_u = 12 M^2/u^2 "
                        "(bond count, the table's N; default), N_open (hairline breaks "
                        "counted as bonds), N_crack or N_cells (from the crack length, as "
                        "for images, in the solid or the cell frame). Tables with simulation rows must have that column.")


def format_fit(fit) -> str:
    """A few lines of text summarising a CollapseFit."""
    from compare.law import DEM_SIZES, PAPER_C

    lo, hi = fit.C_ci
    dem_size = fit.dem_size
    lines = [f"C = {fit.C:.4g}  [{lo:.4g}, {hi:.4g}]  ({fit.level:.0%} CI; paper {PAPER_C}, "
             f"other N definition)",
             f"r2 = {fit.r2:.4f} (R^2 of ln N about the collapse line), n = {fit.n_points}",
             f"DEM N = {dem_size} ({DEM_SIZES.get(dem_size, '?')})",
             "free exponents (bootstrap CI)       theory"]
    for name, e in fit.exponents.items():
        if e.free:
            lines.append(f"  {name:<9} {e.value:+.3f}  [{e.ci[0]:+.3f}, {e.ci[1]:+.3f}]"
                         f"   {e.theory:+.3f}")
        else:
            lines.append(f"  {name:<9} held at theory (does not vary)   {e.theory:+.3f}")
    return "\n".join(lines)


def run(args) -> int:
    from compare._cliutil import print_json
    from compare.fit import collapse
    from compare.tables import read_table, read_tables, with_dem_size

    dem_size = args.dem_size
    if dem_size != "N_u":
        # name the file that lacks the column: after concatenation it is only NaNs
        for path in args.tables:
            t = read_table(path)
            if (t["source"].astype(str) == "simulation").any() and dem_size not in t:
                raise ValueError(f"{path} has no {dem_size!r} column (--dem-size "
                                 f"{dem_size}); rebuild it from current DEM summaries")
    table = read_tables(args.tables)
    # every row is drawn, so the choice applies to the whole table, not just the fit
    table = with_dem_size(table, dem_size)
    rows = table if args.source == "all" else table[table["source"] == args.source]
    if "fitted" in rows and not args.all_rows:
        rows = rows[rows["fitted"].fillna(True).astype(bool).to_numpy()]
    if len(rows) == 0:
        raise ValueError(f"the tables have no {args.source} rows")
    fit = collapse(rows, m=args.m, n_boot=args.bootstrap, seed=args.seed, dem_size=dem_size)
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from compare.figures import plot_collapse, save_figure

        ax = plot_collapse(table, fit, m=args.m)
        save_figure(ax.figure, args.output)
        plt.close(ax.figure)
    if args.json:
        print_json(fit.to_dict())
    else:
        print(format_fit(fit))
    return 0
