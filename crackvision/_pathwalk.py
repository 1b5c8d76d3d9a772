"""Paths of a pixel graph between its nodes of degree other than 2, as numba kernels
that are cached on disk.

This is the path decomposition of skan (``skan.csr.PathGraph``): the same paths, in
the same order, with the same pixel-step lengths, which tests/test_vision_skeleton.py
checks against skan itself. skan's own kernels take a numba ``jitclass`` graph, which
numba cannot cache, so every new process compiled them: 7-11 s before the first
image of every ``crackscale analyze`` (and of every test worker and pool process),
against 0.1 s to analyse a small image. These take plain CSR arrays and are cached
(``cache=True``), so a process pays only the load of the compiled code.

Walk rule (skan's): from every node of degree 1 or at least 3, in id order, each
not yet visited edge, in CSR order, starts a path that runs through degree-2 pixels
until it reaches a node of another degree or returns to its start. Pixels left over
lie on isolated cycles; each is walked once from its lowest id, towards its first
neighbour.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy import sparse


@numba.njit(cache=True, nogil=True)
def _entry(indptr, indices, row, col):
    """Index of entry (row, col) in CSR arrays, -1 if absent."""
    for k in range(indptr[row], indptr[row + 1]):
        if indices[k] == col:
            return k
    return -1


@numba.njit(cache=True, nogil=True)
def _visited(visited, indptr, indices, row, col):
    k = _entry(indptr, indices, row, col)
    return k >= 0 and visited[k]


@numba.njit(cache=True, nogil=True)
def _mark(visited, indptr, indices, a, b):
    k = _entry(indptr, indices, a, b)
    if k >= 0:
        visited[k] = True
    k = _entry(indptr, indices, b, a)
    if k >= 0:
        visited[k] = True


@numba.njit(cache=True, nogil=True)
def _walk(indptr, indices, degrees, visited, node, neighbor, out, start):
    """Write one path from ``node`` through ``neighbor`` into ``out[start:]``;
    returns its number of entries (skan's count, end points included)."""
    out[start] = node
    first = node
    j = start + 1
    while not _visited(visited, indptr, indices, node, neighbor):
        _mark(visited, indptr, indices, node, neighbor)
        out[j] = neighbor
        if degrees[neighbor] != 2 or neighbor == first:
            break
        a = indices[indptr[neighbor]]
        b = indices[indptr[neighbor] + 1]
        nxt = a if a != node else b
        node, neighbor = neighbor, nxt
        j += 1
    return j - start + 1


@numba.njit(cache=True, nogil=True)
def _walk_all(indptr, indices, degrees, path_indptr, path_indices):
    visited = np.zeros(indices.size, np.bool_)
    n_nodes = degrees.size
    p = 0
    j = 0
    for node in range(n_nodes):
        if degrees[node] > 2 or degrees[node] == 1:
            for k in range(indptr[node], indptr[node + 1]):
                nb = indices[k]
                if not _visited(visited, indptr, indices, node, nb):
                    n = _walk(indptr, indices, degrees, visited, node, nb, path_indices, j)
                    path_indptr[p + 1] = path_indptr[p] + n
                    p += 1
                    j += n
    for node in range(n_nodes):
        if degrees[node] > 0:
            nb = indices[indptr[node]]
            if not _visited(visited, indptr, indices, node, nb):
                n = _walk(indptr, indices, degrees, visited, node, nb, path_indices, j)
                path_indptr[p + 1] = path_indptr[p] + n
                p += 1
                j += n
    return p + 1, j


@numba.njit(cache=True, nogil=True)
def _lengths(indptr, indices, data, path_indptr, path_indices):
    """Sum of the edge weights along each path (0 for a missing edge, as skan)."""
    n_paths = path_indptr.size - 1
    out = np.zeros(n_paths)
    for p in range(n_paths):
        d = 0.0
        for i in range(path_indptr[p], path_indptr[p + 1] - 1):
            k = _entry(indptr, indices, path_indices[i], path_indices[i + 1])
            if k >= 0:
                d += data[k]
        out[p] = d
    return out


def build_paths(graph):
    """Paths of a symmetric pixel graph, as skan's ``PathGraph.from_graph`` builds them.

    Parameters
    ----------
    graph : scipy.sparse.csr_matrix, shape (N, N)
        Pixel adjacency, step lengths [px] as values.

    Returns
    -------
    paths : scipy.sparse.csr_matrix, shape (P, N)
        ``paths[i, j]`` is 1 when pixel ``j`` lies on path ``i``; row ``i`` lists the
        path's pixels in walking order (end points included; a cycle lists its start
        twice).
    lengths : (P,) ndarray of float
        Pixel-step length of each path [px].
    """
    indptr = graph.indptr.astype(np.int64)
    indices = graph.indices.astype(np.int64)
    degrees = np.diff(indptr)
    ends = degrees[degrees != 2]
    # Room for skan's bound: every pixel once, end points once per extra path, and a
    # repeated start per isolated cycle (at most a quarter of the entries).
    n_cycles = indices.size // 4
    path_indptr = np.zeros(int(ends.sum()) + n_cycles + 1, np.int64)
    path_indices = np.zeros(indices.size + int(np.maximum(ends - 1, 0).sum()) + n_cycles,
                            np.int64)
    m, n = _walk_all(indptr, indices, degrees, path_indptr, path_indices)
    path_indptr, path_indices = path_indptr[:m], path_indices[:n]
    paths = sparse.csr_matrix((np.ones(n), path_indices, path_indptr),
                              shape=(m - 1, graph.shape[0]))
    lengths = _lengths(indptr, indices, graph.data.astype(np.float64), path_indptr,
                       path_indices)
    return paths, lengths
