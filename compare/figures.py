"""Figures for print: the collapse (paper Fig. 3), the sweeps (Fig. 2d-f), a gallery (Fig. 2a-c).

Every figure function takes a run table (and a fit where relevant), draws on axes it is
given or on a new figure sized for one journal column, and returns the axes (or the
figure for multi-panel plots). :func:`save_figure` writes PNG and PDF side by side.
matplotlib is imported only inside the functions.
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path

import numpy as np
import pandas as pd

from compare.law import M_DEFAULT, PAPER_C, VARIABLES, collapse_variable, theory_exponents
from compare.regression import sweep_exponent
from compare.ensembles import ensemble
from compare.tables import with_dem_size

#: Okabe-Ito colours: distinguishable in colour-blind vision and in gray print.
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
EXPERIMENT_MARKERS = ("s", "^", "D", "v", "p", "h")
COLUMN_WIDTH_IN = 3.4  # one PRL column

_STYLE = {
    "font.size": 8, "axes.labelsize": 8, "axes.titlesize": 8, "legend.fontsize": 6.5,
    "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.linewidth": 0.6,
    "xtick.direction": "in", "ytick.direction": "in", "xtick.top": True, "ytick.right": True,
    "xtick.major.width": 0.6, "ytick.major.width": 0.6, "xtick.minor.width": 0.4,
    "ytick.minor.width": 0.4, "lines.linewidth": 1.0, "lines.markersize": 4,
    "legend.frameon": False, "savefig.bbox": "tight", "savefig.dpi": 200,
    "pdf.fonttype": 42, "mathtext.fontset": "dejavuserif", "font.family": "serif",
}

LABELS = {"delta_hat": r"$\hat\delta_{\rm wet}$", "Phi": r"$\Phi$",
          "H_eff": r"$\mathcal{H}$"}

#: Mathtext symbol of each DEM observable that can be the simulations' N.
DEM_SIZE_LABELS = {"N_u": r"$N_u$", "N_open": r"$N_{\rm open}$",
                   "N_crack": r"$N_{\rm crack}$", "N_cells": r"$N_{\rm cells}$"}


@contextlib.contextmanager
def print_style():
    """Context manager applying the print style to figures made inside it."""
    import matplotlib.pyplot as plt

    with plt.rc_context(_STYLE):
        yield


def _new_axes(ax, size=(COLUMN_WIDTH_IN, 2.8)):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax
    fig, ax = plt.subplots(figsize=size, layout="constrained")
    return ax


def _new_row(axes, n: int, size):
    """``axes`` if given, else a new row of ``n`` panels of the figure size ``size``
    [in]; returns ``(figure, sequence of axes)``. Call inside :func:`print_style`."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, grid = plt.subplots(1, n, figsize=size, layout="constrained", squeeze=False)
        axes = grid[0]
    return axes[0].figure, axes


def save_figure(fig, path, *, pdf: bool = True) -> list[Path]:
    """Save ``fig`` to ``path`` (PNG by default suffix) and a PDF sibling; returns the paths.

    Written atomically, so a reader never sees a partial image.
    """
    from _crackscale_io import atomic_output

    path = Path(path)
    if path.suffix.lower() not in (".png", ".pdf", ".svg"):
        path = path.with_suffix(".png")
    out = []
    targets = [path] + ([path.with_suffix(".pdf")] if pdf and path.suffix != ".pdf" else [])
    for target in targets:
        with atomic_output(target) as tmp:
            fig.savefig(tmp, format=target.suffix[1:])
        out.append(target)
    return out


def _x_log_sigma(df: pd.DataFrame, m: float) -> np.ndarray:
    """First-order log-space uncertainty of the collapse variable per row."""
    th = theory_exponents(m)
    var = np.zeros(len(df))
    for v in VARIABLES:
        col = f"{v}_err"
        if col in df:
            rel = pd.to_numeric(df[col], errors="coerce").to_numpy(float) / df[v].to_numpy(float)
            var += np.where(np.isfinite(rel), (th[v] * rel) ** 2, 0.0)
    return np.sqrt(var)


def plot_collapse(table: pd.DataFrame, fit=None, *, ax=None, m: float | None = None,
                  show_paper: bool = True, dem_size: str | None = None):
    """Collapse plot: ``N`` against ``x = delta_hat^(2/3) Phi^-(2m/3+2/9) H_eff^(4/3)``.

    Simulations are circles (filled ordered, open disordered; rows with a false
    ``fitted`` column, e.g. outside the fit window, hollow grey); experiments one marker
    per bead class (faded when not fitted) with error bars (``N_err`` and the propagated uncertainty of ``x``).
    The fitted ``C x`` line is solid; the paper's ``3.39 x`` dashed (its ``N`` is
    defined differently, so only the slope is comparable).

    ``dem_size`` (default: the fit's, else ``"N_u"``) is the DEM observable drawn as the
    simulations' ``N`` (:func:`compare.tables.with_dem_size`); the legend names it, and
    the y label too when it is not ``N_u``.

    Returns
    -------
    matplotlib.axes.Axes
    """
    m = m if m is not None else (fit.m if fit is not None else M_DEFAULT)
    if dem_size is None:
        dem_size = fit.dem_size if fit is not None else "N_u"
    sym = DEM_SIZE_LABELS.get(dem_size, dem_size)
    with print_style():
        own_axes = ax is None
        ax = _new_axes(ax, size=(COLUMN_WIDTH_IN, 3.6))
        df = with_dem_size(table, dem_size).reset_index(drop=True)
        x = collapse_variable(df, m=m)
        src = df["source"].astype(str) if "source" in df else pd.Series("simulation",
                                                                          index=df.index)
        sim = (src == "simulation").to_numpy()
        dis = df["disordered"].fillna(False).astype(bool).to_numpy() if "disordered" in df \
            else np.zeros(len(df), bool)
        N = df["N"].to_numpy(float)
        fitted = df["fitted"].fillna(True).astype(bool).to_numpy() if "fitted" in df \
            else np.ones(len(df), bool)
        for mask, face, lab in ((sim & ~dis & fitted, COLORS[0], "DEM, ordered"),
                                (sim & dis & fitted, "none", "DEM, disordered")):
            if mask.any():
                ax.plot(x[mask], N[mask], "o", mfc=face, mec=COLORS[0], mew=0.7, ls="none",
                        label=f"{lab} ({sym})", zorder=3)
        if (sim & ~fitted).any():
            # outside the fit window (compare.window) or marked not fitted: hollow grey
            ax.plot(x[sim & ~fitted], N[sim & ~fitted], "o", mfc="none", mec="0.6", mew=0.7,
                    ms=3.5, ls="none", label="DEM, not fitted", zorder=2)
        exp = ~sim
        if exp.any():
            classes = df.loc[exp, "bead_class"].fillna("").astype(str) if "bead_class" in df \
                else pd.Series("", index=df.index[exp])
            for k, cls in enumerate(pd.unique(classes)):
                sel = np.zeros(len(df), bool)
                sel[classes.index[classes == cls]] = True
                for use, alpha in ((sel & fitted, 1.0), (sel & ~fitted, 0.35)):
                    if not use.any():
                        continue
                    nerr = df["N_err"].to_numpy(float)[use] if "N_err" in df else None
                    xs = _x_log_sigma(df[use], m) * x[use]
                    ax.errorbar(x[use], N[use],
                                yerr=None if nerr is None else np.nan_to_num(nerr), xerr=xs,
                                fmt=EXPERIMENT_MARKERS[k % len(EXPERIMENT_MARKERS)],
                                color=COLORS[1 + k % (len(COLORS) - 1)], mfc="white", mew=0.8,
                                elinewidth=0.5, capsize=1.5, ms=4.5, zorder=4, alpha=alpha,
                                label=f"images{': ' + cls if cls else ''}"
                                      + ("" if alpha == 1.0 else " (not fitted)"))
        xs = np.geomspace(x.min() / 1.5, x.max() * 1.5, 50)
        if fit is not None:
            ax.plot(xs, fit.C * xs, "-", color="k", lw=0.9, zorder=2,
                    label=f"fit $C$ = {fit.C:.3g}, $R^2$ = {fit.r2:.2f}")
        if show_paper:
            ax.plot(xs, PAPER_C * xs, "--", color="0.45", lw=0.8, zorder=1,
                    label=f"paper $C$ = {PAPER_C} (other $N$ definition)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"$\hat\delta_{\rm wet}^{2/3}\,\Phi^{-(2m/3+2/9)}\,\mathcal{H}^{4/3}$"
                      f"   ($m$ = {m:g})")
        # the default label stays as published; another DEM observable is named on it
        ax.set_ylabel(r"cluster size $N$" if dem_size == "N_u"
                      else rf"cluster size $N$ (DEM: {sym})")
        if own_axes:  # room below the axes: the legend never hides a point
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=2,
                      handlelength=1.6, columnspacing=1.0)
        else:
            ax.legend(loc="upper left", handlelength=1.6, frameon=True, framealpha=0.85,
                      edgecolor="none", borderpad=0.3)
    return ax


def sweep_rows(table: pd.DataFrame, variable: str) -> pd.DataFrame:
    """Simulation rows belonging to the sweep over ``variable``.

    Uses a ``sweep`` column when present (tags joined by ``+`` for a run in several
    sweeps); otherwise every group of rows that shares the
    other two variables and takes at least three values of ``variable``.
    """
    sim = table[table["source"].astype(str) == "simulation"] if "source" in table else table
    if "sweep" in sim and sim["sweep"].notna().any():
        # a run can belong to several sweeps (the base point): tags joined by "+"
        member = sim["sweep"].fillna("").astype(str).str.split("+").apply(
            lambda tags: variable in tags)
        return sim[member.to_numpy(bool)]
    others = [v for v in VARIABLES if v != variable]
    keep = []
    for _, g in sim.groupby([sim[o].round(12) for o in others]):
        if g[variable].round(12).nunique() >= 3:
            keep.append(g)
    return pd.concat(keep) if keep else sim.iloc[:0]


def plot_sweeps(table: pd.DataFrame, *, m: float = M_DEFAULT, axes=None):
    """Three panels like the paper's Fig. 2d-f: ``N`` against ``H_eff``, ``Phi``, ``delta_hat``.

    One parameter varies per panel; each series (same other parameters, ordered filled /
    disordered open) is drawn with its points joined, and the panel's pooled log-log slope
    (one intercept per series, :func:`compare.regression.sweep_exponent`) is drawn and quoted
    against the theory exponent.

    Returns
    -------
    matplotlib.figure.Figure
    """
    th = theory_exponents(m)
    with print_style():
        fig, axes = _new_row(axes, 3, (2 * COLUMN_WIDTH_IN, 2.5))
        for ax, var in zip(axes, ("H_eff", "Phi", "delta_hat")):
            rows = sweep_rows(table, var)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(LABELS[var])
            ax.set_ylabel(r"$N$")
            if len(rows) == 0:
                ax.text(0.5, 0.5, "no sweep", transform=ax.transAxes, ha="center")
                continue
            others = [v for v in VARIABLES if v != var]
            group_cols = others + [c for c in ("disordered",) if c in rows]
            # draw seed ensembles (geometric means, SE of mean ln N); fit the individual runs
            shown = ensemble(rows) if "source" in rows else rows
            for k, (key, g) in enumerate(shown.groupby(group_cols, sort=True)):
                g = g.sort_values(var)
                dis = bool(g["disordered"].iloc[0]) if "disordered" in g else False
                color = COLORS[k % len(COLORS)]
                lab = ", ".join(f"{LABELS[o]}={g[o].iloc[0]:.3g}" for o in others)
                ax.errorbar(g[var], g["N"],
                            yerr=np.nan_to_num(g["N_err"].to_numpy(float)) if "N_err" in g
                            else None, fmt="o-", color=color, mfc="none" if dis else color,
                            mew=0.7, lw=0.5, elinewidth=0.5, capsize=1.5,
                            label=lab + (" (dis.)" if dis else ""))
            if "fitted" in rows:
                out = rows[~rows["fitted"].astype(bool)]
                if len(out):
                    ax.plot(out[var], out["N"], "x", color="0.55", ms=4, mew=0.8, zorder=5,
                            label="not fitted")
                rows = rows[rows["fitted"].astype(bool)]
            try:
                s = sweep_exponent(rows, var)
            except ValueError:
                s = None
            if s is not None:
                ci = s["ci"]
                pm = (ci[1] - ci[0]) / 2 if all(map(math.isfinite, ci)) else math.nan
                ax.set_title(f"fit slope {s['value']:.2f} $\\pm$ {pm:.2f} (solid)\n"
                             f"theory {th[var]:.2f} (dotted)")
                # each series' line with the common fitted slope (solid) and with the
                # theory slope (dotted), both through the series' geometric centre
                for key, g in rows.groupby(group_cols, sort=True):
                    xv = np.geomspace(g[var].min(), g[var].max(), 20)
                    x0 = np.exp(np.log(g[var]).mean())
                    y0 = np.exp(np.log(g["N"]).mean())
                    ax.plot(xv, y0 * (xv / x0) ** s["value"], "-", color="k", lw=0.9,
                            alpha=0.7, zorder=1)
                    ax.plot(xv, y0 * (xv / x0) ** th[var], ":", color="0.35", lw=0.9,
                            zorder=1)
            _plain_log_ticks(ax, sweep_rows(table, var)[var].unique())
            ax.legend(loc="best", fontsize=5)
    return fig


def _plain_log_ticks(ax, xvalues):
    """Label a short log axis with plain numbers: x at the swept values, y at 1-2-5."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    ax.xaxis.set_major_locator(FixedLocator(sorted(xvalues)))
    ax.xaxis.set_major_formatter(fmt)
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(fmt)
    ax.yaxis.set_minor_formatter(NullFormatter())


def _draw_beads(ax, positions, radii, labels):
    """Draw beads as disks coloured by cluster (a stand-in when Result.plot is missing)."""
    from matplotlib.collections import EllipseCollection

    labels = np.asarray(labels)
    _, inv = np.unique(labels, return_inverse=True)
    rng = np.random.default_rng(0)  # fixed shuffle so that neighbouring clusters differ
    perm = rng.permutation(max(inv.max() + 1, 1))
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    colors = cmap((perm[inv] % 20) / 19.0)
    d = 2 * np.asarray(radii)
    coll = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=positions,
                             offset_transform=ax.transData, facecolors=colors,
                             edgecolors="0.2", linewidths=0.2)
    ax.add_collection(coll)
    ax.set_xlim(positions[:, 0].min() - 2, positions[:, 0].max() + 2)
    ax.set_ylim(positions[:, 1].min() - 2, positions[:, 1].max() + 2)
    ax.set_aspect("equal")
    ax.set_axis_off()


def plot_gallery(results, *, titles=None, axes=None):
    """A row of final packings coloured by cluster, like the paper's Fig. 2a-c.

    Parameters
    ----------
    results : sequence of dem.Result (or objects with ``positions``, ``radii``, ``labels``)
    titles : sequence of str, optional
        Panel titles; by default ``Phi``, ``delta_hat``, friction and ``N_u``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    results = list(results)
    with print_style():
        fig, axes = _new_row(axes, len(results), (2 * COLUMN_WIDTH_IN, 2 * COLUMN_WIDTH_IN
                                                  / max(len(results), 1) + 0.3))
        for k, (ax, res) in enumerate(zip(axes, results)):
            drawn = False
            if hasattr(res, "plot"):
                try:
                    res.plot(ax=ax)
                    drawn = True
                except TypeError:
                    drawn = False
            if not drawn:
                _draw_beads(ax, np.asarray(res.positions), np.asarray(res.radii),
                            np.asarray(res.labels))
            if titles is not None:
                title = titles[k]
            else:
                p = res.params
                title = (f"$\\Phi$={p.phi:g}, $\\hat\\delta$={p.delta_hat:g}, "
                         f"$f$={p.friction:g}\n$N_u$={res.N_u:.1f}, M={res.M}")
            ax.set_title(title, fontsize=6.5)
            ax.set_axis_off()
            ax.set_aspect("equal")
    return fig
