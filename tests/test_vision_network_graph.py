"""The graph tables, pruning rules and gap bridging of ``crackvision.network``, on drawn
skeletons whose every number follows from the drawing.

The length tests (test_vision_length.py) check the length estimator; these check the
rest of ``build_network``: which branches and nodes the tables hold and of what kind,
junction clusters merged at their centroid, extensions to the outline, the spur, piece
and loose-piece rules, the junction that keeps its longest tip branch, the gaps bridged
ahead of a free end, and the dead-end removal of the renderer's truth. Mutation testing
(benchmarks/mutation.py) found these steps unpinned.

Scale ``s = 3`` px throughout (``pixel_scale`` 1, chord 8 px, margin 5 px), so a spur
is removed below ``max(3 s, 3 w_j) = 9`` px, a piece with a free end below ``4 s`` = 12
px, a loose piece below ``8 s`` = 24 px, and a tip meets the outline within
``2 w + 5`` px, ``w`` the path's largest half width (1 px on a one-pixel line).
"""

import numpy as np
import pytest
from skimage import draw

from crackvision.network import _exit_distance, build_network
from crackvision.skeleton import thin

from _drawn_skeletons import ACROSS_TOL, H, ROW, S, W, blank


def graph(sk, **kw):
    """The network without pruning or bridging: the tables of the drawing itself."""
    kw.setdefault("prune", False)
    kw.setdefault("bridge", 0.0)
    return build_network(sk, scale_px=S, **kw)


def across(sk, row=ROW):
    """A crack from frame edge to frame edge: both its ends meet the outline, and are
    extended 0.5 px to it, so that it measures ``W`` (within the exit distance's
    quarter-pixel steps: ``ACROSS_TOL``)."""
    sk[row, :] = True
    return sk


# --- tables ---------------------------------------------------------------------------


def test_t_junction_tables():
    sk = blank()
    sk[ROW, 10:71] = True  # 61 px: free tips at columns 10 and 70
    sk[5:ROW, 40] = True   # up from the junction to row 5, 5.5 px from the frame edge
    net = graph(sk)
    b = net.branches
    assert len(b) == 3 and set(b["kind"]) == {"junction-tip"}
    by_px = b.set_index("n_pixels")
    # left arm 10..40 (31 px, 30 long), right arm 40..70 (31 px, 30 long), stem 5..40
    # (36 px, 35 long) plus its extension to the frame edge at row -0.5
    assert sorted(b["n_pixels"]) == [31, 31, 36]
    assert by_px.loc[36, "extension_px"] == pytest.approx(5.5, abs=0.25)
    assert by_px.loc[36, "length_px"] == pytest.approx(35 + 5.5, abs=0.25)
    assert by_px.loc[36, "raw_length_px"] == 35
    arms = b[b["n_pixels"] == 31]
    np.testing.assert_allclose(arms["length_px"], 30)
    np.testing.assert_allclose(arms["extension_px"], 0)
    np.testing.assert_allclose(b["width_px"], 2.0)  # half width 1 on a one-pixel line
    assert set(b["component"]) == {0}
    nodes = net.nodes
    assert sorted(nodes["kind"]) == ["boundary", "junction", "tip", "tip"]
    j = nodes[nodes["kind"] == "junction"].iloc[0]
    assert (j["row"], j["col"], j["degree"]) == (ROW, 40, 3)
    assert set(nodes.loc[nodes["kind"] != "junction", "degree"]) == {1}
    tips = nodes[nodes["kind"] == "tip"]
    assert sorted(zip(tips["row"], tips["col"])) == [(ROW, 10), (ROW, 70)]
    boundary = nodes[nodes["kind"] == "boundary"].iloc[0]
    assert (boundary["row"], boundary["col"]) == (5, 40)
    # every branch runs between listed nodes, the junction at one end
    jid = nodes.index[nodes["kind"] == "junction"][0]
    assert ((b["src"] == jid) ^ (b["dst"] == jid)).all()
    assert set(b["src"]) | set(b["dst"]) == set(nodes.index)
    # the extension is drawn into the skeleton up to the frame edge
    assert net.skeleton[0:5, 40].all() and net.skeleton[ROW, 10:71].all()
    assert net.length_px == pytest.approx(30 + 30 + 35 + 5.5, abs=0.25)
    assert net.raw_length_px == 95


def test_adjacent_junction_pixels_are_one_node_at_their_centroid():
    # Branches up from column 40 and down from column 41 make two touching junction
    # pixels: one node at (40, 40.5), every branch measured to it, the one-pixel link
    # between them dropped.
    sk = blank()
    sk[ROW, 20:61] = True
    sk[20:ROW, 40] = True
    sk[ROW + 1:61, 41] = True
    net = graph(sk)
    b = net.branches
    assert len(b) == 4 and (b["n_pixels"] > 3).all()
    (j,) = net.nodes.index[net.nodes["kind"] == "junction"]
    assert tuple(net.nodes.loc[j, ["row", "col"]]) == (ROW, 40.5)
    assert net.nodes.loc[j, "degree"] == 4
    length = {tuple(sorted(p)): v for p, v in zip(zip(b["src"], b["dst"]), b["length_px"])}
    tip_at = {(r, c): i for i, r, c in zip(net.nodes.index, net.nodes["row"], net.nodes["col"])}
    key = lambda rc: tuple(sorted((j, tip_at[rc])))  # noqa: E731
    # along the row: from column 20 and from column 60 to column 40.5
    assert length[key((ROW, 20))] == pytest.approx(20.5)
    assert length[key((ROW, 60))] == pytest.approx(19.5)
    # up: polygon (20,40) (28,40) (36,40) then to the centroid (40,40.5)
    assert length[key((20, 40))] == pytest.approx(16 + np.hypot(4, 0.5))
    # down: the centroid, (48,41), (56,41), (60,41)
    assert length[key((60, 41))] == pytest.approx(np.hypot(8, 0.5) + 8 + 4)


def test_two_junctions_a_link_apart_stay_two_nodes():
    sk = blank()
    sk[ROW, 20:61] = True
    sk[20:ROW, 40] = True
    sk[ROW + 1:61, 44] = True
    net = graph(sk)
    b = net.branches
    assert (net.nodes["kind"] == "junction").sum() == 2
    link = b[b["kind"] == "junction-junction"]
    assert len(link) == 1 and link["length_px"].iloc[0] == 4
    assert net.length_px == pytest.approx(20 + 4 + 16 + 20 + 20)


def test_isolated_line_is_tip_to_tip_and_pieces_are_components():
    sk = blank()
    sk[20, 30:71] = True
    sk[60, 30:51] = True
    net = graph(sk)
    b = net.branches.sort_values("n_pixels")
    assert list(b["kind"]) == ["tip-tip", "tip-tip"]
    assert list(b["length_px"]) == [20, 40]
    assert b["component"].nunique() == 2
    assert set(net.nodes["kind"]) == {"tip"} and len(net.nodes) == 4


def test_ring_is_one_cycle_without_nodes():
    sk = blank()
    rr, cc = draw.circle_perimeter(ROW, 60, 25)
    sk[rr, cc] = True
    net = graph(thin(sk))
    assert list(net.branches["kind"]) == ["cycle"]
    assert len(net.nodes) == 0
    assert net.length_px == pytest.approx(2 * np.pi * 25, rel=0.01)
    # chord 1: the polygon through every pixel is the pixel-step sum, biased high
    one = graph(thin(sk), chord=1)
    assert one.length_px == pytest.approx(one.raw_length_px)
    assert one.length_px > 1.03 * 2 * np.pi * 25


def test_width_is_the_mean_full_width_of_the_crack_mask():
    sk = across(blank())
    crack = blank()
    crack[ROW - 3:ROW + 4, :] = True  # 7 px wide: half width 4 at the centre line
    net = graph(sk, crack_mask=crack)
    assert net.branches["width_px"].iloc[0] == pytest.approx(8.0)
    assert net.half_width[ROW, 60] == 4 and net.half_width[ROW - 3, 60] == 1


def test_distance_to_the_outline_is_kept_for_the_separators():
    net = graph(across(blank()))
    r, c = np.mgrid[:H, :W]
    edge = np.minimum.reduce([r, c, H - 1 - r, W - 1 - c]) + 0.5
    np.testing.assert_allclose(net.to_edge, edge, atol=1e-4)
    pack = blank()
    pack[10:70, 20:100] = True
    net = graph(across(blank()), packing=pack)
    assert net.to_edge[ROW, 20] == pytest.approx(0.5)
    assert net.to_edge[ROW, 60] == pytest.approx(29.5)  # row 70 is outside
    assert net.to_edge[0, 0] == pytest.approx(-0.5)


def test_an_empty_skeleton_gives_empty_tables_with_every_column():
    net = build_network(blank(30, 40), scale_px=S)
    assert net.skeleton.shape == (30, 40) and not net.skeleton.any()
    assert net.length_px == 0.0 and net.raw_length_px == 0.0
    assert list(net.branches.columns) == [
        "src", "dst", "length_px", "raw_length_px", "n_pixels", "kind", "extension_px",
        "width_px", "component"]
    assert len(net.branches) == 0
    assert {"row", "col", "kind", "degree"} <= set(net.nodes.columns) and len(net.nodes) == 0
    # a skeleton pruned away entirely ends the same way
    sk = blank(30, 40)
    sk[15, 10:15] = True
    gone = build_network(sk, scale_px=S)
    assert gone.length_px == 0.0 and not gone.skeleton.any()
    assert list(gone.branches.columns) == list(net.branches.columns)


# --- the exit distance to the outline -------------------------------------------------


@pytest.mark.parametrize("a, d, pack_cols, max_t, want", [
    ((10, 10), (0, 1), 20, 20, 9.5),     # to the frame edge at column 19.5
    ((10, 10), (0, 1), 15, 20, 4.5),     # to the packing's edge at column 14.5
    ((10, 10), (-1, 0), 20, 30, 10.5),   # up to row -0.5
    ((10, 10), (0, 1), 15, 3, None),     # the edge is farther than max_t
    ((10, 16), (0, 1), 15, 3, 0.0),      # already outside
])
def test_exit_distance(a, d, pack_cols, max_t, want):
    pack = np.zeros((20, 20), bool)
    pack[:, :pack_cols] = True
    got = _exit_distance(np.array(a, float), np.array(d, float), pack, max_t=max_t)
    if want is None:
        assert got is None
    else:
        assert got == pytest.approx(want, abs=0.125 + 1e-9)


def test_a_tip_near_a_packing_outline_is_extended_to_it():
    pack = blank()
    pack[:, 8:112] = True  # the outline at columns 7.5 and 111.5
    sk = blank()
    sk[ROW, 12:108] = True  # ends 4.5 px short of the outline on both sides
    net = graph(sk, packing=pack)
    assert net.branches["extension_px"].iloc[0] == pytest.approx(9.0, abs=0.5)
    assert set(net.nodes["kind"]) == {"boundary"}
    assert net.skeleton[ROW, 8:112].all() and not net.skeleton[ROW, :7].any()
    # 8.5 px short is beyond the 7 px reach: free tips, no extension
    sk = blank()
    sk[ROW, 16:104] = True
    far = graph(sk, packing=pack)
    assert far.branches["extension_px"].iloc[0] == 0
    assert set(far.nodes["kind"]) == {"tip"}


# --- pruning --------------------------------------------------------------------------


def pruned(sk, **kw):
    return build_network(sk, scale_px=S, bridge=0.0, **kw)


@pytest.mark.parametrize("spur_px, kept", [(6, False), (8, False), (11, True), (20, True)])
def test_a_spur_goes_below_three_bead_radii(spur_px, kept):
    sk = across(blank())
    sk[ROW - spur_px:ROW, 60] = True
    tol = ACROSS_TOL
    assert pruned(sk).length_px == pytest.approx(W + (spur_px if kept else 0), abs=tol)
    assert pruned(sk, prune=False).length_px == pytest.approx(W + spur_px, abs=tol)
    # the spur factor: one bead radius keeps anything over max(3, 3 w_j) = 3 px
    assert pruned(sk, spur=1.0).length_px == pytest.approx(W + spur_px, abs=tol)


def test_a_wide_crack_prunes_longer_spurs():
    # At a junction 4 px half wide, the spur length is max(9, 3 * 4) = 12 px: a 10 px
    # branch there is a corner of the wide crack, not a crack.
    sk = across(blank())
    sk[ROW - 10:ROW, 60] = True
    wide = blank()
    wide[ROW - 3:ROW + 4, :] = True
    wide |= sk
    assert pruned(sk).length_px == pytest.approx(W + 10, abs=ACROSS_TOL)
    assert pruned(sk, crack_mask=wide).length_px == pytest.approx(W, abs=ACROSS_TOL)


@pytest.mark.parametrize("n_px, kept", [(9, False), (13, True), (20, True)])
def test_a_piece_from_the_outline_goes_below_four_bead_radii(n_px, kept):
    # a piece from the frame edge into the packing: one free end
    sk = blank()
    sk[ROW, :n_px] = True
    net = pruned(sk)
    assert (net.length_px > 0) == kept
    if kept:
        assert net.length_px == pytest.approx(n_px - 1 + 0.5, abs=0.25)


@pytest.mark.parametrize("n_px, kept", [(20, False), (24, False), (27, True), (40, True)])
def test_a_loose_piece_goes_below_eight_bead_radii(n_px, kept):
    sk = across(blank(), row=10)
    sk[50, 30:30 + n_px] = True  # both ends free
    assert pruned(sk).length_px == pytest.approx(W + (n_px - 1 if kept else 0), abs=ACROSS_TOL)


def fork(sk, tips, col=60):
    """Tip branches of the given pixel lengths at 45 degrees from the end of a crack
    that comes in from the left frame edge and stops at ``col``; alternately up and
    down, then straight on."""
    sk[ROW, :col + 1] = True
    steps = [(-1, 1), (1, 1), (0, 1)]
    for (dr, dc), n in zip(steps, tips):
        for k in range(1, n + 1):
            sk[ROW + dr * k, col + dc * k] = True
    return sk


def test_a_junction_of_spurs_keeps_its_longest_tip():
    # Two tip branches, both shorter than the spur length: removing both would leave
    # the crack a free end to be eaten back; the longer one stays.
    sk = fork(blank(), [4, 7])
    net = pruned(sk)
    assert net.skeleton[ROW + 7, 67] and not net.skeleton[ROW - 4, 64]
    assert net.length_px == pytest.approx(60 + 7 * np.sqrt(2), abs=1.0)
    # three tips: only the longest (the straight one) stays
    sk = fork(blank(), [3, 4, 8])
    net = pruned(sk)
    assert net.skeleton[ROW, 68] and not net.skeleton[ROW - 3, 63]
    assert not net.skeleton[ROW + 4, 64]
    assert net.length_px == pytest.approx(68 + 0.5, abs=0.5)


def test_a_junction_on_a_through_crack_loses_all_its_spurs():
    sk = across(blank())
    for k in range(1, 6):
        sk[ROW - k, 60 + k] = True
        sk[ROW + k, 60 + k] = True
    assert pruned(sk).length_px == pytest.approx(W, abs=ACROSS_TOL)


def test_without_dead_ends_only_separating_lines_stay():
    sk = across(blank())
    sk[5:ROW, 30] = True    # reaches the top edge: separates two clusters, kept
    sk[ROW:70, 90] = True   # a dead end 30 px long, free at row 69
    keep = pruned(sk)
    assert keep.length_px == pytest.approx(W + 35 + 5.5 + 29, abs=1.0)
    truth = pruned(sk, dead_ends=False)
    assert truth.length_px == pytest.approx(W + 35 + 5.5, abs=1.0)
    assert not truth.skeleton[60, 90] and truth.skeleton[20, 30]
    assert "tip" not in set(truth.nodes["kind"])


# --- gap bridging ---------------------------------------------------------------------


CROSS_ROW = 70  # the crack across, low in the frame, under the stubs


def stub_above(gap, top=10):
    """A vertical crack from row ``top`` (free: 10.5 px from the frame edge) whose free
    lower end stops ``gap`` px above the crack across. Longer than a loose piece (24
    px), so that the pruning before the bridging keeps it."""
    sk = across(blank(), row=CROSS_ROW)
    end = CROSS_ROW - 1 - gap
    assert end - top >= 8 * S
    sk[top:end + 1, 60] = True
    return sk, end


@pytest.mark.parametrize("gap, bridge, filled", [
    (10, 8.0, True),    # 10 px < 8 s = 24 px
    (10, 2.0, False),   # 10 px > 2 s = 6 px
    (20, 8.0, True),
    (25, 8.0, False),   # 25 px > 24 px
])
def test_a_free_end_pointing_at_a_crack_is_bridged_within_reach(gap, bridge, filled):
    sk, end = stub_above(gap)
    net = build_network(sk, scale_px=S, bridge=bridge)
    assert net.skeleton[end + 1:CROSS_ROW, 60].all() == filled
    assert net.skeleton[end + 1:CROSS_ROW, 60].any() == filled
    want = W + (CROSS_ROW - 10 if filled else end - 10)
    assert net.length_px == pytest.approx(want, abs=1.0)


def test_a_free_end_pointing_away_is_not_bridged():
    sk = across(blank())
    sk[ROW + 10:ROW + 30, 60] = True  # hangs below, its free end at the bottom
    sk[ROW + 1:ROW + 10, 60] = False
    net = build_network(sk, scale_px=S, bridge=8.0, prune=False)
    # the upper end points up at the crack across (9 px away) and is bridged; the
    # lower end points down into an empty packing 40 px from the frame edge: stays
    assert net.skeleton[ROW + 1:ROW + 10, 60].all()
    assert not net.skeleton[ROW + 31:, 60].any()


def test_short_breaks_are_closed_before_pruning_even_without_bridging():
    # A 2-px break (under max(3, s/2) px) in a crack: closed by the first pass, which
    # runs with pruning whatever `bridge` is; otherwise the 6 px stub would be a piece
    # under 4 s and pruned away.
    sk = across(blank())
    sk[ROW, 100:103] = False
    sk[ROW, 103:] = False
    sk[ROW, 103:109] = True  # a stub of 6 px beyond the break, free at column 108
    net = build_network(sk, scale_px=S, bridge=0.0)
    assert net.skeleton[ROW, 100:109].all()
    raw = build_network(sk, scale_px=S, bridge=0.0, prune=False)
    assert not raw.skeleton[ROW, 100:103].any()


@pytest.mark.parametrize("share, filled", [(0.0, False), (0.45, False), (0.8, True), (1.0, True)])
def test_a_gap_is_bridged_only_over_gap_like_pixels(share, filled):
    gap = 15
    sk, end = stub_above(gap)
    gap_like = sk.copy()
    n_like = int(round(share * gap))
    gap_like[end + 1:end + 1 + n_like, 60] = True
    net = build_network(sk, scale_px=S, bridge=8.0, gap_like=gap_like)
    assert net.skeleton[end + 1:CROSS_ROW, 60].all() == filled
    # without the gap-like pixels, any gap within reach is bridged
    assert build_network(sk, scale_px=S, bridge=8.0).skeleton[end + 1:CROSS_ROW, 60].all()


def test_a_free_end_near_the_outline_is_bridged_to_it():
    pack = blank()
    rr, cc = draw.disk((ROW, 60), 35, shape=pack.shape)
    pack[rr, cc] = True
    sk = blank()
    sk[ROW, 30:80] = True
    net = build_network(sk, scale_px=S, bridge=8.0, packing=pack)
    # The packing spans columns 26-94 on this row (the disk is open at radius 35). The
    # left end, 4.5 px inside the outline, meets it and is extended; the right end
    # stops 14.5 px short, is free, and is bridged: both ends then meet the outline.
    assert net.skeleton[ROW, 26:95].all()
    assert set(net.nodes["kind"]) == {"boundary"}
    assert net.length_px == pytest.approx(94.5 - 25.5, abs=0.5)
    # with no bridging the right end stays a free tip
    loose = build_network(sk, scale_px=S, bridge=0.0, packing=pack)
    assert sorted(loose.nodes["kind"]) == ["boundary", "tip"]


# --- contracts found unpinned by mutation testing ------------------------------------


def test_masks_of_any_integer_type_read_as_bool():
    # Images arrive as 0/255 uint8 masks as often as bool ones: the same network.
    sk, end = stub_above(12)
    sk[20:30, 100] = True  # a loose piece, pruned
    crack = sk.copy()
    crack[CROSS_ROW - 2:CROSS_ROW + 3, :] = True
    pack = blank()
    pack[2:78, 2:118] = True
    gap_like = sk.copy()
    gap_like[end + 1:CROSS_ROW, 60] = True
    as_bool = build_network(sk, crack_mask=crack, packing=pack, gap_like=gap_like,
                            scale_px=S)
    u8 = lambda m: m.astype(np.uint8) * 255  # noqa: E731
    as_u8 = build_network(u8(sk), crack_mask=u8(crack), packing=u8(pack),
                          gap_like=u8(gap_like), scale_px=S)
    np.testing.assert_array_equal(as_u8.skeleton, as_bool.skeleton)
    assert as_u8.skeleton.dtype == bool
    assert as_u8.length_px == pytest.approx(as_bool.length_px)
    assert as_bool.skeleton[end + 1:CROSS_ROW, 60].all()
    # a gap only partly gap-like (4 of 12 pixels) is refused either way: 255 is one
    # gap-like pixel, not 255 of them
    part = sk.copy()
    part[end + 1:end + 5, 60] = True
    for mask in (part, u8(part)):
        net = build_network(sk, gap_like=mask, scale_px=S)
        assert not net.skeleton[end + 6:CROSS_ROW - 1, 60].any()


def test_table_columns_and_types():
    net = graph(across(blank()))
    assert list(net.branches.columns) == [
        "src", "dst", "length_px", "raw_length_px", "n_pixels", "kind", "extension_px",
        "width_px", "component"]
    assert list(net.branches.index) == list(range(len(net.branches)))
    assert list(net.nodes.columns) == ["row", "col", "kind", "degree"]
    assert net.nodes["degree"].dtype.kind == "i"
    assert net.skeleton.dtype == bool
    empty = build_network(blank(), scale_px=S)
    assert empty.skeleton.dtype == bool
    # a lone pixel: kept in the skeleton, no path, no length, the same columns
    sk = blank()
    sk[ROW, 60] = True
    dot = graph(sk)
    assert dot.length_px == 0 and len(dot.branches) == 0 and dot.skeleton[ROW, 60]
    assert list(dot.nodes.columns) == ["row", "col", "kind", "degree"]


def test_a_junction_at_the_first_pixel_is_a_node():
    # The skeleton's first pixel in raster order (row 10, column 20) is a junction: a
    # one-pixel bump to its right and two diagonals down. It and the bump's other
    # junction form one cluster, one node at their centroid; the bump is a link inside
    # the cluster. (A filter of pixel id 0 once left it out of the node table.)
    sk = blank()
    sk[10, 20] = sk[10, 21] = True
    for k in range(1, 15):
        sk[10 + k, 20 + k] = sk[10 + k, 20 - k] = True
    net = graph(sk)
    b, nodes = net.branches, net.nodes
    assert set(b["src"]) | set(b["dst"]) <= set(nodes.index)
    (j,) = nodes.index[nodes["kind"] == "junction"]
    assert tuple(nodes.loc[j, ["row", "col"]]) == (10.5, 20.5)
    assert nodes.loc[j, "degree"] == 2 and len(b) == 2


@pytest.mark.parametrize("a, d, lo, hi, axis, max_t, want", [
    ((10, 10.3), (0, 1), 0, 20, 1, 20, 9.2),   # a start between pixel centres
    ((10, 9.6), (0, 1), 0, 20, 1, 10, 9.9),    # the edge just inside max_t
    ((10, 10), (0, 1), 0, 19, 1, 20, 8.5),     # the packing ends one column short
    ((10, 10), (0, -1), 1, 20, 1, 20, 9.5),    # ... or starts one column in
    ((10, 10), (1, 0), 0, 20, 0, 20, 9.5),     # down to the frame's last row
    ((10, 10), (1, 0), 0, 19, 0, 20, 8.5),
    ((10, 10), (-1, 0), 1, 20, 0, 20, 9.5),
])
def test_exit_distance_at_every_edge(a, d, lo, hi, axis, max_t, want):
    pack = np.zeros((20, 20), bool)
    if axis == 1:
        pack[:, lo:hi] = True
    else:
        pack[lo:hi, :] = True
    got = _exit_distance(np.array(a, float), np.array(d, float), pack, max_t=max_t)
    assert got == pytest.approx(want, abs=0.125 + 1e-9)


def test_exit_distance_from_outside_is_zero_and_one_step_in_is_one_step():
    pack = np.zeros((20, 20), bool)
    pack[:, :15] = True
    assert _exit_distance(np.array([10.0, 16.0]), np.array([0.0, 1.0]), pack, max_t=3) == 0.0
    # starting 0.1 px inside: the first sample past the edge is 0.25 px on
    one = _exit_distance(np.array([10.0, 14.4]), np.array([0.0, 1.0]), pack, max_t=3)
    assert one == pytest.approx(0.125)


@pytest.mark.parametrize("n_px", [2, 3, 5])
def test_a_short_piece_at_the_frame_edge_is_extended_to_it(n_px):
    # pieces shorter than the chord: their own direction, not a neighbour's
    sk = across(blank(), row=70)
    sk[ROW, 3:3 + n_px] = True  # left end 3.5 px from the frame edge
    net = graph(sk)
    piece = net.branches[net.branches["n_pixels"] == n_px]
    assert piece["extension_px"].iloc[0] == pytest.approx(3.5, abs=0.25)
    assert net.skeleton[ROW, 0:3].all()


def test_an_extension_is_drawn_to_the_first_column():
    sk = blank()
    sk[ROW, 4:100] = True
    net = graph(sk)
    assert net.skeleton[ROW, 0:4].all()
    assert net.branches["extension_px"].iloc[0] == pytest.approx(4.5, abs=0.25)


def test_reach_of_a_tip_is_twice_the_half_width_plus_the_margin():
    # 1-px lines: reach 2 * 1 + 5 = 7 px. A tip 6.5 px from the edge meets it, one
    # 7.5 px away is free.
    for start, kind in ((6, "boundary"), (7, "tip")):
        sk = blank()
        sk[ROW, start:60] = True
        sk[ROW - 20:ROW + 21, 60] = True  # a crack across the frame at column 60
        sk[0:ROW - 20, 60] = True
        sk[ROW + 21:, 60] = True
        net = graph(sk)
        left = net.nodes[(net.nodes["col"] == start) & (net.nodes["row"] == ROW)]
        assert list(left["kind"]) == [kind]


def test_a_horizontal_gap_is_bridged_into_one_piece():
    sk = blank()
    sk[:, 90] = True        # a vertical crack across the frame
    sk[ROW, 20:75] = True   # a crack from the left, ending 14 px short
    net = build_network(sk, scale_px=S, bridge=8.0)
    assert net.skeleton[ROW, 20:90].all()
    assert net.branches["component"].nunique() == 1


def test_a_free_end_pointing_off_the_frame_stays_free():
    sk = blank()
    sk[:, 30] = True
    sk[ROW, 30:105] = True  # ends 14.5 px from the right frame edge, within 8 s = 24
    net = build_network(sk, scale_px=S, bridge=8.0)
    # nothing to meet ahead but the frame edge, which is not the packing's outline
    # here (the whole frame is packing): the end stays, and is not extended
    assert not net.skeleton[ROW, 105:].any()
    assert "tip" in set(net.nodes["kind"])


@pytest.mark.parametrize("n_px, bridged", [(2, False), (3, True)])
def test_only_paths_of_three_pixels_or_more_are_continued(n_px, bridged):
    sk = across(blank(), row=CROSS_ROW)
    sk[CROSS_ROW - 10 - n_px:CROSS_ROW - 10, 60] = True  # 9 px gap below it
    net = build_network(sk, scale_px=S, bridge=8.0, prune=False)
    assert net.skeleton[CROSS_ROW - 9:CROSS_ROW, 60].all() == bridged


@pytest.mark.parametrize("gap, bridged", [(3, True), (4, False)])
def test_lines_of_five_pixels_or_more_need_gap_like_pixels(gap, bridged):
    # with no gap-like pixel at all, a 4-pixel line is drawn and a 5-pixel one is not
    sk, end = stub_above(gap)
    net = build_network(sk, scale_px=S, bridge=8.0, gap_like=sk.copy())
    assert net.skeleton[end + 1:CROSS_ROW, 60].all() == bridged


@pytest.mark.parametrize("n_like, bridged", [(8, True), (7, False)])
def test_a_gap_line_of_exactly_the_least_fraction_is_bridged(n_like, bridged):
    # gap 14: the line runs over 15 pixels (the tip's, 13 of gap, the one beside the
    # crack); the tip and n_like gap pixels are gap-like: 9/15 = 0.6 is enough
    sk, end = stub_above(14)
    gap_like = sk.copy()
    gap_like[end + 1:end + 1 + n_like, 60] = True
    net = build_network(sk, scale_px=S, bridge=8.0, gap_like=gap_like)
    assert net.skeleton[end + 1:CROSS_ROW, 60].all() == bridged


def arch(sk):
    """An arch: legs down columns 40 and 80 from a top at row 10, both ends free 12 px
    above the crack across at ``CROSS_ROW``."""
    sk[10, 40:81] = True
    sk[10:CROSS_ROW - 12, 40] = True
    sk[10:CROSS_ROW - 12, 80] = True
    return sk


def test_each_end_of_a_path_is_continued_along_its_own_direction():
    sk = arch(across(blank(), row=CROSS_ROW))
    net = build_network(sk, scale_px=S, bridge=8.0)
    for col in (40, 80):
        assert net.skeleton[CROSS_ROW - 12:CROSS_ROW, col].all()


@pytest.mark.parametrize("leg", [40, 80])
def test_a_refused_gap_at_one_end_leaves_the_other_end_bridged(leg):
    sk = arch(across(blank(), row=CROSS_ROW))
    gap_like = sk.copy()
    gap_like[CROSS_ROW - 12:CROSS_ROW, leg] = True
    net = build_network(sk, scale_px=S, bridge=8.0, gap_like=gap_like)
    other = 120 - leg
    assert net.skeleton[CROSS_ROW - 12:CROSS_ROW, leg].all()
    assert not net.skeleton[CROSS_ROW - 10:CROSS_ROW - 1, other].any()


def test_a_tip_that_meets_the_outline_is_not_continued():
    # a tip 4.5 px from the left frame edge points down at a crack 10 px below: it is
    # a crack meeting the outline, extended to it, and not bridged to the crack
    sk = across(blank(), row=CROSS_ROW)
    sk[CROSS_ROW - 40:CROSS_ROW - 10, 4] = True
    sk[CROSS_ROW - 40, 0:4] = True  # joined to the edge at its top as well
    net = build_network(sk, scale_px=S, bridge=8.0)
    assert not net.skeleton[CROSS_ROW - 8:CROSS_ROW - 1, 4].any()


def test_the_spur_and_loose_thresholds_are_strict():
    # a spur of exactly 3 s = 9 px and a loose piece of exactly 8 s = 24 px stay
    sk = across(blank())
    sk[ROW - 9:ROW, 60] = True
    assert pruned(sk).length_px == pytest.approx(W + 9, abs=ACROSS_TOL)
    sk = across(blank(), row=10)
    sk[50, 30:55] = True  # 25 pixels, 24 px long
    assert pruned(sk).length_px == pytest.approx(W + 24, abs=ACROSS_TOL)


def test_the_junction_width_term_is_three_half_widths():
    # half width 4 at the junction: spurs under 12 px go, a 13 px one stays
    wide = blank()
    wide[ROW - 3:ROW + 4, :] = True
    for n, kept in ((11, False), (13, True)):
        sk = across(blank())
        sk[ROW - n:ROW, 60] = True
        net = pruned(sk, crack_mask=wide | sk)
        assert net.length_px == pytest.approx(W + (n if kept else 0), abs=ACROSS_TOL)


def test_faint_rule_is_relative_to_the_networks_contrast():
    # The level is `faint` times the network's 90th percentile: scaling every
    # contrast by 2 changes nothing.
    sk = across(blank())
    sk[ROW - 30:ROW, 60] = True
    contrast = np.where(sk, 1.0, 0.0).astype(np.float32)
    contrast[ROW - 30:ROW, 60] = 0.3
    for scale in (1.0, 2.0, 0.5):
        net = build_network(sk, scale_px=S, bridge=0.0, contrast=scale * contrast, faint=0.5)
        assert net.length_px == pytest.approx(W, abs=ACROSS_TOL), scale
    # without a contrast map the faint rule has nothing to act on, and is skipped
    assert build_network(sk, scale_px=S, faint=0.5).length_px == pytest.approx(
        W + 30, abs=ACROSS_TOL)


def test_defaults_are_three_px_spur_three_and_bridge_eight():
    # the documented defaults: scale 3 px, so a 10 px spur stays (under 4 px per bead
    # radius it would go), a 20 px gap is bridged and a 25 px one is not; faint 0
    sk = across(blank())
    sk[ROW - 10:ROW, 60] = True
    assert build_network(sk).length_px == pytest.approx(W + 10, abs=ACROSS_TOL)
    for gap, filled in ((20, True), (25, False)):
        sk, end = stub_above(gap)
        assert build_network(sk).skeleton[end + 1:CROSS_ROW, 60].all() == filled
    sk = across(blank())
    sk[ROW - 30:ROW, 60] = True
    contrast = np.where(sk, 1.0, 0.0).astype(np.float32)
    contrast[ROW - 30:ROW, 60] = 0.1
    assert build_network(sk, contrast=contrast).length_px == pytest.approx(
        W + 30, abs=ACROSS_TOL)


# At 16 px per bead radius the pixel-level constants double (pixel_scale 2): the
# chord (16 px), the margin of the reach (10 px) and the first bridging pass
# (max(3, s/2) = 8 px).
FINE = 16.0


def test_at_fine_sampling_the_reach_and_first_pass_scale():
    big = (160, 400)
    # reach 2 + 10 = 12 px: a tip 10.5 px from the edge meets it (at 3 px per radius
    # it would be free)
    sk = np.zeros(big, bool)
    sk[80, 10:] = True
    net = build_network(sk, scale_px=FINE, bridge=0.0)
    assert set(net.nodes["kind"]) == {"boundary"}
    assert set(build_network(sk, scale_px=S, bridge=0.0, prune=False).nodes["kind"]) == {
        "tip", "boundary"}
    # the first pass closes a 6 px break (under 8 px), not a 20 px one
    for gap, closed in ((6, True), (20, False)):
        sk = np.zeros(big, bool)
        sk[80, :] = True
        sk[80, 200:200 + gap] = False
        net = build_network(sk, scale_px=FINE, bridge=0.0)
        assert net.skeleton[80, 200:200 + gap].all() == closed
    # ... and needs gap-like pixels for lines of five pixels or more
    sk = np.zeros(big, bool)
    sk[80, :] = True
    sk[80, 200:206] = False
    net = build_network(sk, scale_px=FINE, bridge=0.0, gap_like=sk.copy())
    assert not net.skeleton[80, 200:206].any()
    # bridge 1 is one bead radius: a 12 px gap
    sk = np.zeros(big, bool)
    sk[80, :] = True
    sk[80, 200:212] = False
    assert build_network(sk, scale_px=FINE, bridge=1.0).skeleton[80, 200:212].all()


def test_at_fine_sampling_the_chord_is_one_bead_radius():
    # A digital circle of radius 60 px: the default chord at 16 px per bead radius is
    # 16 px, and reads it within 0.3 %; a 4 px chord follows the pixel staircase
    # (+0.4 %) and reads it over 0.5 % longer than the 16 px one.
    sk = np.zeros((160, 160), bool)
    rr, cc = draw.circle_perimeter(80, 80, 60)
    sk[rr, cc] = True
    sk = thin(sk)
    true = 2 * np.pi * 60
    read = lambda **kw: build_network(sk, scale_px=FINE, prune=False, bridge=0.0,  # noqa: E731
                                      **kw).length_px
    default = read()
    assert default == pytest.approx(true, rel=0.003)
    assert default == read(chord=16)
    assert read(chord=4) - default > 0.005 * true


# --- second round: survivors of the mutation run on the tests above -----------------


@pytest.mark.parametrize("from_right", [False, True])
def test_a_horizontal_gap_is_closed_from_either_side(from_right):
    sk = blank()
    sk[:, 60] = True
    if from_right:
        sk[ROW, 75:W] = True   # from the right frame edge, ending 14 px short
        lo, hi = 61, 76
    else:
        sk[ROW, 0:46] = True
        lo, hi = 45, 60
    net = build_network(sk, scale_px=S, bridge=8.0)
    assert net.skeleton[ROW, lo:hi].all()
    assert net.branches["component"].nunique() == 1


def test_two_forks_each_keep_their_longest_tip():
    # A crack across the frame with two forks of spurs, far apart: each junction is
    # its own group, and each keeps its longest tip.
    sk = blank(H, 200)
    sk[ROW, :] = True
    for col, (a, b) in ((50, (4, 7)), (150, (6, 3))):
        sk[ROW + 1:ROW + 1 + 20, col] = True  # a stem down from the crack ...
        end = ROW + 20
        for k in range(1, a + 1):            # ... ending in two spurs
            sk[end + k, col - k] = True
        for k in range(1, b + 1):
            sk[end + k, col + k] = True
    net = build_network(sk, scale_px=S, bridge=0.0)
    e = ROW + 20
    assert net.skeleton[e + 7, 50 + 7] and not net.skeleton[e + 4, 50 - 4]
    assert net.skeleton[e + 6, 150 - 6] and not net.skeleton[e + 3, 150 + 3]


def test_a_tip_near_the_outline_is_not_bridged_to_a_crack_ahead():
    # An L: a free end at (45, 50), a corner at (45, 12), and a tip at (60, 12) 4.5 px
    # from the packing's outline (column 7.5), pointing down at the crack across at
    # row 70. That tip meets the outline; it is not continued to the crack.
    pack = blank()
    pack[:, 8:] = True
    sk = blank()
    sk[CROSS_ROW, 8:] = True
    sk[45, 12:51] = True
    sk[45:61, 12] = True
    net = build_network(sk, scale_px=S, bridge=8.0, packing=pack)
    assert not net.skeleton[62:CROSS_ROW - 1, 12].any()


def test_a_junction_end_is_not_continued():
    # A stem up from a junction on a crack across, free at its top; another crack 11 px
    # below the junction. Only free ends are continued: nothing is drawn between.
    sk = blank()
    sk[ROW, :] = True
    sk[ROW + 12, :] = True
    sk[12:ROW, 60] = True
    net = build_network(sk, scale_px=S, bridge=8.0)
    assert not net.skeleton[ROW + 2:ROW + 11, 60].any()


@pytest.mark.parametrize("side", ["top", "left"])
def test_a_free_end_is_bridged_to_an_outline_on_the_first_row_or_column(side):
    pack = np.ones((H, W), bool)
    sk = blank()
    if side == "top":
        pack[0, :] = False     # the outline between rows 0 and 1
        sk[13:60, 60] = True   # free upper end 12.5 px from it
        gap = (slice(1, 13), 60)
    else:
        pack[:, 0] = False
        sk[ROW, 13:100] = True
        gap = (ROW, slice(1, 13))
    net = build_network(sk, scale_px=S, bridge=8.0, packing=pack)
    assert net.skeleton[gap].all()


def test_the_network_skeleton_stays_one_pixel_wide():
    # After bridging a diagonal gap and pruning a diagonal spur, the drawn and wiped
    # lines are thinned again where they changed: thinning leaves the result alone.
    sk = across(blank(), row=CROSS_ROW)
    for k in range(30):  # a 45-degree crack ending 12 px (diagonally) above the crack
        sk[20 + k, 30 + k] = True
    for k in range(1, 6):  # a 5-px diagonal spur off the crack across
        sk[CROSS_ROW - k, 100 + k] = True
    net = build_network(sk, scale_px=S, bridge=8.0)
    np.testing.assert_array_equal(thin(net.skeleton), net.skeleton)
    assert net.skeleton[CROSS_ROW - 1, 100] or not net.skeleton[CROSS_ROW - 3, 103]


def test_a_branch_exactly_at_the_faint_level_stays():
    # level = faint x 90th percentile = 0.5 x 1.0: a branch of median contrast 0.5 is
    # not below it
    sk = across(blank())
    sk[ROW - 30:ROW, 60] = True
    contrast = np.where(sk, 1.0, 0.0).astype(np.float32)
    contrast[ROW - 30:ROW, 60] = 0.5
    net = build_network(sk, scale_px=S, bridge=0.0, contrast=contrast, faint=0.5)
    assert net.length_px == pytest.approx(W + 30, abs=ACROSS_TOL)


def test_distance_to_an_oblique_outline_is_euclidean():
    # The outline along a 45-degree line: the distance is measured across it, not
    # along rows or columns (OpenCV's 5 x 5 distance mask: within 2 % here).
    r, c = np.mgrid[:H, :W]
    pack = (r + c) > 60
    net = build_network(across(blank(), row=70), scale_px=S, packing=pack, prune=False,
                        bridge=0.0)
    want = (40 + 40 - 60.5) / np.sqrt(2)  # from (40, 40) to the line r + c = 60.5
    assert net.to_edge[40, 40] + 0.5 == pytest.approx(want, rel=0.02)


@pytest.mark.parametrize("gap, closed", [(3, True), (4, False)])
def test_the_first_pass_closes_breaks_of_up_to_three_pixels(gap, closed):
    # max(3, s/2) = 3 px at s = 3, with no bridging after pruning
    sk = across(blank())
    sk[ROW, 60:60 + gap] = False
    net = build_network(sk, scale_px=S, bridge=0.0)
    assert net.skeleton[ROW, 60:60 + gap].all() == closed
