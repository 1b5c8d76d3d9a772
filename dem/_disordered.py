"""Disordered polydisperse packings: random, relaxed, cut to a disk, bonded where touching.

Recipe (all lengths in the mean wet radius, which is 1):

1. Wet radii uniform in ``[1-p, 1+p]``, rescaled to mean 1 (``p = polydispersity``).
2. Random centres in a periodic square at area fraction ``_PHI_GEN`` (just above
   jamming, so the relaxed packing is connected by contacts), relaxed by gradient
   descent on the harmonic soft-disk overlap energy.
3. Cut: grow a connected cluster from the bead nearest the centre, always adding the
   frontier bead (contact-sharing with the cluster) nearest the centre, until it has
   ``beads`` beads, or holds every connected bead within ``2*disk_radius`` of the
   centre (lattice spacing ~ one bead diameter). Rattlers are never picked.
4. Bonds join touching (overlapping) beads of the cluster. Positions are rescaled so
   the mean bonded overlap is ``delta_hat``, then relaxed without friction under the
   bonded law of model.md section 3, so that the wet packing starts in equilibrium;
   bonds whose beads no longer touch are dropped. This is ``preparation="jammed"``.
5. ``preparation="pendular"`` (capillary-compressed): bond every pair now in contact,
   relax again, and repeat until no new contact appears (at most
   ``_PENDULAR_ROUNDS`` rounds; see ``_pendular``).

The same ``seed`` gives the same packing, bit for bit.
"""

from __future__ import annotations

import heapq

import numpy as np
from scipy.spatial import cKDTree

from dem.packing import Packing

__all__ = ["disordered_disk", "equilibrate"]

_PHI_GEN = 0.87       # generation area fraction (random polydisperse jamming ~0.84)
_SOFT_ITERS = 400     # gradient-descent iterations of the soft-disk relaxation
_SOFT_STEP = 0.1      # their step (harmonic stiffness 1)
_MAX_MOVE = 0.05      # largest move of one bead in one iteration [R_wet]
_LIST_EVERY = 5       # pair-list rebuild interval [iterations]
_PENDULAR_ROUNDS = 20  # cap on the bond-and-relax rounds of the pendular preparation


def _soft_relax(pos, radii, box):
    """Gradient descent on ``sum (r_i + r_j - d)**2 / 2`` in a periodic box.

    The pair list is rebuilt every ``_LIST_EVERY`` iterations with a margin larger than
    the distance any bead can move meanwhile (steps are capped at ``_MAX_MOVE``).
    """
    n = len(pos)
    cutoff = 2.0 * radii.max() + 2.0 * _LIST_EVERY * _MAX_MOVE
    for it in range(_SOFT_ITERS):
        if it % _LIST_EVERY == 0:
            pairs = cKDTree(pos, boxsize=box).query_pairs(cutoff, output_type="ndarray")
            i, j = pairs[:, 0], pairs[:, 1]
            rsum = radii[i] + radii[j]
        dvec = pos[i] - pos[j]
        dvec -= box * np.round(dvec / box)
        d = np.sqrt((dvec ** 2).sum(1))
        ov = np.clip(rsum - d, 0.0, None)
        if not ov.any():
            break
        f = (ov / np.maximum(d, 1e-12))[:, None] * dvec
        force = np.empty_like(pos)
        for c in range(2):
            force[:, c] = (np.bincount(i, f[:, c], minlength=n)
                           - np.bincount(j, f[:, c], minlength=n))
        move = _SOFT_STEP * force
        norm = np.sqrt((move ** 2).sum(1))
        move *= np.minimum(1.0, _MAX_MOVE / np.maximum(norm, 1e-300))[:, None]
        pos = np.mod(pos + move, box)
    return pos


def _contacts(pos, radii, box):
    pairs = cKDTree(pos, boxsize=box).query_pairs(2.0 * radii.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    dvec = pos[i] - pos[j]
    dvec -= box * np.round(dvec / box)
    d = np.sqrt((dvec ** 2).sum(1))
    return pairs[radii[i] + radii[j] - d > 0]


def _grow_cluster(pos, pairs, n_target, r_max, centre):
    """Indices of a connected cluster grown from the centre (see module docstring)."""
    n = len(pos)
    dist = np.hypot(*(pos - centre).T)
    nbrs = [[] for _ in range(n)]
    for a, b in pairs:
        nbrs[a].append(b)
        nbrs[b].append(a)
    has_contact = np.array([len(x) > 0 for x in nbrs])
    start = int(np.argmin(np.where(has_contact | (n_target == 1), dist, np.inf)))
    chosen, seen = [], {start}
    heap = [(dist[start], start)]
    while heap and len(chosen) < n_target:
        dk, k = heapq.heappop(heap)
        if dk > r_max:
            break
        chosen.append(k)
        for q in nbrs[k]:
            if q not in seen:
                seen.add(q)
                heapq.heappush(heap, (dist[q], q))
    return np.array(sorted(chosen), dtype=np.int64)


def disordered_disk(params) -> Packing:
    """Disordered polydisperse wet packing for ``params`` (a ``dem.Params``).

    Returns
    -------
    Packing
        Centres [R_wet of the mean bead], wet radii (mean 1), bonds ``i < j``.

    Raises
    ------
    ValueError
        If the requested size cannot be reached (should not happen: the generated
        packing has spare beads).
    """
    rng = np.random.default_rng(params.seed)
    p = params.polydispersity
    if params.beads is not None:
        n_target, r_max = int(params.beads), np.inf
        n_est = n_target
    else:
        r_max = 2.0 * float(params.disk_radius)
        n_target = np.iinfo(np.int64).max
        n_est = int(np.pi * r_max ** 2 * _PHI_GEN / np.pi) + 1
    n_gen = int(1.45 * n_est) + 40
    radii = rng.uniform(1.0 - p, 1.0 + p, n_gen) if p > 0 else np.ones(n_gen)
    radii /= radii.mean()
    box = float(np.sqrt(np.pi * (radii ** 2).sum() / _PHI_GEN))
    pos = rng.uniform(0.0, box, (n_gen, 2))
    pos = _soft_relax(pos, radii, box)
    pairs = _contacts(pos, radii, box)
    keep = _grow_cluster(pos, pairs, n_target, r_max, np.array([box / 2, box / 2]))
    if len(keep) < min(n_target, 1):
        raise ValueError("disordered packing generation failed to reach the requested size")
    if params.beads is not None and len(keep) < n_target:
        raise ValueError(f"disordered packing has only {len(keep)} connected beads, "
                         f"fewer than beads={n_target}")
    index = -np.ones(n_gen, dtype=np.int64)
    index[keep] = np.arange(len(keep))
    both = (index[pairs[:, 0]] >= 0) & (index[pairs[:, 1]] >= 0)
    bonds = np.sort(index[pairs[both]], axis=1).astype(np.int64).reshape(-1, 2)
    bonds = bonds[np.lexsort((bonds[:, 1], bonds[:, 0]))]
    # Unwrap the periodic coordinates around the centre, then centre on the origin.
    x = pos[keep] - box / 2
    x -= box * np.round(x / box)
    r = np.ascontiguousarray(radii[keep])
    if len(bonds):
        i, j = bonds[:, 0], bonds[:, 1]
        d = np.hypot(*(x[i] - x[j]).T)
        target = r[i] + r[j] - params.delta_hat
        x *= float((target * d).sum() / (d * d).sum())
    x = np.ascontiguousarray(x - x.mean(axis=0))
    bonds = equilibrate(x, r, bonds, params.delta_hat)
    if params.preparation == "pendular":
        bonds = _pendular(x, r, bonds, params.delta_hat)
    return Packing(positions=x, radii=r, bonds=bonds)


def equilibrate(x, r, bonds, delta_hat):
    """Relax ``x`` in place, without friction, under the bonded law (model.md section 3).

    Returns the bonds whose beads still touch (``r_i + r_j - d > 0``); the others carry
    no force at equilibrium (the bonded force vanishes at ``delta <= 0``) and are
    dropped. Residual forces are below 1e-6 (loose: far below any friction threshold of
    interest; a frictionless run finishes the job in its own first relaxation).
    """
    from dem.relax import Contacts, relax

    if len(bonds) == 0:
        return bonds
    intact = np.ones(len(bonds), dtype=bool)
    contacts = Contacts(bonds, intact, x, r, skin=1.5)  # the packing rescales: few rebuilds
    relax(x, x.copy(), r, contacts, delta_hat, 0.0, tol=1e-6, max_iter=100_000)
    i, j = bonds[:, 0], bonds[:, 1]
    touching = r[i] + r[j] - np.hypot(*(x[i] - x[j]).T) > 0
    return np.ascontiguousarray(bonds[touching])


def _pendular(x, r, bonds, delta_hat):
    """Bond every pair in contact, re-relax, repeat until no new contact appears.

    The capillary compression pulls beads that were a hair apart at jamming into
    contact; in the pendular state every such contact holds a liquid bridge. In this
    model a bridge needs contact: the bonded law breaks a bond at ``delta <= 0``, so
    no bond can span a gap and "within bridge reach" means "overlapping". Each round's
    new bonds pull the packing tighter and may close further gaps; at most
    ``_PENDULAR_ROUNDS`` rounds (3259 beads, p = 0.1: six rounds, the last adding none).
    """
    n = len(x)
    for _ in range(_PENDULAR_ROUNDS):
        pairs = cKDTree(x).query_pairs(2.0 * r.max(), output_type="ndarray").astype(np.int64)
        pairs.sort(axis=1)
        d = np.hypot(*(x[pairs[:, 0]] - x[pairs[:, 1]]).T)
        pairs = pairs[r[pairs[:, 0]] + r[pairs[:, 1]] - d > 0]
        new = ~np.isin(pairs[:, 0] * n + pairs[:, 1], bonds[:, 0] * n + bonds[:, 1])
        if not new.any():
            break
        bonds = np.concatenate([bonds, pairs[new]])
        bonds = bonds[np.lexsort((bonds[:, 1], bonds[:, 0]))]
        bonds = equilibrate(x, r, bonds, delta_hat)
    return np.ascontiguousarray(bonds)
