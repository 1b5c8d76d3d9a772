"""Follow beads from frame to frame of a time lapse.

A drying packing shrinks and its clusters pull apart, so a bead can end several radii
from where it started (eleven in the loop panel's strand-like states), but between two
frames of a time lapse taken often enough it moves a fraction of a radius. :func:`link`
pairs the beads of two frames by distance; :func:`track` chains the links through a time
lapse, keeping each bead's last known position for a few frames when it is not found
(a bead missed in one frame is usually found in the next).

Linking is greedy by distance: all pairs closer than ``max_step`` are taken in order of
distance, each bead at most once. When every bead moves less than half the distance to
its nearest neighbour this is the assignment that minimises the total displacement, and
unlike a global assignment it needs no dense cost matrix. Ties are broken by index, so
the result is deterministic.
"""

from __future__ import annotations

import numpy as np

__all__ = ["link", "track"]


def link(previous, current, max_step: float) -> np.ndarray:
    """Match each bead of ``previous`` to one of ``current``.

    Parameters
    ----------
    previous : (P, 2) float
        Positions in the earlier frame [px]; rows of NaN are skipped.
    current : (C, 2) float
        Positions found in the later frame [px].
    max_step : float
        Largest displacement between the frames [px].

    Returns
    -------
    (P,) int
        Index into ``current`` of each bead's match, -1 where it has none.
    """
    from scipy.spatial import cKDTree

    previous = np.asarray(previous, float).reshape(-1, 2)
    current = np.asarray(current, float).reshape(-1, 2)
    if not (np.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be a positive number of pixels, got {max_step!r}")
    match = np.full(len(previous), -1, np.int64)
    known = np.flatnonzero(np.isfinite(previous).all(axis=1))
    if len(known) == 0 or len(current) == 0:
        return match
    near = cKDTree(previous[known]).sparse_distance_matrix(cKDTree(current), max_step,
                                                           output_type="ndarray")
    if len(near) == 0:
        return match
    order = np.lexsort((near["j"], near["i"], near["v"]))
    taken = np.zeros(len(current), bool)
    for i, j in zip(near["i"][order], near["j"][order]):
        p = known[i]
        if match[p] < 0 and not taken[j]:
            match[p] = j
            taken[j] = True
    return match


def track(frames, max_step: float, *, memory: int = 3) -> np.ndarray:
    """Chain :func:`link` through a time lapse.

    Parameters
    ----------
    frames : sequence of (K_f, 2) float
        The positions found in each frame [px]; the first frame's beads are the ones
        followed.
    max_step : float or sequence of float
        Largest displacement between consecutive frames [px] (one per link, or one for
        all).
    memory : int
        Frames a bead may go unfound and still be picked up again at its last known
        position (0: lost at the first frame it is missed).

    Returns
    -------
    (F, K_0, 2) float
        Each first-frame bead's position in every frame, NaN where it was not found.
    """
    frames = [np.asarray(f, float).reshape(-1, 2) for f in frames]
    if not frames:
        raise ValueError("track needs at least one frame")
    steps = np.broadcast_to(np.asarray(max_step, float), (max(len(frames) - 1, 1),))
    if memory < 0:
        raise ValueError(f"memory must be >= 0, got {memory!r}")
    out = np.full((len(frames), len(frames[0]), 2), np.nan)
    out[0] = frames[0]
    last = frames[0].copy()
    missed = np.zeros(len(frames[0]), np.int64)
    for f in range(1, len(frames)):
        alive = missed <= memory
        query = np.where(alive[:, None], last, np.nan)
        match = link(query, frames[f], float(steps[f - 1]))
        hit = match >= 0
        out[f, hit] = frames[f][match[hit]]
        last[hit] = out[f, hit]
        missed = np.where(hit, 0, missed + 1)
    return out
