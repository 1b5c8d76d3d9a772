"""Binary morphology with a disk of radius r through the Euclidean distance
transform (cost independent of r, where a structuring element's grows as r**2), and
small-hole filling; shared by segment.py and region.py."""

from __future__ import annotations

import math

import cv2
import numba
import numpy as np
from scipy import ndimage


def _dist(mask):
    """Distance of every pixel to the nearest False pixel of ``mask`` [px].

    Beyond the frame OpenCV sees no False pixel (an all-True mask gives float32's
    largest value everywhere): the frame edge does not erode a mask.
    """
    return cv2.distanceTransform(_u8(mask), cv2.DIST_L2, 5)


def _u8(mask):
    """``mask`` as the contiguous uint8 image OpenCV takes (a view of a bool array)."""
    m = np.ascontiguousarray(mask)
    return m.view(np.uint8) if m.dtype == np.bool_ else m.astype(np.uint8)


# Tiles of the band-limited threshold (_dist_above): side [px], and the share of
# tiles near the mask's edge above which one transform of the whole frame is cheaper.
DIST_TILE = 128
DIST_TILE_SHARE = 0.4


def _dist_above(mask, r):
    """``_dist(mask) > r``, computed only near the edges of ``mask``.

    The distance of a pixel to the nearest False pixel is at least their Chebyshev
    distance (every step of OpenCV's 5 x 5 chamfer mask costs at least its longest
    side), so a pixel's answer depends only on the pixels within ``ceil(r)`` of it.
    Cells (``DIST_TILE / 4`` px square) with no False pixel within that reach are True,
    cells of False pixels are False, and the transform runs only on the tiles that
    hold a cell between, each padded by the reach: the same pixels as one transform of
    the frame, at a cost that follows the length of the mask's edge instead of its
    area. Masks with edges everywhere (a crack mask) take the one transform.

    Parameters
    ----------
    mask : (H, W) ndarray of bool
    r : float
        Distance threshold [px], >= 0.

    Returns
    -------
    (H, W) ndarray of bool
    """
    m = np.ascontiguousarray(mask, dtype=bool)
    reach = int(math.ceil(r)) + 1
    t = max(DIST_TILE, 4 * reach)
    q = t // 4  # cell side; a tile is 4 x 4 cells, and reach <= q
    h, w = m.shape
    if h < 3 * t or w < 3 * t:
        return _dist(m) > r
    any_false, any_true = _tile_flags(m.view(np.uint8), q)
    near_false = ndimage.maximum_filter(any_false, size=3, mode="constant", cval=False)
    between = near_false & any_true
    ny, nx = -(-h // t), -(-w // t)
    cells = np.zeros((4 * ny, 4 * nx), bool)
    cells[:between.shape[0], :between.shape[1]] = between
    mixed = cells.reshape(ny, 4, nx, 4).any(axis=(1, 3))
    if np.count_nonzero(mixed) > DIST_TILE_SHARE * mixed.size:
        return _dist(m) > r
    out = np.empty((h, w), bool)
    _fill_tiles(out.view(np.uint8), (~near_false).view(np.uint8), q)
    for ty, tx in zip(*np.nonzero(mixed)):
        y0, x0 = ty * t, tx * t
        y1, x1 = min(y0 + t, h), min(x0 + t, w)
        wy0, wx0 = max(y0 - reach, 0), max(x0 - reach, 0)
        window = np.ascontiguousarray(m[wy0:min(y1 + reach, h), wx0:min(x1 + reach, w)])
        d = _dist(window)
        out[y0:y1, x0:x1] = d[y0 - wy0:y1 - wy0, x0 - wx0:x1 - wx0] > r
    return out


@numba.njit(cache=True, nogil=True)
def _tile_flags(m, t):
    """Whether each t x t cell of ``m`` (uint8 0/1) holds a 0 and a 1: two
    (ceil(H/t), ceil(W/t)) bool arrays."""
    h, w = m.shape
    ny, nx = (h + t - 1) // t, (w + t - 1) // t
    any_false = np.zeros((ny, nx), np.bool_)
    any_true = np.zeros((ny, nx), np.bool_)
    lo = np.empty(w, np.uint8)  # OR and AND of a band of t rows, column by column
    hi = np.empty(w, np.uint8)
    for ty in range(ny):
        lo[:] = 0
        hi[:] = 1
        for r in range(ty * t, min(ty * t + t, h)):
            for c in range(w):  # (contiguous: the compiler vectorises this)
                lo[c] |= m[r, c]
                hi[c] &= m[r, c]
        for c in range(w):
            if lo[c]:
                any_true[ty, c // t] = True
            if not hi[c]:
                any_false[ty, c // t] = True
    return any_false, any_true


@numba.njit(cache=True, nogil=True)
def _fill_tiles(out, value, t):
    """Set every pixel of ``out`` (uint8) to its t x t cell's entry of ``value``."""
    h, w = out.shape
    nx = value.shape[1]
    for r in range(h):
        ty = r // t
        for tx in range(nx):
            out[r, tx * t:min(tx * t + t, w)] = value[ty, tx]


def _dilate(mask, r):
    return ~_dist_above(~mask, r)


def _erode(mask, r):
    if r < 0.5:
        return mask
    return _dist_above(mask, r)


def _close(mask, r):
    # Pad so the closing does not glue the mask to the frame edge.
    k = int(np.ceil(r)) + 1
    m = np.pad(mask, k)
    return _erode(_dilate(m, r), r)[k:-k, k:-k]


def _open(mask, r):
    return _dilate(_erode(mask, r), r)


def _fill_small_holes(mask, *, max_area=None):
    """Fill holes (4-connected background regions off the frame edge) up to ``max_area``
    px; every hole when ``max_area`` is None."""
    n, lab = label4(~mask)
    if n == 1:  # no background pixel: no hole
        return mask
    fill = np.ones(n, bool) if max_area is None else label_areas(lab, n) <= max_area
    for border in (lab[0], lab[-1], lab[:, 0], lab[:, -1]):
        fill[border] = False
    fill[0] = True  # the mask's own pixels
    return take(fill, lab)


def label4(mask):
    """4-connected components of ``mask`` with OpenCV: ``(count with the background,
    labels int32)``, as ``cv2.connectedComponents(mask, connectivity=4)``.

    For callers that do not depend on the labels' numbering: Spaghetti labelling costs
    three quarters of OpenCV's default for 4-connectivity.
    """
    return cv2.connectedComponentsWithAlgorithm(_u8(mask), 4, cv2.CV_32S, cv2.CCL_SPAGHETTI)


@numba.njit(cache=True, nogil=True)
def label_areas(lab, n):
    """Pixel count of each label 0..n-1 of ``lab``, (n,) int64: ``np.bincount(lab.ravel(),
    minlength=n)`` at a third of its cost."""
    area = np.zeros(n, np.int64)
    h, w = lab.shape
    for r in range(h):
        for c in range(w):
            area[lab[r, c]] += 1
    return area


@numba.njit(cache=True, nogil=True)
def take(table, lab):
    """``table[lab]``, (H, W) of ``table``'s type, at half numpy's cost."""
    out = np.empty(lab.shape, table.dtype)
    h, w = lab.shape
    for r in range(h):
        for c in range(w):
            out[r, c] = table[lab[r, c]]
    return out


@numba.njit(cache=True, nogil=True)
def labels_reaching(lab, n, image, level):
    """Whether each label 0..n-1 of ``lab`` holds a pixel where ``image > level``, (n,)
    bool."""
    hit = np.zeros(n, np.bool_)
    h, w = lab.shape
    for r in range(h):
        for c in range(w):
            if image[r, c] > level:
                hit[lab[r, c]] = True
    return hit


@numba.njit(cache=True, nogil=True)
def label_extents(lab, n):
    """Longer side of the bounding box of each label 0..n-1 of ``lab`` [px], (n,) int64
    (0 for a label that does not occur): OpenCV's statistics pass, or scipy's
    find_objects, cost 4-6x as much on a frame with tens of thousands of specks."""
    h, w = lab.shape
    r0 = np.full(n, h, np.int64)
    r1 = np.full(n, -1, np.int64)
    c0 = np.full(n, w, np.int64)
    c1 = np.full(n, -1, np.int64)
    for r in range(h):
        for c in range(w):
            k = lab[r, c]
            if r < r0[k]:
                r0[k] = r
            r1[k] = r  # rows are visited in order: the last is the largest
            if c < c0[k]:
                c0[k] = c
            if c > c1[k]:
                c1[k] = c
    return np.maximum(np.maximum(r1 - r0 + 1, c1 - c0 + 1), 0)


@numba.njit(cache=True, nogil=True)
def label_moments(lab, n):
    """Pixel count and centroid (row, column) of each label 0..n-1 of ``lab``:
    ``(area (n,) int64, centroid (n, 2) float64)``, the centroid NaN for an absent
    label. The same numbers as OpenCV's statistics (integer sums, exact, divided
    once), in one pass that costs a third of theirs."""
    h, w = lab.shape
    area = np.zeros(n, np.int64)
    sr = np.zeros(n, np.int64)
    sc = np.zeros(n, np.int64)
    for r in range(h):
        for c in range(w):
            k = lab[r, c]
            area[k] += 1
            sr[k] += r
            sc[k] += c
    cen = np.full((n, 2), np.nan)
    for k in range(n):
        if area[k]:
            cen[k, 0] = sr[k] / area[k]
            cen[k, 1] = sc[k] / area[k]
    return area, cen
