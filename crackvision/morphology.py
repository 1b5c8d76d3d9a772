"""Binary morphology with a disk of radius r through the Euclidean distance
transform (cost independent of r, where a structuring element's grows as r**2), and
small-hole filling; shared by segment.py and region.py."""

from __future__ import annotations

import cv2
import numpy as np


def _dist(mask):
    """Distance of every pixel to the nearest False pixel of ``mask`` [px]."""
    return cv2.distanceTransform(np.ascontiguousarray(mask, np.uint8), cv2.DIST_L2, 5)


def _dilate(mask, r):
    return _dist(~mask) <= r


def _erode(mask, r):
    if r < 0.5:
        return mask
    # pad with True so the frame edge does not erode the mask
    m = np.pad(mask, 1, constant_values=True)
    return (_dist(m) > r)[1:-1, 1:-1]


def _close(mask, r):
    # Pad so the closing does not glue the mask to the frame edge.
    k = int(np.ceil(r)) + 1
    m = np.pad(mask, k)
    return _erode(_dilate(m, r), r)[k:-k, k:-k]


def _open(mask, r):
    return _dilate(_erode(mask, r), r)


def _fill_small_holes(mask, *, max_area):
    """Fill holes (4-connected background regions off the frame edge) up to ``max_area`` px."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats((~mask).view(np.uint8), connectivity=4)
    small = stats[:, cv2.CC_STAT_AREA] <= max_area
    for border in (lab[0], lab[-1], lab[:, 0], lab[:, -1]):
        small[border] = False
    small[0] = False
    return mask | small[lab]
