"""Crack evolution side by side: an experiment's time-lapse and a DEM drying trajectory.

The experiment's side is the time-series table of :func:`crackvision.analyze_stack`
(``crackscale analyze STACK --out DIR`` writes it as ``<stem>_timeseries.csv``). The
DEM's side is a trajectory written by :class:`dem.trajectory.TrajectoryWriter`
(``crackscale simulate --trajectory FILE.gsd``): per frame ``u``, ``rho`` (bead radius
ratio ``R/R_wet``), events and intact bonds, from which :func:`trajectory_table` derives
``N_u = 12 M^2/u^2`` and the cluster count (connected components of the intact bonds,
single beads included, as ``dem.Result.n_clusters``).

Both are drawn against **drying progress** in [0, 1]. For the DEM it is the fraction of
the bead volume lost so far, ``(1 - rho^3) / (1 - rho_end^3)``; under steady
evaporation that runs linearly in time, like the experiment's ``(t - t_0)/(t_end - t_0)``
(the frame index when the stack has no times). The two clocks share their end points
only (wet to dry, first to last frame), a **choice**: the model has no time scale.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

#: Columns of :func:`trajectory_table`.
TRAJECTORY_COLUMNS = ("step", "rho", "progress", "M", "u", "N_u", "events", "bonds_intact",
                      "n_clusters")


def trajectory_table(path) -> pd.DataFrame:
    """One row per frame of a DEM drying trajectory (GSD file).

    Parameters
    ----------
    path : str or Path
        A ``.gsd`` file of :class:`dem.trajectory.TrajectoryWriter`.

    Returns
    -------
    pandas.DataFrame
        :data:`TRAJECTORY_COLUMNS`: drying ``step``, ``rho`` = R/R_wet, ``progress``
        (module docstring), bead count ``M``, ``u = 3M - B`` [bead radii of crack],
        ``N_u = 12 M^2/u^2``, bonds broken so far, intact bonds, clusters.

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a GSD trajectory with the ``log/dem/*`` quantities.
    ModuleNotFoundError
        ``gsd`` is not installed (``pip install 'crackscale[gsd]'``).
    """
    import gsd.hoomd

    from dem.result import cluster_labels

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no trajectory file at {path}")
    rows = []
    try:
        with gsd.hoomd.open(path, mode="r") as traj:
            for f in traj:
                if "dem/u" not in f.log or "dem/rho" not in f.log:
                    raise ValueError(f"{path.name} is not a crackscale drying trajectory "
                                     "(no log/dem/u, log/dem/rho)")
                M = int(f.particles.N)
                group = np.asarray(f.bonds.group, np.int64).reshape(-1, 2)[: int(f.bonds.N)]
                labels = cluster_labels(M, group, np.ones(len(group), bool))
                u = float(f.log["dem/u"][0])
                rows.append({"step": int(f.configuration.step),
                             "rho": float(f.log["dem/rho"][0]), "M": M, "u": u,
                             "N_u": 12.0 * M * M / u ** 2 if u > 0 else np.inf,
                             "events": int(f.log.get("dem/events", [0])[0]),
                             "bonds_intact": int(f.bonds.N),
                             "n_clusters": int(labels.max()) + 1 if M else 0})
    except (RuntimeError, OSError) as exc:
        if isinstance(exc, FileNotFoundError):
            raise
        raise ValueError(f"{path.name} is not a readable GSD file ({exc})") from None
    if not rows:
        raise ValueError(f"{path.name} holds no frames")
    df = pd.DataFrame(rows)
    lost = 1.0 - df["rho"] ** 3
    end = float(lost.iloc[-1])
    df["progress"] = lost / end if end > 0 else 0.0
    return df[list(TRAJECTORY_COLUMNS)]


def plot_side_by_side(stack_table: pd.DataFrame | None = None,
                      trajectory: pd.DataFrame | None = None, *, axes=None,
                      stack_label: str = "experiment", dem_label: str = "DEM"):
    """Draw a stack's ``L_c``, ``N``, clusters and a DEM run's ``u``, ``N_u``, clusters.

    Three panels sharing the drying-progress axis (module docstring); with only a stack
    table, its own time axis. The DEM's ``u`` (crack length in bead radii) goes on a
    right-hand axis of the first panel when the stack's ``L_c`` is drawn.

    Returns
    -------
    ndarray of 3 matplotlib axes
    """
    import matplotlib.pyplot as plt

    from crackvision.timelapse import plot_timeseries

    if stack_table is None and trajectory is None:
        raise ValueError("give a stack time-series table, a DEM trajectory, or both")
    if axes is None:
        _, axes = plt.subplots(3, 1, sharex=True, figsize=(6.4, 7.2), constrained_layout=True)
    axes = np.asarray(axes).ravel()
    both = stack_table is not None and trajectory is not None
    if stack_table is not None:
        plot_timeseries(stack_table, axes=axes, label=stack_label, progress=both,
                        color="C0")
    if trajectory is not None:
        x = trajectory["progress"].to_numpy(float)
        kw = {"color": "C3", "lw": 1.5, "label": dem_label}
        ax_u = axes[0].twinx() if stack_table is not None else axes[0]
        ax_u.plot(x, trajectory["u"], **kw)
        ax_u.set_ylabel("DEM u = 3M - B [bead radii]" if stack_table is not None
                        else "u = 3M - B [bead radii of crack]")
        N = trajectory["N_u"].replace(np.inf, np.nan)
        axes[1].plot(x, N, **kw)
        axes[1].set_yscale("log")
        axes[2].plot(x, trajectory["n_clusters"], **kw)
        if stack_table is None:
            axes[1].set_ylabel("N_u [beads per cluster]")
            axes[2].set_ylabel("clusters")
            axes[2].set_xlabel("drying progress (bead volume lost / total)")
        else:
            axes[2].set_xlabel("drying progress (experiment: first to last frame; "
                               "DEM: bead volume lost / total)")
        handles = [h for ax in (axes[0], ax_u) for h in ax.get_legend_handles_labels()[0]]
        axes[0].legend(handles=handles, fontsize="small", loc="upper left")
        for ax in axes:
            ax.grid(True, alpha=0.3)
    return axes


def save_side_by_side(path, stack_table=None, trajectory=None, **kwargs) -> Path:
    """:func:`plot_side_by_side` written to ``path`` (PNG, PDF, SVG by suffix), atomically."""
    import matplotlib.pyplot as plt

    from dem._fileio import atomic_output

    axes = plot_side_by_side(stack_table, trajectory, **kwargs)
    fig = axes[0].figure
    try:
        with atomic_output(path) as tmp:
            fig.savefig(tmp, format=Path(path).suffix.lstrip(".") or "png", dpi=120)
    finally:
        plt.close(fig)
    return Path(path)


def read_stack_table(path) -> pd.DataFrame:
    """Read a ``<stem>_timeseries.csv`` written by ``crackscale analyze`` (or its Parquet twin).

    Raises
    ------
    FileNotFoundError, ValueError
        No such file; unreadable, or lacking the time-series columns.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no time-series table at {path}")
    try:
        df = pd.read_parquet(path) if path.suffix.lower() == ".parquet" else pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path.name} is not a readable table: "
                         f"{' '.join(str(exc).split())}") from None
    need = ("frame", "time_s", "L_c_um", "L_c_px", "n_clusters", "N")
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise ValueError(f"{path.name} is not a stack time-series table (lacks "
                         f"{', '.join(missing)}; write one with crackscale analyze STACK --out DIR)")
    if len(df) == 0:
        raise ValueError(f"{path.name} has no rows")
    return df
