"""Ensembles: simulation rows that differ only in ``seed``, reduced to one row each
(``compare.ensemble``; the module is ``ensembles`` so that the function name stays free).

What it averages. Rows are grouped by every ``dem.Params`` field except ``seed`` (read
from ``params_json``; rows without it by their parameter columns, :data:`KEY_COLUMNS`
and any other ``Params`` field present as a column). For each group of ``n`` runs and
each size column ``X`` of ``N``, ``N_u``, ``N_open``, ``N_crack`` present:

- ``X`` = geometric mean over seeds, ``exp(mean(ln X_i))``: cluster sizes scatter by a
  factor from seed to seed and the collapse is fitted in ``ln N``, so the mean of
  ``ln N`` is what a fit of the single runs would average;
- ``X_sd_log`` = sample standard deviation of ``ln X_i`` (ddof 1): the single-run
  spread, a relative error (0.2 = about 20% per run);
- ``X_err`` = ``X * X_sd_log / sqrt(n)``: the standard error of ``mean(ln X)``,
  ``s = X_sd_log / sqrt(n)``, turned into an absolute error to first order
  (``dX = X d(ln X)``), so that the collapse's log-space error ``X_err / X`` is ``s``
  exactly;
- ``X_arith`` = arithmetic mean, for comparison.

``N_err`` is ``N``'s; ``_err`` and ``_sd_log`` are NaN for a single run. A size is NaN
for the group when any run's value is missing or not positive (an older summary, a
failed observable), so that a mean over some seeds never passes for the ensemble's.
``M``, ``u`` and the other numeric observables (:data:`MEAN_COLUMNS`) become arithmetic
means; ``n_seeds`` counts the runs, ``seed`` is the least seed and ``seeds`` lists
them (``"1+2+3"``); a ``fitted`` column is true when it is for every run. Groups of
one row are returned as they are (so an already averaged row, ``n_seeds > 1``, keeps
its errors: applying :func:`ensemble` twice changes nothing). Image rows pass through unchanged, after the simulation ensembles.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields

import numpy as np
import pandas as pd

#: Size columns averaged geometrically (module doc).
SIZE_COLUMNS = ("N", "N_u", "N_open", "N_crack", "N_cells")

#: Other columns averaged arithmetically when present.
MEAN_COLUMNS = ("M", "u", "u_open", "u_crack", "area_fraction", "bonds_initial",
                "bonds_intact", "n_clusters", "mean_cluster_size", "wall_s")

#: Grouping columns of rows without ``params_json`` (with every ``dem.Params`` field
#: present as a column, ``seed`` excepted).
KEY_COLUMNS = ("Phi", "delta_hat", "H_eff", "m", "friction", "disordered", "disk_radius",
               "beads")


def _params_fields() -> tuple:
    import dem

    return tuple(f.name for f in fields(dem.Params))


def ensemble_keys(table: pd.DataFrame) -> pd.Series:
    """The ensemble each row belongs to: a string of its parameters without ``seed``."""
    cols = [c for c in dict.fromkeys((*KEY_COLUMNS, *_params_fields()))
            if c in table.columns and c != "seed"]

    def from_columns(row) -> str:
        return json.dumps({c: _plain(row[c]) for c in cols}, sort_keys=True, default=str)

    def key(row) -> str:
        text = row.get("params_json")
        if isinstance(text, str) and text.strip():
            try:
                p = json.loads(text)
            except ValueError:
                p = None
            if isinstance(p, dict):
                p.pop("seed", None)
                return json.dumps(p, sort_keys=True, default=str)
        return from_columns(row)

    if len(table) == 0:
        return pd.Series([], index=table.index, dtype=object)
    return table.apply(key, axis=1).astype(object)


def _plain(v):
    """A JSON-stable form of one cell (NaN/None alike; floats rounded to 12 digits)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(f"{float(v):.12g}")
    return str(v)


def _log_stats(values: np.ndarray) -> tuple[float, float, float, float]:
    """``(geometric mean, sd of ln, its standard error as an absolute error, arithmetic
    mean)``; all NaN when a value is missing or not positive."""
    n = len(values)
    if n == 0 or not np.all(np.isfinite(values) & (values > 0)):
        return (math.nan,) * 4
    lnv = np.log(values)
    geo = float(np.exp(lnv.mean()))
    sd = float(lnv.std(ddof=1)) if n > 1 else math.nan
    return geo, sd, geo * sd / math.sqrt(n) if n > 1 else math.nan, float(values.mean())


def _reduce(g: pd.DataFrame) -> dict:
    row = g.iloc[0].to_dict()
    n = len(g)
    for col in SIZE_COLUMNS:
        if col not in g:
            continue
        geo, sd, err, arith = _log_stats(pd.to_numeric(g[col], errors="coerce")
                                         .to_numpy(float))
        row[col], row[f"{col}_sd_log"], row[f"{col}_err"], row[f"{col}_arith"] = \
            geo, sd, err, arith
    for col in MEAN_COLUMNS:
        if col in g:
            row[col] = float(pd.to_numeric(g[col], errors="coerce").mean())
    row["n_seeds"] = n
    if "fitted" in g:  # a run-table mark (reproduce's): the ensemble keeps it if all do
        row["fitted"] = bool(g["fitted"].fillna(True).astype(bool).all())
    if "seed" in g:
        seeds = sorted(int(s) for s in pd.to_numeric(g["seed"], errors="coerce").dropna())
        row["seed"] = seeds[0] if seeds else row.get("seed")
        row["seeds"] = "+".join(map(str, seeds))
    if "label" in g:
        row["label"] = f"{row['label']} (mean of {n} seeds)"
    return row


def ensemble(table: pd.DataFrame) -> pd.DataFrame:
    """One row per ensemble of simulation runs that differ only in ``seed`` (module doc).

    Parameters
    ----------
    table : pandas.DataFrame
        Run-table rows (:mod:`compare.tables` schema).

    Returns
    -------
    pandas.DataFrame
        Simulation ensembles, in the order of their first run, then the other rows
        unchanged; a new index. Columns added: ``<X>_sd_log``, ``<X>_err``,
        ``<X>_arith`` for each size column, ``n_seeds``, ``seeds``.
    """
    from compare.tables import order_columns

    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"ensemble needs a pandas DataFrame, got {type(table).__name__}")
    sim_mask = ((table["source"].astype(str) == "simulation").to_numpy() if "source" in table
                else np.ones(len(table), bool))
    sim, other = table[sim_mask], table[~sim_mask]
    rows = []
    if len(sim):
        keys = ensemble_keys(sim)
        for _, g in sim.groupby(keys.to_numpy(), sort=False):
            if len(g) == 1:
                r = g.iloc[0].to_dict()
                r.setdefault("n_seeds", 1)
                if "seed" in g and "seeds" not in g:
                    r["seeds"] = str(int(r["seed"])) if pd.notna(r["seed"]) else ""
                rows.append(r)
            else:
                rows.append(_reduce(g))
    out = pd.concat([pd.DataFrame(rows), other], ignore_index=True) if rows else \
        other.reset_index(drop=True)
    return order_columns(out)


def spread_table(ens: pd.DataFrame, *, by="disordered", column: str = "N") -> pd.DataFrame:
    """Single-run chaos against ensemble spread, per geometry.

    Parameters
    ----------
    ens : pandas.DataFrame
        Output of :func:`ensemble`.
    by : str or sequence of str or pandas.Series
        What names a geometry (a column, columns, or one label per row).
    column : str
        The size column (``N`` by default).

    Returns
    -------
    pandas.DataFrame
        Per geometry with at least one ensemble of two or more seeds: ``ensembles``
        (how many), ``seeds`` (median runs per ensemble), ``sd_log`` (median over
        ensembles of the sd of ``ln N`` across seeds: one run's chaos) and ``se_log``
        (median standard error of the mean of ``ln N``: the ensemble's spread).
    """
    e = ens[(ens.get("source", "simulation") == "simulation")
            & (pd.to_numeric(ens.get("n_seeds", 1), errors="coerce") >= 2)].copy()
    sd_col = f"{column}_sd_log"
    if len(e) == 0 or sd_col not in e:
        return pd.DataFrame(columns=["geometry", "ensembles", "seeds", "sd_log", "se_log"])
    e["_se"] = e[sd_col] / np.sqrt(e["n_seeds"].astype(float))
    groups = e.groupby(by if not isinstance(by, pd.Series) else by.loc[e.index], sort=True)
    out = [{"geometry": k if not isinstance(k, tuple) else ", ".join(map(str, k)),
            "ensembles": len(g), "seeds": float(g["n_seeds"].median()),
            "sd_log": float(g[sd_col].median()), "se_log": float(g["_se"].median())}
           for k, g in groups]
    return pd.DataFrame(out)
