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

from crackvision.skeleton import RETHIN_MARGIN, path_graph, rethin, thin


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


def _t_beside_a_change(offset, dist):
    """A line across row 40 + offset with a drawn T (its stem up column c + 20, not
    Lee-thinned: thinning takes the junction pixel) and a wiped 3-px spur ``dist``
    columns to the right of the stem; returns (skeleton, changed, junction pixel)."""
    sk = np.zeros((96, 136), bool)
    r0, c0 = 40 + offset, 20 + offset
    sk[r0, c0:c0 + 80] = True
    sk[r0 - 30:r0, c0 + 20] = True
    changed = np.zeros_like(sk)
    changed[r0 + 1:r0 + 4, c0 + 20 + dist] = True
    return sk, changed, (r0, c0 + 20)


@pytest.mark.parametrize("dist", [4, RETHIN_MARGIN, RETHIN_MARGIN + 1, 10, 13, 20])
def test_rethin_does_not_depend_on_where_the_image_lies(dist):
    # Rethinning groups changes on a grid anchored at the frame's origin. Its result
    # must not: the drawn T is thinned when its junction lies within the margin of
    # the change and left as drawn beyond it, for every offset of the grid. Before
    # the write-back was limited to the margin, a T 7-13 px away was thinned at some
    # offsets and not at others.
    kept = []
    for offset in range(8):
        sk, changed, (jr, jc) = _t_beside_a_change(offset, dist)
        assert not thin(sk)[jr, jc]  # the full thinning takes the junction
        out = rethin(sk, changed)
        kept.append(bool(out[jr, jc]))
        r0, c0 = 40 + offset, 20 + offset
        np.testing.assert_array_equal(out[r0 - 35:r0 + 10, c0 - 5:c0 + 85],
                                      rethin(*_t_beside_a_change(0, dist)[:2])[5:50, 15:105])
    assert kept == [dist > RETHIN_MARGIN] * 8
