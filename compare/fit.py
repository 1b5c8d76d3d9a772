"""The scaling-law collapse (paper eq. 5; model.md §7) fitted to a run table.

Model, in log space (natural logarithms)::

    ln N = ln C + a ln(delta_hat) + b ln(Phi) + c ln(H_eff) + e

with theory exponents ``a = 2/3``, ``b = -(2m/3 + 2/9)``, ``c = 4/3``.

Weights. Row ``i`` has log-space variance ``s_i**2 = (N_err_i/N_i)**2 + tau**2``. The
first term is the stated uncertainty of ``N`` (zero where ``N_err`` is missing); the
second, ``tau``, is a scatter common to all rows (finite-size noise, model error) that
the fit estimates so that the reduced chi-square is one (Paule-Mandel). Without any
``N_err`` this is ordinary least squares; with errors that explain the scatter,
``tau = 0`` and it is plain weighted least squares. Confidence intervals use Student's
t with ``n - p`` degrees of freedom.

Collapse quality. ``r2`` is the coefficient of determination of ``ln N`` about the
fixed-exponent collapse line, unweighted:
``r2 = 1 - sum((ln N - ln N_fit)**2) / sum((ln N - mean(ln N))**2)``. It is the fraction
of the spread of ``ln N`` over the table that the collapse variable (theory exponents,
fitted ``C``) explains; 1 is a perfect collapse, and it can be negative when the law
does worse than a constant. The paper's 0.98 is for its own regression, whose
definition it does not give.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from compare.law import (C_DEFINITION, M_DEFAULT, PAPER_C, PAPER_R2, VARIABLES,  # noqa: F401
                         c_definition, collapse_variable, m_from_phi_exponent,
                         theory_exponents)
from compare.regression import check_positive, log_sigma, sweep_exponent, t_quantile, wls  # noqa: F401

#: Fewest rows for which the free-fit intervals come from the bootstrap.
MIN_BOOTSTRAP_ROWS = 10

# ----------------------------------------------------------------------------- input

# ----------------------------------------------------------------------------- results

@dataclass(frozen=True)
class Exponent:
    """A fitted exponent: value, confidence interval (analytic and bootstrap), theory."""

    name: str
    value: float
    ci: tuple[float, float]
    ci_analytic: tuple[float, float]
    theory: float
    free: bool = True

    def to_dict(self) -> dict:
        return {"value": self.value, "ci": list(self.ci),
                "ci_analytic": list(self.ci_analytic), "theory": self.theory,
                "free": self.free}


@dataclass(frozen=True)
class CollapseFit:
    """Result of :func:`collapse`.

    Attributes
    ----------
    C : float
        Prefactor for the theory exponents (definition: :data:`C_DEFINITION`).
    C_ci : (float, float)
        Its confidence interval (``level``, Student t, from the log-space fit).
    r2 : float
        Coefficient of determination of ``ln N`` about the collapse line (module doc).
    n_points : int
        Rows fitted.
    m : float
        Stiffening exponent used for the theory.
    theory : dict
        Theory exponents ``{delta_hat, Phi, H_eff}``.
    exponents : dict of Exponent
        Free fit; ``ci`` is the bootstrap percentile interval where it could be computed
        (otherwise the analytic one). An exponent whose variable does not vary in the
        table is held at theory (``free=False``).
    C_free : float
        Prefactor of the free fit.
    m_free : Exponent
        ``m`` implied by the free ``Phi`` exponent, ``m = -(3/2)(b + 2/9)``.
    r2_free : float
        Coefficient of determination of the free fit.
    tau : float
        Common log-space scatter added to the stated errors (fixed-exponent fit).
    residuals : pandas.Series
        ``ln N - ln(C x)`` per row, indexed like the input table.
    table : pandas.DataFrame
        The rows fitted, with columns ``x`` (collapse variable) and ``residual`` added.
    level : float
        Confidence level of all intervals.
    n_boot : int
        Bootstrap resamples used for the free-fit intervals (0: analytic only).
    dem_size : str
        The DEM observable fitted as the simulations' ``N`` (``"N_u"``, ``"N_open"``,
        ``"N_crack"`` or ``"N_cells"``; :func:`compare.tables.with_dem_size`).
    noise_share : float
        Share of the fixed-exponent fit's residual sum of squares that the points'
        stated log errors account for, ``sum((N_err/N)**2) / sum(residual**2)``: near 1
        the misfit is sampling (more seeds would tighten it), near 0 it is the law's.
        NaN when the residuals are all zero. See :meth:`r2_without_noise`.
    """

    C: float
    C_ci: tuple[float, float]
    r2: float
    n_points: int
    m: float
    theory: dict
    exponents: dict
    C_free: float
    m_free: Exponent
    r2_free: float
    tau: float
    residuals: pd.Series = field(repr=False)
    table: pd.DataFrame = field(repr=False)
    level: float = 0.95
    n_boot: int = 0
    dem_size: str = "N_u"
    noise_share: float = math.nan

    def r2_without_noise(self) -> float:
        """``r2`` with the stated errors' share of the residual removed
        (:func:`r2_without_noise`)."""
        return r2_without_noise(self.r2, self.noise_share)

    def predict(self, table: pd.DataFrame) -> np.ndarray:
        """``C * x`` for the rows of ``table`` (theory exponents), shape (n,)."""
        return self.C * collapse_variable(table, m=self.m)

    def to_dict(self) -> dict:
        """The architecture.md ``collapse`` keys, plus detail keys after them."""
        return {
            "C": self.C, "r2": self.r2, "n_points": self.n_points,
            "exponents": {k: e.to_dict() for k, e in self.exponents.items()},
            "theory": dict(self.theory),
            "C_ci": list(self.C_ci), "m": self.m, "level": self.level,
            "C_free": self.C_free, "m_free": self.m_free.to_dict(), "r2_free": self.r2_free,
            "tau": self.tau, "n_boot": self.n_boot, "noise_share": self.noise_share,
            "C_definition": c_definition(self.dem_size), "dem_size": self.dem_size,
            "paper": {"C": PAPER_C, "r2": PAPER_R2},
            "residuals": [{"label": str(lab), "residual": float(r)} for lab, r in
                          zip(self.table.get("label", self.table.index), self.residuals)],
            # the fitted domain, so that predictions outside it can warn (compare.predict)
            "ranges": {v: [float(self.table[v].min()), float(self.table[v].max())]
                       for v in VARIABLES},
        }

    def plot(self, ax=None, **kwargs):
        """Draw the collapse on ``ax`` (new figure if None); returns the axes.

        Keyword arguments go to :func:`compare.figures.plot_collapse`.
        """
        from compare.figures import plot_collapse

        return plot_collapse(self.table, self, ax=ax, **kwargs)

    def _repr_png_(self):
        import io

        import matplotlib.pyplot as plt

        ax = self.plot()
        buf = io.BytesIO()
        ax.figure.savefig(buf, format="png", dpi=100)
        plt.close(ax.figure)
        return buf.getvalue()


def _r2(y, yhat) -> float:
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    ss_res = float(np.sum((y - yhat) ** 2))
    # Sums of squares at rounding level (equal ln N in every row, and a fit through
    # them) count as zero: they are not a spread to explain, nor one missed.
    tiny = len(y) * (1e-12 * max(1.0, float(np.max(np.abs(y))))) ** 2
    if ss_tot <= tiny:
        return 1.0 if ss_res <= tiny else -math.inf
    return 1.0 - ss_res / ss_tot


def r2_without_noise(r2: float, noise_share: float) -> float:
    """The most that more seeds (ensemble errors shrinking to zero) could raise ``r2``
    to, the law held at theory: ``1 - (1 - r2) (1 - min(noise_share, 1))``; a NaN share
    (no residual to share) counts as none."""
    share = min(noise_share, 1.0) if noise_share == noise_share else 0.0
    return 1.0 - (1.0 - r2) * (1.0 - share)


def collapse(table: pd.DataFrame, *, m: float = M_DEFAULT, level: float = 0.95,
             n_boot: int = 2000, seed: int = 0, dem_size: str = "N_u") -> CollapseFit:
    """Fit the scaling law to a run table.

    Parameters
    ----------
    table : pandas.DataFrame
        Run-table rows (columns ``Phi``, ``delta_hat``, ``H_eff``, ``N``, optional
        ``N_err``, ``m``, ``label``). All four values must be finite and positive.
    m : float, default 9/4
        Stiffening exponent of the theory's ``Phi`` exponent ``-(2m/3 + 2/9)``. A table
        ``m`` column, where present, must agree.
    level : float, default 0.95
        Confidence level of the intervals.
    n_boot : int, default 2000
        Bootstrap resamples (rows with replacement) for the free-fit intervals; 0 gives
        analytic intervals only, as do tables of fewer than :data:`MIN_BOOTSTRAP_ROWS`
        rows or three rows per free parameter.
    seed : int, default 0
        Seed of the bootstrap's ``numpy.random.default_rng``.
    dem_size : {"N_u", "N_open", "N_crack", "N_cells"}, default "N_u"
        The DEM observable fitted as the simulation rows' ``N``
        (:func:`compare.tables.with_dem_size`; their ``N_err`` then comes from a
        ``<dem_size>_err`` column or is unknown). ``"N_u"`` fits the table's ``N`` as it
        is. ``N_crack`` (solid frame) and ``N_cells`` (cell frame) are what images of
        the simulated packings give in crackvision's ``packing_area="solid"`` and
        ``"cells"``, disordered ones included; ``N_u`` of a disordered packing stays below about 12.

    Returns
    -------
    CollapseFit

    Raises
    ------
    ValueError
        Missing columns (``dem_size`` included, for tables with simulation rows),
        non-positive or NaN values, negative ``N_err``, a conflicting ``m``, or fewer
        rows than parameters (1 for ``C``; 1 + number of varying variables for the free
        fit).

    Examples
    --------
    >>> import pandas as pd
    >>> t = pd.DataFrame({"Phi": [2, 4, 8, 2], "delta_hat": [0.1, 0.1, 0.1, 0.05],
    ...                   "H_eff": [20, 20, 50, 20]})
    >>> t["N"] = 3.0 * t.delta_hat**(2/3) * t.Phi**(-(1.5 + 2/9)) * t.H_eff**(4/3)
    >>> round(collapse(t, n_boot=0).C, 6)
    3.0
    """
    from compare.law import resolve_dem_size

    dem_size = resolve_dem_size(table, dem_size)
    table = _checked_table(table, m=m, level=level, dem_size=dem_size)
    th = theory_exponents(m)
    y = np.log(table["N"].to_numpy(float))
    L = np.column_stack([np.log(table[v].to_numpy(float)) for v in VARIABLES])  # (n, 3)
    theta = np.array([th[v] for v in VARIABLES])
    s_meas = log_sigma(table)

    # Fixed exponents: one parameter, ln C.
    fixed = wls(np.ones((len(y), 1)), y - L @ theta, s_meas)
    lnC, se = float(fixed.beta[0]), math.sqrt(max(float(fixed.cov[0, 0]), 0.0))
    tq = t_quantile(level, fixed.dof)
    C_ci = (math.exp(lnC - tq * se), math.exp(lnC + tq * se)) if math.isfinite(tq * se) \
        else (0.0, math.inf)
    yhat = lnC + L @ theta
    resid = y - yhat

    free, X, y_free, exps, boot = _free_fit(y, L, theta, s_meas, level=level,
                                            n_boot=n_boot, seed=seed)
    b_phi = exps["Phi"]
    m_free = Exponent("m", m_from_phi_exponent(b_phi.value),
                      tuple(sorted(m_from_phi_exponent(q) for q in b_phi.ci)),
                      tuple(sorted(m_from_phi_exponent(q) for q in b_phi.ci_analytic)),
                      m, free=b_phi.free)

    table["x"] = np.exp(L @ theta)
    table["residual"] = resid
    ss_res = float(np.sum(resid ** 2))
    noise_share = float(np.sum(s_meas ** 2)) / ss_res if ss_res > 0 else math.nan
    return CollapseFit(
        C=math.exp(lnC), C_ci=C_ci, r2=_r2(y, yhat), n_points=len(y), m=m, theory=th,
        exponents=exps, C_free=math.exp(float(free.beta[0])), m_free=m_free,
        r2_free=_r2(y_free, X @ free.beta), tau=fixed.tau,
        residuals=pd.Series(resid, index=table.index, name="residual"), table=table,
        level=level, n_boot=n_boot if boot is not None else 0, dem_size=dem_size,
        noise_share=noise_share)


def _checked_table(table, *, m: float, level: float, dem_size: str) -> pd.DataFrame:
    """A copy of ``table`` with the DEM observable ``dem_size`` as the simulations' N,
    checked for everything :func:`collapse` needs (its ``Raises`` section)."""
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"collapse needs a pandas DataFrame, got {type(table).__name__}")
    if not (0.0 < level < 1.0):
        raise ValueError(f"level must lie in (0, 1), got {level}")
    if not (math.isfinite(m) and m > 0):
        raise ValueError(f"m must be finite and positive, got {m}")
    from compare.tables import with_dem_size

    table = with_dem_size(table, dem_size)
    if dem_size != "N_u":
        # name the chosen observable, not 'N', when one of its values is unusable
        sim = table[table["source"].astype(str) == "simulation"] if "source" in table \
            else table
        if len(sim):
            check_positive(sim, (dem_size,))
    check_positive(table, ("N", *VARIABLES))
    if len(table) < 1:
        raise ValueError("the table has no rows to fit")
    if "m" in table.columns:
        tm = pd.to_numeric(table["m"], errors="coerce").to_numpy(float)
        tm = tm[np.isfinite(tm)]
        if tm.size and np.any(np.abs(tm - m) > 1e-9):
            values = ", ".join(str(v) for v in sorted(set(np.round(tm, 6).tolist())))
            raise ValueError(f"table rows have m = [{values}], but the "
                             f"collapse was asked for m = {m:g}; pass m= or split the table")
    return table.copy()


def _free_fit(y, L, theta, s_meas, *, level: float, n_boot: int, seed: int):
    """Free fit of ``ln C`` and the exponents of the variables that vary (the others held
    at theory); returns ``(fit, X, y_free, exponents, bootstrap coefficients or None)``."""
    n = len(y)
    varies = [np.ptp(L[:, k]) > 1e-12 for k in range(3)]
    free_idx = [k for k in range(3) if varies[k]]
    p = 1 + len(free_idx)
    if n < p:
        raise ValueError(f"{n} row(s) cannot fit {p} parameters (C and the exponents of "
                         f"{', '.join(VARIABLES[k] for k in free_idx)}); add rows")
    held = [k for k in range(3) if not varies[k]]
    y_free = y - L[:, held] @ theta[held]
    X = np.column_stack([np.ones(n), L[:, free_idx]])
    free = wls(X, y_free, s_meas)
    tq_free = t_quantile(level, free.dof)
    se_free = np.sqrt(np.clip(np.diag(free.cov), 0.0, None))
    # Percentile bootstrap needs enough rows to resample meaningfully; below
    # MIN_BOOTSTRAP_ROWS (or 3 rows per parameter) the analytic interval is reported.
    use_boot = n_boot > 0 and free.dof > 0 and n >= max(MIN_BOOTSTRAP_ROWS, 3 * p)
    boot = _bootstrap(X, y_free, free.sigma, n_boot, seed) if use_boot else None
    alpha = (1.0 - level) / 2.0
    exps = {}
    for j, k in enumerate(free_idx, start=1):
        b, s = float(free.beta[j]), float(se_free[j])
        ana = (b - tq_free * s, b + tq_free * s)
        ci = tuple(float(q) for q in np.quantile(boot[:, j], [alpha, 1 - alpha])) \
            if boot is not None else ana
        exps[VARIABLES[k]] = Exponent(VARIABLES[k], b, ci, ana, float(theta[k]))
    for k in held:
        exps[VARIABLES[k]] = Exponent(VARIABLES[k], float(theta[k]), (math.nan, math.nan),
                                      (math.nan, math.nan), float(theta[k]), free=False)
    return free, X, y_free, {v: exps[v] for v in VARIABLES}, boot


def _bootstrap(X, y, sigma, n_boot: int, seed: int) -> np.ndarray:
    """Row-resampling bootstrap of the weighted fit; returns (n_ok, p) coefficients.

    The weights are those of the full-data fit (stated errors plus its common scatter),
    so each resample is one weighted least-squares solve. Resamples that cannot
    identify every coefficient are dropped.
    """
    rng = np.random.default_rng(seed)
    n, p = X.shape
    w = np.ones(n) if np.all(np.isnan(sigma)) else 1.0 / sigma**2
    sw = np.sqrt(w)
    Xw, yw = X * sw[:, None], y * sw
    out = []
    for _ in range(n_boot):
        idx = rng.integers(0, n, n)
        A = Xw[idx]
        if np.linalg.matrix_rank(A) < p:
            continue
        beta, *_ = np.linalg.lstsq(A, yw[idx], rcond=None)
        out.append(beta)
    if len(out) < max(20, n_boot // 10):
        return None
    return np.array(out)


