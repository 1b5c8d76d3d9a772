"""Truth geometry of dem.render on hand-made states, checked against answers worked out by hand."""

import math

import numpy as np
import pytest

import dem
from dem.geometry import _inside_lengths_all_pairs, crack_geometry, inside_lengths
from dem.rendering import _load_state, render

SPACING = 2.0 - 0.05  # lattice_disk(delta_hat=0.05): neighbour distance [R_wet]


def intact_disk(radius=8):
    p = dem.lattice_disk(radius, delta_hat=0.05)
    return dict(positions=p.positions, radii=p.radii, bonds=p.bonds,
                intact=np.ones(len(p.bonds), bool))


def split_disk(radius=10, *, rho=0.6, gap=0.3):
    """Dried lattice disk cut between the rows y = 0 and y = h; halves pulled apart by ``gap``."""
    p = dem.lattice_disk(radius, delta_hat=0.05)
    shrink = (2 * rho - 0.001) / SPACING
    pos = p.positions * shrink
    row = SPACING * math.sqrt(3) / 2 * shrink
    up = pos[:, 1] > row / 2
    i, j = p.bonds.T
    pos[up, 1] += gap / 2
    pos[~up, 1] -= gap / 2
    y_crack = (row + gap / 2 - gap / 2) / 2  # midway between the row surfaces
    return dict(positions=pos, radii=np.full(len(pos), rho), bonds=p.bonds,
                intact=up[i] == up[j]), y_crack


def _outline_crossings(polygon, y):
    """x where the horizontal line at height y crosses a polygon's edges."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    cross = (a[:, 1] - y) * (b[:, 1] - y) <= 0
    t = (y - a[cross, 1]) / (b[cross, 1] - a[cross, 1])
    return a[cross, 0] + t * (b[cross, 0] - a[cross, 0])


def _crack_outline(state):
    """The packing outline of a one-cluster state (the outer beads' rims)."""
    from dem.crack_size import crack_network

    n = len(state["radii"])
    return crack_network(state["positions"], state["radii"], np.zeros(n, int), state["bonds"],
                         state["intact"])["outlines"][0]


def chord(polygon, y):
    """Length of the horizontal line at height y inside a convex polygon."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    cross = (a[:, 1] - y) * (b[:, 1] - y) <= 0
    t = (y - a[cross, 1]) / (b[cross, 1] - a[cross, 1])
    x = a[cross, 0] + t * (b[cross, 0] - a[cross, 0])
    return x.max() - x.min()


def test_intact_disk_has_no_interior_crack_and_a_round_outline():
    r = render(intact_disk(10), px_per_radius=6, bead_radius_um=20)
    t = r.truth
    assert t["interior_crack_length_um"] == 0 and t["n_clusters"] == 1
    assert t["crack_length_um"] == t["boundary_length_um"]
    # Nearly circular: the perimeter of a lattice disk's outline (a jagged, roughly
    # 12-sided shape) is within 4% of 2 pi R_imaged, and never below it (isoperimetry).
    ratio = t["boundary_length_um"] / (2 * math.pi * t["packing_radius_um"])
    assert 1.0 <= ratio < 1.04
    # The outline hugs the outer beads: R_imaged between the outer centres and the outer rims.
    r_out = np.hypot(*intact_disk(10)["positions"].T).max() * 20
    assert r_out - 20 < t["packing_radius_um"] < r_out + 20
    assert t["u"] == 3 * t["M"] - len(intact_disk(10)["bonds"])
    assert t["N_u"] == pytest.approx(12 * t["M"] ** 2 / t["u"] ** 2)


def test_single_bead_outline_is_its_circle():
    state = dict(positions=np.zeros((1, 2)), radii=np.ones(1), bonds=np.empty((0, 2), int),
                 intact=np.empty(0, bool))
    t = render(state, px_per_radius=8, bead_radius_um=10).truth
    assert t["boundary_length_um"] == pytest.approx(2 * math.pi * 10, rel=1e-3)
    assert t["packing_radius_um"] == pytest.approx(10, rel=1e-3)
    assert t["interior_crack_length_um"] == 0 and t["u"] == 3


def test_two_separated_beads_crack_is_the_bisector_inside_their_hull():
    # Beads of radius 1 at x = -1.5, 1.5: hull of the two disks; bisector x = 0 spans 2.
    state = dict(positions=np.array([[-1.5, 0.0], [1.5, 0.0]]), radii=np.ones(2),
                 bonds=np.array([[0, 1]]), intact=np.array([False]))
    t = render(state, px_per_radius=8, bead_radius_um=1.0).truth
    assert t["n_clusters"] == 2
    assert t["interior_crack_length_um"] == pytest.approx(2.0, rel=1e-3)
    assert t["boundary_length_um"] == pytest.approx(2 * 3.0 + 2 * math.pi, rel=1e-3)


def test_straight_crack_length_is_the_chord():
    state, y_crack = split_disk(gap=0.3)
    labels = _load_state(state).labels
    geo = crack_geometry(state["positions"], state["radii"], labels,
                         state["bonds"][state["intact"]], state["bonds"][~state["intact"]],
                         bridge_gap=1.2)
    assert len(geo["outlines"]) == 1
    expected = chord(geo["outlines"][0], y_crack)
    # The smooth centre line is the chord.
    assert geo["interior_length"] == pytest.approx(expected, rel=0.01)
    # The medial axis of the gap (the truth) zig-zags between the two rows of beads:
    # segments of horizontal run a and rise a**2/h, a half the bead spacing along the
    # row, h the distance between the two rows' centre lines.
    a = 0.5 * (2 * 0.6 - 0.001)
    h = (2 * 0.6 - 0.001) * math.sqrt(3) / 2 + 0.3
    zigzag = math.sqrt(1 + (a / h) ** 2)
    assert geo["medial_interior_length"] == pytest.approx(expected * zigzag, rel=0.015)
    t = render(state, px_per_radius=8, bead_radius_um=20).truth
    assert t["n_clusters"] == 2
    # With the default bridge_gap (4 radii) the outline spans the crack mouths a little
    # farther out, so the crack reaches a little farther.
    assert t["interior_crack_length_um"] == pytest.approx(expected * zigzag * 20 / 0.6, rel=0.03)
    assert t["crack_length_um"] == pytest.approx(
        t["interior_crack_length_um"] + t["boundary_length_um"])


def test_lone_broken_bond_is_no_crack_but_a_dead_end_crack_is():
    p = dem.lattice_disk(8, delta_hat=0.05)
    i, j = p.bonds.T
    x, y = p.positions.T
    lone = np.zeros(len(p.bonds), bool)
    lone[0] = True
    state = dict(positions=p.positions, radii=p.radii, bonds=p.bonds, intact=~lone)
    t = render(state, px_per_radius=4, bead_radius_um=1.0).truth
    assert t["interior_crack_length_um"] == 0 and t["n_clusters"] == 1
    # A cut from the left edge to the centre along the row gap y = h/2: one cluster, but
    # the crack's faces are far apart in the bond network, so it counts.
    h = SPACING * math.sqrt(3) / 2
    crossing = ((y[i] - h / 2) * (y[j] - h / 2) < 0) & (np.minimum(x[i], x[j]) < 0)
    state = dict(positions=p.positions, radii=p.radii, bonds=p.bonds, intact=~crossing)
    t = render(state, px_per_radius=4, bead_radius_um=1.0, min_crack_gap=0).truth
    assert t["n_clusters"] == 1
    # Closed cut: every broken bond's middle lies on y = h/2, so the crack is the straight
    # row line from the outline (x_left) to the tip, which lies between the last broken
    # bond's middle (x = -s/4) and the first intact one's (x = +s/4).
    x_left = _outline_crossings(_crack_outline(state), h / 2).min()
    length = t["interior_crack_length_um"]  # bead radius 1 um: um = R_wet
    assert -x_left - SPACING / 4 <= length <= 1.01 * (-x_left + SPACING / 4)
    # Closed (zero gap), it shows nothing in an image: by default it is no crack.
    assert render(state, px_per_radius=4, bead_radius_um=1.0).truth["interior_crack_length_um"] == 0


def test_wide_gap_across_a_broken_bond_is_a_crack_even_near_its_tip():
    # A rhombus of four beads; bond 0-1 (the short diagonal) broken and its beads pulled
    # 1.5 radii apart while both stay bonded to beads 2 and 3: two hops apart, so the hop
    # rule sees no crack, but a gap that wide shows in any image.
    pos = np.array([[-1.75, 0.0], [1.75, 0.0], [0.0, 1.9], [0.0, -1.9]])
    radii = np.ones(4)
    intact = np.array([[0, 2], [1, 2], [0, 3], [1, 3]])
    broken = np.array([[0, 1]])
    labels = np.zeros(4, int)
    kw = dict(bridge_gap=4.0, crack_hops=3, min_gap=0.1)
    off = crack_geometry(pos, radii, labels, intact, broken, **kw)
    on = crack_geometry(pos, radii, labels, intact, broken, wide_gap=1.0, **kw)
    narrow = crack_geometry(pos, radii, labels, intact, broken, wide_gap=2.0, **kw)
    assert off["medial_interior_length"] == 0 and narrow["medial_interior_length"] == 0
    # The crack is the power bisector x = 0 between the power centres of the two
    # triangles, at y = +-(1.9**2 - 1.75**2) / (2 * 1.9) (equal radii: circumcentres).
    y = (1.9 ** 2 - 1.75 ** 2) / (2 * 1.9)
    assert on["medial_interior_length"] == pytest.approx(2 * y, rel=1e-9)


def test_lengths_scale_with_bead_radius_and_not_with_pixels():
    state, _ = split_disk(radius=6)
    a = render(state, px_per_radius=4, bead_radius_um=10).truth
    b = render(state, px_per_radius=12, bead_radius_um=30).truth
    for key in ("crack_length_um", "interior_crack_length_um", "boundary_length_um",
                "packing_radius_um"):
        assert b[key] == pytest.approx(3 * a[key], rel=1e-9)
    assert b["crack_length_px"] == pytest.approx(3 * a["crack_length_px"], rel=1e-9)
    assert a["pixel_size_um"] == pytest.approx(2.5) and a["bead_radius_um"] == pytest.approx(10)


def test_wet_radius_frame():
    state, _ = split_disk(radius=4, rho=0.5)
    t = render(state, px_per_radius=8, wet_radius_um=60).truth
    assert t["bead_radius_um"] == pytest.approx(30)  # drawn radius = dry radius
    assert t["length_unit_um"] == 60


def test_translation_and_permutation_invariance():
    state, _ = split_disk(radius=5)
    base = render(state, px_per_radius=6, bead_radius_um=20).truth
    perm = np.random.default_rng(1).permutation(len(state["positions"]))
    inv = np.argsort(perm)
    moved = dict(positions=state["positions"][perm] + [123.4, -56.7], radii=state["radii"][perm],
                 bonds=np.sort(inv[state["bonds"]], axis=1), intact=state["intact"])
    t = render(moved, px_per_radius=6, bead_radius_um=20).truth
    for key in ("interior_crack_length_um", "boundary_length_um", "n_clusters", "u"):
        assert t[key] == pytest.approx(base[key], rel=1e-9)


def test_inside_lengths_of_segments_against_a_square():
    square = [np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])]
    a = np.array([[0.5, 0.5], [-1.0, 0.5], [-1.0, -1.0], [0.2, 0.2]])
    b = np.array([[0.7, 0.5], [2.0, 0.5], [-0.5, -1.0], [2.2, 0.2]])
    np.testing.assert_allclose(inside_lengths(a, b, square), [0.2, 1.0, 0.0, 0.8])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_inside_lengths_equal_the_all_pairs_reference_bit_for_bit(seed):
    # Star-shaped (non-convex) polygons, one holding a hole-like second polygon, and
    # segments of every length: short ones near edges, long ones crossing many edges,
    # ones starting on a vertex or along an edge.
    rng = np.random.default_rng(seed)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 60))
    star = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(0.5, 1.5, (60, 1))
    inner = 0.2 * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    polys = [star, inner + 3.0, star * 0.5 + [3.0, 0.0]]
    a = rng.uniform(-2, 4, (400, 2))
    b = a + rng.normal(0, 1, (400, 2)) * rng.choice([0.01, 0.2, 3.0], (400, 1))
    a[:5] = star[:5]  # on vertices
    b[5:10] = star[5:10]
    a[10:15] = 0.5 * (star[10:15] + star[11:16])  # on edges
    fast = inside_lengths(a, b, polys)
    ref = _inside_lengths_all_pairs(a, b, polys)
    assert np.array_equal(fast, ref)
    assert 0 < np.count_nonzero(fast) < len(fast)  # some in, some out
    partial = (fast > 0) & (fast < np.linalg.norm(b - a, axis=1) * (1 - 1e-9))
    assert partial.sum() > 20  # many segments cross an edge


def test_inside_lengths_of_a_cracked_state_equal_the_reference():
    # A real outline and medial segments (the truth's own call), bit for bit.
    from dem.crack_size import crack_network

    p = dem.lattice_disk(8, delta_hat=0.05)
    right = p.positions[:, 0] > 0.1
    cut = right[p.bonds[:, 0]] != right[p.bonds[:, 1]]
    pos = p.positions + np.where(right, 0.6, 0.0)[:, None] * [1.0, 0.0]  # open the crack
    geo = crack_network(pos, p.radii, right.astype(int), p.bonds, ~cut)
    seg = geo["medial_segments"]
    assert len(seg) > 5
    fast = inside_lengths(seg[:, 0], seg[:, 1], geo["outlines"])
    assert np.array_equal(fast, _inside_lengths_all_pairs(seg[:, 0], seg[:, 1], geo["outlines"]))
    assert fast.sum() > 0


@pytest.mark.parametrize("seed", [0, 1])
def test_crosses_broken_equals_the_one_at_a_time_reference(seed):
    from dem.geometry import _crosses_broken, _crosses_broken_loop

    # Random points, random candidate segments and broken bonds, some of them the
    # same pair (either order), some sharing an end, many crossing.
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, 10, (300, 2))
    i, j = rng.integers(0, 300, (2, 500))
    keep = i != j
    i, j = i[keep], j[keep]
    broken = rng.integers(0, 300, (200, 2))
    broken = broken[broken[:, 0] != broken[:, 1]]
    broken[:20] = np.column_stack([j[:20], i[:20]])  # the same pairs, reversed
    fast = _crosses_broken(centres, i, j, broken)
    assert np.array_equal(fast, _crosses_broken_loop(centres, i, j, broken))
    assert fast[:20].all() and 0 < fast[20:].sum() < len(fast) - 20


def test_three_clusters_meet_at_a_junction():
    # A lattice disk cut into three 120-degree sectors: three cracks of about the outline
    # radius each, meeting near the centre.
    p = dem.lattice_disk(10, delta_hat=0.05)
    ang = np.mod(np.arctan2(p.positions[:, 1] - 0.3, p.positions[:, 0] - 0.2), 2 * np.pi)
    sector = (ang // (2 * np.pi / 3)).astype(int)
    i, j = p.bonds.T
    state = dict(positions=p.positions, radii=p.radii, bonds=p.bonds,
                 intact=sector[i] == sector[j])
    t = render(state, px_per_radius=4, bead_radius_um=1.0, min_crack_gap=0).truth
    assert t["n_clusters"] == 3
    # Closed cracks: the medial axis runs along hexagonal-cell edges, up to 2/sqrt(3)
    # longer than three straight radii.
    ratio = t["interior_crack_length_um"] / (3 * t["packing_radius_um"])
    assert 0.97 < ratio < 2 / math.sqrt(3) + 0.03


def test_resolvable_length_drops_the_cracks_narrower_than_two_pixels():
    # split_disk's crack is 0.3 wide between beads of radius 0.6, i.e. half a radius:
    # 4 px at 8 px per radius (resolved), 1 px at 2 px per radius (not).
    state, _ = split_disk(gap=0.3)
    fine = render(state, px_per_radius=8, bead_radius_um=20).truth
    coarse = render(state, px_per_radius=2, bead_radius_um=20).truth
    assert fine["resolvable_interior_crack_length_um"] == pytest.approx(
        fine["interior_crack_length_um"])
    assert coarse["resolvable_interior_crack_length_um"] == 0.0
    assert coarse["interior_crack_length_um"] == pytest.approx(fine["interior_crack_length_um"])
    for t in (fine, coarse):
        assert t["resolvable_crack_length_um"] == pytest.approx(
            t["resolvable_interior_crack_length_um"] + t["boundary_length_um"])


def test_resolvable_gap_is_crackvisions_hairline():
    from crackvision.analysis import HAIRLINE_PX

    from dem.rendering import RESOLVABLE_GAP_PX
    assert RESOLVABLE_GAP_PX == HAIRLINE_PX


def test_truth_cracks_draw_the_straight_crack_along_its_row():
    state, y_crack = split_disk(gap=0.3)
    r = render(state, px_per_radius=8, bead_radius_um=20, truth_cracks=True, labels=True)
    tc = r.truth_cracks
    assert tc.shape == r.image.shape and tc.dtype == bool
    rows, cols = np.nonzero(tc)
    # The medial axis zig-zags a**2/h ~ 0.35 R_wet (2.8 px at 8 px per radius) about the
    # row line. The frame centres the beads' bounding box and flips y.
    y, rad = state["positions"][:, 1], state["radii"]
    centre_y = 0.5 * ((y - rad).min() + (y + rad).max())
    crack_row = (centre_y - y_crack) * 8 / 0.6 + (r.image.shape[0] - 1) / 2
    assert abs(rows.mean() - crack_row) <= 1.5
    assert np.abs(rows - crack_row).max() <= 4.5
    # One pixel per column from rim to rim: an 8-connected line of a slope under 1 has
    # as many pixels as columns, so the count is the chord in pixels (the zig-zag's
    # 9% excess is not counted), and it stays inside the outline.
    chord_px = chord(_crack_outline(state), y_crack) * 8 / 0.6
    assert len(np.unique(cols)) == pytest.approx(chord_px, rel=0.03)
    assert len(cols) <= 1.1 * len(np.unique(cols))
    # It lies in the bead-free gap, not on the beads.
    assert (r.labels[tc] == 0).mean() > 0.9
    # Drawing it changes neither the image nor the truth.
    plain = render(state, px_per_radius=8, bead_radius_um=20)
    assert np.array_equal(plain.image, r.image) and plain.truth == r.truth
    assert plain.truth_cracks is None


def test_truth_cracks_are_empty_without_a_crack():
    r = render(intact_disk(), px_per_radius=6, bead_radius_um=20, truth_cracks=True)
    assert not r.truth_cracks.any()


def _row_cut(x_lo, x_hi, *, lift=0.0, radius=8):
    """Lattice disk with the bonds crossing the row gap y = h/2 broken for x_lo < x_mid <
    x_hi, and the beads above that gap lifted by ``lift`` (opening every crossing pair)."""
    p = dem.lattice_disk(radius, delta_hat=0.05)
    i, j = p.bonds.T
    pos = p.positions.copy()
    h = SPACING * math.sqrt(3) / 2
    x, y = pos.T
    xm = 0.5 * (x[i] + x[j])
    crossing = ((y[i] - h / 2) * (y[j] - h / 2) < 0) & (xm > x_lo) & (xm < x_hi)
    pos[pos[:, 1] > h / 2, 1] += lift
    return dict(positions=pos, radii=p.radii, bonds=p.bonds, intact=~crossing), h


def _interior(state, **rule):
    from dem.crack_size import crack_network

    labels = _load_state(state).labels
    return crack_network(state["positions"], state["radii"], labels, state["bonds"],
                         state["intact"], **rule)["medial_interior_length"]


def test_tip_growth_follows_an_open_crack_to_its_last_broken_bond():
    # A cut from the left rim to x = 2 spacings, opened 0.3 radii: the hop rule stops
    # short of its tip, where the faces are near in the bond network again.
    state, h = _row_cut(-np.inf, 2 * SPACING, lift=0.3)
    today = _interior(state)
    grown = _interior(state, tip_growth=True)
    # Grown, it runs from the outline to between the last broken bond's middle and the
    # first intact one's (x within [2, 2.5] spacings of the centre, up to a quarter
    # spacing either side), along a medial axis that zig-zags by at most 20%.
    x_left = _outline_crossings(_crack_outline(state), h / 2 + 0.15).min()
    assert 2 * SPACING - SPACING / 4 - x_left <= grown <= 1.2 * (2.5 * SPACING + SPACING / 4 - x_left)
    assert grown >= today + SPACING
    # A growth gap above the opening (0.215 radii between the lifted pairs) grows nothing.
    assert _interior(state, tip_growth=True, tip_gap=0.3) == pytest.approx(today)


def test_isolated_short_crack_is_dropped_but_one_that_reaches_the_rim_is_not():
    # A closed cut of four spacings in the middle of the packing: its faces are more than
    # three bonds apart, so today's rule (with no gap needed) counts it, less about
    # crack_hops / 2 beads at each tip.
    state, _ = _row_cut(-2 * SPACING, 2 * SPACING)
    alone = _interior(state, min_crack_gap=0)
    assert SPACING < alone < 1.2 * 4 * SPACING
    assert _interior(state, min_crack_gap=0, min_isolated=alone / 2) == pytest.approx(alone)
    assert _interior(state, min_crack_gap=0, min_isolated=1.01 * alone) == 0
    # The same length cut from the rim inwards meets the outline: kept however short.
    rim_cut, _ = _row_cut(-np.inf, -5 * SPACING)
    from_rim = _interior(rim_cut, min_crack_gap=0)
    assert from_rim > 0
    assert _interior(rim_cut, min_crack_gap=0, min_isolated=100.0) == pytest.approx(from_rim)
    # A crack between two clusters is never dropped: here a ring round a seven-bead
    # cluster cut loose in the middle, which reaches no rim.
    p = dem.lattice_disk(8, delta_hat=0.05)
    inner = np.linalg.norm(p.positions, axis=1) < 1.1 * SPACING
    i, j = p.bonds.T
    ring = dict(positions=p.positions, radii=p.radii, bonds=p.bonds, intact=inner[i] == inner[j])
    assert inner.sum() == 7
    around = _interior(ring, min_crack_gap=0)
    assert around > 2 * math.pi * SPACING
    assert _interior(ring, min_crack_gap=0, min_isolated=1e3) == pytest.approx(around)
    split, _ = split_disk(gap=0.3)
    assert _interior(split) > 0
    assert _interior(split, min_isolated=1e3) == pytest.approx(_interior(split))


def test_crack_rule_options_off_by_default_change_nothing():
    state, _ = _row_cut(-np.inf, 2 * SPACING, lift=0.3)
    from dem.crack_size import CRACK_RULE_OPTIONS

    assert _interior(state, **CRACK_RULE_OPTIONS) == _interior(state)
    with pytest.raises(TypeError, match="unknown crack rule"):
        _interior(state, tip_grwoth=True)
