"""Lee thinning (crackvision._lee): its tables from the definitions, hand-checked
neighbourhoods, and pixel-for-pixel equality with scikit-image, the slow reference."""

import cv2
import numpy as np
import pytest
from skimage.morphology import skeletonize

from crackvision._lee import lee_tables, thin_lee
from crackvision.skeleton import thin


def _code(rows):
    """Neighbourhood code of a 3 x 3 pattern given as three strings of 0/1."""
    bits = "".join(rows)
    return sum(int(b) << k for k, b in enumerate(bits))


def test_hand_checked_neighbourhoods():
    deletable, simple = lee_tables()
    # the end of a line: one neighbour, kept
    assert not deletable[_code(["000", "010", "010"])]
    # a line's middle: two pieces once the centre goes, not simple
    assert not simple[_code(["010", "010", "010"])]
    # the corner of a block: deletable
    assert deletable[_code(["000", "011", "011"])]
    # an isolated pixel: deleting it removes an object (Euler number changes)
    assert not deletable[_code(["000", "010", "000"])]
    # the centre of a ring of eight: deleting it opens a hole
    assert not deletable[_code(["111", "111", "111"])]
    # a background centre is never deletable
    assert not deletable[_code(["000", "001", "011"])]


def test_a_thick_bar_thins_to_a_one_pixel_line_through_its_middle():
    m = np.zeros((11, 40), bool)
    m[3:8, 2:38] = True
    sk = thin_lee(m)
    assert np.array_equal(sk, skeletonize(m, method="lee").astype(bool))
    rows = np.flatnonzero(sk.any(axis=1))
    assert rows.tolist() == [5]  # the middle row, and only it
    assert sk[5].sum() >= 30


@pytest.mark.parametrize("seed", range(4))
def test_equal_to_scikit_image_on_random_masks(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        h, w = rng.integers(3, 70, 2)
        m = rng.random((h, w)) < rng.uniform(0.2, 0.9)
        if rng.random() < 0.5:  # blobs and thick strokes, as well as noise
            m = cv2.GaussianBlur(m.astype(np.float32), (0, 0), rng.uniform(0.5, 3)) > rng.uniform(0.3, 0.6)
        assert np.array_equal(thin_lee(m), skeletonize(m, method="lee").astype(bool))


def test_equal_to_scikit_image_on_a_crack_mask_touching_the_frame():
    from crackvision.synthetic import voronoi_packing
    from crackvision import segment

    s = voronoi_packing((300, 300), n_cells=12, bead_radius=5, seed=3)
    mask = segment.segment(s.image.astype(np.float32), scale_px=5).cracks
    mask[:, :3] = True  # a crack along the frame edge
    assert mask.sum() > 1000
    assert np.array_equal(thin(mask), skeletonize(mask, method="lee").astype(bool))


def test_empty_and_full_masks():
    assert not thin_lee(np.zeros((5, 7), bool)).any()
    full = np.ones((9, 9), bool)
    assert np.array_equal(thin_lee(full), skeletonize(full, method="lee").astype(bool))

