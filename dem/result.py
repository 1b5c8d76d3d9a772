"""The outcome of one drying run: final state, bonds, clusters, event log; save and load.

Observables follow model.md section 6: ``u = 3*M - B`` missing bonds per monolayer
(packing boundary included) and ``N_u = 12*M**2/u**2``, the size of hexagonal
clusters tiling the packing, next to the directly measured cluster sizes. ``u_open``
and ``N_open`` are their image-side twins: a bond that broke but whose beads were
pulled back within a hairline (:data:`OPEN_GAP`) counts as present, as a micrograph
shows it. ``u_crack`` and ``N_crack`` measure the crack network's length on the
state's geometry, as an experiment measures ``L_c`` (:mod:`dem.crack_size`): the
observable that compares with images for any packing, disordered ones included.
``N_crack`` counts beads per cluster in the solid frame (the outline area less the
cracks' area), ``N_cells`` in the cell frame (the outline area the network cuts into
cells): the latter stays at or above about one bead when the packing fragments.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from dem._fileio import atomic_output, to_jsonable
from dem.params import Params

__all__ = ["Result", "load_result", "cluster_labels", "hairline_breaks", "OPEN_GAP"]

#: Narrowest surface gap of a broken bond that still counts as an open crack in
#: ``u_open`` [mean dry bead radii]. A quarter radius is one pixel at 4 px per radius,
#: the coarsest resolution the image analysis is specified for: a narrower gap is a
#: hairline no micrograph resolves (a **choice**).
OPEN_GAP = 0.25

EVENT_COLUMNS = ("step", "rho", "bond", "i", "j", "stretch")


def cluster_labels(n_beads, bonds, intact):
    """Connected components of the intact-bond graph, numbered by first bead.

    Parameters
    ----------
    n_beads : int
    bonds : (B0, 2) int64
    intact : (B0,) bool

    Returns
    -------
    (M,) int64
        Cluster label of each bead; cluster 0 holds bead 0, cluster 1 the lowest bead
        not in cluster 0, and so on.
    """
    live = bonds[np.asarray(intact, bool)]
    graph = coo_matrix((np.ones(len(live)), (live[:, 0], live[:, 1])), shape=(n_beads, n_beads))
    _, raw = connected_components(graph, directed=False)
    # Renumber by first occurrence so the numbering does not depend on scipy's.
    _, first = np.unique(raw, return_index=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[raw].astype(np.int64)


def hexagonal_cluster_size(n_beads, u):
    """``12*M**2/u**2`` [beads]: hexagonal clusters tiling the packing; inf if ``u <= 0``."""
    return 12.0 * n_beads ** 2 / u ** 2 if u > 0 else math.inf


def hairline_breaks(positions, radii, bonds, intact, open_gap=OPEN_GAP):
    """Broken bonds whose beads ended less than ``open_gap`` radii apart.

    Parameters
    ----------
    positions : (M, 2) float
        Final bead centres (any length unit).
    radii : (M,) float
        Final bead radii (same unit).
    bonds : (B0, 2) int
    intact : (B0,) bool
    open_gap : float
        Threshold on the final surface gap ``d - r_i - r_j``, in mean bead radii.

    Returns
    -------
    (B0,) bool
        True for a broken bond with a surface gap ``<= open_gap * mean(radii)``: it
        broke during drying, but the two beads were pulled back (nearly) into contact,
        so no crack shows between them.
    """
    if not (math.isfinite(open_gap) and open_gap >= 0):
        raise ValueError(f"open_gap must be a finite number >= 0, got {open_gap!r}")
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    broken = ~np.asarray(intact, dtype=bool)
    if not broken.any():
        return broken
    d = positions[bonds[:, 1]] - positions[bonds[:, 0]]
    gap = np.hypot(d[:, 0], d[:, 1]) - radii[bonds[:, 0]] - radii[bonds[:, 1]]
    return broken & (gap <= open_gap * float(np.mean(radii)))


@dataclass
class Result:
    """Final state and observables of a drying run (reduced units, model.md section 1).

    Attributes
    ----------
    params : Params
    positions : (M, 2) float64
        Bead centres at the end of drying [R_wet].
    radii : (M,) float64
        Dry bead radii [R_wet].
    initial_positions : (M, 2) float64
        Wet centres [R_wet].
    wet_radii : (M,) float64
        Wet radii [R_wet].
    bonds : (B0, 2) int64
        Initial bond list, ``i < j``.
    intact : (B0,) bool
        Bonds intact at the end.
    labels : (M,) int64
        Cluster of each bead (clusters numbered by first bead).
    events : pandas.DataFrame
        One row per broken bond: ``step`` (drying increment), ``rho`` (radius ratio),
        ``bond`` (index into ``bonds``), ``i``, ``j``, ``stretch`` (``1 - delta/delta_eq``
        when it broke; >= 1 for contact loss).
    iterations : int
        Solver iterations over the whole run.
    wall_s : float
        Wall time of the run [s].
    stats : dict
        Solver bookkeeping: ``relaxations``, ``unconverged``, ``increments``,
        ``max_residual``.
    """

    params: Params
    positions: np.ndarray
    radii: np.ndarray
    initial_positions: np.ndarray
    wet_radii: np.ndarray
    bonds: np.ndarray
    intact: np.ndarray
    labels: np.ndarray
    events: pd.DataFrame
    iterations: int
    wall_s: float
    stats: dict = field(default_factory=dict)

    # -- observables ----------------------------------------------------------------
    @property
    def M(self) -> int:
        """Number of beads."""
        return int(self.positions.shape[0])

    @property
    def bonds_initial(self) -> int:
        return int(len(self.bonds))

    @property
    def bonds_intact(self) -> int:
        return int(np.count_nonzero(self.intact))

    @property
    def u(self) -> int:
        """Missing bonds per monolayer, ``3*M - B`` (model.md section 6)."""
        return 3 * self.M - self.bonds_intact

    @property
    def N_u(self) -> float:
        """Cluster size from ``u``: ``12*M**2/u**2`` [beads]; inf if ``u <= 0``."""
        return hexagonal_cluster_size(self.M, self.u)

    @property
    def u_open(self) -> int:
        """``u`` counting only the broken bonds that left an open gap [missing bonds].

        ``3*M - B - n_hairline``: a bond that broke but whose beads ended within
        :data:`OPEN_GAP` bead radii of each other (:func:`hairline_breaks`) counts as
        present, as it looks in a micrograph. The image-side twin of ``u``; equal to
        ``u`` when every broken bond opened.
        """
        n_hair = int(np.count_nonzero(hairline_breaks(self.positions, self.radii, self.bonds,
                                                      self.intact)))
        return self.u - n_hair

    @property
    def N_open(self) -> float:
        """Cluster size from ``u_open``: ``12*M**2/u_open**2`` [beads]; inf if ``u_open <= 0``."""
        return hexagonal_cluster_size(self.M, self.u_open)

    def crack_observables(self) -> dict:
        """The state's crack network measured as an experiment would (:mod:`dem.crack_size`).

        Returns
        -------
        dict
            ``L_eff`` [R_wet] (interior crack length plus half the outline),
            ``solid_area`` [R_wet**2] (outline area less the cracks' bead-free area),
            ``packing_area`` [R_wet**2] (the outline's area), ``u_crack = L_eff /
            mean dry radius``, ``N_crack`` and ``N_cells`` [beads] and
            ``area_fraction``. Computed once per Result (the arrays are not meant to
            change after the run).
        """
        cached = self.__dict__.get("_crack_observables")
        if cached is None:
            from dem.crack_size import crack_network, crack_size

            geo = crack_network(self.positions, self.radii, self.labels, self.bonds,
                                self.intact)
            cached = crack_size(geo, self.radii)
            self.__dict__["_crack_observables"] = cached
        return dict(cached)

    @property
    def u_crack(self) -> float:
        """Crack length in mean dry bead radii, ``L_eff / R`` (outline counted half)."""
        return float(self.crack_observables()["u_crack"])

    @property
    def N_crack(self) -> float:
        """Cluster size from the crack length, ``2 sqrt(3) M A_solid / L_eff**2`` [beads].

        The experiments' ``N`` on the simulated state: what a micrograph of it gives.
        Use it where ``N_u`` (a bond count) does not describe the cracks, i.e. for
        disordered packings (see :mod:`dem.crack_size`); on a lattice it is close to
        ``N_open``.
        """
        return float(self.crack_observables()["N_crack"])

    @property
    def N_cells(self) -> float:
        """Cluster size in the cell frame, ``2 sqrt(3) M A_outline / L_eff**2`` [beads].

        ``M`` over the number of hexagon-like cells the crack network (centre lines
        through the opened cracks, outline counted half) cuts the outline's area into:
        what crackvision's ``packing_area="cells"`` estimates. Unlike ``N_crack`` it
        does not shrink with the cracks' opened area: a packing shattered into single
        beads gives 1, an uncracked disk ``2 sqrt(3) M / pi`` (:mod:`dem.crack_size`).
        """
        return float(self.crack_observables()["N_cells"])

    @property
    def cluster_sizes(self) -> np.ndarray:
        """Beads per cluster, indexed by cluster label."""
        return np.bincount(self.labels, minlength=int(self.labels.max()) + 1 if self.M else 0)

    @property
    def n_clusters(self) -> int:
        return int(len(self.cluster_sizes))

    @property
    def mean_cluster_size(self) -> float:
        """Number-weighted mean cluster size ``M / n_clusters`` [beads]."""
        return float(self.M / self.n_clusters)

    @property
    def mass_weighted_cluster_size(self) -> float:
        """Mass-weighted mean cluster size ``sum s**2 / sum s`` [beads].

        The size of the cluster a randomly chosen bead belongs to (each bead counts as
        one unit of mass, also in polydisperse packings).
        """
        s = self.cluster_sizes.astype(float)
        return float((s ** 2).sum() / s.sum())

    def summary(self) -> dict:
        """Plain dict with the architecture.md ``simulate`` keys (and a few more)."""
        p = self.params
        return {
            "M": self.M,
            "bonds_initial": self.bonds_initial,
            "bonds_intact": self.bonds_intact,
            "u": self.u,
            "N_u": self.N_u,
            "u_open": self.u_open,
            "N_open": self.N_open,
            "u_crack": self.u_crack,
            "N_crack": self.N_crack,
            "N_cells": self.N_cells,
            "area_fraction": float(self.crack_observables()["area_fraction"]),
            "n_clusters": self.n_clusters,
            "mean_cluster_size": self.mean_cluster_size,
            "mass_weighted_cluster_size": self.mass_weighted_cluster_size,
            "events": int(len(self.events)),
            "iterations": int(self.iterations),
            "wall_s": float(self.wall_s),
            "phi": p.phi,
            "delta_hat": p.delta_hat,
            "friction": p.friction,
            "m": p.m,
            "H_eff": p.H_eff,
            "disordered": p.disordered,
            # the wet packing's structure (dem.packing_stats; a convex hull: cheap)
            "coordination_initial": 2.0 * self.bonds_initial / self.M if self.M else math.nan,
            "packing_fraction_initial": self._initial_packing_fraction(),
            "converged": bool(self.stats.get("unconverged", 0) == 0),
            "relaxations": int(self.stats.get("relaxations", 0)),
            "increments": int(self.stats.get("increments", 0)),
        }

    def _initial_packing_fraction(self) -> float:
        from dem.packing import Packing, packing_stats

        wet = Packing(self.initial_positions, self.wet_radii, self.bonds)
        return packing_stats(wet, self.params.delta_hat)["packing_fraction"]

    # -- files ---------------------------------------------------------------------
    def save(self, path) -> None:
        """Write ``state.npz`` atomically (arrays under their attribute names, plus
        ``params_json``, ``summary_json``, ``stats_json`` and the event columns as
        ``events_<column>``)."""
        arrays = {
            "positions": self.positions, "radii": self.radii,
            "initial_positions": self.initial_positions, "wet_radii": self.wet_radii,
            "bonds": self.bonds, "intact": self.intact, "labels": self.labels,
            "iterations": np.int64(self.iterations), "wall_s": np.float64(self.wall_s),
            "params_json": np.array(json.dumps(self.params.to_dict())),
            "summary_json": np.array(json.dumps(to_jsonable(self.summary()))),
            "stats_json": np.array(json.dumps(to_jsonable(self.stats))),
        }
        for col in EVENT_COLUMNS:
            arrays[f"events_{col}"] = self.events[col].to_numpy()
        with atomic_output(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)

    def plot(self, ax=None, *, cmap="tab20"):
        """Draw the final beads coloured by cluster; returns the axes."""
        import matplotlib.pyplot as plt
        from matplotlib.collections import PatchCollection
        from matplotlib.patches import Circle

        if ax is None:
            _, ax = plt.subplots(figsize=(5, 5))
        circles = [Circle(tuple(c), r) for c, r in zip(self.positions, self.radii)]
        coll = PatchCollection(circles, cmap=cmap, linewidths=0)
        coll.set_array(self.labels % 20)
        ax.add_collection(coll)
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_title(f"M={self.M}, u={self.u}, N_u=12M²/u²={self.N_u:.3g}, "
                     f"{self.n_clusters} clusters", fontsize=9)
        ax.set_xlabel("x [R_wet]")
        ax.set_ylabel("y [R_wet]")
        return ax

    def _repr_png_(self):  # pragma: no cover - notebook display
        import io

        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(4, 4))
        self.plot(ax)
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        plt.close(fig)
        return buf.getvalue()


def load_result(path) -> Result:
    """Read a ``state.npz`` written by :meth:`Result.save`."""
    with np.load(path, allow_pickle=False) as z:
        params = Params.from_dict(json.loads(str(z["params_json"])))
        events = pd.DataFrame({col: z[f"events_{col}"] for col in EVENT_COLUMNS})
        stats = json.loads(str(z["stats_json"])) if "stats_json" in z else {}
        return Result(
            params=params, positions=z["positions"], radii=z["radii"],
            initial_positions=z["initial_positions"], wet_radii=z["wet_radii"],
            bonds=z["bonds"], intact=z["intact"], labels=z["labels"], events=events,
            iterations=int(z["iterations"]), wall_s=float(z["wall_s"]), stats=stats,
        )
