"""Disk morphology through the distance transform (crackvision.morphology)."""

import numpy as np
import pytest

from crackvision.morphology import _close, _dilate, _dist, _erode, _fill_small_holes


def _disk_reference(mask, r, op):
    """Brute force: a pixel of the eroded (dilated) mask has every (some) pixel of the
    Euclidean disk of radius r around it set; pixels beyond the frame count as set
    for erosion (the frame edge does not erode) and unset for dilation."""
    h, w = mask.shape
    k = int(np.ceil(r)) + 1
    pad = np.pad(mask, k, constant_values=(op == "erode"))
    offs = [(dr, dc) for dr in range(-k, k + 1) for dc in range(-k, k + 1) if dr * dr + dc * dc <= r * r]
    stack = np.stack([pad[k + dr:k + dr + h, k + dc:k + dc + w] for dr, dc in offs])
    return stack.all(axis=0) if op == "erode" else stack.any(axis=0)


def test_distance_is_infinite_beyond_the_frame():
    d = _dist(np.ones((5, 6), bool))
    assert np.all(d > 1e30)
    m = np.ones((5, 7), bool)
    m[2, 3] = False
    d = _dist(m)
    assert d[2, 3] == 0 and d[2, 2] == pytest.approx(1.0) and d[0, 0] > 3


@pytest.mark.parametrize("r", [1.0, 2.0, 3.5])
def test_erosion_and_dilation_match_the_disk_on_a_mask_touching_the_frame(r):
    rng = np.random.default_rng(int(r * 10))
    import cv2

    m = cv2.GaussianBlur(rng.random((40, 50)).astype(np.float32), (0, 0), 3) > 0.5
    m[:, :4] = True  # touches the frame edge
    # the chamfer distance is within a few percent of Euclidean: compare off the
    # pixels whose exact distance lies within 5 % of r
    for op, fn in (("erode", _erode), ("dilate", _dilate)):
        got, ref = fn(m, r), _disk_reference(m, r, op)
        near = _disk_reference(m, r * 1.06, op) != _disk_reference(m, r * 0.94, op)
        assert np.array_equal(got[~near], ref[~near]), op
    # the frame edge does not erode the mask
    assert _erode(m, r)[:, 0][10:30].all() == _disk_reference(m, r, "erode")[:, 0][10:30].all()


def test_closing_fills_a_narrow_gap_and_leaves_the_frame_edge_alone():
    m = np.zeros((30, 40), bool)
    m[5:25, 2:18] = True
    m[5:25, 21:38] = True  # a 3-px gap
    c = _close(m, 2.5)
    assert c[7:23, 18:21].all()  # (the gap's ends stay: no disk fits there)
    assert not c[:, 0].any() and not c[0].any()  # not glued to the frame
    assert not c[:4].any()


def test_small_holes_filled_large_and_edge_ones_kept():
    m = np.ones((30, 30), bool)
    m[5, 5] = False  # 1 px hole
    m[10:20, 10:20] = False  # 100 px hole
    m[0, 15] = False  # on the frame edge
    f = _fill_small_holes(m, max_area=4)
    assert f[5, 5] and not f[15, 15] and not f[0, 15]


def test_label_extents_equal_opencvs_boxes():
    import cv2

    from crackvision.morphology import label_extents

    rng = np.random.default_rng(3)
    m = rng.random((80, 120)) < 0.3
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m.view(np.uint8), connectivity=8)
    ref = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
    assert n > 100
    assert np.array_equal(label_extents(lab, n), ref)
    # a label that does not occur has extent 0
    assert label_extents(np.zeros((3, 3), np.int32), 2).tolist() == [3, 0]


def test_label_moments_equal_opencvs_statistics():
    import cv2

    from crackvision.morphology import label_moments

    rng = np.random.default_rng(4)
    m = rng.random((90, 70)) < 0.6
    n, lab, stats, cent = cv2.connectedComponentsWithStats(m.view(np.uint8), connectivity=4)
    area, cen = label_moments(lab, n)
    assert np.array_equal(area, stats[:, cv2.CC_STAT_AREA])
    assert np.array_equal(cen[:, ::-1], cent)  # bit for bit
    # hand-checked: an L of three pixels
    lab = np.zeros((4, 4), np.int32)
    lab[1, 1] = lab[2, 1] = lab[2, 2] = 1
    area, cen = label_moments(lab, 3)
    assert area.tolist() == [13, 3, 0]
    assert cen[1].tolist() == [5 / 3, 4 / 3] and np.isnan(cen[2]).all()


def _band_cases():
    """Masks the band-limited threshold meets: a large disk (few edge tiles), one that
    runs off the frame, a ragged one with specks, noise (edges everywhere), all set and
    none set."""
    rng = np.random.default_rng(7)
    yy, xx = np.mgrid[:700, :820]
    disk = (yy - 350) ** 2 + (xx - 400) ** 2 < 300**2
    off = (yy - 650) ** 2 + (xx - 60) ** 2 < 420**2
    ragged = disk ^ (rng.random(disk.shape) < 0.002)
    return {"disk": disk, "off the frame": off, "ragged": ragged,
            "noise": rng.random(disk.shape) < 0.5, "all": np.ones(disk.shape, bool),
            "none": np.zeros(disk.shape, bool)}


@pytest.mark.parametrize("name", list(_band_cases()))
@pytest.mark.parametrize("r", [0.7, 2.0, 2.5, 16.0, 31.9, 40.0])
def test_band_limited_threshold_equals_one_transform_of_the_frame(name, r):
    from crackvision.morphology import _dist_above

    m = _band_cases()[name]
    assert np.array_equal(_dist_above(m, r), _dist(m) > r)
    assert np.array_equal(_dilate(m, r), _dist(~m) <= r)


def test_band_limited_threshold_on_tiles_of_a_disk_edge():
    # the disk's edge crosses only some tiles: the rest are filled, not transformed
    from crackvision import morphology

    m = _band_cases()["disk"]
    af, at = morphology._tile_flags(m.view(np.uint8), 32)
    assert af.shape == (22, 26) and at[10, 12] and not af[10, 12] and af[0, 0] and not at[0, 0]
    assert np.array_equal(morphology._dist_above(m, 8.0), _dist(m) > 8.0)


def _blobs(seed, shape=(120, 150)):
    import cv2

    rng = np.random.default_rng(seed)
    m = cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), 2) > 0.5
    return m ^ (rng.random(shape) < 0.01)  # pinholes and specks, some on the frame edge


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_label_helpers_equal_numpy_and_opencv(seed):
    import cv2

    from crackvision.morphology import label4, label_areas, labels_reaching, take

    m = _blobs(seed)
    n, lab = label4(m)
    n_ref, lab_ref = cv2.connectedComponents(m.view(np.uint8), connectivity=4)
    # the same components (their numbering is not relied on)
    pairs = np.unique(np.stack([lab.ravel(), lab_ref.ravel()]), axis=1)
    assert n == n_ref and pairs.shape[1] == n and np.array_equal(lab == 0, lab_ref == 0)
    assert np.array_equal(label_areas(lab, n), np.bincount(lab.ravel(), minlength=n))
    table = np.random.default_rng(seed).random(n) < 0.5
    assert np.array_equal(take(table, lab), table[lab])
    ids = np.arange(n, dtype=np.int32)[::-1].copy()
    assert take(ids, lab).dtype == np.int32 and np.array_equal(take(ids, lab), ids[lab])
    # a level float32 cannot hold: compared in the image's type, as numpy does
    image = np.random.default_rng(seed + 10).random(m.shape).astype(np.float32)
    level = np.float32(0.35)
    image.flat[::97] = level
    ref = np.bincount(lab[image > 0.35], minlength=n) > 0
    assert np.array_equal(labels_reaching(lab, n, image, level), ref)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hole_filling_equals_the_labelling_reference(seed):
    from scipy import ndimage

    from crackvision.segment import _fill_holes

    m = _blobs(seed)
    assert np.array_equal(_fill_holes(m), ndimage.binary_fill_holes(m))
    for max_area in (1, 4, 30):
        lab, n = ndimage.label(~m)  # 4-connected background components
        area = np.bincount(lab.ravel())
        on_edge = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
        small = (area <= max_area) & ~np.isin(np.arange(area.size), on_edge)
        small[0] = False
        assert np.array_equal(_fill_small_holes(m, max_area=max_area), m | small[lab]), max_area
