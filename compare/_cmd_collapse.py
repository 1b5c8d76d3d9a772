"""``crackscale collapse TABLE... [-o FIGURE] [--json]``: the scaling-law fit over run tables."""

from __future__ import annotations

HELP = "fit the scaling law to run tables and draw the collapse"
DESCRIPTION = """\
Fit N = C delta_hat^(2/3) Phi^-(2m/3+2/9) H_eff^(4/3) (Cho & Datta 2019, eq. 5) to the
rows of one or more run tables (CSV or Parquet, architecture.md schema): C for the theory
exponents with its confidence interval, the collapse quality r2 (R^2 of ln N about the
collapse line), and a free fit of the three exponents with bootstrap intervals.

With --json, one JSON object on stdout (keys C, r2, n_points, exponents, theory, ...);
otherwise a short text summary. -o FIGURE writes the collapse plot (PNG and PDF).
Rows with a false 'fitted' column are drawn but not fitted unless --all-rows.
"""


def add_arguments(p) -> None:
    p.add_argument("tables", nargs="+", metavar="TABLE", help="run tables (.csv, .parquet)")
    p.add_argument("-o", "--output", metavar="FIGURE",
                   help="write the collapse figure here (PNG, plus a PDF beside it)")
    p.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    p.add_argument("--m", type=float, default=9 / 4, help="stiffening exponent (default 9/4)")
    p.add_argument("--source", choices=("all", "simulation", "experiment"), default="all",
                   help="fit only these rows (all rows are drawn; default all)")
    p.add_argument("--all-rows", action="store_true",
                   help="also fit rows whose 'fitted' column is false (reproduce marks "
                        "fully cracked and finite-size dominated runs so)")
    p.add_argument("--bootstrap", type=int, default=2000, metavar="N",
                   help="bootstrap resamples for the free-fit intervals (default 2000)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")


def format_fit(fit) -> str:
    """A few lines of text summarising a CollapseFit."""
    lo, hi = fit.C_ci
    lines = [f"C = {fit.C:.4g}  [{lo:.4g}, {hi:.4g}]  ({fit.level:.0%} CI; paper 3.39, "
             f"other N definition)",
             f"r2 = {fit.r2:.4f} (R^2 of ln N about the collapse line), n = {fit.n_points}",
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
    from compare.tables import read_tables

    table = read_tables(args.tables)
    rows = table if args.source == "all" else table[table["source"] == args.source]
    if "fitted" in rows and not args.all_rows:
        rows = rows[rows["fitted"].fillna(True).astype(bool).to_numpy()]
    if len(rows) == 0:
        raise ValueError(f"the tables have no {args.source} rows")
    fit = collapse(rows, m=args.m, n_boot=args.bootstrap, seed=args.seed)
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
