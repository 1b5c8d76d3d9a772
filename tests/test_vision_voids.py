"""Bead-free voids inside a packing (a packing dried into strands) read as voids.

The illumination is taken from block medians of the packing; a void wider than half a
block used to set its blocks' level to the background's, which flattened it into the
beads' level and lost it: solid area too high, crack length short (issue 13: a
disordered packing at Phi 8.5 read L_c 27% short and N 2.7 times the DEM's).
"""

import numpy as np
import pytest

import crackvision
from crackvision import segment
from crackvision.segment import _void_blocks
from crackvision.synthetic import voronoi_packing

HOLE_RADIUS = 110.0  # px: about 3.5 blocks of 8 bead radii across


def _grid(shape=(10, 12), *, gradient=0.3, vignetting=0.2):
    """Block medians of beads at level 0.55 under a tilted, vignetted light."""
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    yy, xx = yy / (shape[0] - 1) - 0.5, xx / (shape[1] - 1) - 0.5
    light = (1 + gradient * (0.6 * xx + 0.8 * yy)) * (1 - vignetting * (xx ** 2 + yy ** 2) / 0.5)
    return 0.55 * light, light


def test_void_blocks_flags_exactly_the_bead_free_blocks():
    med, light = _grid()
    void = np.zeros(med.shape, bool)
    void[3:6, 4:8] = True              # a hole 3 x 4 blocks wide
    med = np.where(void, 0.95 * light, med)
    good = np.ones(med.shape, bool)
    flagged = _void_blocks(med, good, void_level=0.95)
    assert np.array_equal(flagged, void)


def test_void_blocks_leaves_a_packing_without_voids_alone():
    med, _ = _grid()
    rng = np.random.default_rng(0)
    med = med * (1 + 0.03 * rng.standard_normal(med.shape))  # bead-to-bead scatter
    assert not _void_blocks(med, np.ones(med.shape, bool), void_level=0.95).any()


def test_void_blocks_keeps_a_half_bead_block():
    # A block half beads, half bare substrate is not bead-free: kept as beads.
    med, light = _grid()
    half = np.exp(0.5 * (np.log(0.55) + np.log(0.95))) * light
    med[4, 5] = half[4, 5]
    assert not _void_blocks(med, np.ones(med.shape, bool), void_level=0.95).any()


def test_void_blocks_needs_contrast_and_enough_blocks():
    med, light = _grid()
    med[2, 2] = 0.95 * light[2, 2]
    good = np.ones(med.shape, bool)
    # background hardly brighter than the beads: nothing is told apart by level
    assert not _void_blocks(med, good, void_level=1.05 * float(np.median(med))).any()
    assert _void_blocks(med, good, void_level=0.95)[2, 2]
    few = np.zeros(med.shape, bool)
    few[:2, :3] = True
    assert not _void_blocks(med, few, void_level=0.95).any()


@pytest.mark.parametrize("cracks", ["bright", "dark"])
@pytest.mark.parametrize("seed", [1, 2])
def test_a_hole_in_the_packing_is_taken_out_of_the_solid_area(seed, cracks, monkeypatch):
    kw = dict(shape=(768, 768), n_cells=12, bead_radius=8.0, seed=seed, cracks=cracks)
    base = voronoi_packing(**kw)
    c = base.center
    holed = voronoi_packing(holes=[(c[0] + 20, c[1] - 30, HOLE_RADIUS)], **kw)
    hole = np.pi * HOLE_RADIUS ** 2

    def lost_area():
        return (crackvision.analyze(base.image).summary()["solid_area_px2"]
                - crackvision.analyze(holed.image).summary()["solid_area_px2"]) / hole

    # most of the hole leaves the solid area (its rim within a few px of the beads is
    # shared with them)
    assert 0.75 <= lost_area() <= 1.05
    # without the void test the hole's blocks set the light and it is mostly lost
    monkeypatch.setattr(segment, "VOID_SHARE", np.inf)
    assert lost_area() < 0.4
