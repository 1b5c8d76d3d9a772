"""``crackscale collapse TABLE... [-o FIGURE] [--json]``: the scaling-law fit over run tables."""

from __future__ import annotations

from compare.law import LAW_TEXT, M_DEFAULT
from compare.window import K_MIN, N_MIN

HELP = "fit the scaling law to run tables and draw the collapse"
DESCRIPTION = f"""\
Fit N = C * {LAW_TEXT} (Cho & Datta 2019, eq. 5)
to the rows of one or more run tables (CSV or Parquet, architecture.md schema): C for
the theory exponents with its confidence interval, the collapse quality r2 (R^2 of ln N about the
collapse line), and a free fit of the three exponents with bootstrap intervals.

Ensembles. Simulation rows that differ only in their seed (every other dem.Params
field equal) are first reduced to one row each (compare.ensemble): N is the geometric
mean over the seeds, exp(mean ln N), and N_err = N * sd(ln N)/sqrt(n), the standard
error of mean ln N. --no-ensemble fits the single runs.

Fit window (compare.window). The headline fit uses the rows with
  N_MIN <= N <= M / K_MIN  (inclusive)  and not every bond broken,
N the fitted size in beads, M the packing's bead count (rows without M: N >= N_MIN
only): K_MIN is the least number of clusters (near crack onset N is set by the packing
size), N_MIN the least cluster size (bead-scale fragmentation below). Defaults
N_MIN = {N_MIN:g}, K_MIN = {K_MIN:g}, set before looking at any result. The fit over
every row is reported beside it, with the rows excluded per reason; the figure draws
excluded rows hollow and grey. --no-window fits every row.

With --json, one JSON object on stdout (keys C, r2, n_points, exponents, theory, ... of
the windowed fit; 'window': rule, numbers, excluded counts; 'all_points': the fit over
every row); otherwise a short text summary of both. -o FIGURE writes the collapse plot
(PNG and PDF). Rows with a false 'fitted' column are drawn but not fitted unless
--all-rows.

--dem-size picks the DEM observable used as the simulations' N: by default (auto)
N_cells, from the crack length as images measure N, where every simulation row has it
(tables built from older summaries fall back to N_u, the table's N; the output names
the one used); or
N_u (the paper's bond count; a disordered packing's N_u stays below about 12), N_open,
N_crack.
N_crack counts the cells in the beads' solid area, N_cells in the whole outlined area
the crack network cuts (the frames of crackvision's --packing-area solid and cells;
N_cells stays at about one bead or more when a packing fragments). The JSON
(dem_size, C_definition), the text summary and the figure name it; the window judges
that N. A 'fitted' column is honoured as written (reproduce's tables carry none: their
'in_window' column is the single run's window on N_u, for reading only).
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
                   help="also fit rows whose 'fitted' column is false (a mark of your "
                        "own; the fit window is separate: --no-window)")
    p.add_argument("--bootstrap", type=int, default=2000, metavar="N",
                   help="bootstrap resamples for the free-fit intervals (default 2000)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument("--dem-size", choices=("auto", "N_u", "N_open", "N_crack", "N_cells"),
                   default="auto",
                   help="DEM observable taken as the simulations' N: N_cells (from the "
                        "crack length in the cell frame, what an image's N measures), "
                        "N_crack (the same in the solid frame), N_u = 12 M^2/u^2 (the "
                        "paper's bond count), N_open (hairline breaks counted as bonds). "
                        "Default auto: N_cells where every simulation row has it, else "
                        "N_u (tables from older summaries). A named column must exist.")
    p.add_argument("--window-min-n", type=float, default=N_MIN, metavar="N",
                   help=f"fit window: least fitted N in beads (default {N_MIN:g})")
    p.add_argument("--window-min-clusters", type=float, default=K_MIN, metavar="K",
                   help=f"fit window: least clusters per packing, N <= M/K "
                        f"(default {K_MIN:g})")
    p.add_argument("--no-window", action="store_true",
                   help="fit every row (no fit window); the all-points fit")
    p.add_argument("--no-ensemble", action="store_true",
                   help="fit single runs instead of seed-ensemble means")


def format_windowed(wf) -> str:
    """The windowed fit's summary, then the window and the all-points fit in brief."""
    from compare.window import window_text

    lines = [format_fit(wf.fit), f"fit window: {window_text(wf.min_n, wf.min_clusters)}; "
             f"{wf.fit.n_points} rows in, excluded: " + ", ".join(
                 f"{k.replace('_', ' ')} {v}" for k, v in wf.excluded.items())]
    a = wf.all_points
    if a is None:
        lines.append("all points: not fittable")
    else:
        lines.append(f"all points (n = {a.n_points}): C = {a.C:.4g}, r2 = {a.r2:.4f}; free "
                     + ", ".join(f"{k} {e.value:+.3f}" if e.free else f"{k} held"
                                 for k, e in a.exponents.items()))
    return "\n".join(lines)


def _noise_lines(fit) -> list[str]:
    """How much of the misfit the stated errors (sampling) explain."""
    share = fit.noise_share
    if share != share:
        return []
    if share >= 1.0:
        return ["  the stated errors are as large as the whole misfit: the law fits "
                "within sampling"]
    return [f"  {100 * share:.1f}% of the misfit is the stated errors; with every error "
            f"at zero r2 would be at most {fit.r2_without_noise():.4f}"]


def format_fit(fit) -> str:
    """A few lines of text summarising a CollapseFit."""
    from compare.law import DEM_SIZES, PAPER_C

    lo, hi = fit.C_ci
    dem_size = fit.dem_size
    lines = [f"C = {fit.C:.4g}  [{lo:.4g}, {hi:.4g}]  ({fit.level:.0%} CI; paper {PAPER_C}, "
             f"other N definition)",
             f"r2 = {fit.r2:.4f} (R^2 of ln N about the collapse line), n = {fit.n_points}",
             *_noise_lines(fit),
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
    import pandas as pd

    from compare._cliutil import print_json
    from compare.ensembles import ensemble
    from compare.fit import collapse
    from compare.law import resolve_dem_size
    from compare.tables import order_columns, read_table, with_dem_size
    from compare.window import collapse_windowed

    # each table is read once: the per-file check names the file that lacks a column
    # (after concatenation it is only NaNs)
    if not args.tables:
        raise ValueError("no run tables given")
    parts = [(path, read_table(path)) for path in args.tables]
    table = order_columns(pd.concat([t for _, t in parts], ignore_index=True))
    # "auto": the summary and the JSON name the observable used ("DEM N = ...")
    dem_size = resolve_dem_size(table, args.dem_size)
    if dem_size != "N_u":
        for path, t in parts:
            if (t["source"].astype(str) == "simulation").any() and dem_size not in t:
                raise ValueError(f"{path} has no {dem_size!r} column (--dem-size "
                                 f"{dem_size}); rebuild it from current DEM summaries")
    # every row is drawn, so the choice applies to the whole table, not just the fit
    table = with_dem_size(table, dem_size)
    if not args.no_ensemble:
        table = ensemble(table)
    rows = table if args.source == "all" else table[table["source"] == args.source]
    if "fitted" in rows and not args.all_rows:
        rows = rows[rows["fitted"].fillna(True).astype(bool).to_numpy()]
    if len(rows) == 0:
        raise ValueError(f"the tables have no {args.source} rows")
    kw = dict(m=args.m, n_boot=args.bootstrap, seed=args.seed, dem_size=dem_size)
    if args.no_window:
        fit = collapse(rows, **kw)
    else:
        fit = collapse_windowed(rows, min_n=args.window_min_n,
                                min_clusters=args.window_min_clusters, **kw)
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from compare.figures import plot_collapse, save_figure

        drawn = table
        if not args.no_window:  # rows outside the window: hollow grey
            from compare.window import in_window

            drawn = table.copy()
            inside = in_window(drawn, min_n=args.window_min_n,
                               min_clusters=args.window_min_clusters)
            old = drawn["fitted"].fillna(True).astype(bool).to_numpy() \
                if "fitted" in drawn else True
            drawn["fitted"] = inside & old
        ax = plot_collapse(drawn, fit.fit if hasattr(fit, "all_points") else fit, m=args.m)
        save_figure(ax.figure, args.output)
        plt.close(ax.figure)
    if args.json:
        print_json(fit.to_dict())
    else:
        print(format_fit(fit) if args.no_window else format_windowed(fit))
    return 0
