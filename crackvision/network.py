"""The crack network: thinning, skeleton graph, spur pruning, junction merging, lengths.

Method
------
- **Thinning** by Lee's method (``skimage.morphology.skeletonize(method="lee")``,
  computed pixel for pixel alike by ``skeleton.thin``, faster): it keeps lines at
  every angle, where the default (Zhang) thinning erodes 45-degree lines.
- **Graph**: skan's path graph (paths between junction and tip pixels), built by
  ``skeleton.path_graph`` (the same graph, faster); after a pass removes or draws
  lines, only the windows around the change are thinned again (``skeleton.rethin``).
- **Breaks.** Before pruning, line ends are continued straight ahead by up to
  ``max(3, s/2)`` px to meet the network (a thin crack dipping below the threshold
  for a few pixels), so that pruning cannot eat the loose ends.
- **Spurs.** A path from a junction to a free tip is a spur, and is removed, when it
  is shorter than ``L_spur = max(spur * s, 3 * w_j)`` (``s`` the scale, i.e. the
  imaged bead radius; ``spur`` default 3; ``w_j`` the crack half width at its
  junction): bumps from pores along a crack edge and the corners of wide cracks make
  such spurs. Isolated pieces shorter than ``4 s`` are removed too. A tip is *not*
  free when it lies within ``2 w + 5`` px of the packing outline (or the frame edge;
  ``_reach``: 2 px of uninspected rim and 3 px for blur, scaled with the sampling):
  that is a crack meeting the boundary, kept whatever its length, and extended along
  its direction up to the outline (thinning retracts line ends by about a half width).
  A junction keeps at least two branches (its longest tip branch is spared), so a
  crack that ends freely is not eaten back spur by spur. Pruning is repeated until
  nothing changes (at most 4 rounds).
- **Gaps.** A crack that fades leaves a free end pointing at the crack it joins: each
  free end is continued straight ahead (direction of its last ``chord`` pixels) and,
  if within ``bridge * s`` px (default 8 s) it meets the network or the outline, the
  gap is drawn in as crack -- but only where at least ``BRIDGE_FRACTION`` (0.6) of the
  line runs over gap-like pixels (crack contrast above 0.15 of the threshold,
  analysis.py). A crack that really ends inside an intact cluster stays a dead end;
  a straight line through beads is no crack.
- **Faint branches and loose pieces.** Free-ended branches whose median contrast is
  under ``faint`` (0.5, analysis.py) of the open cracks' (90th percentile of the
  skeleton) are removed: rows of enlarged pores between touching beads, joined by
  blur into faint wiggly lines (at most 3 rounds: removing one can free the next).
  Loose pieces with both ends free shorter than ``LOOSE`` (8) bead radii are removed
  too.
- **Junction clusters.** Adjacent junction pixels are merged into one node at their
  centroid; every path that ends in the cluster is measured to that centroid, and the
  links inside the cluster are dropped.
- **Length.** Summing pixel steps (1 or sqrt 2) along a digital path overestimates
  the length of a line at angle ``theta`` by ``cos(theta) + (sqrt(2)-1) sin(theta) - 1``
  (up to 8 %, about 5 % on average). Instead each path is measured as the polygon
  through every ``chord``-th pixel and its end points: the staircase
  error then falls as ``1/chord**2`` (well under 1 %), while the chord error on a
  curve of radius ``R`` is ``chord**2 / (24 R**2)`` (0.1 % at ``R = 30`` px).
  The chord is 8 px up to 8 px per bead radius and one bead radius above
  (``CHORD * pixel_scale(s)``, segment.py): a crack between beads wiggles at the bead
  scale, and a chord fixed in pixels follows wiggles of half a bead radius at 16 px
  that it cuts across at 8 px (+3 to +6 % of L_c on the loop sets at 16 px).
- **Pixel-level margins** (how far a crack end may stop short of the outline) scale
  the same way, as the ring inside the outline where cracks are looked for does.
"""

from __future__ import annotations

import dataclasses

import cv2
import numba
import numpy as np
import pandas as pd
from scipy import sparse
from scipy.sparse import csgraph
from skimage import draw

from .segment import INNER_PX, pixel_scale
from .skeleton import path_graph, rethin, thin

#: Polygon chord of the length estimator [px] up to 8 px per bead radius (then one bead
#: radius; see the module docstring).
CHORD = 8
#: Least fraction of a bridging line on gap-like pixels (see ``build_network``).
BRIDGE_FRACTION = 0.6
#: Loose pieces (both ends free) shorter than this many bead radii are removed.
LOOSE = 8.0


@dataclasses.dataclass
class Network:
    """A crack network in pixel units.

    Attributes
    ----------
    skeleton : (H, W) ndarray of bool
        One-pixel-wide crack centre lines, after pruning, with the boundary
        extensions drawn in.
    branches : pandas.DataFrame
        One row per branch: ``src``, ``dst`` (node ids), ``length_px`` (corrected
        length), ``raw_length_px`` (pixel-step sum), ``n_pixels``, ``kind``
        (``"junction-junction"``, ``"junction-tip"``, ``"tip-tip"``, ``"cycle"``),
        ``extension_px`` (added to reach the outline), ``width_px`` (mean full crack
        width along the branch), ``component``.
    nodes : pandas.DataFrame
        One row per node: ``row``, ``col`` [px], ``degree``, ``kind`` (``"junction"``,
        ``"tip"``, ``"boundary"``).
    """

    skeleton: np.ndarray
    branches: pd.DataFrame
    nodes: pd.DataFrame
    #: (H, W) float32: crack half width [px] and distance to the outline [px], kept
    #: for the cluster separators (analysis.py).
    half_width: np.ndarray | None = dataclasses.field(default=None, repr=False)
    to_edge: np.ndarray | None = dataclasses.field(default=None, repr=False)

    @property
    def length_px(self) -> float:
        """Total corrected length of the interior cracks [px]."""
        return float(self.branches["length_px"].sum()) if len(self.branches) else 0.0

    @property
    def raw_length_px(self) -> float:
        """Uncorrected pixel-step length, for comparison [px]."""
        return float(self.branches["raw_length_px"].sum()) if len(self.branches) else 0.0


def build_network(skeleton, *, crack_mask=None, packing=None, scale_px: float = 3.0,
                  spur: float = 3.0, bridge: float = 8.0, chord: int | None = None,
                  prune: bool = True, dead_ends: bool = True, gap_like=None,
                  contrast=None, faint: float = 0.0) -> Network:
    """Graph, pruning and corrected lengths of a skeleton.

    Parameters
    ----------
    skeleton : (H, W) array_like of bool
        One-pixel-wide lines (e.g. from :func:`thin`).
    crack_mask : (H, W) array_like of bool, optional
        The crack pixels the skeleton came from (gives local widths); default the
        skeleton itself.
    packing : (H, W) array_like of bool, optional
        The packing region; its outline (and the frame edge) is where cracks may end.
        Default: the whole frame.
    scale_px : float
        Scale ``s`` (imaged bead radius) [px].
    spur : float
        Spur length threshold in units of ``s``.
    chord : int, optional
        Pixels between the polygon vertices of the length estimator; default
        ``CHORD * pixel_scale(scale_px)`` (8 px up to 8 px per bead radius, one bead
        radius above).
    bridge : float
        Longest gap bridged ahead of a free crack end, in units of ``s`` (0: none).
    dead_ends : bool
        Keep cracks that end freely inside the packing (default). False removes them
        after gap bridging, keeping only lines that separate clusters (with the
        outline): the definition of the renderer's truth, and less sensitive to faint,
        partly detected cracks.
    prune : bool
        Whether to remove spurs and small isolated pieces.
    gap_like : (H, W) array_like of bool, optional
        Pixels that look like a (possibly faint) crack. When given, a gap is bridged
        only where most of the bridging line runs over such pixels, so that a crack
        that ends inside an intact cluster stays a dead end.
    contrast : (H, W) array_like of float, optional
        Crack contrast of each pixel; with ``faint > 0``, free-ended branches (dead ends
        and loose pieces) whose median contrast is below ``faint`` times the median over
        the whole network are removed: rows of pores between touching beads, joined
        by blur into faint wiggly lines, are not cracks.
    faint : float
        See ``contrast`` (0: keep every branch).

    Returns
    -------
    Network
    """
    k = pixel_scale(scale_px)
    if chord is None:
        chord = int(round(CHORD * k))
    if gap_like is not None:
        gap_like = np.asarray(gap_like, bool)
    sk = np.asarray(skeleton, bool).copy()
    shape = sk.shape
    crack = sk if crack_mask is None else np.asarray(crack_mask, bool)
    pack = np.ones(shape, bool) if packing is None else np.asarray(packing, bool)
    # Half width of the crack at each pixel, and distance to the outline/frame edge.
    half_w = _edt(crack)
    to_edge = _edt(np.pad(pack, 1, constant_values=False))[1:-1, 1:-1] - 0.5
    margin = _MARGIN_PX * k  # see _reach
    graph = _LastGraph()

    if prune and sk.any():
        # Short breaks first, before pruning can eat the loose ends.
        sk = _bridge_gaps(graph(sk), sk, half_w, to_edge, pack,
                          max_gap=max(3.0, 0.5 * scale_px), chord=chord, gap_like=gap_like,
                          margin=margin)
    sk = _prune(sk, half_w, to_edge, spur_px=spur * scale_px, piece_px=4 * scale_px,
                loose_px=LOOSE * scale_px, rounds=4 if prune else 0, margin=margin, graph=graph)
    if bridge > 0 and sk.any():
        sk = _bridge_gaps(graph(sk), sk, half_w, to_edge, pack,
                          max_gap=bridge * scale_px, chord=chord,
                          gap_like=gap_like, margin=margin)
    if prune and contrast is not None and faint > 0 and sk.any():
        contrast = np.asarray(contrast, np.float32)
        ref = float(np.percentile(contrast[sk], 90))
        sk = _drop_faint(sk, contrast, half_w, to_edge, level=faint * ref, margin=margin,
                         graph=graph)
    if not dead_ends and sk.any():
        sk = _prune(sk, half_w, to_edge, spur_px=np.inf, piece_px=np.inf, rounds=50,
                    margin=margin, graph=graph)
    if not sk.any():
        return _empty(shape)
    skel = graph(sk)
    net = _measure(skel, sk, half_w, to_edge, pack, chord, margin=margin)
    net.half_width, net.to_edge = half_w, to_edge
    return net


class _LastGraph:
    """``path_graph`` that keeps the last skeleton's graph.

    Consecutive passes often see the same skeleton (a pruning round or gap pass that
    changed nothing hands it on as it was), and a build costs tens of milliseconds on
    a 16-megapixel image where the comparison costs a few. The graphs are only read.
    """

    def __init__(self):
        self._sk, self._graph = None, None

    def __call__(self, sk):
        if self._sk is None or not np.array_equal(self._sk, sk):
            self._sk, self._graph = sk.copy(), path_graph(sk)
        return self._graph


def _prune_rounds(sk, half_w, to_edge, *, rounds, choose, margin, graph=path_graph):
    """Repeatedly remove the skeleton paths that ``choose(skel, info)`` flags.

    Each round takes the path graph of the skeleton as it now stands (``graph``:
    built afresh, or kept from the pass before when the skeleton is unchanged), since
    removing a branch can turn its neighbour into a new spur. Stops when nothing is flagged or after ``rounds`` rounds; a junction
    pixel left with one neighbour is a 1-pixel stub, removed by the final rethinning.
    """
    start = sk
    for _ in range(rounds):
        if not sk.any():
            break
        skel = graph(sk)
        drop = choose(skel, _paths(skel, half_w, to_edge, margin))
        if not drop.any():
            break
        sk = _wipe_paths(sk, skel, drop)
    return rethin(sk, sk != start) if sk is not start else sk


def _prune(sk, half_w, to_edge, *, spur_px, piece_px, rounds, loose_px=0.0, margin,
           graph=path_graph):
    """Remove free-ended branches shorter than ``max(spur_px, 3 w_j)`` and isolated
    pieces with a free end shorter than ``piece_px``, repeating up to ``rounds`` times."""

    def choose(skel, info):
        l_spur = np.maximum(spur_px, 3 * info["w_junction"])
        drop = (info["tips"] == 1) & (info["free_tips"] == 1) & (info["raw"] < l_spur)
        drop = _keep_continuation(skel, drop, info["raw"])
        comp_len = np.bincount(info["comp"], weights=info["raw"])
        drop |= ((info["tips"] == 2) & (info["free_tips"] >= 1)
                 & (comp_len[info["comp"]] < piece_px))
        drop |= ((info["tips"] == 2) & (info["free_tips"] == 2)
                 & (comp_len[info["comp"]] < loose_px))
        return drop

    return _prune_rounds(sk, half_w, to_edge, rounds=rounds, choose=choose, margin=margin,
                         graph=graph)


def _drop_faint(sk, contrast, half_w, to_edge, *, level, rounds=3, margin, graph=path_graph):
    """Remove free-ended branches much fainter than the network (see ``build_network``)."""

    def choose(skel, info):
        indptr, idx = skel.paths.indptr, skel.paths.indices
        rc = np.round(skel.coordinates[idx]).astype(int)
        v = contrast[rc[:, 0], rc[:, 1]]
        med = _path_median(indptr, v)
        drop = (info["free_tips"] >= 1) & (med < level)
        return _keep_continuation(skel, drop & (info["tips"] == 1), info["raw"]) | (
            drop & (info["tips"] == 2))

    return _prune_rounds(sk, half_w, to_edge, rounds=rounds, choose=choose, margin=margin,
                         graph=graph)


def _path_median(indptr, v):
    """Median of ``v`` over each path (``v`` listed path by path, ``indptr`` as in
    CSR), as ``np.median`` per path gives it: one sort for all paths."""
    n = np.diff(indptr)
    pid = np.repeat(np.arange(n.size), n)
    sv = v[np.lexsort((v, pid))]
    lo, hi = indptr[:-1] + (n - 1) // 2, indptr[:-1] + n // 2
    return (sv[lo] + sv[hi]) / v.dtype.type(2)


def _wipe_paths(sk, skel, drop):
    """Copy of ``sk`` without the paths of ``skel`` flagged in ``drop``; junction pixels stay."""
    wipe = np.concatenate([skel.path(i) for i in np.flatnonzero(drop)])
    wipe = wipe[skel.degrees[wipe] <= 2]
    rc = np.round(skel.coordinates[wipe]).astype(int)
    sk = sk.copy()
    sk[rc[:, 0], rc[:, 1]] = False
    return sk


def _junction_labels(skel):
    """8-connected groups of junction pixels (degree >= 3): ``(n, labels)`` with
    ``labels`` per pixel id, 0 off junctions and 1..n numbered as
    ``cv2.connectedComponents`` numbers them on the junction image (tested); found
    among the junction pixels alone, not over the whole frame."""
    deg = skel.degrees
    labels = np.zeros(deg.size, np.int32)
    jn = np.flatnonzero(deg >= 3)
    if jn.size == 0:
        return 0, labels
    h, w = skel.skeleton_shape
    ic = np.round(skel.coordinates[jn]).astype(np.int64)
    key = ic[:, 0] * w + ic[:, 1]
    order = np.argsort(key, kind="stable")
    skey = key[order]
    a, b = [], []
    for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):  # each neighbour pair once
        ok = (ic[:, 1] + dc >= 0) & (ic[:, 1] + dc < w)
        nk = key + dr * w + dc
        pos = np.minimum(np.searchsorted(skey, nk), skey.size - 1)
        hit = ok & (skey[pos] == nk)
        a.append(np.flatnonzero(hit))
        b.append(order[pos[hit]])
    a, b = np.concatenate(a), np.concatenate(b)
    adj = sparse.coo_matrix((np.ones(a.size, np.int8), (a, b)), shape=(jn.size, jn.size))
    n, comp = csgraph.connected_components(adj, directed=False)
    # cv2's 8-connected labelling scans 2 x 2 blocks: a group is numbered by the first
    # block of it in raster order
    first = np.full(n, np.iinfo(np.int64).max)
    np.minimum.at(first, comp, (ic[:, 0] // 2) * w + ic[:, 1] // 2)
    rank = np.empty(n, np.int32)
    rank[np.argsort(first, kind="stable")] = np.arange(1, n + 1, dtype=np.int32)
    labels[jn] = rank[comp]
    return n, labels


def _keep_continuation(skel, drop, length):
    """Never strip a junction of all but one branch: keep its longest tip branch.

    A junction whose short tip branches are all spurs would otherwise become a tip,
    and a crack that ends freely would be eaten back, spur by spur, round after
    round. At most ``branches - 2`` branches are removed at one junction (a cluster of
    adjacent junction pixels counts as one), the longest tip branch being kept.
    """
    cand = np.flatnonzero(drop)
    if cand.size == 0:
        return drop
    indptr, idx = skel.paths.indptr, skel.paths.indices
    src, dst = idx[indptr[:-1]], idx[indptr[1:] - 1]
    deg = skel.degrees
    _, jlab = _junction_labels(skel)
    cs, cd = jlab[src], jlab[dst]
    n_per = np.diff(indptr)
    internal = (cs == cd) & (cs > 0) & (n_per <= 3)
    ends = np.concatenate([cs[~internal], cd[~internal]])
    branches = np.bincount(ends[ends > 0], minlength=int(jlab.max()) + 1)
    junction = np.where(deg[src[cand]] == 1, cd[cand], cs[cand])
    out = drop.copy()
    order = np.lexsort((-length[cand], junction))
    cand, junction = cand[order], junction[order]
    starts = np.flatnonzero(np.r_[True, junction[1:] != junction[:-1]])
    for a, b in zip(starts, np.r_[starts[1:], cand.size]):
        j = junction[a]
        if j > 0 and branches[j] - (b - a) < 2:
            out[cand[a]] = False  # the longest: the end of a real crack
    return out


def _bridge_gaps(skel, sk, half_w, to_edge, pack, *, max_gap, chord, gap_like=None,
                 min_fraction=BRIDGE_FRACTION, margin):
    """Continue each free crack end straight ahead until it meets the network.

    A crack that fades (thin, faint, or broken by noise) leaves a free end pointing
    at the crack it would join. The end's direction is that of its last ``chord``
    pixels; if, within ``max_gap`` px along it, the ray meets another part of the
    network or leaves the packing, the gap is drawn in as crack. Ends that meet
    nothing stay free.
    """
    indptr, idx = skel.paths.indptr, skel.paths.indices
    deg = skel.degrees
    coords = skel.coordinates.astype(float)
    ic = np.round(coords).astype(int)
    reach = _reach(_path_max(skel, half_w), margin)
    # Thicken the targets by one pixel so a ray cannot slip between diagonal pixels.
    target = cv2.dilate(sk.view(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    out = sk.copy()
    t = np.arange(0.5, max_gap + 0.5, 0.5)
    # Only paths with a free end can be continued: pick them first.
    ends_at = np.stack([idx[indptr[:-1]], idx[indptr[1:] - 1]])
    free = (deg[ends_at] == 1) & (to_edge[ic[ends_at, 0], ic[ends_at, 1]] > reach)
    cand = np.flatnonzero(free.any(axis=0) & (np.diff(indptr) >= 3))
    # For each candidate path, its two ends, each with the direction over the last
    # `chord` pixels and then over three times as many (an end that hooks, e.g. into
    # a bead rim, points astray at first); the first network or outside pixel ahead
    # of each is found for all at once (_first_hits), then tried in this order.
    ends = []
    for p in cand:
        path = idx[indptr[p]:indptr[p + 1]]
        n = path.size - 1
        ends += [(p, path[0], path[min(k, n)]) for k in (chord, 3 * chord)]
        ends += [(p, path[-1], path[-1 - min(k, n)]) for k in (chord, 3 * chord)]
    if not ends:
        return out
    ends = np.array(ends, np.int64)
    hits = _first_hits(coords, ends[:, 1], ends[:, 2], t, target, pack)
    done = set()
    for (p, tip, _), (hr, hc) in zip(ends, hits):
        if (p, tip) in done or deg[tip] != 1 or to_edge[ic[tip, 0], ic[tip, 1]] <= reach[p]:
            continue
        if hr < 0:
            continue
        rr, cc = draw.line(ic[tip, 0], ic[tip, 1], hr, hc)
        ok = pack[rr, cc]
        if gap_like is not None and ok.sum() > 4:
            # The line must run along gap-like pixels, not through beads.
            if gap_like[rr[ok], cc[ok]].mean() < min_fraction:
                continue
        out[rr[ok], cc[ok]] = True
        done.add((p, tip))
    return rethin(out, out & ~sk) if out is not sk else out


def _edt(mask):
    m = np.ascontiguousarray(mask, np.uint8)
    return cv2.distanceTransform(m, cv2.DIST_L2, 5)


@numba.njit(cache=True, nogil=True)
def _first_hits(coords, tips, backs, t, target, pack):
    """First pixel ahead of each free end that is network or outside the packing.

    The ray from ``coords[tip]`` along the unit direction from ``coords[back]`` is
    sampled at the distances ``t`` and rounded to pixels; samples off the frame are
    skipped, and the end's own pixels (within 2.5 px) are not a hit. Returns (n, 2)
    int64 (row, column), -1 where nothing is hit or the direction is undefined.
    (The loop it replaces, numpy per end, is kept as _first_hits_reference.)
    """
    h, w = pack.shape
    out = np.full((tips.size, 2), -1, np.int64)
    for i in range(tips.size):
        tr, tc = coords[tips[i], 0], coords[tips[i], 1]
        d0, d1 = tr - coords[backs[i], 0], tc - coords[backs[i], 1]
        nd = np.hypot(d0, d1)
        if nd == 0:
            continue
        d0, d1 = d0 / nd, d1 / nd
        for j in range(t.size):
            r = np.int64(np.rint(tr + t[j] * d0))
            c = np.int64(np.rint(tc + t[j] * d1))
            if r < 0 or r >= h or c < 0 or c >= w:
                continue
            own = np.hypot(r - tr, c - tc) < 2.5
            if (target[r, c] and not own) or not pack[r, c]:
                out[i, 0], out[i, 1] = r, c
                break
    return out


def _first_hits_reference(coords, tips, backs, t, target, pack):
    """:func:`_first_hits` with numpy, one end at a time (the slow reference)."""
    h, w = pack.shape
    out = np.full((len(tips), 2), -1, np.int64)
    for i, (tip, back) in enumerate(zip(tips, backs)):
        d = coords[tip] - coords[back]
        nd = np.hypot(*d)
        if nd == 0:
            continue
        d = d / nd
        q = coords[tip][None, :] + t[:, None] * d[None, :]
        r = np.round(q[:, 0]).astype(int)
        c = np.round(q[:, 1]).astype(int)
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        r, c = r[inside], c[inside]
        own = np.hypot(r - coords[tip, 0], c - coords[tip, 1]) < 2.5
        k = np.flatnonzero((target[r, c] & ~own) | ~pack[r, c])
        if k.size:
            out[i] = r[k[0]], c[k[0]]
    return out


def _path_max(skel, values):
    """Maximum of ``values`` over the pixels of each path, shape (n_paths,)."""
    indptr, idx = skel.paths.indptr, skel.paths.indices
    ic = np.round(skel.coordinates[idx]).astype(int)
    v = values[ic[:, 0], ic[:, 1]]
    return np.maximum.reduceat(v, indptr[:-1]) if v.size else np.zeros(skel.n_paths)


#: Margin of :func:`_reach` at the reference sampling [px]: the ring inside the outline
#: where no crack is looked for (segment.py) and 3 px more for blur.
_MARGIN_PX = INNER_PX + 3.0


def _reach(half_width, margin):
    """How far a crack end may stop short of the outline and still meet it [px].

    Thinning retracts an end by about the crack half width, and cracks are looked
    for ``INNER_PX`` (2 px) inside the outline (segment.py); 3 px more allow for blur.
    Both are pixel-level lengths, so ``margin`` is ``_MARGIN_PX`` (5 px) times
    ``pixel_scale(s)``, like the ring itself.
    """
    return 2 * half_width + margin


def _paths(skel, half_w, to_edge, margin):
    """Per-path end-point facts used for pruning."""
    indptr, idx = skel.paths.indptr, skel.paths.indices
    src, dst = idx[indptr[:-1]], idx[indptr[1:] - 1]
    deg = skel.degrees
    coords = np.round(skel.coordinates).astype(int)

    hw = _path_max(skel, half_w)

    def at_edge(node):
        return to_edge[coords[node, 0], coords[node, 1]] <= _reach(hw, margin)

    tip_s, tip_d = deg[src] == 1, deg[dst] == 1
    free_s, free_d = tip_s & ~at_edge(src), tip_d & ~at_edge(dst)
    wj = np.where(tip_s, half_w[coords[dst, 0], coords[dst, 1]],
                  half_w[coords[src, 0], coords[src, 1]])
    from scipy.sparse import csgraph

    _, comp_of_node = csgraph.connected_components(skel.graph, directed=False)
    return {
        "tips": tip_s.astype(int) + tip_d.astype(int),
        "free_tips": free_s.astype(int) + free_d.astype(int),
        "w_junction": wj,
        "raw": skel.path_lengths(),
        "comp": comp_of_node[src],
    }


def _measure(skel, sk, half_w, to_edge, pack, chord, *, margin):
    """Branch and node tables with corrected lengths (see module docstring)."""
    indptr, idx = skel.paths.indptr, skel.paths.indices
    n_paths = skel.n_paths
    n_per = np.diff(indptr)
    deg = skel.degrees
    coords = skel.coordinates.astype(float)
    icoords = np.round(coords).astype(int)

    # Junction clusters: 8-connected groups of junction pixels, one node each.
    # (every pixel id counts, 0 included: skan's old 1-based ids once made a filter of
    # id 0 necessary, and with 0-based ids it dropped a junction at the first pixel)
    n_j, jlab = _junction_labels(skel)
    if n_j:
        jn = np.flatnonzero(jlab)
        jn = jn[np.lexsort((icoords[jn, 1], icoords[jn, 0]))]  # raster order
        rr, cc, lab = icoords[jn, 0], icoords[jn, 1], jlab[jn]
        cnt = np.bincount(lab, minlength=n_j + 1)[1:]
        cen = np.column_stack([np.bincount(lab, rr, n_j + 1)[1:], np.bincount(lab, cc, n_j + 1)[1:]])
        cen /= cnt[:, None]
    else:
        cen = np.zeros((0, 2))

    src, dst = idx[indptr[:-1]], idx[indptr[1:] - 1]

    def node_of(node):
        """Node id: junction cluster (0..n_j-1) or n_j + pixel id for a tip."""
        j = jlab[node]
        return np.where(j > 0, j - 1, n_j + node)

    nsrc, ndst = node_of(src), node_of(dst)
    pts = coords[idx].copy()
    first, last = indptr[:-1], indptr[1:] - 1
    js, jd = jlab[src], jlab[dst]
    pts[first[js > 0]] = cen[js[js > 0] - 1]
    pts[last[jd > 0]] = cen[jd[jd > 0] - 1]

    # Tips at the outline: extend along the local direction up to the outline.
    ext = np.zeros(n_paths)
    ext_lines = []
    reach = _reach(_path_max(skel, half_w), margin)
    for end, other_end, sign in ((src, first, +1), (dst, last, -1)):
        tip = deg[end] == 1
        r, c = icoords[end, 0], icoords[end, 1]
        near = tip & (to_edge[r, c] <= reach)
        for p in np.flatnonzero(near):
            k = min(chord, n_per[p] - 1)
            if k < 1:
                continue
            a = pts[other_end[p]]
            b = pts[other_end[p] + sign * k]
            d = a - b
            nd = np.hypot(*d)
            if nd == 0:
                continue
            d /= nd
            t_exit = _exit_distance(a, d, pack, max_t=reach[p] + 2)
            if t_exit is not None:
                ext[p] += t_exit
                ext_lines.append((a, a + d * (t_exit + 0.5)))

    # Corrected length: polygon through every `chord`-th pixel and the end points.
    pos = np.arange(idx.size) - np.repeat(indptr[:-1], n_per)
    keep = (pos % chord == 0) | (pos == np.repeat(n_per - 1, n_per))
    pid = np.repeat(np.arange(n_paths), n_per)[keep]
    kp = pts[keep]
    seg = np.hypot(*np.diff(kp, axis=0).T)
    same = pid[1:] == pid[:-1]
    length = np.bincount(pid[1:][same], weights=seg[same], minlength=n_paths) + ext
    raw = skel.path_lengths()
    width = np.bincount(np.repeat(np.arange(n_paths), n_per),
                        weights=2 * half_w[icoords[idx, 0], icoords[idx, 1]],
                        minlength=n_paths) / np.maximum(n_per, 1)

    kinds = np.full(n_paths, "junction-junction", dtype=object)
    tip_s, tip_d = deg[src] == 1, deg[dst] == 1
    kinds[tip_s ^ tip_d] = "junction-tip"
    kinds[tip_s & tip_d] = "tip-tip"
    kinds[(nsrc == ndst) & ~(tip_s & tip_d)] = "cycle"
    # Links inside one junction cluster carry no length of their own.
    internal = (nsrc == ndst) & (n_per <= 3) & (js > 0)
    from scipy.sparse import csgraph

    _, comp = csgraph.connected_components(skel.graph, directed=False)
    branches = pd.DataFrame({
        "src": nsrc, "dst": ndst, "length_px": length, "raw_length_px": raw,
        "n_pixels": n_per, "kind": kinds, "extension_px": ext, "width_px": width,
        "component": comp[src],
    })[~internal].reset_index(drop=True)

    # Nodes: junction clusters first, then tips.
    tip_nodes = np.unique(np.concatenate([src[tip_s], dst[tip_d]]))
    used = set(np.concatenate([branches["src"], branches["dst"]]).tolist()) if len(branches) else set()
    node_rows = []
    for j in range(n_j):
        if j in used:
            node_rows.append((j, cen[j, 0], cen[j, 1], "junction"))
    boundary_tips = set()
    for end in (src, dst):
        on = (deg[end] == 1) & (to_edge[icoords[end, 0], icoords[end, 1]] <= reach)
        boundary_tips.update(end[on].tolist())
    for t in tip_nodes:
        kind = "boundary" if t in boundary_tips else "tip"
        node_rows.append((n_j + t, coords[t, 0], coords[t, 1], kind))
    nodes = pd.DataFrame(node_rows, columns=["node", "row", "col", "kind"]).set_index("node")
    if len(branches):
        deg_n = pd.concat([branches["src"], branches["dst"]]).value_counts()
        nodes["degree"] = deg_n.reindex(nodes.index).fillna(0).astype(int)
    else:
        nodes["degree"] = 0

    out = sk.copy()
    for a, b in ext_lines:
        rr, cc = draw.line(int(round(a[0])), int(round(a[1])), int(round(b[0])), int(round(b[1])))
        ok = (rr >= 0) & (rr < sk.shape[0]) & (cc >= 0) & (cc < sk.shape[1])
        out[rr[ok], cc[ok]] = True
    return Network(skeleton=out, branches=branches, nodes=nodes)


def _exit_distance(a, d, pack, *, max_t, step=0.25):
    """Distance from ``a`` along unit ``d`` to the edge of ``pack`` (or the frame)."""
    t = np.arange(0, max_t + step, step)
    p = a[None, :] + t[:, None] * d[None, :]
    h, w = pack.shape
    r = np.clip(np.round(p[:, 0]).astype(int), 0, h - 1)
    c = np.clip(np.round(p[:, 1]).astype(int), 0, w - 1)
    outside = (p[:, 0] < -0.5) | (p[:, 0] > h - 0.5) | (p[:, 1] < -0.5) | (p[:, 1] > w - 0.5)
    inb = ~outside
    outside[inb] |= ~pack[r[inb], c[inb]]
    hit = np.flatnonzero(outside)
    if hit.size == 0:
        return None
    i = hit[0]
    if i == 0:
        return 0.0
    return float(t[i] - step / 2)


def _empty(shape) -> Network:
    b = pd.DataFrame({"src": [], "dst": [], "length_px": [], "raw_length_px": [], "n_pixels": [],
                      "kind": [], "extension_px": [], "width_px": [], "component": []})
    n = pd.DataFrame({"row": [], "col": [], "kind": [], "degree": []})
    return Network(skeleton=np.zeros(shape, bool), branches=b, nodes=n)
