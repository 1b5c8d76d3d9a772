"""Lattice facts from model.md section 6, worked out by counting sites by hand/brute force."""

import numpy as np
import pytest

from dem.packing import lattice_disk, lattice_disk_radius_for_beads


@pytest.mark.parametrize("radius, beads, bonds", [(5, 91, 240), (13, 613, 1746), (15, 823, 2364)])
def test_paper_lattice_disks(radius, beads, bonds):
    p = lattice_disk(radius, delta_hat=0.1)
    assert p.n_beads == beads
    assert len(p.bonds) == bonds
    assert 3 * beads - bonds == {91: 33, 613: 93, 823: 105}[beads]  # u before any crack


def test_tiny_disks_by_hand():
    # radius 0: one bead; radius 1: a hexagon around the centre (7 beads, 12 bonds).
    assert lattice_disk(0, delta_hat=0.1).n_beads == 1
    hexagon = lattice_disk(1, delta_hat=0.1)
    assert hexagon.n_beads == 7 and len(hexagon.bonds) == 12


def test_spacing_is_two_minus_delta_hat_and_bonds_are_sorted():
    p = lattice_disk(5, delta_hat=0.2)
    i, j = p.bonds.T
    d = np.linalg.norm(p.positions[i] - p.positions[j], axis=1)
    np.testing.assert_allclose(d, 1.8, rtol=1e-12)
    assert np.all(i < j)
    assert np.all(np.diff(i * p.n_beads + j) > 0)


@pytest.mark.parametrize("beads", [91, 613, 823])
def test_beads_picks_the_paper_disks(beads):
    assert lattice_disk(lattice_disk_radius_for_beads(beads), delta_hat=0.1).n_beads == beads


def test_bad_radius_is_rejected():
    with pytest.raises(ValueError, match="disk_radius"):
        lattice_disk(float("nan"), delta_hat=0.1)
    with pytest.raises(ValueError, match="beads"):
        lattice_disk_radius_for_beads(0)
