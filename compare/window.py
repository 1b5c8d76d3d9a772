"""The fit window of the collapse: which rows the scaling law is fitted to (one stated rule).

Rule (:data:`WINDOW_RULE`). A row is *in the window* when

    ``N_MIN <= N <= M / K_MIN``   and   not every bond is broken,

boundaries inclusive, with ``N`` the row's fitted cluster size (after
:func:`compare.tables.with_dem_size`) in beads and ``M`` its bead count (for an image, the
imaged packing's, :func:`compare.rows.experiment_row`). Why:

- ``N <= M / K_MIN``: the packing holds at least ``K_MIN`` clusters. Near crack onset
  (one or a few clusters) ``N`` is set by the packing's size, not by the law
  (finite-size dominated; model.md §9).
- ``N >= N_MIN``: clusters of a few beads are bead-scale fragmentation, where ``N`` is
  set by the bead, not by the law (and the bond count's floor is ``N_u = 4/3``).
- every bond broken (simulation rows with ``bonds_intact <= 0``): ``N_u = 4/3`` whatever
  the parameters.

Rows without ``M`` (or with a NaN one) are judged by the ``N_MIN`` rule (and the bond
rule) alone. The defaults, ``N_MIN = 4`` beads and ``K_MIN = 10`` clusters, were chosen
before looking at any fit. ``min_n=None`` or ``min_clusters=None`` switches that part off.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

#: Least cluster size fitted [beads] (bead-scale fragmentation below).
N_MIN = 4.0

#: Least number of clusters a fitted packing holds: ``N <= M / K_MIN``.
K_MIN = 10

#: Reasons a row leaves the window, in the order they are tested (a row is counted under
#: the first that applies).
REASONS = ("all_bonds_broken", "too_few_clusters", "too_small")

WINDOW_RULE = ("fit window: N_MIN <= N <= M / K_MIN (inclusive; N in beads, M the "
               "packing's bead count, K_MIN the least number of clusters) and not every "
               "bond broken; rows without M by N >= N_MIN alone")


def window_text(min_n=N_MIN, min_clusters=K_MIN) -> str:
    """The rule with its numbers, e.g. ``"4 <= N <= M/10, not every bond broken"``."""
    parts = []
    lo = f"{min_n:g} <= " if min_n is not None else ""
    hi = f" <= M/{min_clusters:g}" if min_clusters is not None else ""
    if lo or hi:
        parts.append(f"{lo}N{hi}")
    parts.append("not every bond broken")
    return ", ".join(parts)


def exclusion_reasons(table: pd.DataFrame, *, min_n=N_MIN,
                      min_clusters=K_MIN) -> pd.Series:
    """Why each row is outside the window: one of :data:`REASONS`, or ``""`` when inside.

    Parameters
    ----------
    table : pandas.DataFrame
        Run-table rows with ``N`` (fitted size, beads); optional ``M``, ``source`` and
        ``bonds_intact`` (read for simulation rows only, or for every row without a
        ``source`` column).
    min_n : float or None, default :data:`N_MIN`
        Least ``N`` in the window [beads]; None: no lower bound.
    min_clusters : float or None, default :data:`K_MIN`
        Least number of clusters ``M / N``; None: no upper bound on ``N``.

    Returns
    -------
    pandas.Series of str, indexed like ``table``
    """
    if min_n is not None and not (np.isfinite(min_n) and min_n >= 0):
        raise ValueError(f"window min_n must be finite and >= 0, got {min_n}")
    if min_clusters is not None and not (np.isfinite(min_clusters) and min_clusters > 0):
        raise ValueError(f"window min_clusters must be finite and > 0, got {min_clusters}")
    n = len(table)
    N = pd.to_numeric(table["N"], errors="coerce").to_numpy(float)
    sim = ((table["source"].astype(str) == "simulation").to_numpy() if "source" in table
           else np.ones(n, bool))
    broken = np.zeros(n, bool)
    if "bonds_intact" in table:
        broken = sim & (pd.to_numeric(table["bonds_intact"], errors="coerce")
                        .to_numpy(float) <= 0)
    few = np.zeros(n, bool)
    if min_clusters is not None and "M" in table:
        M = pd.to_numeric(table["M"], errors="coerce").to_numpy(float)
        with np.errstate(invalid="ignore"):
            few = N * min_clusters > M  # NaN M compares False: rule not applied
    small = np.zeros(n, bool) if min_n is None else (N < min_n)
    out = np.full(n, "", dtype=object)
    for reason, hit in zip(REASONS[::-1], (small, few, broken)):  # first reason wins
        out[hit] = reason
    return pd.Series(out, index=table.index, name="excluded", dtype=object)


def in_window(table: pd.DataFrame, *, min_n=N_MIN, min_clusters=K_MIN) -> np.ndarray:
    """Boolean mask, shape (n,): rows inside the fit window (module doc)."""
    return (exclusion_reasons(table, min_n=min_n, min_clusters=min_clusters) == "").to_numpy()


def exclusion_counts(reasons: pd.Series) -> dict:
    """``{reason: count}`` for every reason of :data:`REASONS` (zeros included)."""
    return {r: int((reasons == r).sum()) for r in REASONS}


# ----------------------------------------------------------------------------- windowed fit

@dataclass(frozen=True)
class WindowedFit:
    """The collapse fitted inside the window (the headline) and to every row.

    Attributes
    ----------
    fit : compare.fit.CollapseFit
        Fit of the rows in the window. Its attributes are also this object's
        (``wf.C``, ``wf.r2``, ...), so a WindowedFit reads like the headline fit.
    all_points : compare.fit.CollapseFit or None
        Fit of every row (None when that is not fittable).
    reasons : pandas.Series of str
        Per input row, why it is outside the window (``""``: inside); indexed like the
        table given.
    min_n, min_clusters : float or None
        The window's numbers (None: that part off).
    """

    fit: object
    all_points: object
    reasons: pd.Series = field(repr=False)
    min_n: float | None = N_MIN
    min_clusters: float | None = K_MIN

    def __getattr__(self, name):  # only called for names not found on the dataclass
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.fit, name)

    @property
    def excluded(self) -> dict:
        """``{reason: rows}`` outside the window, every reason of :data:`REASONS`."""
        return exclusion_counts(self.reasons)

    def window_dict(self) -> dict:
        return {"rule": WINDOW_RULE, "text": window_text(self.min_n, self.min_clusters),
                "min_n": self.min_n, "min_clusters": self.min_clusters,
                "n_in_window": int((self.reasons == "").sum()),
                "n_excluded": self.excluded}

    def to_dict(self) -> dict:
        """The headline fit's keys (:meth:`CollapseFit.to_dict`), then ``window`` and
        ``all_points`` (the all-rows fit's dict, or None)."""
        d = self.fit.to_dict()
        d["window"] = self.window_dict()
        d["all_points"] = None if self.all_points is None else self.all_points.to_dict()
        return d

    def plot(self, ax=None, **kwargs):
        """The collapse with the rows outside the window drawn hollow and grey."""
        from compare.figures import plot_collapse

        if self.all_points is not None:  # every row, in the order of ``reasons``
            t = self.all_points.table.assign(fitted=(self.reasons == "").to_numpy())
        else:
            t = self.fit.table.assign(fitted=True)
        return plot_collapse(t, self.fit, ax=ax, **kwargs)


def collapse_windowed(table: pd.DataFrame, *, min_n=N_MIN, min_clusters=K_MIN,
                      dem_size: str = "N_u", **kwargs) -> WindowedFit:
    """:func:`compare.fit.collapse` inside the fit window, and over every row.

    Parameters
    ----------
    table : pandas.DataFrame
        Run-table rows (as for :func:`~compare.fit.collapse`).
    min_n : float or None, default :data:`N_MIN`
        Least fitted ``N`` [beads] (None: off).
    min_clusters : float or None, default :data:`K_MIN`
        Least clusters per packing, ``N <= M / min_clusters`` (None: off).
    dem_size : str
        The simulations' observable (:func:`compare.tables.with_dem_size`); the window
        judges that ``N``.
    **kwargs
        Passed to :func:`~compare.fit.collapse` (``m``, ``level``, ``n_boot``, ``seed``).

    Returns
    -------
    WindowedFit

    Raises
    ------
    ValueError
        As :func:`~compare.fit.collapse`; or too few rows in the window to fit (the
        message gives the counts per reason).
    """
    from compare.fit import _checked_table, collapse
    from compare.law import M_DEFAULT, resolve_dem_size

    dem_size = resolve_dem_size(table, dem_size)

    # every row is checked, not only those in the window: a bad value is an error,
    # never a silent exclusion
    t = _checked_table(table, m=kwargs.get("m", M_DEFAULT), level=kwargs.get("level", 0.95),
                       dem_size=dem_size)
    reasons = exclusion_reasons(t, min_n=min_n, min_clusters=min_clusters)
    inside = t[(reasons == "").to_numpy()]
    try:
        fit = collapse(inside, dem_size=dem_size, **kwargs)
    except ValueError as exc:
        counts = ", ".join(f"{k} {v}" for k, v in exclusion_counts(reasons).items() if v)
        raise ValueError(f"{len(inside)} of {len(t)} rows in the fit window "
                         f"({window_text(min_n, min_clusters)}; excluded: "
                         f"{counts or 'none'}): {exc}") from None
    if len(inside) == len(t):
        everything = fit
    else:
        try:
            everything = collapse(t, dem_size=dem_size, **kwargs)
        except ValueError:
            everything = None
    return WindowedFit(fit, everything, reasons, min_n, min_clusters)
