"""Numba kernel of the renderer: which bead covers each pixel, and how deep inside it.

Private. The kernel takes plain contiguous arrays in pixel units and writes into arrays
the caller allocates (architecture.md); ``nearest_bead_map_reference`` is the plain-NumPy
version the tests compare it with.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def nearest_bead_map(cx, cy, rad, reach, s_out, idx_out):  # pragma: no cover - jitted
    """Fill the nearest-bead map, visiting only each bead's bounding box.

    Parameters
    ----------
    cx, cy : (M,) ndarray of float64
        Bead centres [px]: ``cx`` along columns, ``cy`` along rows; pixel ``(i, j)`` has
        its centre at ``(cy, cx) = (i, j)``.
    rad : (M,) ndarray of float64
        Bead radii [px], > 0.
    reach : float
        Pixels farther than ``reach`` [px] outside every bead surface stay background.
    s_out : (H, W) ndarray of float32
        Output, pre-filled by the caller with a value > 1 + reach/min(rad): the smallest
        normalised distance ``|p - c| / r`` over the beads that reach pixel ``p``.
    idx_out : (H, W) ndarray of int32
        Output, pre-filled with -1: the index of that bead (-1 where none reaches).

    Notes
    -----
    Where beads overlap (dried beads keep a slight compression) the pixel goes to the
    bead in whose radius it lies deepest, so that each bead keeps its own dark rim and
    touching beads show a dark line between them, as in brightfield.
    """
    height, width = s_out.shape
    for b in range(cx.shape[0]):
        r = rad[b]
        outer = r + reach
        i0 = max(int(math.floor(cy[b] - outer)), 0)
        i1 = min(int(math.ceil(cy[b] + outer)), height - 1)
        j0 = max(int(math.floor(cx[b] - outer)), 0)
        j1 = min(int(math.ceil(cx[b] + outer)), width - 1)
        outer2 = outer * outer
        inv_r = 1.0 / r
        for i in range(i0, i1 + 1):
            dy = i - cy[b]
            for j in range(j0, j1 + 1):
                dx = j - cx[b]
                d2 = dx * dx + dy * dy
                if d2 > outer2:
                    continue
                s = math.sqrt(d2) * inv_r
                if s < s_out[i, j]:
                    s_out[i, j] = s
                    idx_out[i, j] = b


def nearest_bead_map_reference(cx, cy, rad, reach, shape):
    """Plain-NumPy reference of :func:`nearest_bead_map` (whole image per bead; slow).

    Returns
    -------
    s : (H, W) ndarray of float32
    idx : (H, W) ndarray of int32
    """
    height, width = shape
    ii, jj = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    s = np.full(shape, np.float32(np.inf), dtype=np.float32)
    idx = np.full(shape, -1, dtype=np.int32)
    for b in range(len(cx)):
        d = np.hypot(jj - cx[b], ii - cy[b])
        sb = (d / rad[b]).astype(np.float32)
        hit = (d <= rad[b] + reach) & (sb < s)
        s[hit] = sb[hit]
        idx[hit] = b
    return s, idx
