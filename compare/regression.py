"""Weighted least squares in log space, shared by the collapse fit and the sweep slopes.

Row ``i`` has log-space variance ``s_i**2 + tau**2``: its stated uncertainty and a common
scatter ``tau`` fitted so that the reduced chi-square is one (see :mod:`compare.fit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import optimize, stats

from compare.law import VARIABLES


def check_positive(table: pd.DataFrame, cols) -> None:
    for col in cols:
        if col not in table.columns:
            raise ValueError(f"table lacks the column {col!r} needed for the collapse")
        vals = pd.to_numeric(table[col], errors="coerce").to_numpy(float)
        bad = ~(np.isfinite(vals) & (vals > 0))
        if bad.any():
            labels = (table["label"].astype(str) if "label" in table else
                      pd.Series(table.index.astype(str), index=table.index))
            which = ", ".join(labels[bad].iloc[:3])
            more = f" and {bad.sum() - 3} more" if bad.sum() > 3 else ""
            raise ValueError(f"column {col!r} must be finite and positive; "
                             f"{bad.sum()} row(s) are not ({which}{more})")


def log_sigma(table: pd.DataFrame) -> np.ndarray:
    """Stated log-space uncertainty of N per row (0 where unknown)."""
    if "N_err" not in table.columns:
        return np.zeros(len(table))
    err = pd.to_numeric(table["N_err"], errors="coerce").to_numpy(float)
    if np.any(err[np.isfinite(err)] < 0):
        raise ValueError("column 'N_err' has negative values")
    err = np.where(np.isfinite(err), err, 0.0)
    return err / table["N"].to_numpy(float)


@dataclass(frozen=True)
class LinFit:
    beta: np.ndarray        # (p,)
    cov: np.ndarray         # (p, p)
    dof: int
    tau: float              # common log-space scatter added to the stated errors
    sigma: np.ndarray       # (n,) total log-space sigma used as weights (nan for OLS)


def wls(X: np.ndarray, y: np.ndarray, s_meas: np.ndarray) -> LinFit:
    """Least squares of ``y`` on ``X`` with variances ``s_meas**2 + tau**2``, tau fitted."""
    n, p = X.shape
    dof = n - p
    if np.linalg.matrix_rank(X) < p:
        raise ValueError("the table does not vary enough to fit these exponents "
                         "(design matrix is rank deficient)")

    def solve(w):
        sw = np.sqrt(w)
        beta, *_ = np.linalg.lstsq(X * sw[:, None], y * sw, rcond=None)
        return beta

    def chi2(tau2):
        w = 1.0 / (s_meas**2 + tau2)
        r = y - X @ solve(w)
        return float(np.sum(w * r**2))

    if not np.any(s_meas > 0):  # no stated errors: ordinary least squares
        beta = solve(np.ones(n))
        rss = float(np.sum((y - X @ beta) ** 2))
        s2 = rss / dof if dof > 0 else np.nan
        cov = s2 * np.linalg.inv(X.T @ X)
        return LinFit(beta, cov, dof, math.sqrt(s2) if dof > 0 else np.nan, np.full(n, np.nan))

    if dof <= 0:
        tau2 = 0.0 if np.all(s_meas > 0) else 1e-300
    elif np.all(s_meas > 0) and chi2(0.0) <= dof:
        tau2 = 0.0  # stated errors already explain the scatter
    else:
        hi = max(float(np.var(y)), 1e-12)
        while chi2(hi) > dof:
            hi *= 10.0
        f = lambda t: chi2(t) - dof  # noqa: E731 - one-liner for brentq
        lo = 1e-300
        tau2 = lo if f(lo) <= 0 else optimize.brentq(f, lo, hi, xtol=1e-14 * hi, rtol=1e-12)
    w = 1.0 / (s_meas**2 + tau2)
    beta = solve(w)
    cov = np.linalg.inv(X.T @ (X * w[:, None]))
    return LinFit(beta, cov, dof, math.sqrt(tau2), 1.0 / np.sqrt(w))


def t_quantile(level: float, dof: int) -> float:
    return float(stats.t.ppf(0.5 + level / 2.0, dof)) if dof > 0 else math.inf


def sweep_exponent(table: pd.DataFrame, variable: str, *, group_by=None,
                   level: float = 0.95) -> dict:
    """Slope of ``ln N`` against ``ln variable``, one intercept per group.

    Used for the one-at-a-time sweeps (paper Fig. 2d-f): rows in a group share every
    parameter but ``variable`` (by default grouped on the other two variables and on
    ``disordered``/``M`` where present), so the common slope is that variable's exponent.

    Returns
    -------
    dict
        ``value``, ``ci`` (Student t, analytic), ``n_points``, ``n_groups``.
    """
    if variable not in VARIABLES:
        raise ValueError(f"variable must be one of {VARIABLES}, got {variable!r}")
    check_positive(table, ("N", variable))
    if len(table) < 2:
        raise ValueError(f"a sweep of {variable} needs at least 2 rows, got {len(table)}")
    if group_by is None:
        group_by = [v for v in VARIABLES if v != variable]
        group_by += [c for c in ("disordered", "M") if c in table.columns]
    keys = table[list(group_by)].round(12).astype(str).agg("|".join, axis=1) \
        if group_by else pd.Series("", index=table.index)
    codes, uniq = pd.factorize(keys)
    G = np.eye(len(uniq))[codes]
    x = np.log(table[variable].to_numpy(float))
    X = np.column_stack([x, G])
    y = np.log(table["N"].to_numpy(float))
    if len(y) < X.shape[1] + 1:
        raise ValueError(f"sweep over {variable} has {len(y)} rows; need at least "
                         f"{X.shape[1] + 1} to fit a slope with a confidence interval")
    fit = wls(X, y, log_sigma(table))
    s = math.sqrt(max(float(fit.cov[0, 0]), 0.0))
    tq = t_quantile(level, fit.dof)
    b = float(fit.beta[0])
    return {"value": b, "ci": [b - tq * s, b + tq * s], "n_points": len(y),
            "n_groups": len(uniq)}
