"""Neighbour-list construction for ``relax.Contacts``: cell list and CSR, in numba.

The list is the one the reference build (``relax.Contacts.build_reference``: scipy's
``cKDTree.query_pairs`` then numpy sorts) makes, array for array:

- ``pairs``: the intact bonds in bond order, then every other pair ``i < j`` with
  ``|x_i - x_j| <= cutoff``, sorted by ``(i, j)``;
- the CSR over beads: the slots of bead ``i`` are the pairs whose first bead is ``i``
  (in pair order), then the pairs whose second bead is ``i`` (in pair order), which is
  what a stable sort of ``[first beads, second beads]`` gives.

Why a rewrite. At 10^5 beads the reference build costs ~0.2-0.3 s, of which the k-d
tree is a quarter and the sorts, ``isin`` and concatenations the rest; a drying run
rebuilds ~200 times (18 % of the run's wall time on 2 threads). Here a uniform cell
grid (cell side at least the cutoff, so the 3 x 3 cells round a bead hold all its
candidates) and counting sorts make it linear in the bead count. The pair search runs
on threads over fixed chunks of beads, concatenated in order; everything else is serial
and in a fixed order, so the result does not depend on the thread count.

The two builds can differ only for a pair at *exactly* the cutoff distance, where the
rounding of the squared distance decides; that has measure zero for sliding beads, and
the cutoff (``2 max R + skin``) is far from any lattice distance.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _partners(n, bonded):
    """CSR of each bead's larger bonded partners, ascending: ``(ptr (n+1,), nbr)``."""
    ptr = np.zeros(n + 1, dtype=np.int64)
    for b in range(bonded.shape[0]):
        i = min(bonded[b, 0], bonded[b, 1])
        ptr[i + 1] += 1
    for i in range(n):
        ptr[i + 1] += ptr[i]
    fill = ptr[:-1].copy()
    nbr = np.empty(bonded.shape[0], dtype=np.int64)
    for b in range(bonded.shape[0]):
        i = min(bonded[b, 0], bonded[b, 1])
        nbr[fill[i]] = max(bonded[b, 0], bonded[b, 1])
        fill[i] += 1
    for i in range(n):  # insertion sort of each short row
        for s in range(ptr[i] + 1, ptr[i + 1]):
            v = nbr[s]
            t = s - 1
            while t >= ptr[i] and nbr[t] > v:
                nbr[t + 1] = nbr[t]
                t -= 1
            nbr[t + 1] = v
    return ptr, nbr


@njit(cache=True)
def _is_partner(ptr, nbr, i, j):
    for s in range(ptr[i], ptr[i + 1]):
        if nbr[s] == j:
            return True
    return False


@njit(cache=True)
def _grid(pos, cutoff):
    """Beads sorted by cell (stable): ``(cell of each bead, order, cell start, nx, ny)``."""
    n = pos.shape[0]
    xmin = pos[0, 0]
    xmax = pos[0, 0]
    ymin = pos[0, 1]
    ymax = pos[0, 1]
    for i in range(1, n):
        xmin = min(xmin, pos[i, 0])
        xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    h = cutoff if cutoff > 0.0 else 1.0
    # Widen the cells when the beads are scattered far apart, so that the grid has at
    # most ~4 cells per bead (any side >= cutoff is correct).
    while ((xmax - xmin) / h + 1.0) * ((ymax - ymin) / h + 1.0) > 4.0 * n + 16.0:
        h *= 2.0
    nx = int((xmax - xmin) / h) + 1
    ny = int((ymax - ymin) / h) + 1
    cell = np.empty(n, dtype=np.int64)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        cx = min(int((pos[i, 0] - xmin) / h), nx - 1)
        cy = min(int((pos[i, 1] - ymin) / h), ny - 1)
        c = cy * nx + cx
        cell[i] = c
        start[c + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return cell, order, start, nx, ny


@njit(cache=True, inline="always")
def _bead_row(i, pos, cutoff2, ptr, nbr, cell, order, start, nx, ny, out, k):
    """Write bead i's non-bonded partners ``j > i`` within the cutoff into ``out[k:]``,
    sorted by j; returns the new end, or -1 if ``out`` is full (nothing is lost: the
    caller grows it and redoes the bead)."""
    c = cell[i]
    cx = c % nx
    cy = c // nx
    row = k
    for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
        for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
            g = gy * nx + gx
            for s in range(start[g], start[g + 1]):
                j = order[s]
                if j <= i:
                    continue
                dx = pos[i, 0] - pos[j, 0]
                dy = pos[i, 1] - pos[j, 1]
                if dx * dx + dy * dy <= cutoff2 and not _is_partner(ptr, nbr, i, j):
                    if k == out.shape[0]:
                        return -1
                    out[k, 0] = i
                    out[k, 1] = j
                    k += 1
    for s in range(row + 1, k):  # sort bead i's row by j (a handful of entries)
        v = out[s, 1]
        t = s - 1
        while t >= row and out[t, 1] > v:
            out[t + 1, 1] = out[t, 1]
            t -= 1
        out[t + 1, 1] = v
    return k


@njit(cache=True)
def _rows_serial(pos, cutoff2, ptr, nbr, cell, order, start, nx, ny, lo, hi, out):
    """Rows of beads ``lo..hi-1`` in order, from ``out`` (grown by doubling when full).
    Returns ``(out, k)``: the rows are ``out[:k]``."""
    k = 0
    i = lo
    while i < hi:
        k_new = _bead_row(i, pos, cutoff2, ptr, nbr, cell, order, start, nx, ny, out, k)
        if k_new < 0:
            grown = np.empty((2 * out.shape[0] + 16, 2), dtype=np.int64)
            grown[:k] = out[:k]
            out = grown
            continue  # redo bead i
        k = k_new
        i += 1
    return out, k


# Beads per chunk of the threaded build: fixed, so that the chunks, and with them the
# order of the output, do not depend on the thread count.
NEAR_CHUNK = 8192


@njit(cache=True)
def near_pairs_serial(pos, cutoff, bonded):
    """:func:`near_pairs` in one thread, bead by bead: its reference."""
    n = pos.shape[0]
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    ptr, nbr = _partners(n, bonded)
    cell, order, start, nx, ny = _grid(pos, cutoff)
    out = np.empty((4 * n + 16, 2), dtype=np.int64)
    out, k = _rows_serial(pos, cutoff * cutoff, ptr, nbr, cell, order, start, nx, ny, 0, n,
                          out)
    return out[:k].copy()


@njit(cache=True, parallel=True, nogil=True)
def near_pairs(pos, cutoff, bonded):
    """Non-bonded pairs ``i < j`` with ``|x_i - x_j| <= cutoff``, sorted by ``(i, j)``.

    Chunks of :data:`NEAR_CHUNK` beads are listed on numba's threads, each into its own
    region of one buffer (4 pairs per bead, grown by the chunk where that is short),
    and concatenated in chunk order: the same array as :func:`near_pairs_serial`.

    Parameters
    ----------
    pos : (M, 2) float64
        Bead centres [R_wet].
    cutoff : float
        Listing distance [R_wet].
    bonded : (B, 2) int64
        Pairs to leave out (the intact bonds).

    Returns
    -------
    (P, 2) int64
    """
    n = pos.shape[0]
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    ptr, nbr = _partners(n, bonded)
    cell, order, start, nx, ny = _grid(pos, cutoff)
    cutoff2 = cutoff * cutoff
    n_chunks = (n + NEAR_CHUNK - 1) // NEAR_CHUNK
    cap = 4 * NEAR_CHUNK + 16
    buf = np.empty((n_chunks * cap, 2), dtype=np.int64)
    counts = np.zeros(n_chunks, dtype=np.int64)
    full = np.zeros(n_chunks, dtype=np.bool_)
    for c in prange(n_chunks):
        lo = c * NEAR_CHUNK
        hi = min(lo + NEAR_CHUNK, n)
        region = buf[c * cap:(c + 1) * cap]
        k = 0
        for i in range(lo, hi):
            k = _bead_row(i, pos, cutoff2, ptr, nbr, cell, order, start, nx, ny, region, k)
            if k < 0:
                full[c] = True
                break
        counts[c] = k if k >= 0 else 0
    offsets = np.zeros(n_chunks + 1, dtype=np.int64)
    spill = []
    for c in range(n_chunks):
        k = counts[c]
        if full[c]:  # a dense chunk: list it again, alone, in a growing buffer
            lo = c * NEAR_CHUNK
            hi = min(lo + NEAR_CHUNK, n)
            grown, k = _rows_serial(pos, cutoff2, ptr, nbr, cell, order, start, nx, ny, lo,
                                    hi, np.empty((2 * cap, 2), dtype=np.int64))
            spill.append(grown[:k])
            counts[c] = k
        offsets[c + 1] = offsets[c] + counts[c]
    out = np.empty((offsets[n_chunks], 2), dtype=np.int64)
    n_spilled = 0
    for c in range(n_chunks):
        if full[c]:
            out[offsets[c]:offsets[c + 1]] = spill[n_spilled]
            n_spilled += 1
    for c in prange(n_chunks):
        if not full[c]:
            out[offsets[c]:offsets[c + 1]] = buf[c * cap:c * cap + counts[c]]
    return out


@njit(cache=True)
def csr(n, pairs):
    """CSR of a pair list over ``n`` beads, as a stable sort of ``[firsts, seconds]``.

    Returns ``(indptr (n+1,), nbr (2P,), order (2P,))``: slot ``s`` of bead ``i``
    (``indptr[i] <= s < indptr[i+1]``) holds entry ``order[s]`` of the concatenated
    list, i.e. pair ``order[s]`` seen from its first bead if ``order[s] < P``, else pair
    ``order[s] - P`` seen from its second; ``nbr[s]`` is the other bead.
    """
    n_pairs = pairs.shape[0]
    indptr = np.zeros(n + 1, dtype=np.int64)
    for p in range(n_pairs):
        indptr[pairs[p, 0] + 1] += 1
        indptr[pairs[p, 1] + 1] += 1
    for i in range(n):
        indptr[i + 1] += indptr[i]
    fill = indptr[:-1].copy()
    order = np.empty(2 * n_pairs, dtype=np.int64)
    nbr = np.empty(2 * n_pairs, dtype=np.int64)
    for side in range(2):
        for p in range(n_pairs):
            i = pairs[p, side]
            s = fill[i]
            order[s] = side * n_pairs + p
            nbr[s] = pairs[p, 1 - side]
            fill[i] = s + 1
    return indptr, nbr, order
