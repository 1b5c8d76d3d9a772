"""Run tables: one row per packing, from images or simulations, in one schema.

The schema (``../shared/design/architecture.md``) has the columns of
:data:`REQUIRED_COLUMNS`, ``_err`` columns where an uncertainty is known (one standard
deviation, same units as the value), side-specific columns, and provenance. All
quantities are dimensionless except those with a unit suffix (``_um``).

``H_eff = H / f_fr`` (paper eq. 3), with ``H`` the packing height in bead monolayers and
``f_fr = F_fr / (2*pi*gamma*R_wet)`` the reduced substrate friction. A simulation is one
monolayer (``H = 1``), so ``H_eff = 1/friction``; the experiments use ``F_fr = 0.02``.

CSV is always available; Parquet (``.parquet``) needs pyarrow. Writes are atomic.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from _crackscale_io import make_readable  # noqa: F401 - an old public name here
from compare.law import DEM_SIZES  # noqa: F401 - public here too

#: Row builders that lived here before :mod:`compare.rows`; still importable from here.
_MOVED_TO_ROWS = ("simulation_row", "experiment_row", "experiment_rows",
                  "normalize_metadata", "EXPERIMENT_FRICTION", "HEX_PACKING_FRACTION")


def __getattr__(name):
    if name in _MOVED_TO_ROWS:
        import importlib

        return getattr(importlib.import_module("compare.rows"), name)
    raise AttributeError(f"module 'compare.tables' has no attribute {name!r}")

#: Columns every run table has.
REQUIRED_COLUMNS = ("source", "label", "Phi", "delta_hat", "H_eff", "m", "N")

#: Known optional columns, in the order written after the required ones.
OPTIONAL_COLUMNS = (
    "Phi_err", "delta_hat_err", "H_eff_err", "N_err",
    # simulation side
    "M", "u", "N_u", "u_open", "N_open", "u_crack", "N_crack", "N_cells", "area_fraction",
    "bonds_initial", "bonds_intact", "n_clusters", "mean_cluster_size",
    "friction", "disordered", "seed", "n_seeds", "disk_radius", "beads", "wall_s",
    # experiment side
    "bead_class", "H", "H_err", "F_fr", "delta_wet_um", "delta_wet_um_err", "R_wet_um",
    "R_wet_um_err", "pixel_size_um", "L_c_um", "N_image", "N_image_err", "image", "packing",
    # provenance
    "sweep", "params_json", "version",
)

SOURCES = ("experiment", "simulation")

#: Summary keys copied into simulation rows when the summary has them (older summaries
#: lack the crack-length ones; their rows then have no such column, NaN once mixed).
_SUMMARY_OBSERVABLES = ("u_open", "N_open", "u_crack", "N_crack", "N_cells", "area_fraction")

def order_columns(df: pd.DataFrame) -> pd.DataFrame:
    """Return ``df`` with the schema's columns first, in schema order, then the rest."""
    known = [c for c in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS) if c in df.columns]
    rest = [c for c in df.columns if c not in known]
    return df[known + rest]


def validate_table(df: pd.DataFrame, *, name: str = "table") -> pd.DataFrame:
    """Check that ``df`` has the required columns and sane values; return it.

    Raises
    ------
    ValueError
        Missing required columns, an unknown ``source``, or no rows.
    """
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"{name} is a {type(df).__name__}, not a pandas DataFrame")
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{name} lacks the run-table column(s) {', '.join(missing)}")
    if len(df) == 0:
        raise ValueError(f"{name} has no rows")
    bad = sorted(set(df["source"].astype(str)) - set(SOURCES))
    if bad:
        raise ValueError(f"{name} has unknown source value(s) {bad}; expected one of {SOURCES}")
    return df


def read_table(path) -> pd.DataFrame:
    """Read a run table from CSV or Parquet (chosen by the suffix) and validate it.

    Parameters
    ----------
    path : str or Path
        ``*.csv`` or ``*.parquet``.

    Returns
    -------
    pandas.DataFrame
        One row per packing, schema columns first.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    ValueError
        Unreadable or not a run table (missing columns, no rows).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no run table at {path}")
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path)
    except ImportError as exc:
        raise ValueError(f"cannot read {path.name}: Parquet needs pyarrow ({exc})") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path.name} is not a readable run table: "
                         f"{' '.join(str(exc).split())}") from None
    except Exception as exc:  # pyarrow raises its own types on a corrupt file
        if type(exc).__module__.startswith("pyarrow"):
            raise ValueError(f"{path.name} is not a readable Parquet file") from None
        raise
    return order_columns(validate_table(df, name=path.name))


def read_tables(paths) -> pd.DataFrame:
    """Read several run tables and concatenate them (rows keep their order)."""
    frames = [read_table(p) for p in paths]
    if not frames:
        raise ValueError("no run tables given")
    return order_columns(pd.concat(frames, ignore_index=True))


def write_table(df: pd.DataFrame, path, *, schema: bool = True) -> Path:
    """Write a run table atomically; the suffix picks the format (``.csv``/``.parquet``).

    ``schema=False`` writes any table (no run-table validation, columns as given).

    Returns
    -------
    Path
        ``path``.
    """
    from _crackscale_io import atomic_output

    path = Path(path)
    if schema:
        df = order_columns(validate_table(df))
    with atomic_output(path) as tmp:
        if path.suffix.lower() in (".parquet", ".pq"):
            try:
                df.to_parquet(tmp, index=False)
            except ImportError as exc:
                raise ValueError(f"writing {path.name} needs pyarrow ({exc})") from None
        else:
            df.to_csv(tmp, index=False, float_format="%.10g")
    return path


def write_tables(df: pd.DataFrame, stem, *, schema: bool = True) -> list[Path]:
    """Write ``stem.csv``, and ``stem.parquet`` when pyarrow is present; return the paths."""
    stem = Path(stem)
    paths = [write_table(df, stem.with_suffix(".csv"), schema=schema)]
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return paths
    paths.append(write_table(df, stem.with_suffix(".parquet"), schema=schema))
    return paths


def with_dem_size(table: pd.DataFrame, dem_size: str = "N_u") -> pd.DataFrame:
    """The table with the DEM observable ``dem_size`` as the simulation rows' ``N``.

    Parameters
    ----------
    table : pandas.DataFrame
        Run-table rows; experiment rows pass through unchanged.
    dem_size : {"N_u", "N_open", "N_crack", "N_cells"}, default "N_u"
        Which observable the simulations' ``N`` is (:data:`DEM_SIZES`). ``"N_u"`` returns
        ``table`` itself: :func:`compare.rows.simulation_row` already puts ``N_u`` in ``N``, and the
        default must leave a table, and every fit of it, exactly as it was.

    Returns
    -------
    pandas.DataFrame
        A copy whose simulation rows have ``N = table[dem_size]`` and ``N_err`` from a
        ``<dem_size>_err`` column, else NaN: a table's ``N_err`` (a standard error over
        seeds, :func:`aggregate_seeds`) belongs to the ``N`` it was computed for.
        Applying it twice gives the same table.

    Raises
    ------
    ValueError
        Unknown ``dem_size``; or the table has simulation rows but no ``dem_size``
        column, or rows where it is missing (summaries from before that observable).
    """
    from compare.law import resolve_dem_size

    dem_size = resolve_dem_size(table, dem_size)
    if dem_size not in DEM_SIZES:
        raise ValueError(f"dem_size must be one of {', '.join(DEM_SIZES)} or 'auto', "
                         f"got {dem_size!r}")
    if dem_size == "N_u":
        return table
    sim = (table["source"].astype(str) == "simulation").to_numpy() if "source" in table \
        else np.ones(len(table), bool)
    if not sim.any():
        return table.copy()
    if dem_size not in table.columns:
        raise ValueError(f"the table has simulation rows but no {dem_size!r} column "
                         f"(chosen as the DEM's N); rebuild it from current DEM summaries")
    values = pd.to_numeric(table[dem_size], errors="coerce").to_numpy(float)
    missing = sim & np.isnan(values)
    if missing.any():
        labels = table["label"].astype(str).to_numpy() if "label" in table \
            else table.index.astype(str).to_numpy()
        which = ", ".join(labels[missing][:3])
        more = f" and {missing.sum() - 3} more" if missing.sum() > 3 else ""
        raise ValueError(f"column {dem_size!r} (chosen as the DEM's N) is missing for "
                         f"{missing.sum()} simulation row(s) ({which}{more})")
    out = table.copy()
    n = pd.to_numeric(out["N"], errors="coerce").to_numpy(float).copy()
    n[sim] = values[sim]
    err_col = f"{dem_size}_err"
    err = (pd.to_numeric(out[err_col], errors="coerce").to_numpy(float)
           if err_col in out.columns else np.full(len(out), np.nan))
    n_err = (pd.to_numeric(out["N_err"], errors="coerce").to_numpy(float).copy()
             if "N_err" in out.columns else np.full(len(out), np.nan))
    n_err[sim] = err[sim]
    out["N"] = n
    out["N_err"] = n_err
    return out


def packing_size(table: pd.DataFrame) -> pd.Series:
    """The requested packing size of each simulation row: ``disk_radius`` or ``beads``.

    Taken from those columns, else from ``params_json``; NaN where unknown. Disordered
    packings of one requested size differ in ``M`` from seed to seed, so this, not ``M``,
    is what groups repeated seeds.
    """
    out = pd.Series(np.nan, index=table.index, dtype=float)
    for col in ("disk_radius", "beads"):
        if col in table:
            out = out.fillna(pd.to_numeric(table[col], errors="coerce"))
    if "params_json" in table and out.isna().any():
        def from_json(text):
            try:
                p = json.loads(text)
            except (TypeError, ValueError):
                return np.nan
            v = p.get("disk_radius")
            v = p.get("beads") if v is None else v
            return np.nan if v is None else float(v)
        out = out.fillna(table["params_json"].map(from_json))
    return out


def aggregate_seeds(table: pd.DataFrame, *, by=("Phi", "delta_hat", "H_eff", "size",
                                                 "disordered")) -> pd.DataFrame:
    """Average simulation rows that differ only in seed (or sampled inputs).

    ``size`` in ``by`` is :func:`packing_size` (``M`` where that is unknown). ``N``
    becomes the mean over the group and ``N_err`` the standard error of that mean (NaN
    for a single run); ``M`` the mean bead count; ``n_seeds`` counts the runs. The other
    observables (``u``, ``N_u``, ``N_open``, ``N_crack``, ...) become group means too;
    apply :func:`with_dem_size` first to average and take the error of another one.
    Non-simulation rows pass through.
    """
    sim = table[table["source"] == "simulation"].copy()
    other = table[table["source"] != "simulation"]
    if "size" in by:
        size = packing_size(sim)
        sim["_size"] = size.fillna(pd.to_numeric(sim.get("M", np.nan), errors="coerce"))
        by = tuple("_size" if k == "size" else k for k in by)
    keys = [k for k in by if k in sim.columns]
    out = []
    for _, g in sim.groupby(keys, sort=False, dropna=False):
        row = g.iloc[0].to_dict()
        n = len(g)
        row["N"] = float(g["N"].mean())
        row["N_err"] = float(g["N"].std(ddof=1) / math.sqrt(n)) if n > 1 else np.nan
        for col in ("M", "u", "N_u", "mean_cluster_size", "wall_s"):
            if col in g:
                row[col] = float(g[col].mean())
        for col in _SUMMARY_OBSERVABLES:
            # NaN when a seed lacks it (older summary), so that a mean over some of
            # the seeds never passes for the group's (with_dem_size then refuses it)
            if col in g:
                row[col] = float(pd.to_numeric(g[col], errors="coerce").mean(skipna=False))
        row["n_seeds"] = n
        if "seed" in g:
            row["seed"] = int(g["seed"].min())
        row.pop("_size", None)
        out.append(row)
    return order_columns(pd.concat([pd.DataFrame(out), other], ignore_index=True))
