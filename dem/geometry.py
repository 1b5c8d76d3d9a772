"""Packing geometry of a state: triangulation, outline, crack network and their lengths.

:func:`crack_geometry` is used by :func:`dem.crack_size.crack_network` (``N_crack`` of
every result) and by :func:`dem.render` (the image's ground truth). No plotting here,
so a simulation never loads matplotlib. All lengths are in the state's own units
(whatever ``positions`` and ``radii`` are in); the renderer converts.

Definitions (documented for users in :mod:`dem.rendering` and DEVELOPERS.md)
------------------------------------------------------------------------
*Packing outline*: take the regular (power-weighted Delaunay) triangulation of the bead
centres, keep the triangles whose three edges all have a surface gap
``d - r_i - r_j <= bridge_gap``, fill holes, and offset the boundary of that region
outward by each bead's radius: straight tangent segments between successive boundary
beads, arcs around convex corners. So the outline hugs the outer beads, spans the
crack mouths narrower than ``bridge_gap`` and the pores between boundary beads.

*Cracked pairs*: an edge of the triangulation is cracked when its two beads lie in
different clusters, or are more than ``crack_hops`` intact bonds apart with a broken
bond between them (see :func:`crack_geometry`).

*Crack network* (interior, the truth): the power-diagram edges dual to cracked edges,
clipped to the outline (hull edges send rays outward). For equal beads this is the
exact medial axis of the bead-free gap between the crack faces, which a thinned
binary image approximates; it zig-zags at the bead scale.

*Centre line* (diagnostic): in every triangle with two cracked edges the crack runs
between the middles of the surface gaps of those edges; a triangle with three is a
junction (the middles joined at its centroid); one cracked edge is a crack tip. Where it
meets the outer boundary loop it runs straight out to the outline. A crack along a
lattice row is a straight line here.

*Total crack length* ``L_c`` = interior + boundary (outline length), the quantity the
paper measures on its thinned images (crack network including the packing outline).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import ConvexHull, QhullError

ARC_STEP = np.pi / 90.0  # outline arcs sampled every 2 degrees: perimeter error < 1e-4
# Largest perimeter / (2 pi sqrt(area/pi)) accepted for the outline before its bridge is
# widened (a lattice disk's outline is about 1.03; a hexagon's 1.05).
MAX_ROUNDNESS = 1.2


# --------------------------------------------------------------------------- polygons

@njit(cache=True, inline="always")
def _flips(poly, e, tx, ty):  # pragma: no cover - compiled
    # Whether edge e of the closed polygon crosses the ray from (tx, ty) towards +x.
    k = poly.shape[0]
    x0, y0 = poly[e, 0], poly[e, 1]
    x1, y1 = poly[(e + 1) % k, 0], poly[(e + 1) % k, 1]
    above0, above1 = y0 >= ty, y1 >= ty
    return above0 != above1 and (((y1 - ty) * (x0 - x1) >= (x1 - tx) * (y0 - y1)) == above1)


@njit(cache=True)
def _crossing_parity(points, poly, inside):  # pragma: no cover - compiled
    # Even-odd rule with a ray towards +x. The same comparisons, in the same floating-
    # point operations, as matplotlib's Path.contains_points (which this replaces, so
    # that dem needs no plotting library): points on an edge fall the same way.
    k = poly.shape[0]
    for i in range(points.shape[0]):
        tx, ty = points[i, 0], points[i, 1]
        flag = False
        for e in range(k):
            if _flips(poly, e, tx, ty):
                flag = not flag
        inside[i] = flag


@njit(cache=True)
def _crossing_parity_binned(points, poly, inside):  # pragma: no cover - compiled
    # _crossing_parity with the edges sorted into horizontal slabs. An edge can flip a
    # point's parity only if exactly one end is at or above the point's y, i.e. if the
    # point's y lies in (y_low, y_high] of the edge; an edge is listed in every slab
    # its y-range touches (the slab of a y is monotone in y), so each point meets every
    # edge that can flip it, in the same floating-point test: the same parity.
    k = poly.shape[0]
    y_lo, y_hi = poly[:, 1].min(), poly[:, 1].max()
    n_slabs = max(1, k // 2)
    scale = n_slabs / (y_hi - y_lo) if y_hi > y_lo else 0.0
    if not np.isfinite(scale):  # a subnormal height: one slab
        scale = 0.0
    first = np.empty(k, dtype=np.int64)
    last = np.empty(k, dtype=np.int64)
    count = np.zeros(n_slabs + 1, dtype=np.int64)
    for e in range(k):
        ya, yb = poly[e, 1], poly[(e + 1) % k, 1]
        first[e] = min(int((min(ya, yb) - y_lo) * scale), n_slabs - 1)
        last[e] = min(int((max(ya, yb) - y_lo) * scale), n_slabs - 1)
        for b in range(first[e], last[e] + 1):
            count[b + 1] += 1
    for b in range(n_slabs):
        count[b + 1] += count[b]
    fill = count[:-1].copy()
    slab_edges = np.empty(count[-1], dtype=np.int64)
    for e in range(k):
        for b in range(first[e], last[e] + 1):
            slab_edges[fill[b]] = e
            fill[b] += 1
    for i in range(points.shape[0]):
        tx, ty = points[i, 0], points[i, 1]
        flag = False
        if y_lo <= ty <= y_hi:  # outside the polygon's y-range no edge can flip it
            b = min(int((ty - y_lo) * scale), n_slabs - 1)
            for s in range(count[b], count[b + 1]):
                if _flips(poly, slab_edges[s], tx, ty):
                    flag = not flag
        inside[i] = flag


def points_in_polygon(points, polygon, *, binned=None) -> np.ndarray:
    """Which ``points`` (N, 2) lie inside the closed ``polygon`` (K, 2); (N,) bool.

    Even-odd rule; the last vertex joins the first. ``binned`` (default: when
    ``N * K`` exceeds 10^5) tests each point only against the edges of its horizontal
    slab, ~N + K work instead of N x K (a packing's outline has ~sqrt(M) vertices, and
    every bead or crack segment of a 10^6-bead state is tested against it); the answer
    is the same bit for bit.
    """
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    polygon = np.ascontiguousarray(polygon, dtype=np.float64).reshape(-1, 2)
    inside = np.zeros(len(points), dtype=np.bool_)
    if binned is None:
        binned = len(points) * len(polygon) > 100_000
    if len(polygon) and len(points):
        (_crossing_parity_binned if binned else _crossing_parity)(points, polygon, inside)
    return inside


# --------------------------------------------------------------------------- triangulation

def regular_triangulation(centres, radii):
    """Power-weighted Delaunay triangulation (the dual of the power diagram).

    Returns
    -------
    simplices : (T, 3) ndarray of int64
        Counter-clockwise triangles.
    neighbours : (T, 3) ndarray of int64
        ``neighbours[t, k]``: triangle across the edge opposite vertex ``k``; -1 on the hull.
    """
    lifted = np.column_stack([centres, np.einsum("ij,ij->i", centres, centres) - radii ** 2])
    # Centre and scale the lift so that qhull's tolerances are relative to the bead scale.
    lifted = lifted - lifted.mean(axis=0)
    lifted[:, 2] /= max(np.abs(lifted[:, 2]).max(), 1e-300) / max(np.ptp(centres), 1e-300)
    try:
        hull = ConvexHull(lifted)
    except QhullError as exc:
        raise ValueError("cannot triangulate the bead centres (fewer than 3 beads not all "
                         "on one line are needed)") from exc
    del lifted
    # Lower facets only; facets over collinear hull points are vertical (normal z = 0)
    # up to round-off, and flat triangles have no power centre, so both are dropped.
    lower = np.flatnonzero(hull.equations[:, 2] < -1e-9)
    all_simplices, all_neighbours, n_facets = hull.simplices, hull.neighbors, len(hull.simplices)
    del hull  # qhull's own structures (~0.6 kB per bead) go before the arrays below are made
    tri_pts = centres[all_simplices[lower]]
    area2 = np.abs((tri_pts[:, 1, 0] - tri_pts[:, 0, 0]) * (tri_pts[:, 2, 1] - tri_pts[:, 0, 1])
                   - (tri_pts[:, 1, 1] - tri_pts[:, 0, 1]) * (tri_pts[:, 2, 0] - tri_pts[:, 0, 0]))
    lower = lower[area2 > 1e-12 * np.ptp(centres) ** 2]
    del tri_pts, area2
    index = -np.ones(n_facets, dtype=np.int64)
    index[lower] = np.arange(len(lower))
    simplices = all_simplices[lower].astype(np.int64)
    neighbours = index[all_neighbours[lower]]
    del all_simplices, all_neighbours, index
    a, b, c = (centres[simplices[:, k]] for k in range(3))
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    flip = cross < 0
    simplices[flip] = simplices[flip][:, [0, 2, 1]]
    neighbours[flip] = neighbours[flip][:, [0, 2, 1]]
    return simplices, neighbours


def _gap(centres, radii, i, j):
    return np.linalg.norm(centres[j] - centres[i], axis=-1) - radii[i] - radii[j]


def _gap_middle(centres, radii, i, j):
    """Point halfway across the surface gap on the line of centres of beads i and j."""
    e = centres[j] - centres[i]
    d = np.linalg.norm(e, axis=-1, keepdims=True)
    return centres[i] + e * ((d[:, 0] + radii[i] - radii[j]) / (2.0 * d[:, 0]))[:, None]


# --------------------------------------------------------------------------- outline

def _boundary_loops(simplices, keep, n, neighbours=None):
    """Directed boundary loops (vertex lists) of the union of the kept CCW triangles.

    A kept triangle's edge ``v_k -> v_k+1`` is on the boundary when the triangle across it
    (``neighbours[t, k+2]``) is missing or not kept. Without ``neighbours`` the reverse
    edges are looked up by sorting all edge keys instead (the reference: the same edges
    in the same order, at ~0.6 kB per bead of sort scratch against ~0.1).
    """
    tri = simplices[keep]
    if neighbours is None:
        starts = tri.reshape(-1)
        ends = tri[:, [1, 2, 0]].reshape(-1)
        key = starts * n + ends
        boundary = ~np.isin(key, ends * n + starts)
        starts, ends = starts[boundary], ends[boundary]
    else:
        across = neighbours[keep][:, [2, 0, 1]]  # the triangle across edge v_k -> v_k+1
        boundary = (across < 0) | ~keep[np.maximum(across, 0)]
        starts, ends = tri[boundary], tri[:, [1, 2, 0]][boundary]  # row-major, as above
    nxt = {}
    for s, e in zip(starts.tolist(), ends.tolist()):
        nxt.setdefault(s, []).append(e)
    loops = []
    while nxt:
        start = next(iter(nxt))
        loop, v = [], start
        while True:
            loop.append(v)
            outs = nxt[v]
            w = outs.pop()
            if not outs:
                del nxt[v]
            v = w
            if v == start or v not in nxt:
                break
        loops.append(np.asarray(loop, dtype=np.int64))
    return loops


def _signed_area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _offset_loop(loop, centres, radii, arc_step=ARC_STEP):
    """Outline polygon of a CCW loop of bead centres offset outward by the bead radii."""
    c = centres[loop]
    r = radii[loop]
    c2, r2 = np.roll(c, -1, axis=0), np.roll(r, -1)
    e = c2 - c
    d = np.linalg.norm(e, axis=1)
    e = e / d[:, None]
    n0 = np.column_stack([e[:, 1], -e[:, 0]])  # right of a CCW loop: outward
    sin_b = np.clip((r - r2) / d, -1.0, 1.0)
    normal = sin_b[:, None] * e + np.sqrt(1.0 - sin_b ** 2)[:, None] * n0
    points = []
    k_edges = len(loop)
    for k in range(k_edges):  # corner at vertex k+1 between edge k and edge k+1
        v = (k + 1) % k_edges
        n_in, n_out = normal[k], normal[v]
        centre, rad = c[v], r[v]
        turn = np.arctan2(n_in[0] * n_out[1] - n_in[1] * n_out[0], float(n_in @ n_out))
        if turn >= 0.0:
            steps = max(int(np.ceil(turn / arc_step)), 1)
            phi = np.arctan2(n_in[1], n_in[0]) + np.linspace(0.0, turn, steps + 1)
            points.append(centre + rad * np.column_stack([np.cos(phi), np.sin(phi)]))
        else:  # reflex corner: the two tangent lines meet
            p1, t1 = centre + rad * n_in, np.array([-n_in[1], n_in[0]])
            p2, t2 = centre + rad * n_out, np.array([-n_out[1], n_out[0]])
            det = t1[0] * (-t2[1]) - t1[1] * (-t2[0])
            if abs(det) < 1e-12:
                points.append(p1[None, :])
            else:
                rhs = p2 - p1
                s = (rhs[0] * (-t2[1]) - rhs[1] * (-t2[0])) / det
                points.append((p1 + s * t1)[None, :])
    return np.concatenate(points, axis=0)


def _disk_hull_outline(centres, radii, arc_step=ARC_STEP):
    """Convex hull of the bead disks (fallback for tiny or degenerate packings)."""
    phi = np.arange(0.0, 2 * np.pi, arc_step / 4)
    ring = np.column_stack([np.cos(phi), np.sin(phi)])
    pts = (centres[:, None, :] + radii[:, None, None] * ring[None]).reshape(-1, 2)
    hull = ConvexHull(pts)
    return pts[hull.vertices]  # counter-clockwise


def _kept(centres, radii, simplices, bridge_gap):
    """Triangles of the outline region: every edge's surface gap at most ``bridge_gap``."""
    i, j, k = simplices.T
    return ((_gap(centres, radii, i, j) <= bridge_gap) & (_gap(centres, radii, j, k) <= bridge_gap)
            & (_gap(centres, radii, k, i) <= bridge_gap))


def packing_outlines(centres, radii, simplices, *, bridge_gap, neighbours=None):
    """Outer outline polygons of the packing (holes filled); see the module docstring.

    ``neighbours`` (:func:`regular_triangulation`'s) makes finding the outline's edges
    cheaper in memory; the outlines are the same without it.

    Returns
    -------
    outlines : list of (K, 2) ndarray
        Offset outlines, counter-clockwise.
    loops : list of (L,) ndarray of int
        The outer boundary loops of bead indices that the outlines offset (empty for the
        convex-hull fallback of tiny packings).
    """
    if simplices is None or len(simplices) == 0:
        return [_disk_hull_outline(centres, radii)], []
    keep = _kept(centres, radii, simplices, bridge_gap)
    if not keep.any():
        return [_disk_hull_outline(centres, radii)], []
    loops = [loop for loop in _boundary_loops(simplices, keep, len(centres), neighbours)
             if len(loop) >= 3 and _signed_area(centres[loop]) > 0]  # outer (holes are CW)
    # Holes are filled, so an island inside another loop's hole (a cluster cut off by a
    # crack wider than bridge_gap) is interior, not a second outline.
    polys = [centres[loop] for loop in loops]
    loops = [loop for k, loop in enumerate(loops)
             if not any(points_in_polygon(centres[loop[0]], polys[m])[0]
                        for m in range(len(loops)) if m != k)]
    return [_offset_loop(loop, centres, radii) for loop in loops], loops


def polygon_perimeter(poly):
    return float(np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1).sum())


# --------------------------------------------------------------------------- clipping

def inside_lengths(a, b, polygons):
    """Length of each segment ``a[s] -> b[s]`` that lies inside the union of ``polygons``.

    Parameters
    ----------
    a, b : (S, 2) ndarray of float
    polygons : list of (K, 2) ndarray of float
        Closed polygons (last vertex joins the first).

    Returns
    -------
    (S,) ndarray of float

    Notes
    -----
    Only segment-edge pairs whose midpoints lie within half the segment's length plus
    half the longest edge's of each other can cross (the crossing point is within half
    its length of each midpoint), so a k-d tree of the edges' midpoints hands each
    segment its few candidate edges: cost ~ (S + E) log E, where testing every pair
    costs S x E (~M^1.5 for a packing's outline of ~sqrt(M) edges; 10 s of a
    36,000-bead run's summary, and 150 MB of pair arrays). The crossings, and so the
    lengths, are bit for bit those of testing every pair (:func:`_inside_lengths_all_pairs`,
    the reference the tests compare with).
    """
    a, b, d, p0, q, inside = _segments_and_edges(a, b, polygons)
    if len(a) == 0:
        return np.zeros(0)
    if len(p0) == 0:
        return np.zeros(len(a))
    from scipy.spatial import cKDTree

    reach = 0.5 * np.linalg.norm(d, axis=1) + 0.5 * float(np.linalg.norm(q, axis=1).max())
    # a tiny margin: the midpoint test must not lose a crossing to round-off
    reach = reach * (1.0 + 1e-9) + 1e-12
    seg, edge = _flatten_hits(cKDTree(p0 + 0.5 * q).query_ball_point(a + 0.5 * d, reach))
    t, hit = _crossings(a[seg], d[seg], p0[edge], q[edge])
    crossings = [[] for _ in range(len(a))]
    for s_, t_ in zip(seg[hit], t[hit]):
        crossings[s_].append(t_)
    return _lengths(a, b, d, crossings, inside)


def _segments_and_edges(a, b, polygons):
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    if polygons:
        p0 = np.concatenate(polygons, axis=0)
        p1 = np.concatenate([np.roll(p, -1, axis=0) for p in polygons], axis=0)
    else:
        p0 = p1 = np.zeros((0, 2))

    def inside(points):
        hit = np.zeros(len(points), dtype=bool)
        for poly in polygons:
            hit |= points_in_polygon(points, poly)
        return hit

    return a, b, b - a, p0, p1 - p0, inside


def _crossings(da, dd, p0, q):
    """Parameter ``t`` along each segment (start ``da``, direction ``dd``) of its
    crossing with the edge (start ``p0``, direction ``q``), and whether they cross;
    arrays broadcast (the same arithmetic for one pair or a block of pairs)."""
    w = p0 - da
    den = dd[..., 0] * q[..., 1] - dd[..., 1] * q[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * q[..., 1] - w[..., 1] * q[..., 0]) / den
        u = (w[..., 0] * dd[..., 1] - w[..., 1] * dd[..., 0]) / den
    return t, (den != 0) & (t > 0) & (t < 1) & (u >= 0) & (u < 1)


def _lengths(a, b, d, crossings, inside):
    out = np.zeros(len(a))
    length = np.linalg.norm(d, axis=1)
    simple = np.array([not c for c in crossings], dtype=bool)
    out[simple] = np.where(inside(0.5 * (a[simple] + b[simple])), length[simple], 0.0)
    for s in np.nonzero(~simple)[0]:
        ts = np.concatenate([[0.0], np.sort(crossings[s]), [1.0]])
        mids = a[s] + 0.5 * (ts[:-1] + ts[1:])[:, None] * d[s]
        out[s] = length[s] * float(np.sum(np.diff(ts)[inside(mids)]))
    return out


def _inside_lengths_all_pairs(a, b, polygons, *, chunk=2_000_000):
    """:func:`inside_lengths` testing every segment against every edge (the slow
    reference, S x E)."""
    a, b, d, p0, q, inside = _segments_and_edges(a, b, polygons)
    crossings = [[] for _ in range(len(a))]
    step = max(1, chunk // max(len(p0), 1))
    for s0 in range(0, len(a), step):
        sl = slice(s0, s0 + step)
        t, hit = _crossings(a[sl, None, :], d[sl, None, :], p0[None, :, :], q[None, :, :])
        for s, e in zip(*np.nonzero(hit)):
            crossings[s0 + s].append(t[s, e])
    return _lengths(a, b, d, crossings, inside)


# --------------------------------------------------------------------------- cracks

def _edge_table(simplices, neighbours):
    """Unique triangulation edges with their one or two triangles and opposite vertices.

    Returns
    -------
    edges : tuple of five (E,) int64 arrays
        ``(i, j, t, o, opposite)``: edge ``i -> j`` is the edge opposite vertex
        ``opposite`` of triangle ``t`` (counter-clockwise there), ``o`` the triangle
        across it (-1 on the hull); each interior edge once, from its lower triangle, in
        the order of ``(t, k)``.
    half : (T, 3) int64
        The index into ``edges`` of the edge opposite vertex ``k`` of each triangle (-1
        in a degenerate triangulation whose neighbour does not list the triangle back).
    """
    *edges, half = _edge_arrays(np.ascontiguousarray(simplices, dtype=np.int64),
                                np.ascontiguousarray(neighbours, dtype=np.int64))
    return tuple(edges), half


@njit(cache=True)
def _edge_arrays(simplices, neighbours):  # pragma: no cover - compiled
    n_tri = simplices.shape[0]
    n_edges = 0
    for t in range(n_tri):
        for k in range(3):
            if neighbours[t, k] < 0 or t < neighbours[t, k]:
                n_edges += 1
    ei = np.empty(n_edges, dtype=np.int64)
    ej = np.empty(n_edges, dtype=np.int64)
    et = np.empty(n_edges, dtype=np.int64)
    eo = np.empty(n_edges, dtype=np.int64)
    eopp = np.empty(n_edges, dtype=np.int64)
    half = -np.ones((n_tri, 3), dtype=np.int64)
    e = 0
    for t in range(n_tri):
        for k in range(3):
            o = neighbours[t, k]
            if o < 0 or t < o:
                ei[e] = simplices[t, (k + 1) % 3]
                ej[e] = simplices[t, (k + 2) % 3]
                et[e] = t
                eo[e] = o
                eopp[e] = simplices[t, k]
                half[t, k] = e
                e += 1
            else:  # the lower triangle o listed this edge already
                for kk in range(3):
                    if neighbours[o, kk] == t:
                        half[t, k] = half[o, kk]
                        break
    return ei, ej, et, eo, eopp, half


def _outward_rays(centres, i, j, opposite, origin, length):
    """Segments from ``origin`` outward, perpendicular to hull edge (i, j)."""
    e = centres[j] - centres[i]
    n = np.column_stack([e[:, 1], -e[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    away = np.einsum("ij,ij->i", n, 0.5 * (centres[i] + centres[j]) - centres[opposite])
    n *= np.where(away < 0, -1.0, 1.0)[:, None]
    return origin, origin + length * n


def _power_centres(centres, radii, simplices):
    a, b, c = (simplices[:, k] for k in range(3))
    w = np.einsum("ij,ij->i", centres, centres) - radii ** 2
    m = np.stack([centres[b] - centres[a], centres[c] - centres[a]], axis=1) * 2.0
    rhs = np.column_stack([w[b] - w[a], w[c] - w[a]])
    return np.linalg.solve(m, rhs[..., None])[..., 0]


def _contour(centres, radii, simplices, cut):
    """Crack centre line over the triangles: segments, and the surface gap they cross.

    ``cut[t, k]`` says whether the edge opposite vertex ``k`` of triangle ``t`` is cracked.
    Two cut edges: join their gap middles. Three: a junction at the centroid. One: a
    crack tip inside the triangle (it ends at that edge).
    """
    def edge_at(rows, k):  # gap middle and gap of the edge opposite vertex k
        i, j = simplices[rows, (k + 1) % 3], simplices[rows, (k + 2) % 3]
        return _gap_middle(centres, radii, i, j), _gap(centres, radii, i, j)

    n_cut = cut.sum(axis=1)
    seg_a, seg_b, seg_gap = [np.empty((0, 2))], [np.empty((0, 2))], [np.empty(0)]
    rows = np.nonzero(n_cut == 2)[0]
    if len(rows):
        kk = np.argsort(~cut[rows], axis=1, kind="stable")[:, :2]
        (m0, g0), (m1, g1) = edge_at(rows, kk[:, 0]), edge_at(rows, kk[:, 1])
        seg_a.append(m0)
        seg_b.append(m1)
        seg_gap.append(0.5 * (g0 + g1))
    rows = np.nonzero(n_cut == 3)[0]
    if len(rows):
        centroid = centres[simplices[rows]].mean(axis=1)
        for k in range(3):
            m, g = edge_at(rows, k)
            seg_a.append(m)
            seg_b.append(centroid)
            seg_gap.append(g)
    return np.concatenate(seg_a), np.concatenate(seg_b), np.concatenate(seg_gap)


def _bead_free_area(centres, radii, simplices):
    """Area of each triangle not covered by its three corner beads' sectors (>= 0).

    A corner bead covers the sector ``theta r**2 / 2`` of its triangle (``theta`` the
    corner angle); overlaps of neighbouring sectors (beads in compression by at most a
    few percent of a radius) are neglected, and sectors that reach past the opposite
    edge (flat triangles) are clipped by clipping the result at zero.
    """
    p = centres[simplices]
    r = radii[simplices]
    e = [p[:, (k + 2) % 3] - p[:, (k + 1) % 3] for k in range(3)]  # edge opposite k
    side = [np.linalg.norm(x, axis=1) for x in e]
    area = 0.5 * np.abs(e[2][:, 0] * (-e[1][:, 1]) - e[2][:, 1] * (-e[1][:, 0]))
    covered = np.zeros(len(simplices))
    for k in range(3):
        a, b, c = side[k], side[(k + 1) % 3], side[(k + 2) % 3]
        cos_k = np.clip((b * b + c * c - a * a) / np.maximum(2 * b * c, 1e-300), -1.0, 1.0)
        covered += 0.5 * np.arccos(cos_k) * r[:, k] ** 2
    return np.clip(area - covered, 0.0, None)


def _crack_area(centres, radii, simplices, cut, centre_loops, mouth_gaps, mouth_lengths):
    """Bead-free area of the cracks inside the outline.

    A triangle with a cracked edge has its pore opened onto the crack, so its whole
    bead-free area is crack (as an image's crack mask shows it); the pores of intact
    triangles are not. Crack mouths between the outer loop and the outline add their
    gap times their length.
    """
    rows = np.nonzero(cut.any(axis=1))[0]
    if len(rows) == 0:
        inner = 0.0
    else:
        centroid = centres[simplices[rows]].mean(axis=1)
        inside = np.zeros(len(rows), dtype=bool)
        for loop in centre_loops:
            inside |= points_in_polygon(centroid, loop)
        inner = float(_bead_free_area(centres, radii, simplices[rows[inside]]).sum())
    mouths = float(np.dot(np.clip(mouth_gaps, 0.0, None), mouth_lengths))
    return inner + mouths


def _loop_rays(centres, radii, loops, is_cut, span):
    """Crack mouths: from each cracked edge of an outer loop straight out to the outline."""
    a, b, g = [np.empty((0, 2))], [np.empty((0, 2))], [np.empty(0)]
    for loop in loops:
        i, j = loop, np.roll(loop, -1)
        sel = is_cut(i, j)
        if not sel.any():
            continue
        i, j = i[sel], j[sel]
        e = centres[j] - centres[i]
        n = np.column_stack([e[:, 1], -e[:, 0]]) / np.linalg.norm(e, axis=1, keepdims=True)
        origin = _gap_middle(centres, radii, i, j)  # outward = right of a CCW loop
        a.append(origin)
        b.append(origin + span * n)
        g.append(_gap(centres, radii, i, j))
    return np.concatenate(a), np.concatenate(b), np.concatenate(g)


def _bond_graph(n, pairs):
    """CSR adjacency ``(ptr (n+1,), nbr)`` of the bead graph with edges ``pairs``."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    ends = np.concatenate([pairs[:, 0], pairs[:, 1]])
    order = np.argsort(ends, kind="stable")
    nbr = np.concatenate([pairs[:, 1], pairs[:, 0]])[order]
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(ends, minlength=n), out=ptr[1:])
    return ptr, nbr


@njit(cache=True)
def _within_hops(ptr, nbr, i, j, hops):  # pragma: no cover - compiled
    """Whether beads ``i[q]`` and ``j[q]`` are at most ``max(hops, 1)`` edges apart in the
    CSR graph (a bead is within reach of itself): breadth-first from ``i[q]``, stopped at
    depth ``hops`` or at ``j[q]``. Costs the few beads within reach per query; the
    sparse matrix power of the whole bond graph it replaced held ~37 entries per bead
    of a lattice for ``hops`` 3, and its products' scratch besides."""
    n = ptr.shape[0] - 1
    seen = np.full(n, -1, dtype=np.int64)  # the query that last reached each bead
    queue = np.empty(n, dtype=np.int64)
    out = np.zeros(i.shape[0], dtype=np.bool_)
    for q in range(i.shape[0]):
        a, b = i[q], j[q]
        if a == b:
            out[q] = True
            continue
        seen[a] = q
        queue[0] = a
        head, tail = 0, 1
        for _ in range(max(hops, 1)):
            level_end = tail
            while head < level_end and not out[q]:
                v = queue[head]
                head += 1
                for s in range(ptr[v], ptr[v + 1]):
                    w = nbr[s]
                    if w == b:
                        out[q] = True
                        break
                    if seen[w] != q:
                        seen[w] = q
                        queue[tail] = w
                        tail += 1
            if out[q]:
                break
    return out


def _sorted_unique(keys):
    """``np.unique`` of an int array by one sort (no hash table)."""
    keys = np.sort(np.asarray(keys, dtype=np.int64).reshape(-1))
    if len(keys) == 0:
        return keys
    first = np.empty(len(keys), dtype=bool)
    first[0] = True
    np.not_equal(keys[1:], keys[:-1], out=first[1:])
    return keys[first]


def _is_member(keys, sorted_keys):
    """``np.isin(keys, sorted_keys)`` for ascending unique ``sorted_keys``, by binary
    search: no sort or hash table of the queries."""
    keys = np.asarray(keys, dtype=np.int64)
    if len(sorted_keys) == 0:
        return np.zeros(keys.shape, dtype=bool)
    at = np.searchsorted(sorted_keys, keys)
    np.minimum(at, len(sorted_keys) - 1, out=at)
    return sorted_keys[at] == keys


def _pair_keys(i, j, n):
    """One integer per unordered bead pair (i, j), for set lookups."""
    return np.minimum(i, j) * n + np.maximum(i, j)


def _flatten_hits(hits):
    """``(owner, other)`` int64 index arrays of a k-d tree's per-query neighbour lists."""
    counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
    owner = np.repeat(np.arange(len(hits)), counts)
    other = (np.concatenate([np.asarray(h, dtype=np.int64) for h in hits if h])
             if counts.sum() else np.zeros(0, dtype=np.int64))
    return owner, other


def _broken_candidates(centres, i, j, broken):
    """Per segment i-j, the broken bonds that can cross it: midpoints closer than half
    the segment's length plus half the longest broken bond's (a list of lists)."""
    from scipy.spatial import cKDTree

    bi, bj = broken[:, 0], broken[:, 1]
    mid_b = 0.5 * (centres[bi] + centres[bj])
    half_b = 0.5 * np.linalg.norm(centres[bj] - centres[bi], axis=1).max()
    mid_e = 0.5 * (centres[i] + centres[j])
    half_e = 0.5 * np.linalg.norm(centres[j] - centres[i], axis=1)
    return cKDTree(mid_b).query_ball_point(mid_e, half_e + half_b + 1e-9)


def _side(u, v, w):
    """Sign of the turn u -> v -> w (+1 left, -1 right, 0 collinear); broadcasts."""
    return np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1])
                   - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0]))


def _crosses_broken(centres, i, j, broken):
    """Whether segment i-j is a broken bond or crosses one (so a crack lies between).

    Candidates come from a k-d tree of the broken bonds' midpoints (a crossing lies
    within half of each segment's length of its midpoint); all candidate pairs are then
    tested at once, with the arithmetic of :func:`_crosses_broken_loop`.
    """
    out = np.zeros(len(i), dtype=bool)
    if len(i) == 0 or len(broken) == 0:
        return out
    bi, bj = broken[:, 0], broken[:, 1]
    e, near = _flatten_hits(_broken_candidates(centres, i, j, broken))
    p, q = centres[i[e]], centres[j[e]]
    a, b = centres[bi[near]], centres[bj[near]]
    same = ((bi[near] == i[e]) & (bj[near] == j[e])) | ((bi[near] == j[e]) & (bj[near] == i[e]))
    proper = (_side(p, q, a) * _side(p, q, b) < 0) & (_side(a, b, p) * _side(a, b, q) < 0)
    out[np.unique(e[same | proper])] = True
    return out


def _crosses_broken_loop(centres, i, j, broken):
    """:func:`_crosses_broken` one segment at a time (the slow reference)."""
    out = np.zeros(len(i), dtype=bool)
    if len(i) == 0 or len(broken) == 0:
        return out
    bi, bj = broken[:, 0], broken[:, 1]
    for e, near in enumerate(_broken_candidates(centres, i, j, broken)):
        if not near:
            continue
        near = np.asarray(near)
        p, q = centres[i[e]], centres[j[e]]
        a, b = centres[bi[near]], centres[bj[near]]
        same = ((bi[near] == i[e]) & (bj[near] == j[e])) | ((bi[near] == j[e]) & (bj[near] == i[e]))
        proper = (_side(p, q, a) * _side(p, q, b) < 0) & (_side(a, b, p) * _side(a, b, q) < 0)
        out[e] = bool(np.any(same | proper))
    return out


def crack_geometry(centres, radii, labels, intact_pairs, broken_pairs=(), *, bridge_gap,
                   crack_hops=3, min_gap=0.0, wide_gap=np.inf, tip_growth=False,
                   tip_gap=None, min_isolated=0.0):
    """Outline, crack network and lengths, in the units of ``centres``.

    Parameters
    ----------
    centres : (M, 2) ndarray of float
    radii : (M,) ndarray of float
    labels : (M,) ndarray of int
        Cluster of each bead.
    intact_pairs, broken_pairs : (K, 2) ndarray of int
        Intact and broken bonds.
    bridge_gap : float
        The outline spans surface gaps up to this width (same units); widened by factors
        of 1.5 (up to 8 times) while no single outline holds 90% of the beads or the
        outline is over :data:`MAX_ROUNDNESS` times the perimeter of a circle of its area.
    crack_hops : int
        Two neighbouring beads (a triangulation edge) have a crack between them when they
        lie in different clusters, or when more than ``crack_hops`` intact bonds separate
        them along the bond network *and* a broken bond lies between them (their edge is
        a broken bond or crosses one) or they were never bonded and are not both outline
        beads: cracks are where beads near in space are far apart in the network. A
        lone broken bond, a pore, or the notch of a jagged outline is no crack; a
        dead-end crack counts up to about ``crack_hops / 2`` beads short of its tip.
    min_gap : float
        Only pairs whose surface gap exceeds this (same units) are cracked: a closed
        crack shows no bead-free gap in an image.
    wide_gap : float
        A broken bond whose surface gap exceeds this (same units) is cracked however
        few intact bonds join its beads round the tip: a gap that wide is an open crack
        in any image (the mouth of a crack held shut further in, near the rim).

    Returns
    -------
    dict
        ``outlines`` (list of (K, 2) arrays), ``boundary_length``, ``packing_area``,
        ``medial_interior_length`` (the truth: power-diagram edges of cracked pairs),
        ``interior_length`` (centre line of the same cracks), ``separating_length``
        (centre line of the cracks between different clusters only),
        ``crack_segments`` and ``medial_segments`` ((S, 2, 2) centre-line and
        medial-axis segments, before clipping),
        ``crack_gaps`` and ``crack_gap_weights`` (surface gap under each centre-line
        segment and its clipped length, for width statistics), ``crack_area``
        (bead-free area of the cracks inside the outline, pores that open onto a crack
        included; :func:`_crack_area`).
    """
    centres = np.ascontiguousarray(centres, dtype=float)
    radii = np.ascontiguousarray(radii, dtype=float)
    labels = np.asarray(labels)
    n = len(centres)
    simplices, neighbours = _triangulate(centres, radii)
    outlines, loops, bridge_gap = _outline(centres, radii, simplices, bridge_gap, neighbours)
    out = {
        "outlines": outlines, "bridge_gap": bridge_gap,
        "boundary_length": sum(polygon_perimeter(p) for p in outlines),
        "packing_area": sum(_signed_area(p) for p in outlines),
        "interior_length": 0.0, "separating_length": 0.0, "medial_interior_length": 0.0,
        "crack_segments": np.empty((0, 2, 2)), "medial_segments": np.empty((0, 2, 2)),
        "crack_gaps": np.empty(0),
        "crack_gap_weights": np.empty(0), "crack_area": 0.0,
    }
    span = 4.0 * (np.ptp(centres, axis=0).max() + 2 * radii.max())
    if n == 2 and labels[0] != labels[1]:
        # Two beads: the crack is their power bisector across the whole outline.
        mid = _gap_middle(centres, radii, np.array([0]), np.array([1]))
        e = centres[1] - centres[0]
        t = np.array([-e[1], e[0]]) / np.linalg.norm(e)
        a, b = mid - span * t, mid + span * t
        length = float(inside_lengths(a, b, outlines).sum())
        out.update(interior_length=length, separating_length=length,
                   medial_interior_length=length, crack_segments=np.stack([a, b], axis=1))
        return out
    if simplices is None or not loops:
        return out

    edges, half = _edge_table(simplices, neighbours)
    cracked = _crack_rule(centres, radii, labels, loops, intact_pairs, broken_pairs,
                          crack_hops=crack_hops, min_gap=min_gap, wide_gap=wide_gap)
    # The rule is evaluated once per triangulation edge; the triangles look their
    # edges up (each interior edge is shared by two).
    cut = cracked(edges[0], edges[1])
    if tip_growth or min_isolated > 0:
        cracked, cut = _observable_rule(centres, radii, simplices, edges, outlines, span,
                                        cracked, cut, broken_pairs,
                                        tip_gap=min_gap if tip_gap is None else tip_gap,
                                        tip_growth=tip_growth, min_isolated=min_isolated)
    out.update(_centre_line(centres, radii, simplices, outlines, loops, cracked, span,
                            edges, half, cut))
    out.update(_medial_axis(centres, radii, simplices, outlines, span, edges, cut))
    return out


def _triangulate(centres, radii):
    """``(simplices, neighbours)`` of :func:`regular_triangulation`; one triangle for three
    beads (qhull needs four points for the lifted hull); None for fewer beads or all
    centres on one line (the outline is then the disks' hull)."""
    n = len(centres)
    if n == 3 and _signed_area(centres) != 0.0:
        order = [0, 1, 2] if _signed_area(centres) > 0 else [0, 2, 1]
        return np.array([order]), -np.ones((1, 3), dtype=np.int64)
    if n >= 4:
        try:
            return regular_triangulation(centres, radii)
        except ValueError:
            pass
    return None, None


def _outline(centres, radii, simplices, bridge_gap, neighbours=None):
    """``(outlines, loops, bridge_gap used)``: :func:`packing_outlines` with the bridge
    widened as :func:`crack_geometry` describes.

    A packing torn apart by cracks wider than bridge_gap is still one (disk-shaped)
    packing with one outline: widen the bridge until one outline holds nearly all beads
    and is not much longer than a circle of its area (it would otherwise run down into
    the wide cracks).
    """
    bridge_gap_start = bridge_gap
    while True:
        outlines, loops = packing_outlines(centres, radii, simplices, bridge_gap=bridge_gap,
                                           neighbours=neighbours)
        if not loops or bridge_gap >= 8 * bridge_gap_start:
            break
        big = int(np.argmax([_signed_area(p) for p in outlines]))
        held = points_in_polygon(centres, centres[loops[big]]).sum() + len(loops[big])
        roundness = polygon_perimeter(outlines[big]) / (
            2 * np.sqrt(np.pi * _signed_area(outlines[big])))
        if held >= 0.9 * len(centres) and roundness <= MAX_ROUNDNESS:
            break
        bridge_gap *= 1.5
    return outlines, loops, bridge_gap


def _crack_rule(centres, radii, labels, loops, intact_pairs, broken_pairs, *, crack_hops,
                min_gap, wide_gap):
    """``cracked(i, j, separating_only=False) -> bool array``: which neighbour pairs
    (index arrays of any shape) have a crack between them (rule: :func:`crack_geometry`)."""
    n = len(centres)
    ptr, nbr = _bond_graph(n, intact_pairs)
    broken = np.asarray(broken_pairs, dtype=np.int64).reshape(-1, 2)
    all_bonds = np.concatenate([np.asarray(intact_pairs, np.int64).reshape(-1, 2), broken])
    bonded_keys = _sorted_unique(_pair_keys(all_bonds[:, 0], all_bonds[:, 1], n))
    broken_keys = _sorted_unique(_pair_keys(broken[:, 0], broken[:, 1], n))
    del all_bonds
    on_rim = np.zeros(n, dtype=bool)
    for loop in loops:
        on_rim[loop] = True

    def cracked(i, j, separating_only=False):
        shape = i.shape
        i, j = i.reshape(-1), j.reshape(-1)
        same = labels[i] == labels[j]
        opened = _gap(centres, radii, i, j) > min_gap if min_gap > 0 else np.ones(len(i), bool)
        between = ~same & opened  # a closed crack is no crack in an image
        if not separating_only:
            far = same & opened
            far[far] = ~_within_hops(ptr, nbr, i[far], j[far], int(crack_hops))
            # Far apart in the network, and either a broken bond lies between them, or
            # they never had a bond (a disordered packing's neighbours that were not in
            # contact, which dry apart as a crack would) and are not both on the
            # outline, where such pairs only span a notch of the rim.
            fi, fj = i[far], j[far]
            never = ~_is_member(_pair_keys(fi, fj, n), bonded_keys) & ~(on_rim[fi] & on_rim[fj])
            far[far] = never | _crosses_broken(centres, fi, fj, broken)
            between |= far
            if np.isfinite(wide_gap):
                wide = same & ~between
                wide[wide] = _is_member(_pair_keys(i[wide], j[wide], n), broken_keys)
                wide[wide] = _gap(centres, radii, i[wide], j[wide]) > wide_gap
                between |= wide
        return between.reshape(shape)

    return cracked


def _observable_rule(centres, radii, simplices, edges, outlines, span, cracked, cut,
                     broken_pairs, *, tip_gap, tip_growth, min_isolated):
    """``(cracked, cut)`` refined by :func:`crack_geometry`'s ``tip_growth`` and
    ``min_isolated``: ``cut`` the edges' (:func:`_edge_table`) cracked flags, and a
    callable with ``cracked``'s signature that looks pairs up in the refined set
    (separating cracks are never dropped)."""
    n = len(centres)
    ei, ej, et, eo, _ = edges
    cut = cut.copy()
    if tip_growth:
        broken = np.asarray(broken_pairs, dtype=np.int64).reshape(-1, 2)
        grow = (_is_member(_pair_keys(ei, ej, n), _sorted_unique(_pair_keys(broken[:, 0],
                                                                           broken[:, 1], n)))
                & (_gap(centres, radii, ei, ej) > tip_gap) & ~cut)
        interior = eo >= 0
        for _ in range(len(ei)):
            # Triangles with a cracked edge; a growable edge of such a triangle joins in.
            hot = np.zeros(len(simplices), dtype=bool)
            hot[et[cut]] = True
            hot[eo[cut & interior]] = True
            new = grow & (hot[et] | (interior & hot[np.maximum(eo, 0)]))
            if not new.any():
                break
            cut |= new
            grow &= ~new
    if min_isolated > 0 and cut.any():
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        # Pieces: triangles joined across cracked edges.
        link = cut & (eo >= 0)
        graph = coo_matrix((np.ones(link.sum()), (et[link], eo[link])),
                           shape=(len(simplices), len(simplices)))
        _, comp = connected_components(graph, directed=False)
        a, b = _dual_segments(centres, radii, simplices, tuple(e[cut] for e in edges), span)
        inside = inside_lengths(a, b, outlines)
        full = np.linalg.norm(b - a, axis=1)
        piece = comp[et[cut]]
        length = np.bincount(piece, weights=inside, minlength=comp.max() + 1)
        keep = np.zeros(comp.max() + 1, dtype=bool)
        # A piece reaches the outline where a segment is cut by it (or runs out of the hull).
        keep[piece[(inside < full * (1 - 1e-9)) | (eo[cut] < 0)]] = True
        keep[piece[cracked(ei[cut], ej[cut], True)]] = True
        keep |= length >= min_isolated
        idx = np.nonzero(cut)[0]
        cut[idx[~keep[piece]]] = False
    keys = _sorted_unique(_pair_keys(ei[cut], ej[cut], n))

    def refined(i, j, separating_only=False):
        if separating_only:
            return cracked(i, j, True)
        k = _pair_keys(np.asarray(i).reshape(-1), np.asarray(j).reshape(-1), n)
        return _is_member(k, keys).reshape(np.shape(i))

    return refined, cut


def _on_triangles(edge_values, half, simplices, cracked, separating_only):
    """``(T, 3)`` flags of the triangles' edges (opposite vertex k) from the edges' own;
    an edge whose triangle has no index in the table (degenerate triangulations only)
    is asked of the rule directly."""
    cut = edge_values[np.maximum(half, 0)]
    missing = half < 0
    if missing.any():
        t, k = np.nonzero(missing)
        cut[t, k] = cracked(simplices[t, (k + 1) % 3], simplices[t, (k + 2) % 3],
                            separating_only)
    return cut


def _centre_line(centres, radii, simplices, outlines, loops, cracked, span, edges, half,
                 cut_edges) -> dict:
    """Centre-line lengths (all cracks, and separating ones only), segments, gaps and
    the crack area; ``cut_edges`` flags the cracked edges of ``edges``."""
    out = {}
    centre_loops = [centres[loop] for loop in loops]
    sep_edges = cracked(edges[0], edges[1], True)
    for key, only, on_edges in (("separating_length", True, sep_edges),
                                ("interior_length", False, cut_edges)):
        cut = _on_triangles(on_edges, half, simplices, cracked, only)
        ca, cb, cg = _contour(centres, radii, simplices, cut)
        ra, rb, rg = _loop_rays(centres, radii, loops, lambda i, j: cracked(i, j, only), span)
        inner = inside_lengths(ca, cb, centre_loops)
        mouth = inside_lengths(ra, rb, outlines)
        out[key] = float(inner.sum() + mouth.sum())
    out["crack_segments"] = np.stack([np.concatenate([ca, ra]), np.concatenate([cb, rb])], axis=1)
    out["crack_gaps"] = np.concatenate([cg, rg])
    out["crack_gap_weights"] = np.concatenate([inner, mouth])
    out["crack_area"] = _crack_area(centres, radii, simplices, cut, centre_loops,
                                    rg, mouth)
    return out


def _dual_segments(centres, radii, simplices, edges, span):
    """``(a, b)``, (E, 2) each: the power-diagram edge dual to each triangulation edge of
    ``edges`` (:func:`_edge_table`'s tuple), between the power centres of its two
    triangles, or from its one triangle's outward along a ray for a hull edge."""
    ei, ej, et, eo, eopp = edges
    pc = _power_centres(centres, radii, simplices)
    a, b = pc[et].copy(), pc[np.maximum(eo, 0)].copy()
    hull = np.nonzero(eo < 0)[0]
    if len(hull):
        a[hull], b[hull] = _outward_rays(centres, ei[hull], ej[hull], eopp[hull], pc[et[hull]],
                                         span)
    return a, b


def _medial_axis(centres, radii, simplices, outlines, span, edges, cut_edges) -> dict:
    """The truth: the exact medial axis of the gaps (power-diagram edges of the cracked
    edges ``cut_edges`` of ``edges``), clipped to the outline; empty dict when nothing
    is cracked."""
    if not cut_edges.any():
        return {}
    da, db = _dual_segments(centres, radii, simplices, tuple(e[cut_edges] for e in edges), span)
    return {"medial_interior_length": float(inside_lengths(da, db, outlines).sum()),
            "medial_segments": np.stack([da, db], axis=1)}
