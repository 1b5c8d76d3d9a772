"""DEM parameters that match an experiment (paper eqs. 1 and 3).

An experiment is given by its bead class (``Phi``, ``delta_wet`` and ``R_wet`` in
micrometres), its height ``H`` in bead monolayers and the reduced substrate friction
``F_fr = F_fr / (2*pi*gamma*R_wet)`` (0.02 in the paper). The matching 2D simulation is
one monolayer with

- ``delta_hat = delta_wet / R_wet`` (eq. 1),
- ``friction f_fr = F_fr / H`` (per bead of the 2D cross-section), so that
  ``H_eff = 1/f_fr = H/F_fr`` equals the experiment's (eq. 3),
- the same ``Phi`` and ``m``.

Uncertain inputs can be drawn from truncated normal distributions so that the matched
simulations, run over the draws, give ``N`` an error bar.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from compare.law import M_DEFAULT
from compare.rows import EXPERIMENT_FRICTION

#: Range of ``delta_hat`` that the DEM handles (model.md §1); draws are truncated to it.
DELTA_HAT_RANGE = (1e-3, 0.5)

def _get(row, *names, default=None):
    for n in names:
        if n in row and row[n] is not None and not (isinstance(row[n], float)
                                                    and math.isnan(row[n])):
            return row[n]
    if default is not None:
        return default
    raise ValueError(f"experiment row lacks {names[0]!r}")


def match_experiment(row, *, friction: float | None = None, m: float = M_DEFAULT) -> dict:
    """DEM parameter values (``dem.Params`` keywords) that match one experiment.

    Parameters
    ----------
    row : mapping or pandas.Series
        ``Phi``, ``delta_wet_um`` and ``R_wet_um`` (or ``delta_hat`` directly), ``H``
        [monolayers], optional ``F_fr``.
    friction : float, optional
        Reduced substrate friction ``F_fr``; the row's ``F_fr``, else
        :data:`compare.rows.EXPERIMENT_FRICTION` (0.02).
    m : float, default 9/4

    Returns
    -------
    dict
        ``phi``, ``delta_hat``, ``friction`` (2D, ``F_fr/H``), ``m``, and ``H_eff``
        (for checking; not a ``Params`` field).

    Examples
    --------
    >>> p = match_experiment({"Phi": 8.5, "delta_wet_um": 21, "R_wet_um": 59, "H": 4})
    >>> round(p["delta_hat"], 4), p["friction"], p["H_eff"]
    (0.3559, 0.005, 200.0)
    """
    phi = float(_get(row, "Phi", "phi"))
    if "delta_hat" in row and not ("delta_wet_um" in row and "R_wet_um" in row):
        dh = float(row["delta_hat"])
    else:
        dh = float(_get(row, "delta_wet_um", "delta_wet")) / float(_get(row, "R_wet_um",
                                                                         "R_wet"))
    h = float(_get(row, "H", "height"))
    f_exp = float(friction if friction is not None else _get(row, "F_fr",
                                                             default=EXPERIMENT_FRICTION))
    if not (phi >= 1 and dh > 0 and h > 0 and f_exp > 0):
        raise ValueError(f"cannot match Phi={phi}, delta_hat={dh}, H={h}, F_fr={f_exp}: "
                         "need Phi >= 1 and positive delta_hat, H and F_fr")
    f2d = f_exp / h
    return {"phi": phi, "delta_hat": dh, "friction": f2d, "m": m, "H_eff": 1.0 / f2d}


def _truncnorm(rng, mean, sd, lo, hi, n):
    if not (sd > 0 and math.isfinite(sd)):
        return np.full(n, float(mean))
    a, b = (lo - mean) / sd, (hi - mean) / sd
    return stats.truncnorm.rvs(a, b, loc=mean, scale=sd, size=n, random_state=rng)


def sample_matches(row, n: int, *, rng=None, friction: float | None = None,
                   m: float = M_DEFAULT) -> list[dict]:
    """``n`` matched parameter sets with the row's uncertain inputs drawn at random.

    ``Phi`` ~ N(Phi, Phi_err) truncated to ``>= 1``; ``delta_wet`` and ``R_wet`` ~ normal
    truncated to positive values, their ratio then truncated to
    :data:`DELTA_HAT_RANGE` by redrawing; ``H`` ~ N(H, H_err) truncated to ``>= 1``.
    Inputs without an ``_err`` are held fixed.

    Parameters
    ----------
    row : mapping or pandas.Series
        As for :func:`match_experiment`, plus optional ``_err`` columns.
    n : int
        Number of draws.
    rng : numpy.random.Generator or int, optional
        Random generator or seed (``numpy.random.default_rng``).

    Returns
    -------
    list of dict
        As :func:`match_experiment`, one per draw, plus ``draw`` (0..n-1).
    """
    if n < 1:
        raise ValueError(f"need at least one draw, got n={n}")
    rng = np.random.default_rng(rng)
    base = match_experiment(row, friction=friction, m=m)
    err = lambda k: float(row[k]) if k in row and row[k] is not None else math.nan  # noqa: E731
    phi = _truncnorm(rng, base["phi"], err("Phi_err"), 1.0, math.inf, n)
    h0 = float(_get(row, "H", "height"))
    h = _truncnorm(rng, h0, err("H_err"), 1.0, math.inf, n)
    if "delta_wet_um" in row and "R_wet_um" in row:
        d0, r0 = float(row["delta_wet_um"]), float(row["R_wet_um"])
        dh = np.empty(n)
        lo, hi = DELTA_HAT_RANGE
        for i in range(n):
            for _ in range(1000):
                d = _truncnorm(rng, d0, err("delta_wet_um_err"), 0.0, math.inf, 1)[0]
                r = _truncnorm(rng, r0, err("R_wet_um_err"), 0.0, math.inf, 1)[0]
                if lo <= d / r <= hi:
                    break
            else:
                raise ValueError("delta_wet/R_wet draws never fall in "
                                 f"{DELTA_HAT_RANGE}; check the row's values")
            dh[i] = d / r
    else:
        dh = _truncnorm(rng, base["delta_hat"], err("delta_hat_err"), *DELTA_HAT_RANGE, n)
    f_exp = base["friction"] * h0
    out = []
    for i in range(n):
        f2d = f_exp / h[i]
        out.append({"phi": float(phi[i]), "delta_hat": float(dh[i]), "friction": float(f2d),
                    "m": m, "H_eff": 1.0 / f2d, "draw": i})
    return out
