"""Skeleton primitives shared by the network passes: Lee thinning (``_lee.py``), local rethinning,
and the skan path graph built without skan's per-pixel Python loop.

A 16-megapixel crack image has a few hundred thousand skeleton pixels; the pruning,
gap bridging and faint-branch passes of network.py each need the path graph again
and, after removing or drawing a few lines, a thinned skeleton again. Two costs of
doing that naively are removed here, with results identical to the naive route:

- :func:`path_graph` builds the same graph as ``skan.Skeleton`` (skan's pixel graph,
  junction clusters reduced to their minimum spanning tree, paths between nodes of
  degree other than 2), but selects the junction-junction edges with array masks,
  where ``skan.csr._mst_junctions`` loops in Python over every non-junction pixel
  (about 0.2 us per pixel, half of skan's time on such images), and walks the paths
  with cached numba kernels (``_pathwalk.py``), where skan's must be compiled again
  in every process (7-11 s).
- :func:`rethin` thins again only windows around the pixels that changed: a
  Lee-thinned skeleton is stable under thinning, so only pixels near a change can
  be deleted, and deletions spread at most a few pixels along a one-pixel line.
  Each window is thinned with a margin of ``RETHIN_MARGIN`` px whose result is
  discarded (pixels at a crop's edge see a false background beyond it).
"""

from __future__ import annotations

import cv2
import numba
import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from ._lee import thin_lee
from ._pathwalk import build_paths

#: Margin [px] around a changed pixel within which rethinning may delete pixels, and
#: again around each window that is thinned (its result there is discarded).
RETHIN_MARGIN = 6
#: Side [px] of the grid cells on which rethinning groups the changed pixels into
#: windows; the grid is anchored at the frame's origin (which decides how windows are
#: grouped, not the result: only pixels within the margin of a change are rewritten).
RETHIN_CELL = 8


def thin(mask) -> np.ndarray:
    """Lee thinning of a binary mask, (H, W) bool -> (H, W) bool.

    Equal to ``skimage.morphology.skeletonize(mask, method="lee")`` pixel for pixel,
    4-5x faster on a crack mask (``_lee.py``). Only the bounding box of the mask
    (with a blank margin) is thinned: thinning visits the foreground pixels in raster
    order and decides from their 3 x 3 neighbourhoods, so the result is the same, at
    the cost of the box alone.
    """
    mask = np.asarray(mask, bool)
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    out = np.zeros(mask.shape, bool)
    if rows.size == 0:
        return out
    r0, r1 = max(0, rows[0] - 2), min(mask.shape[0], rows[-1] + 3)
    c0, c1 = max(0, cols[0] - 2), min(mask.shape[1], cols[-1] + 3)
    out[r0:r1, c0:c1] = thin_lee(mask[r0:r1, c0:c1])
    return out


def rethin(sk, changed, *, margin: int = RETHIN_MARGIN) -> np.ndarray:
    """``thin(sk)`` for a Lee-thinned skeleton changed at the pixels ``changed``.

    The windows around the changes (each with its margin) are laid side by side, a
    blank gutter apart, in one mosaic that is thinned in one call: thinning decides
    from 3 x 3 neighbourhoods, so windows a gutter apart do not see each other, and
    one call on the mosaic costs a fraction of thousands of small calls.

    Parameters
    ----------
    sk : (H, W) ndarray of bool
        A skeleton that was Lee-thinned before pixels were set or cleared.
    changed : (H, W) ndarray of bool
        The pixels set or cleared since.
    margin : int
        See ``RETHIN_MARGIN``.

    Returns
    -------
    (H, W) ndarray of bool
        Equal to ``thin(sk)`` (checked on the test and benchmark images). Pixels
        farther than ``margin`` from every change keep their value, so a line drawn
        (not Lee-thinned) there stays as drawn, wherever the image lies in the frame.
    """
    if not changed.any():
        return sk
    h, w = sk.shape
    # Windows: groups of changed pixels found on a grid of `cell`-px cells (cheap on
    # a large frame), widened by the margin where thinning may act.
    cell = RETHIN_CELL
    rr, cc = np.nonzero(changed)
    grid = np.zeros((h // cell + 1, w // cell + 1), np.uint8)
    grid[rr // cell, cc // cell] = 1
    _, _, stats, _ = cv2.connectedComponentsWithStats(grid, connectivity=8)
    boxes = []  # (crop rows, crop cols, window rows, window cols)
    for x, y, bw, bh, _ in stats[1:]:
        r0, r1 = max(0, y * cell - margin), min(h, (y + bh) * cell + margin)
        c0, c1 = max(0, x * cell - margin), min(w, (x + bw) * cell + margin)
        a0, a1 = max(0, r0 - margin), min(h, r1 + margin)
        b0, b1 = max(0, c0 - margin), min(w, c1 + margin)
        boxes.append((a0, a1, b0, b1, r0, r1, c0, c1))
    # Shelf packing: tallest first, rows of crops up to `width` px wide. The gutter
    # keeps crops apart for thinning (2 px) and for the margin's dilation below.
    gutter = max(2, margin)
    width = max(256, min(w, 2048))
    boxes.sort(key=lambda b: b[0] - b[1])
    place, r, c, row_h = [], 0, 0, 0
    for b in boxes:
        bh, bw = b[1] - b[0], b[3] - b[2]
        if c and c + bw > width:
            r, c, row_h = r + row_h + gutter, 0, 0
        place.append((r, c))
        c += bw + gutter
        row_h = max(row_h, bh)
    shape = (r + row_h, max(width, max(b[3] - b[2] for b in boxes)))
    mosaic = np.zeros(shape, bool)
    moved = np.zeros(shape, np.uint8)
    for (a0, a1, b0, b1, *_), (r, c) in zip(boxes, place):
        mosaic[r:r + a1 - a0, c:c + b1 - b0] = sk[a0:a1, b0:b1]
        moved[r:r + a1 - a0, c:c + b1 - b0] = changed[a0:a1, b0:b1]
    # Only pixels within the margin of a change take the thinned value. A window's
    # extent depends on where the grid's cells fall, so without this a line that was
    # drawn (not Lee-thinned) 7-13 px from a change was thinned or left as drawn
    # according to the image's position in the frame. The gutter is at least the
    # margin, so the dilation does not reach the next crop.
    near = cv2.dilate(moved, np.ones((2 * margin + 1, 2 * margin + 1), np.uint8)).view(bool)
    mosaic = np.where(near, thin(mosaic), mosaic)
    out = sk.copy()
    for (a0, _, b0, _, r0, r1, c0, c1), (r, c) in zip(boxes, place):
        out[r0:r1, c0:c1] = mosaic[r + r0 - a0:r + r1 - a0, c + c0 - b0:c + c1 - b0]
    return out


class SkeletonGraph:
    """The parts of ``skan.Skeleton`` that network.py uses, built faster.

    Attributes
    ----------
    graph : scipy.sparse.csr_matrix, shape (N, N)
        Pixel adjacency with step lengths (1 or sqrt 2) as values.
    coordinates : (N, 2) ndarray
        Row and column of each skeleton pixel.
    paths : scipy.sparse.csr_matrix, shape (P, N)
        ``paths[i, j]`` set when pixel ``j`` lies on path ``i`` (end points included).
    n_paths : int
    degrees : (N,) ndarray of int
    skeleton_shape : tuple
    """

    def __init__(self, sk):
        sk = np.asarray(sk, bool)
        graph, pixels = _pixel_graph(sk)
        graph = _mst_junctions(graph)
        self.graph = graph
        self.coordinates = np.transpose(np.unravel_index(pixels, sk.shape))
        self.paths, self._lengths = build_paths(graph)
        self.n_paths = self.paths.shape[0]
        self.degrees = np.diff(graph.indptr)
        self.skeleton_shape = sk.shape

    def path(self, index):
        """Pixel ids of path ``index``, end points included."""
        a, b = self.paths.indptr[index:index + 2]
        return self.paths.indices[a:b]

    def path_lengths(self):
        """Pixel-step length of each path [px], shape (P,)."""
        return self._lengths


def path_graph(sk):
    """Path graph of a skeleton image, a :class:`SkeletonGraph`: the paths of
    ``skan.Skeleton(sk)``, in its order (tests/test_vision_skeleton.py)."""
    return SkeletonGraph(sk)


#: Neighbour offsets (row, col) in raster order: the order of their ids, which is the
#: order scipy's COO -> CSR conversion (in skan) sorts each row's entries into.
_OFFSETS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


def _pixel_graph(sk):
    """``skan.csr.pixel_graph(sk, mask=sk, connectivity=2)``: the same CSR matrix (the
    same entries in the same order); built in one pass by
    :func:`_pixel_csr`, where skan maps ids through a hash table and goes through
    COO."""
    pixels = np.flatnonzero(sk)
    steps = np.hypot(_OFFSETS[:, 0], _OFFSETS[:, 1])
    indptr, indices, data = _pixel_csr(np.ascontiguousarray(sk, np.bool_), pixels,
                                       _OFFSETS, steps)
    graph = sparse.csr_matrix((data, indices, indptr), shape=(pixels.size, pixels.size))
    return graph, pixels


@numba.njit(cache=True, nogil=True)
def _pixel_csr(sk, pixels, offsets, steps):
    """CSR arrays (indptr, indices, data) of the 8-neighbour graph of the ``pixels``
    (flat indices of ``sk``'s set pixels, ascending): row k lists the ids (ranks in
    raster order) of pixel k's set neighbours in ``offsets``' order, with the step
    lengths ``steps`` as values. int32 indices, as scipy chooses for such a matrix.

    Ids run in raster order, so a neighbour's id is found by a binary search among
    its row's set pixels: no lookup image of the frame's size (which cost as much
    as the rest of the graph on a 16-megapixel frame).
    """
    h, w = sk.shape
    n = pixels.size
    no = offsets.shape[0]
    row_start = np.searchsorted(pixels, np.arange(h + 1) * w)
    indptr = np.zeros(n + 1, np.int32)
    indices = np.empty(n * no, np.int32)
    data = np.empty(n * no, np.float64)
    e = 0
    for k in range(n):
        r, c = pixels[k] // w, pixels[k] % w
        for o in range(no):
            rr, cc = r + offsets[o, 0], c + offsets[o, 1]
            if rr < 0 or rr >= h or cc < 0 or cc >= w or not sk[rr, cc]:
                continue
            key = rr * w + cc
            lo, hi = row_start[rr], row_start[rr + 1]
            while lo < hi:
                mid = (lo + hi) // 2
                if pixels[mid] < key:
                    lo = mid + 1
                else:
                    hi = mid
            indices[e] = lo
            data[e] = steps[o]
            e += 1
        indptr[k + 1] = e
    return indptr, indices[:e].copy(), data[:e].copy()


def _mst_junctions(g):
    """``skan.csr._mst_junctions`` with array masks: the edges between junction pixels
    (degree 3 or more) are reduced to their minimum spanning tree."""
    deg = np.diff(g.indptr)
    rows = np.repeat(np.arange(g.shape[0]), deg)
    keep = (deg[rows] >= 3) & (deg[g.indices] >= 3)
    # Same edge order as skan's (a CSC -> CSR round trip sorts the indices), so the
    # spanning tree picks the same edge among equal weights.
    jj = sparse.csr_matrix((g.data[keep], g.indices[keep],
                            np.r_[0, np.cumsum(np.bincount(rows[keep], minlength=g.shape[0]))]),
                           shape=g.shape).tocsc().tocsr()
    jj.eliminate_zeros()
    mst = csgraph.minimum_spanning_tree(jj)
    return g - (jj - (mst + mst.T))
