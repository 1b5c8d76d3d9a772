"""Rules of ``crackvision.network`` that the mutation run left unpinned, on drawn
skeletons whose expected outcome follows from the drawing.

benchmarks/mutation.py listed survivors in: the count of branches at a junction cluster
that decides whether its longest spur is spared, the grouping of spur candidates by
junction, the rethinning after lines are drawn or wiped, the direction estimate of a
free end that hooks, the caps on the pruning rounds, the reference contrast of the
faint rule, and the extension of a tip to the outline. Each test below pins one of
them and says why the rule matters.

Scale ``s = 3`` px throughout (``pixel_scale`` 1, chord 8 px, margin 5 px), as in
test_vision_network_graph.py: a spur goes below ``max(3 s, 3 w_j) = 9`` px, and a tip
meets the outline within ``2 w + 5 = 7`` px on a one-pixel line.
"""

import numpy as np
import pytest
from skimage import draw

from crackvision.network import build_network
from crackvision.skeleton import thin

from _drawn_skeletons import ACROSS_TOL, H, ROW, S, W, blank


def pruned(sk, **kw):
    """Pruning only: no gap bridging after it."""
    kw.setdefault("bridge", 0.0)
    return build_network(sk, scale_px=S, **kw)


# --- the branch count of a junction (_keep_continuation) ------------------------------


def test_a_two_pixel_spur_on_a_through_crack_is_pruned():
    """A spur of three pixels (2 px long) hanging below a crack across the frame goes.

    Its junction keeps the two halves of the crack, so nothing needs sparing: every
    path that ends at the junction counts as a branch there, however short. (Not
    counting paths of up to three pixels -- the rule for the links inside a junction
    cluster -- would find two branches there, the spur one of them, and spare it as
    the crack's continuation.)
    """
    sk = blank()
    sk[ROW, :] = True
    sk[ROW + 1:ROW + 3, 60] = True
    net = pruned(sk)
    want = blank()
    want[ROW, :] = True
    np.testing.assert_array_equal(net.skeleton, want)
    assert net.length_px == pytest.approx(W, abs=ACROSS_TOL)


def test_spurs_at_six_junctions_all_go_in_the_first_round():
    """Six 6-px spurs up from six points of a crack across the frame all go.

    The spurs are grouped by junction (one group each), and each junction keeps the
    two halves of the crack, so none is spared: at the k-th junction the count is
    its own three branches less its own one spur, whatever the groups before it.
    They all go in the first round; six is more than the four rounds of pruning, so
    a junction spared in error in one round would not be cleared by the rounds after.
    """
    sk = blank(w=200)
    sk[ROW, :] = True
    for col in (30, 58, 86, 114, 142, 170):
        sk[ROW - 6:ROW, col] = True
    net = pruned(sk)
    want = blank(w=200)
    want[ROW, :] = True
    np.testing.assert_array_equal(net.skeleton, want)


def test_a_fork_at_a_two_pixel_junction_cluster_keeps_its_longest_tip():
    """A crack from the left frame edge ends at two adjacent junction pixels, (40, 40)
    and (40, 41), with three short tips: 5 px up from column 40, 7 px down from
    column 41, and 4 px straight on. The pair is one junction of four branches, the
    one-pixel link between them not counted: three spurs of four branches leave one,
    so the longest (down) tip is spared as the crack's continuation.

    The second round sees what the first left (the skeleton is thinned again only
    after the last round): (40, 41), a junction pixel, stays when the tips are
    wiped, so (40, 40), (40, 41) and (41, 41) make a triangle, a junction cluster
    with a three-pixel link inside it. That link must not count either, or the
    cluster would have four branches and the spared tip would go in that round.
    """
    sk = blank()
    sk[ROW, :46] = True
    sk[ROW - 5:ROW, 40] = True      # up, 5 px
    sk[ROW + 1:ROW + 8, 41] = True  # down, 7 px (to row 47)
    net = pruned(sk)
    out = net.skeleton
    assert out[ROW + 1:ROW + 8, 41].all()      # the longest tip stays
    assert not out[ROW - 5:ROW, 40].any()      # the others go
    assert not out[ROW, 42:46].any()
    assert out[ROW, :41].all()                 # and the crack with it
    # the crack (40 px to the junction, 0.5 px extension to the frame edge) turns
    # down into the kept tip: 40.5 + 7 px, within a pixel for the corner
    assert net.length_px == pytest.approx(40.5 + 7, abs=1.0)


def lollipop(spur_px):
    """A crack up from the bottom frame edge along column 60 that ends in a ring of four
    pixels round a one-pixel hole at (39, 60): (40, 60), (39, 59), (38, 60), (39, 61),
    with a spur of ``spur_px`` pixels to the right from (39, 61). The junctions (40, 60)
    and (39, 61) are one cluster; the ring from it back to it is a path of four pixels.
    """
    sk = blank()
    for p in ((ROW, 60), (ROW - 1, 59), (ROW - 2, 60), (ROW - 1, 61)):
        sk[p] = True
    sk[ROW + 1:, 60] = True
    sk[ROW - 1, 62:62 + spur_px] = True
    assert (thin(sk) == sk).all()  # a thinned skeleton: the ring keeps its hole
    return sk


def test_a_ring_at_a_junction_counts_as_two_branches():
    """The spur next to a ring at a crack's end goes: the ring's path leaves the junction
    cluster and comes back to it, two branch ends, so with the crack the junction keeps
    three branches without the spur. Only links of up to three pixels are inside the
    cluster; the ring's path has four.
    """
    sk = lollipop(6)
    net = pruned(sk)
    assert not net.skeleton[ROW - 1, 62:68].any()
    ring = [(ROW, 60), (ROW - 1, 59), (ROW - 2, 60), (ROW - 1, 61)]
    assert all(net.skeleton[p] for p in ring)
    assert net.skeleton[ROW + 1:, 60].all()


def test_a_two_pixel_ring_off_a_junction_cluster_is_a_cycle_branch():
    """In the tables (no pruning), the ring's four-pixel path is a branch of kind
    ``cycle``, from the cluster's node to itself; only the one-pixel link between the
    two junction pixels is dropped as internal. Its corrected length is 0 (the polygon
    runs from the cluster centroid back to it), its pixel-step length 3 sqrt 2, and it
    adds two to the junction's degree.
    """
    net = build_network(lollipop(6), scale_px=S, prune=False, bridge=0.0)
    b = net.branches
    assert sorted(b["kind"]) == ["cycle", "junction-tip", "junction-tip"]
    cyc = b[b["kind"] == "cycle"].iloc[0]
    assert cyc["n_pixels"] == 4 and cyc["src"] == cyc["dst"]
    assert cyc["raw_length_px"] == pytest.approx(3 * np.sqrt(2))
    assert cyc["length_px"] == pytest.approx(0.0)
    j = net.nodes[net.nodes["kind"] == "junction"]
    assert len(j) == 1 and j["degree"].iloc[0] == 4
    # the centroid of (40, 60) and (39, 61)
    assert (j["row"].iloc[0], j["col"].iloc[0]) == (ROW - 0.5, 60.5)
    assert net.raw_length_px == pytest.approx(39 + 6 + 3 * np.sqrt(2), abs=1e-6)


# --- rethinning after drawing and wiping lines ----------------------------------------


CROSS_ROW = 70


def test_a_gap_bridged_onto_a_crack_is_thinned_where_it_joins():
    """A vertical crack from row 10 ends 10 px above a crack across at row 70; the gap
    line drawn down to it makes a T at (70, 60), whose centre thinning removes (a
    one-pixel line's junction is a Y: (69, 60) joined diagonally to (70, 59) and (70,
    61)). The network's skeleton is thinned again where lines were drawn: thinning
    it once more changes nothing.
    """
    sk = blank()
    sk[CROSS_ROW, :] = True
    sk[10:60, 60] = True
    assert (thin(sk) == sk).all()
    net = build_network(sk, scale_px=S, bridge=8.0)
    out = net.skeleton
    assert out[10:CROSS_ROW, 60].all()           # bridged
    np.testing.assert_array_equal(thin(out), out)
    assert not out[CROSS_ROW, 60]


def test_a_pruned_spur_leaves_no_corner_pixel():
    """A crack from the top frame edge down column 60 turns at (40, 60) to run left to
    the left frame edge; a 5-px spur leaves the corner diagonally, down and right.
    The spur goes, and with it the corner pixel it held: (39, 60) and (40, 59) touch
    diagonally, so (40, 60) is one pixel too many once the spur is wiped (a junction
    pixel: wiping keeps it, the thinning after the pruning removes it).
    """
    sk = blank()
    sk[:ROW, 60] = True
    sk[ROW, :61] = True
    for k in range(1, 6):
        sk[ROW + k, 60 + k] = True
    assert (thin(sk) == sk).all()
    net = pruned(sk)
    out = net.skeleton
    want = sk.copy()
    for k in range(1, 6):
        want[ROW + k, 60 + k] = False
    want[ROW, 60] = False
    np.testing.assert_array_equal(out, want)
    np.testing.assert_array_equal(thin(out), out)


def test_pruning_thins_again_only_around_what_it_removed():
    """A drawn T (a branch up from a crack across, to the top frame edge at column 30)
    is one pixel wide but not a Lee-thinned junction: thinning would take its centre
    (40, 30). Pruning a spur 60 px away thins again only the windows around the
    spur, as the module docstring says: the T stays as drawn, and the skeleton is
    the drawing less the spur, pixel for pixel.
    """
    sk = blank()
    sk[ROW, :] = True
    sk[:ROW, 30] = True             # to the top frame edge: kept
    sk[ROW + 1:ROW + 7, 90] = True  # a 6-px spur: pruned
    assert not thin(sk)[ROW, 30]
    net = pruned(sk)
    want = sk.copy()
    want[ROW + 1:ROW + 7, 90] = False
    np.testing.assert_array_equal(net.skeleton, want)


# --- the direction of a free end (_bridge_gaps) ---------------------------------------


def arch_with_feet(foot, cross_row, h=80, w=160):
    """An arch: a top along row 10 (columns 51..108), legs down columns 50 and 109 to row
    40, and mirrored feet drawn by ``foot(sk, sign, col)`` from the bottom of each leg;
    a crack across the frame at ``cross_row``. The arch is one path with two free
    ends, the left one first (skan starts a path at its lower pixel id)."""
    sk = np.zeros((h, w), bool)
    sk[10, 51:w - 51] = True
    sk[11:41, 50] = True
    sk[11:41, w - 51] = True
    foot(sk, -1, 50)
    foot(sk, +1, w - 51)
    sk[cross_row, :] = True
    assert (thin(sk) == sk).all()
    return sk


def test_a_hooked_end_is_continued_along_its_last_three_chords():
    """Each foot of the arch hooks outward: from the leg at (40, 50), one pixel
    diagonally to (41, 49), then 15 px along row 41 to a free tip at (41, 34) (mirrored
    on the right: (41, 125)). The crack across is at row 50.

    Along the last chord (8 px) the end points straight along the hook, left, and
    meets nothing within ``8 s = 24`` px. Along the last three chords (24 px back, at
    (32, 50)) it points (9, -16): the ray from the tip reaches the row above the crack,
    49, 15.5 px on (samples every half pixel), at column 34 - 15.5 * 16 / sqrt(337) =
    20.49, i.e. (49, 20), where the gap line ends; (49, 139) on the right. From four
    chords back ((24, 50), direction (17, -16)) it would end at (49, 27).
    """
    def hook(sk, sign, col):
        sk[41, col + sign * np.arange(1, 17)] = True

    sk = arch_with_feet(hook, 50)
    net = build_network(sk, scale_px=S, bridge=8.0)
    out = net.skeleton
    # one gap line per foot, each ending where the three-chord direction meets the
    # crack: the only pixels of row 49 on either side
    np.testing.assert_array_equal(np.flatnonzero(out[49, :80]), [20])
    np.testing.assert_array_equal(np.flatnonzero(out[49, 80:]) + 80, [159 - 20])
    assert out[42:50, :80].any(axis=1).all() and out[42:50, 80:].any(axis=1).all()
    assert net.branches["component"].nunique() == 1


def test_a_hooked_end_that_meets_the_crack_along_its_last_chord_is_bridged_once():
    """Each foot of the arch runs 8 px at 45 degrees, outward and down, from the bottom
    of its leg (40, 50) to a free tip at (48, 42) (mirrored: (48, 117)); the crack
    across is at row 60. The last chord (back to (40, 50)) points at the crack: the
    gap line runs on at 45 degrees to (59, 31), beside the crack, and that end is
    done. The direction over three chords ((24, 50) to the tip: (24, -8)) would meet
    the crack too, at (59, 38), but a bridged end is not continued a second time.
    """
    def diagonal(sk, sign, col):
        for k in range(1, 9):
            sk[40 + k, col + sign * k] = True

    sk = arch_with_feet(diagonal, 60)
    out = build_network(sk, scale_px=S, bridge=8.0).skeleton
    for k in range(1, 12):  # the line from (48, 42) to (59, 31), and its mirror
        assert out[48 + k, 42 - k] and out[48 + k, 117 + k]
    # and nothing else between the feet and the crack
    assert out[49:60].sum() == 2 * 11


def test_a_free_end_shorter_than_the_chord_points_along_the_whole_path():
    """A six-pixel piece, (30, 60) down to (34, 60) then one step to (35, 61), under a
    crack across at row 10; no pruning, so that the short piece stays. It is shorter
    than the chord (8 px), so its upper end points along the whole piece, from its
    other end (35, 61): (-5, -1). The ray meets row 11, beside the crack, 19 px on at
    column 60 - 19 / sqrt(26) = 56.3: the gap line ends at (11, 56), not at (11, 60)
    (straight up, as from the piece's second-to-last pixel (34, 60)).
    """
    sk = blank()
    sk[10, :] = True
    sk[30:35, 60] = True
    sk[35, 61] = True
    out = build_network(sk, scale_px=S, bridge=8.0, prune=False).skeleton
    np.testing.assert_array_equal(np.flatnonzero(out[11]), [56])
    assert out[11:30].any(axis=1).all()
    assert not out[11:26, 60].any()


# --- extensions to the outline (_measure) ---------------------------------------------


def test_an_extension_reaches_the_first_pixel_outside_the_packing():
    """A crack along row 40 from column 12 to 107 inside a packing of columns 8..111:
    both tips are within reach (4.5 px) of the outline and are extended to it. The
    line is drawn half a pixel past the exit point, so that it ends on the first pixel
    outside the packing, (40, 7) and (40, 112): the crack then touches the outline, and
    closes the clusters on either side of it.
    """
    pack = blank()
    pack[:, 8:112] = True
    sk = blank()
    sk[ROW, 12:108] = True
    out = build_network(sk, scale_px=S, bridge=0.0, packing=pack).skeleton
    np.testing.assert_array_equal(np.flatnonzero(out[ROW]), np.arange(7, 113))
    assert out.sum() == 113 - 7


@pytest.mark.parametrize("tip_col, extended", [(4, True), (5, False)])
def test_an_oblique_tip_is_extended_only_within_its_reach_and_two_pixels(tip_col, extended):
    """A straight crack at slope (4, -3) down to a tip near the left frame edge, in row
    40 and column 4 or 5 (4.5 or 5.5 px from the edge: within the 7 px reach, a
    boundary tip either way). Along its direction (0.8, -0.6) the edge is 4.5 / 0.6 =
    7.5 or 5.5 / 0.6 = 9.17 px away; the extension is looked for up to the reach + 2 =
    9 px, so the first tip is extended (by 7.625 px: quarter-pixel steps) and the second
    is not: running that obliquely, the crack is not taken to meet the edge there.
    """
    sk = blank()
    rr, cc = draw.line(ROW - 32, tip_col + 24, ROW, tip_col)
    sk[rr, cc] = True
    net = build_network(sk, scale_px=S, bridge=0.0)
    b = net.branches
    assert len(b) == 1
    assert b["extension_px"].iloc[0] == pytest.approx(7.625 if extended else 0.0)
    tip = net.nodes[(net.nodes["row"] == ROW) & (net.nodes["col"] == tip_col)]
    assert list(tip["kind"]) == ["boundary"]
    assert net.skeleton[ROW:, :tip_col].any() == extended


# --- the caps on the pruning rounds, and the faint rule's reference -------------------


def spur_tree(sk, root, lengths, stem):
    """A full binary tree up from ``root`` on a crack: a stem of ``stem`` px up, then at
    each fork two children, at 45 degrees up-left and up-right, of ``lengths[k]`` px.
    Sibling subtrees keep 6 px apart for lengths (24, 12, 6, 3)."""
    r, c = root
    sk[r - stem:r, c] = True
    tops = [(r - stem, c)]
    for n in lengths:
        nxt = []
        for r0, c0 in tops:
            for side in (-1, 1):
                for k in range(1, n + 1):
                    sk[r0 - k, c0 + side * k] = True
                nxt.append((r0 - n, c0 + side * n))
        tops = nxt
    return tops


def test_spur_pruning_stops_after_four_rounds():
    """A tree of spurs four forks deep (16 tips) on a crack across the frame, every
    root-to-tip path (5 px, then 24 + 12 + 6 + 3 px diagonally: 68.6 px) under the
    spur length (``spur=30``: 90 px). A fork of spurs keeps its longest tip, so each
    round strips one level of forks, and the fifth round -- which would take the last
    path, now a spur of a junction on the through crack -- is not run: pruning stops
    after four rounds (module docstring). One root-to-tip path stays.
    """
    sk = blank(w=160)
    sk[70, :] = True
    tips = spur_tree(sk, (70, 80), (24, 12, 6, 3), 5)
    net = build_network(sk, scale_px=S, bridge=0.0, spur=30.0)
    b = net.branches
    assert sorted(b["kind"]) == ["junction-tip"] * 3
    kept = [t for t in tips if net.skeleton[t]]
    assert len(kept) == 1
    assert net.length_px == pytest.approx(160 + 5 + 45 * np.sqrt(2), abs=2.0)


def test_faint_pruning_stops_after_three_rounds():
    """The same with faint branches: a faint tree three forks deep (8 tips; branches of
    24, 12 and 6 px, every one longer than the spur length ``spur=1``: 3 px, so that
    the spur pruning leaves them) on a strong crack. Faint pruning keeps the longest
    tip of a fork as spur pruning does, so it strips one level of forks a round, and
    runs three rounds: one faint root-to-tip path stays, where a fourth round would
    have removed it.
    """
    sk = blank(w=160)
    sk[70, :] = True
    tips = spur_tree(sk, (70, 80), (24, 12, 6), 5)
    contrast = np.where(sk, np.float32(0.2), np.float32(0.0))
    contrast[70, :] = 1.0  # the crack: 160 of 309 pixels, so the 90th percentile is 1
    net = build_network(sk, scale_px=S, bridge=0.0, spur=1.0, contrast=contrast,
                        faint=0.5)
    kept = [t for t in tips if net.skeleton[t]]
    assert len(kept) == 1
    assert net.length_px == pytest.approx(160 + 5 + 42 * np.sqrt(2), abs=2.0)
    # without the faint rule the whole tree stays
    full = build_network(sk, scale_px=S, bridge=0.0, spur=1.0)
    assert all(full.skeleton[t] for t in tips)


@pytest.mark.parametrize("faint, kept", [(0.337, True), (0.34, False)])
def test_the_faint_reference_is_the_90th_percentile_of_the_skeleton(faint, kept):
    """A crack across the frame whose contrast rises steadily along it, 1.00, 1.01, ...,
    2.19 (120 px), and a 31-px dead end up from it at contrast 0.69: 151 skeleton
    pixels. Sorted, the 90th percentile is the value at index 0.9 x 150 = 135: the 31
    dead-end values come first, so it is the crack's 105th, 2.04 (the 91st percentile
    would be 2.055). The dead end goes when 0.69 is below ``faint`` x 2.04: at faint
    0.34 (level 0.694), not at 0.337 (level 0.687).
    """
    sk = blank()
    sk[ROW, :] = True
    sk[ROW - 31:ROW, 60] = True
    contrast = np.zeros((H, W), np.float32)
    contrast[ROW, :] = 1.0 + 0.01 * np.arange(W)
    contrast[ROW - 31:ROW, 60] = 0.69
    net = build_network(sk, scale_px=S, bridge=0.0, contrast=contrast, faint=faint)
    assert net.skeleton[ROW - 31:ROW, 60].all() == kept
    assert net.length_px == pytest.approx(W + (31 if kept else 0), abs=ACROSS_TOL)
