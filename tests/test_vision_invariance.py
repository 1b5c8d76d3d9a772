"""Invariances: rotating by 90 degrees or transposing the image leaves lengths alone;
doubling the pixel size doubles every micrometre length and leaves N unchanged."""

import numpy as np
import pytest

import crackvision
from crackvision.synthetic import voronoi_packing


@pytest.fixture(scope="module")
def case():
    s = voronoi_packing((600, 520), n_cells=12, bead_radius=5, seed=31, noise=0.02)
    return s, crackvision.analyze(s.image, spacing=1.5, bead_radius=7.5)


@pytest.mark.parametrize("op", [np.rot90, np.transpose, lambda a: np.rot90(a, 3), np.flipud])
def test_rotation_and_transpose(case, op):
    s, ref = case
    res = crackvision.analyze(np.ascontiguousarray(op(s.image)), spacing=1.5, bead_radius=7.5)
    # Thinning and the block grid are not exactly symmetric; 0.5 % is the tolerance.
    assert res.crack_length_px == pytest.approx(ref.crack_length_px, rel=5e-3)
    assert res.boundary_length_px == pytest.approx(ref.boundary_length_px, rel=5e-3)
    assert res.packing_area_px2 == pytest.approx(ref.packing_area_px2, rel=2e-3)
    assert res.n_clusters == ref.n_clusters


def test_doubling_spacing_doubles_lengths(case):
    s, ref = case
    res = crackvision.analyze(s.image, spacing=3.0, bead_radius=15.0)
    a, b = ref.summary(), res.summary()
    for key in ("crack_length_um", "interior_crack_length_um", "boundary_length_um",
                "packing_radius_um"):
        assert b[key] == pytest.approx(2 * a[key], rel=1e-12)
    assert b["packing_area_um2"] == pytest.approx(4 * a["packing_area_um2"], rel=1e-12)
    assert b["crack_length_px"] == a["crack_length_px"]
    assert b["N"] == pytest.approx(a["N"], rel=1e-12)
    assert b["n_clusters"] == a["n_clusters"]


def test_same_image_twice_gives_identical_results(case):
    # Determinism: a second analysis of the same pixels (a fresh copy, so no state can
    # ride on the array) reproduces every number and every table bit for bit.
    s, ref = case
    res = crackvision.analyze(s.image.copy(), spacing=1.5, bead_radius=7.5)
    assert res.summary() == ref.summary()
    np.testing.assert_array_equal(res.network.skeleton, ref.network.skeleton)
    np.testing.assert_array_equal(res.clusters.labels, ref.clusters.labels)
    np.testing.assert_array_equal(res.segmentation.cracks, ref.segmentation.cracks)
    assert res.network.branches.equals(ref.network.branches)
    assert res.network.nodes.equals(ref.network.nodes)
