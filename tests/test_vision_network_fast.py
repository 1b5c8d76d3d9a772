"""Fast paths of crackvision.network against their slow references."""

import cv2
import numpy as np
import pytest

from crackvision.network import _junction_labels
from crackvision.skeleton import path_graph, thin


def _cv2_junction_labels(skel):
    """The reference: 8-connected components of the junction image."""
    ic = np.round(skel.coordinates).astype(int)
    jn = np.flatnonzero(skel.degrees >= 3)
    img = np.zeros(skel.skeleton_shape, np.uint8)
    img[ic[jn, 0], ic[jn, 1]] = 1
    n, lab = cv2.connectedComponents(img, connectivity=8)
    out = np.zeros(skel.degrees.size, np.int32)
    out[jn] = lab[ic[jn, 0], ic[jn, 1]]
    return n - 1, out


@pytest.mark.parametrize("seed", range(6))
def test_junction_labels_equal_cv2s_numbering(seed):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(20, 200, 2)
    blobs = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), rng.uniform(1, 3))
    sk = thin(blobs > np.quantile(blobs, rng.uniform(0.3, 0.7)))
    if seed % 2:  # junctions on the frame edge too
        sk[:, 0] = sk[:, -1] = True
    skel = path_graph(sk)
    n, lab = _junction_labels(skel)
    n_ref, ref = _cv2_junction_labels(skel)
    assert n == n_ref and n > 0
    assert np.array_equal(lab, ref)


def test_junction_labels_of_a_cross_and_of_no_junction():
    sk = np.zeros((9, 9), bool)
    sk[4, :] = sk[:, 4] = True
    n, lab = _junction_labels(path_graph(sk))
    assert n == 1 and np.count_nonzero(lab) >= 1
    line = np.zeros((5, 9), bool)
    line[2, 1:8] = True
    n, lab = _junction_labels(path_graph(line))
    assert n == 0 and not lab.any()


@pytest.mark.parametrize("seed", range(4))
def test_first_hits_equal_the_numpy_reference(seed):
    from crackvision.network import _first_hits, _first_hits_reference

    rng = np.random.default_rng(seed)
    h, w = 120, 150
    target = rng.random((h, w)) < 0.02
    yy, xx = np.mgrid[:h, :w]
    pack = (yy - 60) ** 2 + (xx - 75) ** 2 < 55 ** 2
    coords = np.column_stack([rng.uniform(-2, h + 2, 400), rng.uniform(-2, w + 2, 400)])
    coords[::7] = np.round(coords[::7])  # pixel centres, and exact ties of rounding
    coords[5] = coords[6]  # a zero direction
    tips, backs = rng.integers(0, 400, 300), rng.integers(0, 400, 300)
    tips[0], backs[0] = 5, 6
    t = np.arange(0.5, 40.5, 0.5)
    fast = _first_hits(coords, tips, backs, t, target, pack)
    ref = _first_hits_reference(coords, tips, backs, t, target, pack)
    assert np.array_equal(fast, ref)
    assert (fast[:, 0] >= 0).sum() > 100 and fast[0, 0] == -1
