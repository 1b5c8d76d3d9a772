"""The neighbour list: the numba cell-list build against scipy's k-d tree."""

import numpy as np
import pytest

from dem import _neighbours as NB
from dem import lattice_disk
from dem.relax import Contacts

FIELDS = ("pairs", "pair_kind", "indptr", "nbr", "kind", "slot_ref", "bond_slots",
          "bond_pair", "ref_pos")


def _assert_same_list(bonds, intact, x, radii, skin=0.3):
    fast = Contacts(bonds, intact.copy(), x, radii, skin=skin)
    ref = Contacts(bonds, intact.copy(), x, radii, skin=skin)
    ref.build_reference(x, radii)
    for name in FIELDS:
        a, b = getattr(fast, name), getattr(ref, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert fast.built_rmax == ref.built_rmax
    return fast


def test_three_beads_by_hand():
    # 0-1 bonded, 1-2 at 2.2 (within 2 + 0.3), 0-2 at 4.2 (beyond): one near pair.
    x = np.array([[0.0, 0.0], [2.0, 0.0], [4.2, 0.0]])
    radii = np.ones(3)
    bonds = np.array([[0, 1]], dtype=np.int64)
    c = _assert_same_list(bonds, np.ones(1, bool), x, radii)
    np.testing.assert_array_equal(c.pairs, [[0, 1], [1, 2]])
    np.testing.assert_array_equal(c.pair_kind, [1, 0])
    # bead 1's slots: pair 1 from its first bead, then pair 0 from its second
    np.testing.assert_array_equal(c.indptr, [0, 1, 3, 4])
    np.testing.assert_array_equal(c.nbr, [1, 2, 0, 1])
    np.testing.assert_array_equal(c.slot_ref, [0, 1, 2, 3])
    # without the bond, both close pairs are near pairs, in (i, j) order
    assert NB.near_pairs(x, 2.25, np.empty((0, 2), np.int64)).tolist() == [[0, 1], [1, 2]]
    assert NB.near_pairs(x, 2.1, np.empty((0, 2), np.int64)).tolist() == [[0, 1]]


@pytest.mark.parametrize("disk", [3, 12, 40])
@pytest.mark.parametrize("jitter", [0.0, 0.05, 0.4])
def test_lattice_lists_equal_the_reference(disk, jitter):
    pk = lattice_disk(disk, delta_hat=0.1)
    rng = np.random.default_rng(disk)
    x = pk.positions + rng.normal(0.0, jitter, pk.positions.shape)
    intact = rng.random(len(pk.bonds)) > 0.3
    _assert_same_list(pk.bonds, intact, x, pk.radii * 0.9)


def test_scattered_and_degenerate_packings():
    rng = np.random.default_rng(7)
    none = np.empty((0, 2), dtype=np.int64)
    # beads far apart: the grid's cells widen instead of growing to (1e6 / 2.3)^2 cells
    x = rng.uniform(-1e6, 1e6, (50, 2))
    x[:5] = [[0, 0], [1.5, 0], [0, 1.9], [1e6, 1e6], [1e6 + 1, 1e6]]
    _assert_same_list(none, np.zeros(0, bool), x, np.ones(50))
    # all beads on one point, one bead, no bead
    _assert_same_list(none, np.zeros(0, bool), np.zeros((4, 2)), np.ones(4))
    c = _assert_same_list(none, np.zeros(0, bool), np.zeros((1, 2)), np.ones(1))
    assert len(c.pairs) == 0
    assert NB.near_pairs(np.zeros((0, 2)), 1.0, none).shape == (0, 2)


def test_a_bond_listed_either_way_round_is_left_out_of_the_near_pairs():
    x = np.array([[0.0, 0.0], [2.0, 0.0]])
    assert NB.near_pairs(x, 2.3, np.array([[1, 0]], dtype=np.int64)).shape == (0, 2)
    assert NB.near_pairs(x, 2.3, np.array([[0, 1]], dtype=np.int64)).shape == (0, 2)


@pytest.mark.parametrize("cutoff", [2.3, 6.0])
def test_threaded_search_is_the_serial_one(cutoff):
    # More than two chunks of beads, bonds listed either way round, and 500 beads of the
    # first chunk in one cluster: ~125,000 pairs, past the chunk's room for 4 per bead,
    # so that chunk spills and is listed again (at 6.0 every chunk does).
    rng = np.random.default_rng(7)
    n = 2 * NB.NEAR_CHUNK + 1234
    x = rng.uniform(0.0, 2.0 * np.sqrt(n), (n, 2))
    x[:500] = rng.uniform(0.0, 3.0, (500, 2))
    bonds = rng.integers(0, n, (3000, 2))
    bonds = bonds[bonds[:, 0] != bonds[:, 1]]
    fast = NB.near_pairs(x, cutoff, bonds)
    ref = NB.near_pairs_serial(x, cutoff, bonds)
    assert np.count_nonzero(ref[:, 0] < NB.NEAR_CHUNK) > 4 * NB.NEAR_CHUNK + 16
    np.testing.assert_array_equal(fast, ref)
