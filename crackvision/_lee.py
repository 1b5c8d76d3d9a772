"""Lee thinning of a 2-D mask from two 512-entry tables and a list of the foreground,
equal pixel for pixel to ``skimage.morphology.skeletonize(mask, method="lee")``.

scikit-image thins a 2-D mask as a one-voxel-thick slab of a 3-D volume (Lee, Kashyap
& Chu 1994). Each pass takes the four in-plane border directions in turn (row - 1,
row + 1, column + 1, column - 1). For one direction it

1. collects, in raster order and from the image as it stands, the foreground pixels
   whose neighbour in that direction is background and that are *deletable*: not an
   end point (exactly one neighbour), deletion keeps the Euler characteristic, and
   the point is *simple* (its foreground neighbours form one connected piece);
2. visits them in that order and deletes each that is still simple.

Passes repeat until all four directions delete nothing. In a slab the planes above
and below are empty, so each test depends only on the pixel's 3 x 3 neighbourhood:
both are 512-entry tables (:func:`lee_tables`), built here once from the definitions
(26-connectivity and the Euler number of the 3 x 3 x 3 cube, as in the 3-D method).

scikit-image scans the whole frame for candidates in every direction of every pass;
a crack mask covers a tenth of a micrograph, so :func:`thin_lee` scans a raster-ordered
list of the foreground pixels instead and drops the deleted ones after each direction.
The candidates and their order are the same, hence the result (checked against
scikit-image in tests/test_vision_thin.py).
"""

from __future__ import annotations

import functools

import numba
import numpy as np

#: Bit of each 3 x 3 neighbour in a neighbourhood code: (row offset, column offset).
#: The centre is bit 4.
_OFFSETS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)]


@functools.cache
def lee_tables():
    """(deletable, simple): two (512,) bool tables indexed by the 3 x 3 code.

    ``code = sum(bit_k << k)`` over the neighbourhood in row-major order, centre at
    bit 4. ``simple[code]``: the centre's foreground neighbours form at most one
    26-connected piece. ``deletable[code]``: the centre is set, simple, not an end
    point, and deleting it leaves the Euler number (26-connected foreground) of its
    3 x 3 x 3 cube unchanged.
    """
    from scipy import ndimage
    from skimage.measure import euler_number

    simple = np.zeros(512, bool)
    deletable = np.zeros(512, bool)
    for code in range(512):
        cube = np.zeros((3, 3, 3), bool)
        for k, (dr, dc) in enumerate(_OFFSETS):
            cube[1, 1 + dr, 1 + dc] = (code >> k) & 1
        ring = cube.copy()
        ring[1, 1, 1] = False
        _, pieces = ndimage.label(ring, structure=np.ones((3, 3, 3)))
        simple[code] = pieces <= 1
        if not cube[1, 1, 1]:
            continue
        end_point = ring.sum() == 1
        padded = np.pad(cube, 1)
        removed = np.pad(ring, 1)
        euler_kept = euler_number(padded, connectivity=3) == euler_number(removed, connectivity=3)
        deletable[code] = simple[code] and not end_point and euler_kept
    return deletable, simple


@numba.njit(cache=True, nogil=True)
def _code(img, i, w):
    """3 x 3 neighbourhood code of flat index ``i`` in a frame-padded image of width ``w``."""
    c = 0
    k = 0
    for r in (i - w, i, i + w):
        for j in (r - 1, r, r + 1):
            c |= np.int64(img[j]) << k
            k += 1
    return c


@numba.njit(cache=True, nogil=True)
def _thin(img, w, fg, deletable, simple):
    """Thin ``img`` (flat uint8, padded by one blank pixel all round) in place.

    ``fg`` holds the flat indices of its foreground pixels, ascending. Returns the
    number of passes.
    """
    n = fg.size
    cand = np.empty(n, np.int64)
    # the border directions in the 3-D method's order: row - 1, row + 1, column + 1,
    # column - 1, as offsets in the flat image
    steps = np.array([-w, w, 1, -1])
    passes = 0
    unchanged = 0
    while unchanged < 4:
        unchanged = 0
        passes += 1
        for d in range(4):
            step = steps[d]
            m = 0
            for k in range(n):
                i = fg[k]
                if img[i + step] == 0 and deletable[_code(img, i, w)]:
                    cand[m] = i
                    m += 1
            deleted = 0
            for k in range(m):
                i = cand[k]
                if simple[_code(img, i, w)]:
                    img[i] = 0
                    deleted += 1
            if deleted == 0:
                unchanged += 1
            else:
                kept = 0
                for k in range(n):
                    if img[fg[k]]:
                        fg[kept] = fg[k]
                        kept += 1
                n = kept
    return passes


def thin_lee(mask) -> np.ndarray:
    """Lee thinning of ``mask``, (H, W) bool -> (H, W) bool; see the module docstring."""
    mask = np.asarray(mask, bool)
    h, w = mask.shape
    img = np.zeros((h + 2, w + 2), np.uint8)
    img[1:-1, 1:-1] = mask
    flat = img.ravel()
    fg = np.flatnonzero(flat)
    deletable, simple = lee_tables()
    _thin(flat, w + 2, fg, deletable, simple)
    return img[1:-1, 1:-1].astype(bool)
