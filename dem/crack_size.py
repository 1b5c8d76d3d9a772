"""Cluster size from the crack length of a state: the experiments' ``N``, on a simulation.

``N_u = 12 M**2 / u**2`` counts bonds: ``u = 3 M - B`` is the number of missing bonds
relative to a six-coordinated lattice. An experiment cannot count bonds; it measures the
total crack length ``L_c`` and converts it (paper; model.md section 6). On a triangular
lattice the two agree because a crack along a lattice row costs one missing bond per
bead radius of its length (``u R = L_eff``). In a disordered packing they part ways:
its beads touch about four neighbours, not six, so ``u`` starts near ``M`` before any
crack (``N_u`` stays below about 12 whatever the cracking), and a crack's length per
broken bond depends on the path it takes through the pores (1.2 to 2.2 bead radii per
broken bond in the loop benchmark's disordered sets). This module measures cracks the
way an experiment does, on the state's geometry, so that simulations of any packing
compare with micrographs:

- ``L_eff = L_interior + L_boundary / 2`` [R_wet]: the interior crack length (power-
  diagram edges between cracked neighbours, :func:`dem.geometry.crack_geometry`,
  the renderer's truth) plus half the packing outline (the outline borders one
  cluster, an interior crack two).
- ``A_solid`` [R_wet**2]: the area the beads occupy, the packing outline's area less
  the cracks' bead-free area (a pore that opens onto a crack is part of it, as in an
  image's crack mask; the pores between intact neighbours are not), and never less
  than the beads' own area.
- ``A_outline`` [R_wet**2]: the area inside the packing outline (cracks included),
  ``geo["packing_area"]``.
- ``N_crack = 2 sqrt(3) M A_solid / L_eff**2`` [beads], the *solid frame*: beads per
  cluster if hexagonal clusters of the state's own area per bead tiled ``A_solid`` with
  that crack length, i.e. crackvision's ``packing_area="solid"`` formula with the
  state's own bead count. On a triangular lattice (``A_solid = 2 sqrt(3) R**2 M``) it is
  ``12 M**2 / u_crack**2`` with ``u_crack = L_eff / R``, the bond count's form.
- ``N_cells = 2 sqrt(3) M A_outline / L_eff**2 = M / K`` [beads], the *cell frame*:
  the network's lines run through the middle of the opened cracks, so it cuts the
  whole outline area, not the solid area, into ``K = L_eff**2 / (2 sqrt(3) A_outline)``
  hexagon-like cells, each holding ``M / K`` beads. Where cracks are wide (large
  ``Phi``, fragmentation) the solid frame undercounts by ``A_solid / A_outline`` (0.34
  at ``Phi`` 6 on a lattice) and gives ``N_crack`` below one bead; the cell frame gives
  exactly 1 for a packing shattered into single beads (each bead its own cell) and
  ``2 sqrt(3) M / pi = 1.10 M`` for an uncracked disk (the outline alone). The two
  frames agree where the cracks' area is small (``A_solid / A_outline`` 0.96 at crack
  onset).
- ``area_fraction = sum(pi r**2) / A_solid``: the ``eta`` an image analysis needs to
  count beads from area (0.91 for a triangular lattice, about 0.84 disordered).

The crack rule (which neighbour pairs are cracked) is the renderer's, with the same
defaults (:data:`CRACK_RULE`), so a micrograph's truth and a run's ``N_crack`` /
``N_cells`` agree with crackvision's ``N`` in the same frame (``packing_area="solid"`` /
``"cells"``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CLOSED_PER_CELL", "CRACK_RULE", "CRACK_RULE_OPTIONS", "clusters_per_cell",
           "crack_network", "crack_size"]

#: The crack rule's defaults, in mean bead radii (see ``dem.render`` for their meaning):
#: outline bridge, hop distance that makes a dead-end crack, narrowest gap that shows,
#: gap above which a broken bond is open whatever its hop distance.
CRACK_RULE = dict(bridge_gap=4.0, crack_hops=3, min_crack_gap=0.1, wide_crack_gap=1.0)
#: Options of the crack rule, off by default (:func:`dem.geometry.crack_geometry`; tried
#: against the images in ``benchmarks/results/crack_rule.md``): follow cracks past their
#: tip while the gap exceeds ``tip_gap`` mean bead radii (default ``min_crack_gap``), and
#: drop isolated pieces shorter than ``min_isolated`` mean bead radii.
CRACK_RULE_OPTIONS = dict(tip_growth=False, tip_gap=None, min_isolated=0.0)


def crack_network(positions, radii, labels, bonds, intact, **rule):
    """Outline and crack network of a state (lengths in the units of ``positions``).

    Parameters
    ----------
    positions : (M, 2) float
        Bead centres.
    radii : (M,) float
        Bead radii (same unit).
    labels : (M,) int
        Cluster of each bead.
    bonds : (B0, 2) int
        Initial bonds.
    intact : (B0,) bool
        Bonds intact at the end.
    **rule
        Overrides of :data:`CRACK_RULE` (``bridge_gap``, ``crack_hops``,
        ``min_crack_gap``, ``wide_crack_gap``; gaps in mean bead radii) and of
        :data:`CRACK_RULE_OPTIONS` (``tip_growth``, ``tip_gap``, ``min_isolated``).

    Returns
    -------
    dict
        What :func:`dem.geometry.crack_geometry` returns.
    """
    from dem.geometry import crack_geometry

    unknown = set(rule) - set(CRACK_RULE) - set(CRACK_RULE_OPTIONS)
    if unknown:
        raise TypeError(f"unknown crack rule option(s): {', '.join(sorted(unknown))}")
    opts = {**CRACK_RULE, **CRACK_RULE_OPTIONS, **rule}
    radii = np.asarray(radii, dtype=float)
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    intact = np.asarray(intact, dtype=bool)
    mean_r = float(radii.mean())
    return crack_geometry(positions, radii, np.asarray(labels), bonds[intact], bonds[~intact],
                          bridge_gap=opts["bridge_gap"] * mean_r,
                          crack_hops=int(opts["crack_hops"]),
                          min_gap=opts["min_crack_gap"] * mean_r,
                          wide_gap=opts["wide_crack_gap"] * mean_r,
                          tip_growth=bool(opts["tip_growth"]),
                          tip_gap=None if opts["tip_gap"] is None else opts["tip_gap"] * mean_r,
                          min_isolated=float(opts["min_isolated"]) * mean_r)


def crack_size(geo, radii):
    """``L_eff``, the areas, ``u_crack``, ``N_crack``, ``N_cells`` and ``area_fraction``.

    Parameters
    ----------
    geo : dict
        :func:`crack_network`'s result.
    radii : (M,) float
        Bead radii, in the unit of ``geo``'s lengths.

    Returns
    -------
    dict
        ``L_eff``, ``solid_area`` and ``packing_area`` (the outline's area; units of
        ``geo``), ``u_crack = L_eff / mean(radii)``, ``N_crack`` (solid frame) and
        ``N_cells`` (cell frame) [beads] (inf without any crack or outline; module
        docstring), ``area_fraction``.
    """
    radii = np.asarray(radii, dtype=float)
    m = len(radii)
    interior = float(geo["medial_interior_length"])
    boundary = float(geo["boundary_length"])
    l_eff = interior + 0.5 * boundary
    crack_area = float(geo["crack_area"])
    bead_area = float(np.pi * np.dot(radii, radii))
    # The beads cover at least their own area: in a packing shattered into single beads
    # the triangles' sector sums undercount the rims and the difference could go below.
    outline = float(geo["packing_area"])
    solid = max(outline - crack_area, bead_area)
    k = 2.0 * math.sqrt(3.0) * m / l_eff ** 2 if l_eff > 0 else math.inf
    return {
        "L_eff": l_eff,
        "solid_area": solid,
        "packing_area": outline,
        "u_crack": l_eff / float(radii.mean()),
        "N_crack": k * solid,
        # The outline polygon's area, at least the solid area (which is bounded below by
        # the beads' own area where the outline polygon runs inside the rim).
        "N_cells": k * max(outline, solid),
        "area_fraction": bead_area / solid if solid > 0 else math.nan,
    }


#: Clusters per network cell at or above which a crack network counts as closed: most
#: of its cells are clusters cut off all round (benchmarks/results/fidelity.md section 6).
CLOSED_PER_CELL = 0.5


def clusters_per_cell(n_clusters, n_cells, m):
    """Clusters per cell of the crack network, ``n_clusters N_cells / M``.

    ``M / N_cells`` is the number of cells the crack length would cut the packing into if
    the cracks closed into hexagonal clusters; the measured cluster count over it is 1
    where the cracks outline every cluster, near 0 where they end inside a packing that
    holds together (dead-end cracks). Below a few clusters the packing's own outline
    dominates the network, so the measure is read only with enough clusters.

    Parameters
    ----------
    n_clusters : float or array_like
        Clusters in the state.
    n_cells : float or array_like
        ``N_cells`` [beads] (:func:`crack_size`).
    m : float or array_like
        Beads in the packing.

    Returns
    -------
    float or numpy.ndarray
        Same shape as the broadcast inputs.
    """
    return np.asarray(n_clusters, float) * np.asarray(n_cells, float) / np.asarray(m, float)
