"""Binary morphology with a disk of radius r through the Euclidean distance
transform (cost independent of r, where a structuring element's grows as r**2), and
small-hole filling; shared by segment.py and region.py."""

from __future__ import annotations

import cv2
import numba
import numpy as np


def _dist(mask):
    """Distance of every pixel to the nearest False pixel of ``mask`` [px].

    Beyond the frame OpenCV sees no False pixel (an all-True mask gives float32's
    largest value everywhere): the frame edge does not erode a mask.
    """
    m = np.ascontiguousarray(mask)
    m = m.view(np.uint8) if m.dtype == np.bool_ else m.astype(np.uint8)  # (no copy for bool)
    return cv2.distanceTransform(m, cv2.DIST_L2, 5)


def _dilate(mask, r):
    return _dist(~mask) <= r


def _erode(mask, r):
    if r < 0.5:
        return mask
    return _dist(mask) > r


def _close(mask, r):
    # Pad so the closing does not glue the mask to the frame edge.
    k = int(np.ceil(r)) + 1
    m = np.pad(mask, k)
    return _erode(_dilate(m, r), r)[k:-k, k:-k]


def _open(mask, r):
    return _dilate(_erode(mask, r), r)


def _fill_small_holes(mask, *, max_area):
    """Fill holes (4-connected background regions off the frame edge) up to ``max_area`` px."""
    # (the areas by bincount: OpenCV's statistics pass costs twice the labelling)
    n, lab = cv2.connectedComponents((~mask).view(np.uint8), connectivity=4)
    small = np.bincount(lab.ravel(), minlength=n) <= max_area
    for border in (lab[0], lab[-1], lab[:, 0], lab[:, -1]):
        small[border] = False
    small[0] = False
    return mask | small[lab]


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
