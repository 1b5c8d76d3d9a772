"""dem.geometry's lean paths against their references: the crack network's rule looked
up per triangulation edge, hop distances by breadth-first search, outline edges from the
triangle neighbours, membership by binary search.

Each lean path replaced one that cost memory in proportion to the packing (a boolean
matrix power of the bond graph, sorts and hash tables of every triangle edge); the
crack network of every result goes through them, so each must give the same answer.
"""

import numpy as np
import pytest
from scipy.sparse import coo_matrix, identity

import dem
from dem.geometry import (_bond_graph, _boundary_loops, _edge_table, _is_member, _kept,
                          _sorted_unique, _within_hops, crack_geometry, points_in_polygon,
                          regular_triangulation)


def hops_reference(n, pairs, hops):
    """Boolean ``(A + I)**hops`` of the bond graph: beads at most ``hops`` bonds apart."""
    a = coo_matrix((np.ones(2 * len(pairs)), (np.r_[pairs[:, 0], pairs[:, 1]],
                                               np.r_[pairs[:, 1], pairs[:, 0]])),
                   shape=(n, n)).tocsr() + identity(n, format="csr")
    a.data[:] = 1.0
    out = a.copy()
    for _ in range(hops - 1):
        out = out @ a
        out.data[:] = 1.0
    return out.toarray() > 0


@pytest.fixture(scope="module")
def cracked_state():
    """A disordered 337-bead packing dried until it cracked into a few dozen clusters."""
    r = dem.simulate(dem.Params(disk_radius=10, phi=2.0, delta_hat=0.1, friction=0.03,
                                disordered=True, seed=5))
    assert 10 < r.n_clusters < r.M / 2
    return r


def test_hops_on_a_path_by_hand():
    # 0 - 1 - 2 - 3 - 4, and bead 5 alone.
    ptr, nbr = _bond_graph(6, np.array([[0, 1], [2, 1], [2, 3], [3, 4]]))
    i = np.array([0, 0, 0, 2, 5, 4, 1])
    j = np.array([3, 4, 0, 4, 0, 0, 3])
    assert _within_hops(ptr, nbr, i, j, 3).tolist() == [True, False, True, True, False,
                                                         False, True]
    assert _within_hops(ptr, nbr, i, j, 1).tolist() == [False, False, True, False, False,
                                                         False, False]
    # Zero hops reach as far as one (the matrix power it replaced did the same).
    assert (_within_hops(ptr, nbr, i, j, 0) == _within_hops(ptr, nbr, i, j, 1)).all()


@pytest.mark.parametrize("hops", [1, 2, 3, 5])
def test_hops_agree_with_the_matrix_power(cracked_state, hops):
    r = cracked_state
    live = r.bonds[r.intact]
    reach = hops_reference(r.M, live, hops)
    rng = np.random.default_rng(hops)
    i = np.r_[rng.integers(0, r.M, 3000), live[:, 0]]
    j = np.r_[rng.integers(0, r.M, 3000), live[:, 1]]
    ptr, nbr = _bond_graph(r.M, live)
    got = _within_hops(ptr, nbr, i, j, hops)
    assert (got == reach[i, j]).all()
    assert got.any() and not got.all()


def test_membership_and_unique_agree_with_numpy():
    rng = np.random.default_rng(0)
    keys = rng.integers(-50, 50, 400)
    table = rng.integers(-40, 60, 90)
    assert (_sorted_unique(table) == np.unique(table)).all()
    assert (_is_member(keys, _sorted_unique(table)) == np.isin(keys, table)).all()
    assert _is_member(keys, _sorted_unique(np.zeros(0, np.int64))).sum() == 0
    assert len(_sorted_unique(np.zeros(0, np.int64))) == 0


def test_edge_table_lists_every_edge_once_and_each_triangle_finds_its_own(cracked_state):
    r = cracked_state
    simplices, neighbours = regular_triangulation(r.positions, r.radii)
    (ei, ej, et, eo, eopp), half = _edge_table(simplices, neighbours)
    n_tri = len(simplices)
    hull_edges = int((neighbours < 0).sum())
    assert len(ei) == (3 * n_tri + hull_edges) // 2
    keys = np.minimum(ei, ej) * r.M + np.maximum(ei, ej)
    assert len(np.unique(keys)) == len(keys)
    # The edge opposite vertex k of triangle t is the pair of its other two vertices,
    # and the edge's own triangle and opposite vertex say so.
    for k in range(3):
        a, b = simplices[:, (k + 1) % 3], simplices[:, (k + 2) % 3]
        e = half[:, k]
        assert (e >= 0).all()
        assert ((ei[e] == a) & (ej[e] == b) | (ei[e] == b) & (ej[e] == a)).all()
    assert (simplices[et, [0] * len(et)] == eopp).sum() + (simplices[et, 1] == eopp).sum() \
        + (simplices[et, 2] == eopp).sum() == len(et)
    assert ((eo < 0) | (et < eo)).all()


@pytest.mark.parametrize("drop", [0.0, 0.05, 0.3])
def test_outline_edges_from_neighbours_match_the_sort(cracked_state, drop):
    r = cracked_state
    simplices, neighbours = regular_triangulation(r.positions, r.radii)
    keep = _kept(r.positions, r.radii, simplices, 4.0 * r.radii.mean())
    keep &= np.random.default_rng(1).random(len(keep)) >= drop  # holes and islands
    lean = _boundary_loops(simplices, keep, r.M, neighbours)
    reference = _boundary_loops(simplices, keep, r.M)
    assert len(lean) == len(reference) >= 1
    assert all((x == y).all() for x, y in zip(lean, reference))


def test_the_rule_per_edge_is_the_rule_per_triangle_side(cracked_state):
    # The triangles look their sides' flags up in the edge table; asking the rule of
    # each side directly (both orientations of a shared edge) must give the same flags.
    from dem.geometry import _crack_rule, _on_triangles, _outline, _triangulate

    r = cracked_state
    c, rad = r.positions, r.radii
    simplices, neighbours = _triangulate(c, rad)
    _, loops, _ = _outline(c, rad, simplices, 4.0 * rad.mean(), neighbours)
    bonds = r.bonds
    cracked = _crack_rule(c, rad, r.labels, loops, bonds[r.intact], bonds[~r.intact],
                          crack_hops=3, min_gap=0.1 * rad.mean(), wide_gap=rad.mean())
    edges, half = _edge_table(simplices, neighbours)
    for only in (False, True):
        per_side = cracked(simplices[:, [1, 2, 0]], simplices[:, [2, 0, 1]], only)
        looked_up = _on_triangles(cracked(edges[0], edges[1], only), half, simplices,
                                  cracked, only)
        assert (per_side == looked_up).all()
        assert per_side.any()
    geo = crack_geometry(c, rad, r.labels, bonds[r.intact], bonds[~r.intact],
                         bridge_gap=4.0 * rad.mean(), min_gap=0.1 * rad.mean())
    assert geo["medial_interior_length"] > 0


@pytest.mark.parametrize("shape", ["star", "lattice", "flat", "subnormal"])
def test_slab_binned_point_in_polygon_matches_every_edge(shape):
    rng = np.random.default_rng(7)
    if shape == "star":  # jagged, with spikes spanning many slabs
        phi = np.sort(rng.uniform(0, 2 * np.pi, 300))
        rad = 1.0 + rng.uniform(0, 1, 300) ** 4 * 5
        poly = np.column_stack([rad * np.cos(phi), rad * np.sin(phi)])
        pts = rng.uniform(-6, 6, (20000, 2))
    elif shape == "lattice":  # vertices and points on one integer grid: exact ties
        t = np.arange(40)
        poly = np.concatenate([np.column_stack([t, 0 * t]), np.column_stack([40 + 0 * t, t]),
                               np.column_stack([40 - t, 40 + (t % 3)]),
                               np.column_stack([0 * t, 40 - t])]).astype(float)
        g = np.arange(-2, 44, 0.5)
        pts = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    elif shape == "flat":  # a horizontal sliver: one slab
        poly = np.array([[0.0, 1.0], [5.0, 1.0], [5.0, 1.0 + 1e-300], [0.0, 1.0 + 1e-300]])
        pts = np.column_stack([rng.uniform(-1, 6, 5000), np.full(5000, 1.0)])
    else:  # a height so small that slabs per unit height overflow
        poly = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 1e-310], [0.0, 1e-310]])
        pts = np.column_stack([rng.uniform(-1, 6, 5000), rng.choice([0.0, 5e-311], 5000)])
    slow = points_in_polygon(pts, poly, binned=False)
    fast = points_in_polygon(pts, poly, binned=True)
    assert (slow == fast).all()
    assert shape == "flat" or 0 < slow.sum() < len(pts)


def test_a_side_missing_from_the_edge_table_is_asked_of_the_rule():
    # Two triangles sharing edge 1-2 in a degenerate triangulation: triangle 1 says 0 is
    # across its side 2-1, triangle 0 does not say so back. The side gets no edge index,
    # and the rule is asked for it directly.
    from dem.geometry import _on_triangles

    simplices = np.array([[1, 2, 0], [3, 2, 1]])  # side 1-2: k = 2 of triangle 0, k = 0 of 1
    edges, half = _edge_table(simplices, np.array([[-1, -1, -1], [0, -1, -1]]))
    assert half[1, 0] == -1 and (half[0] >= 0).all()

    def rule(i, j, separating_only=False):  # only the pair 1-2 is cracked
        return (np.minimum(i, j) == 1) & (np.maximum(i, j) == 2)

    cut = _on_triangles(rule(edges[0], edges[1]), half, simplices, rule, False)
    assert cut[0, 2] and cut[1, 0] and not cut[0, :2].any() and not cut[1, 1:].any()
