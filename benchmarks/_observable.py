"""The truth's crack rule fed what a dried packing's geometry shows (issue 13).

The truth (:func:`dem.crack_size.crack_network`) decides from the bonds: which pairs held
a capillary bridge and which broke. A micrograph of the dried packing shows only where
beads touch. :func:`observable_rules` computes ``N_cells`` with the same rule fed
geometry instead: *contacts* are the neighbour pairs (edges of the regular
triangulation) with a surface gap of at most ``min_crack_gap``, clusters are the contact
graph's components, and every other neighbour pair is either never bonded (``G0``) or
a broken bond (``G1``). Used by ``study_observable_truth.py`` and ``bench_loop.py``.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from dem.crack_size import CRACK_RULE, crack_network, crack_size
from dem.geometry import regular_triangulation

#: The narrowest surface gap an image at 8 px per bead radius resolves [bead radii]
#: (``dem.rendering.RESOLVABLE_GAP_PX`` = 2 px).
RESOLVED_GAP = 0.25


def neighbour_pairs(positions, radii):
    """Edges of the regular triangulation, (E, 2) int, and their surface gaps (E,)."""
    simplices, _ = regular_triangulation(np.asarray(positions, float), np.asarray(radii, float))
    e = np.concatenate([simplices[:, [0, 1]], simplices[:, [1, 2]], simplices[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    gap = np.linalg.norm(positions[e[:, 1]] - positions[e[:, 0]], axis=1) - radii[e].sum(axis=1)
    return e, gap


def components(n, pairs):
    """Connected components of the graph on ``n`` beads with edges ``pairs``; (n,) int."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def n_cells(positions, radii, labels, bonds, intact):
    """``N_cells`` with the default crack rule fed these clusters and bonds."""
    geo = crack_network(positions, radii, labels, bonds, intact)
    return crack_size(geo, radii)["N_cells"]


def n_cells_of_bonds(positions, radii, bonds, intact):
    """``N_cells`` with the default crack rule, the clusters those of the intact bonds."""
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    intact = np.asarray(intact, dtype=bool)
    labels = components(len(positions), bonds[intact])
    return n_cells(positions, radii, labels, bonds, intact)


def g0(positions, radii, pairs, contact):
    """``N_cells`` by rule G0: the ``pairs`` in ``contact`` are the only bonds there are."""
    bonds = np.asarray(pairs)[np.asarray(contact, dtype=bool)]
    return n_cells_of_bonds(positions, radii, bonds, np.ones(len(bonds), bool))


def observable_rules(result, *, resolved_gap=RESOLVED_GAP) -> dict:
    """``N_cells`` of one state: the truth, and the crack rule fed geometry only.

    Parameters
    ----------
    result : dem.Result or an object with ``positions``, ``radii``, ``bonds``,
        ``intact`` and ``labels``
    resolved_gap : float
        The narrowest surface gap the image resolves [mean bead radii].

    Returns
    -------
    dict
        ``truth``; ``closed`` (broken bonds whose beads touch counted as intact);
        ``closed_resolved`` (the same for gaps up to ``resolved_gap``: the bonds known,
        the dried state seen at the image's resolution); ``G0`` and ``G1`` (module
        docstring); ``closed_share``, the share of broken bonds whose beads touch
        (surface gap at most ``min_crack_gap``).
    """
    pos, radii = np.asarray(result.positions, float), np.asarray(result.radii, float)
    bonds, intact = np.asarray(result.bonds).reshape(-1, 2), np.asarray(result.intact, bool)
    touch = CRACK_RULE["min_crack_gap"] * float(radii.mean())
    out = {"truth": n_cells(pos, radii, result.labels, bonds, intact)}

    bond_gap = (np.linalg.norm(pos[bonds[:, 1]] - pos[bonds[:, 0]], axis=1)
                - radii[bonds].sum(axis=1))
    closed = ~intact & (bond_gap <= touch)
    out["closed_share"] = float(closed.sum() / max((~intact).sum(), 1))
    out["closed"] = n_cells_of_bonds(pos, radii, bonds, intact | closed)
    # The same at the narrowest gap the image resolves.
    blurred = intact | (bond_gap <= resolved_gap * float(radii.mean()))
    out["closed_resolved"] = n_cells_of_bonds(pos, radii, bonds, blurred)

    pairs, gap = neighbour_pairs(pos, radii)
    contact = gap <= touch
    # G0: the contacts are the only bonds there ever were.
    out["G0"] = g0(pos, radii, pairs, contact)
    # G1: every neighbour pair was bonded; those that gap now broke.
    out["G1"] = n_cells_of_bonds(pos, radii, pairs, contact)
    return out
