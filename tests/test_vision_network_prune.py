"""Faint-branch pruning of ``crackvision.network.build_network``, on drawn skeletons.

``build_network(..., contrast=, faint=)`` removes free-ended branches (dead ends and
loose pieces) whose median crack contrast is below ``faint`` times the network's 90th
percentile, but never strips a junction of all but one branch. Mutation testing
(benchmarks/mutation.py) found that no test exercised it. Here every length follows
from the drawing: straight lines of known pixel counts.
"""

import numpy as np
import pytest

from crackvision.network import _path_median, build_network

H, W, ROW = 100, 200, 50


def frame():
    sk = np.zeros((H, W), bool)
    contrast = np.zeros((H, W), np.float32)
    sk[ROW, :] = True  # a strong crack from frame edge to frame edge
    contrast[ROW, :] = 1.0
    return sk, contrast


def net(sk, contrast, faint):
    # bridge=0: no gap bridging, so that only the pruning acts
    return build_network(sk, scale_px=3.0, bridge=0.0, contrast=contrast, faint=faint)


@pytest.mark.parametrize("level, kept", [(0.2, False), (0.8, True)])
def test_a_faint_dead_end_goes_a_strong_one_stays(level, kept):
    sk, contrast = frame()
    sk[ROW - 30:ROW, 100] = True  # a 30-px dead end up from the crack
    contrast[ROW - 30:ROW, 100] = level
    base = net(*frame(), faint=0.5).length_px
    n = net(sk, contrast, faint=0.5)
    assert n.length_px == pytest.approx(base + (30 if kept else 0), abs=3)
    # without the faint rule the branch stays whatever its contrast
    assert net(sk, contrast, faint=0.0).length_px == pytest.approx(base + 30, abs=3)


@pytest.mark.parametrize("level, kept", [(0.2, False), (0.8, True)])
def test_a_faint_loose_piece_goes(level, kept):
    sk, contrast = frame()
    sk[80, 20:120] = True  # a 100-px piece with both ends free, apart from the crack
    contrast[80, 20:120] = level
    base = net(*frame(), faint=0.5).length_px
    assert net(sk, contrast, faint=0.5).length_px == pytest.approx(
        base + (99 if kept else 0), abs=3)


def test_a_fork_of_faint_tips_keeps_its_longest_branch():
    # A strong crack from the left edge ends in a fork of two faint tips, 40 and 20 px.
    # Removing both would turn the junction into a free end and eat the crack back;
    # the longest tip stays as the crack's continuation.
    sk = np.zeros((H, W), bool)
    contrast = np.zeros((H, W), np.float32)
    sk[ROW, :100] = True
    contrast[ROW, :100] = 1.0
    for k in range(1, 41):  # up and right, 45 degrees
        sk[ROW - k, 99 + k] = True
        contrast[ROW - k, 99 + k] = 0.2
    for k in range(1, 21):  # down and right
        sk[ROW + k, 99 + k] = True
        contrast[ROW + k, 99 + k] = 0.2
    n = net(sk, contrast, faint=0.5)
    kept = n.skeleton
    assert kept[ROW - 30, 129] and not kept[ROW + 10, 109]
    assert n.length_px == pytest.approx(net(sk, contrast, faint=0.0).length_px
                                        - 20 * np.sqrt(2), abs=4)


def test_path_median_is_numpys_median_per_path():
    rng = np.random.default_rng(0)
    n = np.array([1, 2, 3, 4, 7, 10, 1, 2])  # odd and even lengths
    indptr = np.concatenate([[0], np.cumsum(n)])
    v = rng.normal(size=indptr[-1]).astype(np.float32)
    want = [np.median(v[a:b]) for a, b in zip(indptr[:-1], indptr[1:])]
    np.testing.assert_allclose(_path_median(indptr, v), want, rtol=1e-6)
    assert _path_median(indptr, v).dtype == np.float32
