"""``crackvision.skeleton.path_graph`` against skan, its slow reference.

network.py reads everything about the crack graph (pixel coordinates, degrees, the
paths between junctions and tips, their pixel-step lengths) from ``path_graph``, which
rebuilds skan's ``Skeleton`` with array code and cached numba kernels. These tests
hold it to skan's own result, entry for entry, on skeletons with every kind of path:
junction clusters, tips, isolated cycles, one-pixel pieces, lines along the frame.
"""

import numpy as np
import pytest
import skan
from skimage import draw

from crackvision.skeleton import path_graph, thin


def lines_and_rings(seed, shape=(120, 160)):
    """Thinned random lines and circles: junctions, tips, cycles, loose pixels."""
    rng = np.random.default_rng(seed)
    img = np.zeros(shape, bool)
    h, w = shape
    for _ in range(12):
        r0, r1 = rng.integers(0, h, 2)
        c0, c1 = rng.integers(0, w, 2)
        rr, cc = draw.line(r0, c0, r1, c1)
        img[rr, cc] = True
    for _ in range(3):
        rr, cc = draw.circle_perimeter(rng.integers(15, h - 15), rng.integers(15, w - 15),
                                       rng.integers(4, 14), shape=shape)
        img[rr, cc] = True
    img[rng.integers(0, h, 5), rng.integers(0, w, 5)] = True  # isolated pixels
    return thin(img)


def ring_and_dot():
    img = np.zeros((40, 40), bool)
    rr, cc = draw.circle_perimeter(20, 20, 9)
    img[rr, cc] = True
    img[2, 2] = True
    img[0, 5:30] = True  # along the frame edge
    return thin(img)


def same_as_skan(sk):
    ours = path_graph(sk)
    ref = skan.Skeleton(sk)
    np.testing.assert_array_equal(ours.coordinates, ref.coordinates)
    np.testing.assert_array_equal(ours.degrees, ref.degrees)
    assert ours.n_paths == ref.n_paths
    np.testing.assert_array_equal(ours.paths.indptr, ref.paths.indptr)
    np.testing.assert_array_equal(ours.paths.indices, ref.paths.indices)
    np.testing.assert_allclose(ours.path_lengths(), ref.path_lengths(), rtol=0, atol=1e-12)
    for i in range(0, ours.n_paths, max(1, ours.n_paths // 10)):
        np.testing.assert_array_equal(ours.path(i), ref.path(i))
    return ours


@pytest.mark.parametrize("seed", range(6))
def test_random_lines_and_rings_give_skans_paths(seed):
    ours = same_as_skan(lines_and_rings(seed))
    assert ours.n_paths > 10 and (ours.degrees >= 3).any()


def test_isolated_cycle_dot_and_edge_line_give_skans_paths():
    ours = same_as_skan(ring_and_dot())
    # the ring is one closed path: it starts and ends at the same pixel
    closed = [i for i in range(ours.n_paths) if ours.path(i)[0] == ours.path(i)[-1]
              and ours.path(i).size > 2]
    assert len(closed) == 1
    ring = ours.path(closed[0])
    assert ours.path_lengths()[closed[0]] == pytest.approx(2 * np.pi * 9, rel=0.1)
    assert ring.size - 1 == np.count_nonzero(ours.degrees[ring[:-1]] == 2)


def test_a_straight_line_is_one_path_of_its_length():
    sk = np.zeros((5, 30), bool)
    sk[2, 3:23] = True
    g = path_graph(sk)
    assert g.n_paths == 1 and g.path_lengths()[0] == 19
    assert list(g.coordinates[g.path(0)][[0, -1], 1]) == [3, 22]


def test_an_empty_skeleton_has_no_paths():
    g = path_graph(np.zeros((10, 10), bool))
    assert g.n_paths == 0 and g.path_lengths().size == 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pixel_graph_is_skans_csr_entry_for_entry(seed):
    import cv2
    from skan.csr import pixel_graph
    from skimage.morphology import skeletonize

    from crackvision.skeleton import _pixel_graph

    rng = np.random.default_rng(seed)
    m = cv2.GaussianBlur(rng.random((90, 130)).astype(np.float32), (0, 0), 2) > 0.55
    m[:, :3] = True  # lines along the frame edge
    sk = skeletonize(m)
    ref, nodes = pixel_graph(sk, mask=sk, connectivity=2)
    got, pixels = _pixel_graph(sk)
    assert np.array_equal(pixels, nodes)
    for part in ("indptr", "indices", "data"):
        assert np.array_equal(getattr(got, part), getattr(ref, part)), part
        assert getattr(got, part).dtype == getattr(ref, part).dtype, part
