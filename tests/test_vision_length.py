"""Hand-checked lengths: straight lines, a circle, a square mesh (each within 1 %).

Every expected value is geometry worked out here (segment lengths, 2 pi R, grid line
counts), never a number taken from the code under test.
"""

import math

import numpy as np
import pytest
from skimage.draw import circle_perimeter, line

import crackvision
from crackvision.network import build_network, thin

ANGLES = [0.0, 10.0, 22.5, 30.0, 45.0]


def _digital_segment(shape, p0, p1):
    img = np.zeros(shape, bool)
    rr, cc = line(*p0, *p1)
    img[rr, cc] = True
    return img


@pytest.mark.parametrize("angle", ANGLES)
def test_digital_line_length_within_1_percent(angle):
    t = math.radians(angle)
    c = 300
    p0 = (round(c - 200 * math.sin(t)), round(c - 200 * math.cos(t)))
    p1 = (round(c + 200 * math.sin(t)), round(c + 200 * math.cos(t)))
    true = math.dist(p0, p1)  # the end pixels are exact points of the line
    net = build_network(_digital_segment((600, 600), p0, p1), scale_px=3)
    assert net.length_px == pytest.approx(true, rel=0.01)


def test_raw_pixel_sum_is_biased_and_the_estimator_is_not():
    # At 22.5 degrees an 8-connected path runs cos + (sqrt2 - 1) sin = 1.082 long.
    t = math.radians(22.5)
    p0 = (100, 50)
    p1 = (round(100 + 400 * math.sin(t)), round(50 + 400 * math.cos(t)))
    net = build_network(_digital_segment((400, 500), p0, p1), scale_px=3)
    true = math.dist(p0, p1)
    assert net.raw_length_px / true > 1.05
    assert abs(net.length_px / true - 1) < 0.005


def _strip_image(shape, point, direction, width, *, dark=True):
    """A straight crack of ``width`` px through ``point`` across the whole frame."""
    rr, cc = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    d = np.asarray(direction, float) / np.hypot(*direction)
    dist = np.abs((rr - point[0]) * d[1] - (cc - point[1]) * d[0])
    cover = np.clip(width / 2 - dist + 0.5, 0, 1)
    bead, bg = 0.8, 0.1 if dark else 1.0
    return (bead * (1 - cover) + bg * cover).astype(np.float32)


def _clipped_length(shape, point, direction):
    """Length of the infinite line inside the frame box [-0.5, n - 0.5]."""
    d = np.asarray(direction, float) / np.hypot(*direction)
    lo, hi = -np.inf, np.inf
    for k in range(2):
        if abs(d[k]) < 1e-12:
            continue
        a = (-0.5 - point[k]) / d[k]
        b = (shape[k] - 0.5 - point[k]) / d[k]
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return hi - lo


@pytest.mark.parametrize("angle", ANGLES)
def test_crack_across_the_frame_end_to_end(angle):
    shape = (500, 600)
    t = math.radians(angle)
    point, direction = (250.3, 300.7), (math.sin(t), math.cos(t))
    img = _strip_image(shape, point, direction, width=4)
    res = crackvision.analyze(img, packing="full")
    assert res.boundary_length_px == 0
    assert res.crack_length_px == pytest.approx(_clipped_length(shape, point, direction), rel=0.01)
    assert res.n_clusters == 2


@pytest.mark.parametrize("shape, width, angle", [((200, 80), 16, 0.0), ((160, 80), 12, 30.0)])
def test_short_wide_crack_is_extended_to_the_frame(shape, width, angle):
    # Thinning retracts each end of a crack by about its half width: on a crack 12-16 px
    # wide and only 80-90 px long the two retracted ends are 10-20 % of the length, so
    # the length is right only if the ends are carried out to the frame edge.
    t = math.radians(angle)
    point, direction = (shape[0] / 2 + 0.3, shape[1] / 2 + 0.4), (math.sin(t), math.cos(t))
    res = crackvision.analyze(_strip_image(shape, point, direction, width), packing="full")
    assert res.crack_length_px == pytest.approx(_clipped_length(shape, point, direction),
                                                rel=0.01)
    assert res.n_clusters == 2


def test_digital_circle_within_1_percent():
    img = np.zeros((500, 500), bool)
    rr, cc = circle_perimeter(250, 250, 180)
    img[rr, cc] = True
    net = build_network(thin(img), scale_px=3)
    assert net.length_px == pytest.approx(2 * math.pi * 180, rel=0.01)


def test_ring_crack_end_to_end():
    rr, cc = np.mgrid[0:600, 0:600].astype(float)
    dist = np.abs(np.hypot(rr - 299.5, cc - 301.2) - 200.0)
    cover = np.clip(2.5 - dist + 0.5, 0, 1)  # 5 px wide
    img = (0.3 * (1 - cover) + 0.9 * cover).astype(np.float32)
    res = crackvision.analyze(img, packing="full", cracks="bright")
    assert res.crack_length_px == pytest.approx(2 * math.pi * 200, rel=0.01)
    assert res.n_clusters == 2  # the disk and the rest of the frame


def test_square_mesh_length_and_cells():
    n, pitch = 600, 60
    img = np.full((n, n), 0.7, np.float32)
    for k in range(pitch, n, pitch):  # 9 lines each way, 3 px wide, edge to edge
        img[k - 1:k + 2, :] = 0.1
        img[:, k - 1:k + 2] = 0.1
    true = 2 * 9 * n  # every line spans the frame: from -0.5 to n - 0.5
    res = crackvision.analyze(img, packing="full")
    assert res.crack_length_px == pytest.approx(true, rel=0.01)
    assert res.n_clusters == 100
    assert (res.network.nodes["kind"] == "junction").sum() == 81
