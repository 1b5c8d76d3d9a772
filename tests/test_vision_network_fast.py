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
