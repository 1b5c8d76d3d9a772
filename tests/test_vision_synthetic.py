"""Synthetic Voronoi crack networks in a disk of textured beads (crackvision.synthetic).

The truth is geometric: Voronoi edges clipped to the disk plus its circumference, and
the Voronoi cells rasterised by nearest seed. Images carry blur, noise, an illumination
gradient, vignetting and crack widths drawn from 2-8 px.
"""

import numpy as np
import pytest

import crackvision
from crackvision.synthetic import voronoi_packing

CASES = [  # (cracks, seed, bead radius [px])
    ("bright", 11, 6.0),
    ("dark", 12, 6.0),
    ("bright", 13, 4.0),
]
# (bright, 22, 3 px) was an xfail, "pore rows of a perfect lattice alias at 3 px/radius":
# it passes now, so it is an ordinary case (markers are strict: pyproject).
SLOW_CASES = [(c, s, r)
              for c in ("bright", "dark") for s in (21, 22, 23) for r in (3.0, 5.0, 8.0)]


def _run(cracks, seed, r, *, shape=(1024, 1024), **kw):
    s = voronoi_packing(shape, n_cells=30, bead_radius=r, crack_width=(2, 8), cracks=cracks,
                        blur=1.0, noise=0.02, gradient=0.3, vignetting=0.15, seed=seed, **kw)
    return s, crackvision.analyze(s.image, bead_radius_px=r)


def _check(s, res):
    # Total L_c (boundary included) within 2 % of the geometric truth.
    assert res.crack_length_px == pytest.approx(s.total_length_px, rel=0.02)
    assert res.boundary_length_px == pytest.approx(s.boundary_length_px, rel=0.02)
    assert not res.fills_frame
    assert res.segmentation.polarity == s.cracks
    # Cluster count exact for clusters larger than four times the minimum area: each
    # such true cell holds exactly one detected cluster at its seed, and there are as
    # many large detected clusters as large true cells.
    amin = res.clusters.min_area_px
    big = np.flatnonzero(s.cell_areas_px > 4 * amin)
    found = [res.clusters.labels[int(round(p[0])), int(round(p[1]))] for p in s.seeds[big]]
    assert 0 not in found
    assert len(set(found)) == len(big)
    assert int(np.count_nonzero(res.clusters.areas_px > 4 * amin)) == len(big)


@pytest.mark.parametrize("cracks, seed, r", CASES)
def test_voronoi_length_and_clusters(cracks, seed, r):
    _check(*_run(cracks, seed, r))


@pytest.mark.slow
@pytest.mark.parametrize("cracks, seed, r", SLOW_CASES)
def test_voronoi_length_and_clusters_more(cracks, seed, r):
    _check(*_run(cracks, seed, r))


def test_truth_is_geometric():
    # The generator's truth is what geometry says, for a disk radius chosen here (not
    # the generator's default): the circumference, no interior crack for one cell, and
    # for two cells one chord along the seeds' perpendicular bisector,
    # 2 sqrt(R**2 - d**2) with d the bisector's distance from the centre.
    s = voronoi_packing((256, 256), n_cells=1, packing_radius=100.0, bead_radius=4, seed=0)
    assert s.interior_length_px == 0
    assert s.boundary_length_px == pytest.approx(2 * np.pi * 100.0)
    assert s.cell_areas_px.sum() == pytest.approx(np.pi * 100.0 ** 2, rel=0.01)
    assert np.hypot(*(np.argwhere(s.cell_labels > 0).mean(axis=0) - (127.5, 127.5))) < 1.0
    two = voronoi_packing((256, 256), n_cells=2, packing_radius=100.0, bead_radius=4, seed=3)
    a, b = two.seeds
    normal = (b - a) / np.linalg.norm(b - a)
    d = abs(np.dot((a + b) / 2 - (127.5, 127.5), normal))  # the frame centre
    assert two.interior_length_px == pytest.approx(2 * np.sqrt(100.0 ** 2 - d ** 2), rel=1e-9)


def test_pores_between_touching_beads_are_not_cracks():
    # No cracks at all: a single cell. The pores must not create crack length.
    s = voronoi_packing((512, 512), n_cells=1, bead_radius=6, seed=5, noise=0.03)
    res = crackvision.analyze(s.image, bead_radius_px=6)
    assert res.interior_crack_length_px < 0.01 * s.boundary_length_px
    assert res.n_clusters == 1


def test_narrow_opened_crack_is_found():
    # A crack 2 px wide, a third of the bead radius, still cuts the packing in two.
    s = voronoi_packing((512, 512), n_cells=2, bead_radius=6, crack_width=2.0, seed=3)
    res = crackvision.analyze(s.image, bead_radius_px=6)
    assert res.interior_crack_length_px == pytest.approx(s.interior_length_px, rel=0.05)
    assert res.n_clusters == 2


def test_packing_cut_by_the_frame_edge():
    # Crop the left part of the frame away: the frame edge is not packing boundary.
    s = voronoi_packing((640, 640), n_cells=10, bead_radius=5, seed=17)
    cut = 150
    res = crackvision.analyze(np.ascontiguousarray(s.image[:, cut:]), bead_radius_px=5)
    edge = cut - 0.5  # left edge of the cropped frame, in the original columns
    th = np.linspace(0, 2 * np.pi, 200001)
    col = s.center[1] + s.packing_radius_px * np.sin(th)
    arc = 2 * np.pi * s.packing_radius_px * np.mean(col >= edge)
    t = np.linspace(0, 1, 20001)
    inner = 0.0
    for p0, p1 in s.segments:  # the part of each crack right of the edge
        c = p0[1] + t * (p1[1] - p0[1])
        inner += np.hypot(*(p1 - p0)) * np.mean(c >= edge)
    assert not res.fills_frame
    assert res.boundary_length_px == pytest.approx(arc, rel=0.02)
    assert res.crack_length_px == pytest.approx(arc + inner, rel=0.02)
