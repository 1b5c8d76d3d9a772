"""Beads and their contacts, read from a micrograph whose beads are resolved.

The pixel route (:mod:`crackvision.segment`, :mod:`crackvision.network`) reads a crack
network from the crack pixels. Where the beads are resolved (about 8 px per radius and
more), an image also says where each bead is and which neighbours touch. This module
reads that; :mod:`crackvision.tracking` follows the beads through a time lapse, and
``compare.drying_reading`` turns a wet frame's contacts (the capillary bonds) and a dried
frame's (the bonds still intact) into the crack network by the simulation's own rule.

- :func:`find_beads`: bead centres, the peaks of the normalised cross-correlation of
  the image with a dark ring (a brightfield bead's rim scatters light away) over a few
  radii around the expected one, refined to sub-pixel precision.
- :func:`refine_centres`: each centre again, as the centre of the circle through the
  darkest point of the bead's rim along rays that point away from its neighbours. The
  ring template's peak is pulled towards a bead's contacts, where two rims darken
  together (0.3-0.5 px at 8 px radii on the faces of a crack, which reads as that much
  more gap); a ray into a gap or a pore sees the bead's own rim alone.
- :func:`neighbour_pairs`: candidate neighbours, the edges of the Delaunay triangulation
  of the centres (beads of one size: the regular triangulation is the Delaunay one).
- :func:`read_contacts`: a pair touches when, across its surface gap and a little either
  side along the line of centres, the image stays below :data:`CONTACT_RATIO` times the
  two beads' own level: light passes a gap, not a contact. Nor does a pair touch where
  the light between its two dark rims rises above both of them by more than
  :data:`GAP_RISE` of the beads' level and :data:`NOISE_SIGMAS` times the image's noise:
  a gap of a pixel or two, too narrow to pass much light through the blur, still shows
  as a bright line between the rims, where a contact shows one dark neck.
- :func:`radius_from_contacts`: the beads' radius in the image, half the median distance
  between touching neighbours.

Everything is in pixels, centres as ``(x, y)`` = (column, row). The constants were set on
simulated micrographs (``benchmarks/study_bead_route.py``), seeds other than the loop
panel's; ``benchmarks/bench_loop_timelapse.py`` measures the reading.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CONTACT_RATIO", "CONTACT_SPAN", "GAP_RISE", "MIN_SCORE", "NOISE_SIGMAS",
           "RING_SCALES", "ROOM", "ROOM_OF_SPACING", "ROOM_SCORE_SHARE", "find_beads",
           "gap_rise", "image_noise", "neighbour_pairs", "radius_from_contacts",
           "read_contacts", "refine_centres"]

#: A pair touches when the brightest point across its gap stays below this multiple of
#: its beads' own level (bead-free background reads about 1.7 times it in brightfield).
CONTACT_RATIO = 1.2
#: How far either side of the surface gap the image is read [bead radii]: a contact's
#: dark neck is narrower than this, a gap's light spreads over it.
CONTACT_SPAN = 0.35
#: A pair is open where the light between its two rims rises above the darker of them
#: by more than this share of the beads' level (and :data:`NOISE_SIGMAS` times the
#: noise): a contact has a single dark neck between the beads' middles.
GAP_RISE = 0.05
#: ... and by more than this many times the image's noise relative to the beads' level,
#: so that noise alone (a 200-photon frame) does not open touching pairs.
NOISE_SIGMAS = 2.0
#: The light between the rims is sought within this distance [bead radii] of the
#: middle of the surface gap, beyond half the gap, and averaged over lines this far
#: either side of the line of centres [bead radii] (along the gap, where a gap's light
#: is the same, and the noise is not).
GAP_WINDOW = 0.2
GAP_LINES = 0.125
#: Rays of :func:`refine_centres`: how many round a bead, the radii searched for the
#: rim's darkest point [the bead's radius], the half-angle blocked round the direction
#: of each neighbour [degrees] and the surface gap under which a bead is a neighbour
#: [mean radii].
RIM_RAYS = 72
RIM_SEARCH = (0.7, 1.15)
RIM_BLOCKED_DEG = 20.0
RIM_NEIGHBOUR_GAP = 0.15
#: A fit that moves a centre further than this [radii] caught something other than the
#: bead's rim (moves over 0.15 radii made the centres worse on the loop panel's dried
#: frames; the template's pull towards the contacts is about 0.05 radii).
RIM_MAX_MOVE = 0.15
#: Ring template radii [expected bead radii], and the least correlation that is a bead.
RING_SCALES = (0.85, 0.92, 1.0, 1.08, 1.15)
MIN_SCORE = 0.2
#: A weaker peak, down to this share of ``min_score``, is a bead where a whole bead has
#: room: at least :data:`ROOM` expected radii from every stronger bead (two radii less a
#: compressed wet contact's overlap) and from the other weak peaks taken.
ROOM_SCORE_SHARE = 0.6
ROOM = 1.7
#: ... or this share of the strong beads' median centre spacing where that is less
#: (1.7 of 1.9 radii): a packing compressed by ``delta_hat`` 0.36 has its wet beads
#: 1.5-1.6 radii apart, so :data:`ROOM` leaves no room anywhere in it, and its beads,
#: whose rims overlap, ring weakly (session 28).
ROOM_OF_SPACING = 0.9
#: ... measured where at least this many strong beads were found.
ROOM_SPACING_BEADS = 7
#: ... and has two stronger beads within this many expected radii (touching reach).
ROOM_NEIGHBOURS_REACH = 2.3
#: Least distance between two bead centres [expected radii]. Touching beads sit two
#: radii apart (1.9 in a wet packing's overlaps); the false peaks of the ring template
#: lie about one radius from a bead's centre, where two or three rims meet.
SEPARATION = 1.3
#: A bead's middle (a ring at 0.3 radii) transmits at most this share of the light that
#: passes a gap nearby (beads about 0.6-0.8 in brightfield); pores and bead-free
#: background, where the ring template also finds dark rims around, transmit it all.
MAX_CENTRE_LEVEL = 0.9
#: How far the local background is sought [radii]: far enough to reach a pore or the
#: outside from inside a compressed wet packing, near enough to follow the illumination.
BACKGROUND_REACH = 10.0
#: Light brighter than this multiple of the beads' middles is bead-free (beads pass
#: about 0.6-0.8 of it in brightfield).
BRIGHTER_THAN_BEADS = 1.3


def _ring(radius, sigma, half):
    # A dark rim at 0.93 of the radius, where a brightfield bead's edge is darkest.
    y, x = np.mgrid[-half:half + 1, -half:half + 1]
    return (-np.exp(-0.5 * ((np.hypot(x, y) - 0.93 * radius) / sigma) ** 2)).astype(np.float32)


def _as_gray(image) -> np.ndarray:
    from .io import to_gray

    if np.ndim(image) not in (2, 3):
        raise ValueError(f"need a 2D gray or RGB image, got shape {np.shape(image)}")
    gray = to_gray(image)
    if not np.all(np.isfinite(gray)):
        raise ValueError("image contains NaN or inf")
    return gray


def _check_radius(radius_px) -> float:
    r = float(radius_px)
    if not (np.isfinite(r) and r >= 2.0):
        raise ValueError(f"bead radius must be at least 2 px to find beads, got {radius_px!r}")
    return r


def _ring_level(gray, centres, radius):
    """(K,) the median gray level over 16 points on a circle of ``radius`` [px] (a
    scalar or one per centre) about each centre ``(x, y)``."""
    from scipy import ndimage as ndi

    angle = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    unit = np.stack([np.cos(angle), np.sin(angle)], axis=-1)[None]
    radius = np.broadcast_to(np.asarray(radius, float), (len(centres),))
    xy = centres[:, None, :] + radius[:, None, None] * unit
    values = ndi.map_coordinates(gray, [xy[..., 1].ravel(), xy[..., 0].ravel()], order=1,
                                 mode="nearest").reshape(xy.shape[:2])
    return np.median(values, axis=1)


def _bead_like(gray, peaks, r, reference=None):
    """(P,) bool: False for the peaks that sit in light that passes a gap, a pore or the
    outside: their middle (a ring at 0.3 radii) is at least ``MAX_CENTRE_LEVEL`` times
    the local background, the brightest blurred level within ``BACKGROUND_REACH``
    radii. Where that brightest level is itself a bead's (inside a compressed packing,
    no bead-free light within reach: under ``BRIGHTER_THAN_BEADS`` times the median
    middle of the ``reference`` peaks, by default ``peaks``), nothing is rejected."""
    import cv2

    if len(peaks) == 0:
        return np.zeros(0, bool)
    # On a grid coarser by a quarter radius: the background varies over many radii.
    k = max(1, int(r // 4))
    blurred = cv2.GaussianBlur(gray, (0, 0), max(1.0, 0.15 * r))
    coarse = cv2.resize(blurred, (max(1, gray.shape[1] // k), max(1, gray.shape[0] // k)),
                        interpolation=cv2.INTER_AREA) if k > 1 else blurred
    size = 2 * int(np.ceil(BACKGROUND_REACH * r / k)) + 1
    coarse = cv2.dilate(coarse, np.ones((size, size), np.uint8))
    rows = np.minimum(peaks[:, 0] // k, coarse.shape[0] - 1)
    cols = np.minimum(peaks[:, 1] // k, coarse.shape[1] - 1)
    background = coarse[rows, cols]
    middle = _ring_level(gray, peaks[:, ::-1].astype(float), 0.3 * r)
    typical = middle if reference is None else _ring_level(
        gray, np.asarray(reference)[:, ::-1].astype(float), 0.3 * r)
    lit = background > BRIGHTER_THAN_BEADS * np.median(typical)
    return ~lit | (middle < MAX_CENTRE_LEVEL * background)


def _strongest_apart(peaks, values, distance):
    """The peaks kept by greedy non-maximum suppression: strongest first, each kept
    unless a kept one lies within ``distance`` [px]; ties by position."""
    from scipy.spatial import cKDTree

    if len(peaks) == 0:
        return peaks
    order = np.lexsort((peaks[:, 1], peaks[:, 0], -values))
    tree = cKDTree(peaks[order].astype(float))
    neighbours = tree.query_ball_point(peaks[order].astype(float), distance)
    keep = np.zeros(len(order), bool)
    for rank, near in enumerate(neighbours):
        keep[rank] = not any(keep[n] for n in near if n < rank)
    return peaks[order[keep]]


def find_beads(image, radius_px: float, *, region=None, min_score: float = MIN_SCORE,
               scales=RING_SCALES, polarity: str = "bright"):
    """Find the bead centres in a micrograph.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like
        Gray micrograph (any linear scale); RGB is converted to luminance.
    radius_px : float
        Expected bead radius [px], at least 2; the beads found may be ``scales`` times
        it.
    region : (H, W) bool array, optional
        Where beads may be (for instance the packing's region, dilated by a radius);
        everywhere by default.
    min_score : float
        Least normalised correlation (-1..1) with the ring that counts as a bead;
        :data:`ROOM_SCORE_SHARE` of it where a whole bead has room (:data:`ROOM`, or
        :data:`ROOM_OF_SPACING` of the strong beads' median spacing where that is less:
        a compressed packing's beads sit closer).
    scales : sequence of float
        Ring radii tried, in units of ``radius_px``.
    polarity : {"bright", "dark"}
        ``"bright"``: the gaps between beads are brighter than the beads (brightfield);
        ``"dark"``: the image is inverted first.

    Returns
    -------
    centres : (K, 2) float
        ``(x, y)`` [px] of each bead, sorted by row then column.
    radii : (K,) float
        The ring radius that matched each bead best, interpolated between the
        templates [px] (the median over many beads is good to about 2%;
        :func:`radius_from_contacts` is better where beads touch).
    """
    import cv2
    from skimage.feature import peak_local_max

    gray = _polarised(image, polarity)
    r = _check_radius(radius_px)
    scales = np.asarray(scales, float)
    sigma = max(0.7, 0.1 * r)
    half = int(np.ceil(1.3 * r * scales.max() + 2 * sigma))
    padded = cv2.copyMakeBorder(gray, half, half, half, half, cv2.BORDER_REFLECT)
    scores = np.stack([cv2.matchTemplate(padded, _ring(s * r, sigma, half),
                                         cv2.TM_CCOEFF_NORMED) for s in scales])
    best = scores.argmax(axis=0)
    score = np.take_along_axis(scores, best[None], axis=0)[0]
    score = np.nan_to_num(score, nan=-1.0)
    labels = None
    if region is not None:
        region = np.asarray(region, dtype=bool)
        if region.shape != gray.shape:
            raise ValueError(f"region has shape {region.shape}, image {gray.shape}")
        labels = region.astype(np.uint8)
    peaks = peak_local_max(score, min_distance=2,
                           threshold_abs=float(ROOM_SCORE_SHARE * min_score),
                           labels=labels, exclude_border=False)
    # A centre within half a radius of the frame's edge is mostly out of view, and the
    # mirrored border makes rings of its own there.
    edge = 0.5 * r
    inside = ((peaks >= edge) & (peaks <= np.array(gray.shape) - 1 - edge)).all(axis=1)
    peaks = peaks[inside]
    strong = score[peaks[:, 0], peaks[:, 1]] >= min_score
    weak, peaks = peaks[~strong], peaks[strong]
    # The beads' own level is judged on the strong peaks alone: the weak ones include
    # pores and background, which would shift it.
    reference = peaks
    peaks = peaks[_bead_like(gray, peaks, r)]
    beads = _strongest_apart(peaks, score[peaks[:, 0], peaks[:, 1]], SEPARATION * r)
    if len(beads) and len(weak):
        weak = weak[_bead_like(gray, weak, r, reference=reference)]
        # A weaker ring where a whole bead has room (a small bead beside a pore, whose
        # bright light dilutes the correlation): far from every bead, and from each
        # other. The template's false peaks sit about a radius from a bead.
        from scipy.spatial import cKDTree

        tree = cKDTree(beads.astype(float))
        room = ROOM * r
        if len(beads) >= ROOM_SPACING_BEADS:
            # The packing's own spacing: a compressed packing's beads sit closer.
            spacing = float(np.median(tree.query(beads.astype(float), 2)[0][:, 1]))
            room = min(room, ROOM_OF_SPACING * spacing)
        weak = weak[tree.query(weak.astype(float))[0] >= room]
        # ... and held among beads, as a bead of the packing is: two of them within
        # touching reach (the correlation's noise outside the packing is not).
        near = tree.query_ball_point(weak.astype(float), ROOM_NEIGHBOURS_REACH * r,
                                     return_length=True) if len(weak) else np.zeros(0)
        weak = weak[np.asarray(near) >= 2]
        weak = _strongest_apart(weak, score[weak[:, 0], weak[:, 1]], room)
        beads = np.concatenate([beads, weak])
    peaks = beads
    peaks = peaks[np.lexsort((peaks[:, 1], peaks[:, 0]))]
    centres = peaks[:, ::-1].astype(float)
    # Sub-pixel: the vertex of the parabola through each peak and its two neighbours.
    for axis in (0, 1):
        step = np.eye(2, dtype=int)[axis]
        i, j = peaks[:, 0], peaks[:, 1]
        inner = ((peaks - step >= 0) & (peaks + step < score.shape)).all(axis=1)
        a = score[np.where(inner, i - step[0], i), np.where(inner, j - step[1], j)]
        c = score[np.where(inner, i + step[0], i), np.where(inner, j + step[1], j)]
        b = score[i, j]
        curve = a - 2 * b + c
        shift = np.where(inner & (curve < 0), 0.5 * (a - c) / np.where(curve < 0, curve, -1), 0.0)
        centres[:, 1 - axis] += np.clip(shift, -0.5, 0.5)
    # The radius: the vertex of the parabola through the scores at the best ring and
    # its two neighbours (the templates step by about 8% of a radius).
    i, j = peaks[:, 0], peaks[:, 1]
    k = best[i, j]
    inner = (k > 0) & (k < len(scales) - 1)
    lo, hi = np.maximum(k - 1, 0), np.minimum(k + 1, len(scales) - 1)
    a, b, c = scores[lo, i, j], scores[k, i, j], scores[hi, i, j]
    curve = a - 2 * b + c
    shift = np.where(inner & (curve < 0), 0.5 * (a - c) / np.where(curve < 0, curve, -1), 0.0)
    shift = np.clip(np.nan_to_num(shift), -0.5, 0.5)
    step = np.where(shift < 0, scales[k] - scales[lo], scales[hi] - scales[k])
    radii = (scales[k] + shift * step) * r
    return centres, radii


def refine_centres(image, centres, radii, *, iterations: int = 2,
                   polarity: str = "bright"):
    """Bead centres fitted to the beads' own dark rims, clear of their neighbours.

    Along :data:`RIM_RAYS` rays from each centre, the darkest point between
    :data:`RIM_SEARCH` times its radius (sub-pixel, the vertex of a parabola) is a point
    of its rim, unless the ray points within :data:`RIM_BLOCKED_DEG` of a neighbour
    (a bead whose surface gap is under :data:`RIM_NEIGHBOUR_GAP` mean radii), where the
    two rims darken together at the contact. The centre is that of the least-squares
    circle through the clear rays' points (Kasa's algebraic fit), repeated
    ``iterations`` times from the new centre.

    Parameters
    ----------
    image : (H, W) array_like
    centres : (K, 2) float
        Centres ``(x, y)`` [px], for instance :func:`find_beads`'s.
    radii : float or (K,) float
        Bead radii [px] (to about 10%), which scale the search.
    iterations : int
    polarity : {"bright", "dark"}

    Returns
    -------
    centres : (K, 2) float
        The refined centres [px]. A bead keeps its centre where fewer than 8 rays are
        clear, where they lie to one side (their mean direction over 0.5 long), or where
        the fit moves it by more than :data:`RIM_MAX_MOVE` radii.
    rim_radii : (K,) float
        The radius of each fitted circle [px] (the rim's darkest line, about 0.9 of the
        bead's radius in brightfield); ``radii`` where the centre was kept.
    """
    from scipy import ndimage as ndi
    from scipy.spatial import cKDTree

    gray = _polarised(image, polarity)
    centres = np.asarray(centres, float).reshape(-1, 2)
    k = len(centres)
    radii = np.broadcast_to(np.asarray(radii, float), (k,)).copy()
    if k == 0:
        return centres.copy(), radii
    angle = np.linspace(0.0, 2 * np.pi, RIM_RAYS, endpoint=False)
    ray = np.stack([np.cos(angle), np.sin(angle)], axis=-1)          # (A, 2)
    # Rays blocked by a neighbour, from the centres given (they move by a fraction of a
    # pixel, not enough to change which rays meet a neighbour).
    mean_r = float(radii.mean())
    pairs = cKDTree(centres).query_pairs(2 * radii.max() + RIM_NEIGHBOUR_GAP * mean_r,
                                         output_type="ndarray").reshape(-1, 2)
    d = np.linalg.norm(centres[pairs[:, 1]] - centres[pairs[:, 0]], axis=1)
    pairs = pairs[d - radii[pairs].sum(axis=1) < RIM_NEIGHBOUR_GAP * mean_r]
    blocked = np.zeros((k, RIM_RAYS), bool)
    if len(pairs):
        towards = centres[pairs[:, 1]] - centres[pairs[:, 0]]
        towards /= np.linalg.norm(towards, axis=1, keepdims=True)
        cos_blocked = np.cos(np.radians(RIM_BLOCKED_DEG))
        np.logical_or.at(blocked, pairs[:, 0], (towards @ ray.T) > cos_blocked)   # (P, A)
        np.logical_or.at(blocked, pairs[:, 1], (-towards @ ray.T) > cos_blocked)
    clear = ~blocked
    n_clear = clear.sum(axis=1)
    balanced = np.linalg.norm(clear @ ray / np.maximum(n_clear, 1)[:, None], axis=1) <= 0.5
    usable = (n_clear >= 8) & balanced
    steps = np.linspace(RIM_SEARCH[0], RIM_SEARCH[1], 19)
    start = centres.copy()
    out, rim = centres.copy(), radii.copy()
    for _ in range(max(1, int(iterations))):
        reach = steps[None, :] * radii[:, None]                      # (K, S) [px]
        pts = out[:, None, None, :] + reach[:, None, :, None] * ray[None, :, None, :]
        v = ndi.map_coordinates(gray, [pts[..., 1].ravel(), pts[..., 0].ravel()], order=1,
                                mode="nearest").reshape(pts.shape[:3])  # (K, A, S)
        j = np.clip(v.argmin(axis=2), 1, len(steps) - 2)
        a, b, c = (np.take_along_axis(v, (j + o)[..., None], axis=2)[..., 0]
                   for o in (-1, 0, 1))
        curve = a - 2 * b + c
        shift = np.where(curve > 0, 0.5 * (a - c) / np.where(curve > 0, curve, 1.0), 0.0)
        at = steps[0] + (j + np.clip(shift, -0.5, 0.5)) * (steps[1] - steps[0])
        dark = at * radii[:, None]                                     # (K, A) [px]
        x = out[:, 0, None] + dark * ray[None, :, 0]                 # (K, A) rim points
        y = out[:, 1, None] + dark * ray[None, :, 1]
        # Kasa's fit, x^2 + y^2 = 2 a x + 2 b y + c, by the normal equations of the clear
        # rays only, bead by bead (relative to the current centre, for conditioning).
        xr, yr = x - out[:, 0, None], y - out[:, 1, None]
        w = clear.astype(float)
        design = np.stack([xr, yr, np.ones_like(xr)], axis=-1)        # (K, A, 3)
        lhs = np.einsum("ka,kai,kaj->kij", w, design, design)
        rhs = np.einsum("ka,kai,ka->ki", w, design, xr ** 2 + yr ** 2)
        solvable = usable & (np.abs(np.linalg.det(lhs)) > 1e-9)
        sol = np.zeros((k, 3))
        if solvable.any():
            sol[solvable] = np.linalg.solve(lhs[solvable], rhs[solvable][..., None])[..., 0]
        moved = out + 0.5 * sol[:, :2]
        circle = np.sqrt(np.maximum(sol[:, 2] + 0.25 * (sol[:, :2] ** 2).sum(axis=1), 0.0))
        ok = solvable & (np.linalg.norm(moved - start, axis=1) < RIM_MAX_MOVE * radii)
        out = np.where(ok[:, None], moved, out)
        rim = np.where(ok, circle, rim)
    return out, rim


def neighbour_pairs(centres) -> np.ndarray:
    """Candidate neighbours: the Delaunay edges of ``centres`` (K, 2), as (E, 2) int with
    ``i < j``, sorted. Fewer than three beads (or all in a line) give the pairs of
    consecutive beads."""
    from scipy.spatial import Delaunay, QhullError

    centres = np.asarray(centres, float).reshape(-1, 2)
    k = len(centres)
    if k < 2:
        return np.zeros((0, 2), np.int64)
    try:
        tri = Delaunay(centres).simplices
    except (QhullError, ValueError):  # collinear or too few: neighbours along the line
        order = np.lexsort((centres[:, 1], centres[:, 0]))
        e = np.column_stack([order[:-1], order[1:]])
        return np.unique(np.sort(e, axis=1), axis=0).astype(np.int64)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0).astype(np.int64)


def image_noise(image) -> float:
    """Standard deviation of the pixel-to-pixel noise of an image [its gray units].

    The image filtered with the 3x3 mask ``[[1, -2, 1], [-2, 4, -2], [1, -2, 1]]``,
    which cancels any plane and most of a smooth image and multiplies white noise's
    standard deviation by 6 (Immerkaer 1996); the median of its magnitude over the
    image, rather than the mean, so that the edges of beads and cracks do not count.
    """
    import cv2

    gray = _as_gray(image)    # refuses images too small to analyse
    mask = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)
    filtered = cv2.filter2D(gray.astype(np.float32), -1, mask)[1:-1, 1:-1]
    # 1.4826: the median of |x| of a normal variable is 0.6745 of its standard deviation.
    return float(1.4826 * np.median(np.abs(filtered)) / 6.0)


def gap_rise(image, centres, radius_px, pairs, *, span: float = CONTACT_SPAN,
             polarity: str = "bright") -> np.ndarray:
    """How far the light between two beads' rims rises above the darker rim.

    Along the line of centres, from ``span`` radii inside one bead to ``span`` inside
    the other (averaged over lines :data:`GAP_LINES` radii either side, along the gap),
    the brightest point within :data:`GAP_WINDOW` radii of the middle of the surface gap
    (beyond half the gap) less the darker of the two minima either side of it, over the
    two beads' own level. A contact has one dark neck there (a rise near 0); a gap has a
    bright line between two dark rims, however narrow.

    Parameters
    ----------
    image : (H, W) array_like
    centres : (K, 2) float
        Bead centres ``(x, y)`` [px].
    radius_px : float or (K,) float
        Bead radii [px].
    pairs : (E, 2) int
    span : float
        As in :func:`read_contacts`.
    polarity : {"bright", "dark"}

    Returns
    -------
    (E,) float
        The rise, in units of the beads' level (the median over a ring at half a
        radius, as in :func:`read_contacts`).
    """
    if len(np.asarray(pairs).reshape(-1, 2)) == 0:
        return np.zeros(0)
    pair = _across_pairs(_polarised(image, polarity), centres, radius_px, pairs, span=span,
                         samples=41, lines=np.linspace(-GAP_LINES, GAP_LINES, 5))
    profile, along = pair["profile"], pair["along"]
    central = np.abs(along) <= (pair["half_gap"] + GAP_WINDOW * pair["mean_r"])[:, None]
    top = np.where(central, profile, -np.inf).argmax(axis=1)
    peak = profile[np.arange(len(top)), top]
    index = np.arange(profile.shape[1])[None, :]
    left = np.where(index <= top[:, None], profile, np.inf).min(axis=1)
    right = np.where(index >= top[:, None], profile, np.inf).min(axis=1)
    return (peak - np.maximum(left, right)) / np.maximum(pair["bead_level"], 1e-12)


def _across_pairs(gray, centres, radius_px, pairs, *, span, samples, lines=(0.0,)):
    """The light along each pair's line of centres, from ``span`` mean radii inside one
    bead to as far inside the other (beyond half the surface gap), averaged over lines
    ``lines`` mean radii to either side; with the pairs' geometry and beads' level.

    Returns a dict: ``profile`` (E, samples) gray levels, ``along`` (E, samples) [px]
    from the middle of the surface gap, ``gap`` and ``half_gap`` (E,) [px], ``mean_r``
    [px], ``level`` (K,) each bead's own level and ``bead_level`` (E,) the pair's mean.
    """
    from scipy import ndimage as ndi

    centres = np.asarray(centres, float).reshape(-1, 2)
    radii = np.broadcast_to(np.asarray(radius_px, float), (len(centres),))
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    a, b = centres[pairs[:, 0]], centres[pairs[:, 1]]
    d = np.linalg.norm(b - a, axis=1)
    unit = (b - a) / np.maximum(d, 1e-9)[:, None]
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=-1)
    gap = d - radii[pairs].sum(axis=1)
    middle = a + unit * ((d + radii[pairs[:, 0]] - radii[pairs[:, 1]]) / 2)[:, None]
    mean_r = float(radii.mean())
    half_gap = np.maximum(gap, 0) / 2
    t = np.linspace(-1.0, 1.0, samples)
    along = t[None, :] * (half_gap + span * mean_r)[:, None]
    profile = np.zeros(along.shape)
    for w in np.asarray(lines, float) * mean_r:
        pts = middle[:, None, :] + along[..., None] * unit[:, None, :] + w * normal[:, None, :]
        profile += ndi.map_coordinates(gray, [pts[..., 1].ravel(), pts[..., 0].ravel()],
                                       order=1, mode="nearest").reshape(along.shape)
    profile /= len(lines)
    # Each bead's own level: the median over a ring at half its radius (inside the dark
    # rim, outside the bright centre). Against it, not against the background, so that
    # uneven illumination and the packing's outline do not enter.
    level = _ring_level(gray, centres, 0.5 * radii)
    return dict(profile=profile, along=along, gap=gap, half_gap=half_gap, mean_r=mean_r,
                level=level, bead_level=0.5 * (level[pairs[:, 0]] + level[pairs[:, 1]]))


def _polarised(image, polarity):
    gray = _as_gray(image)
    if polarity == "dark":
        return gray.max() - gray
    if polarity != "bright":
        raise ValueError(f"polarity must be 'bright' or 'dark', got {polarity!r}")
    return gray


def read_contacts(image, centres, radius_px, pairs, *, ratio: float = CONTACT_RATIO,
                  span: float = CONTACT_SPAN, rise: float | None = GAP_RISE,
                  polarity: str = "bright") -> np.ndarray:
    """Which neighbour pairs touch in the image (module docstring).

    Parameters
    ----------
    image : (H, W) array_like
    centres : (K, 2) float
        Bead centres ``(x, y)`` [px].
    radius_px : float or (K,) float
        Bead radii [px].
    pairs : (E, 2) int
        The pairs to judge.
    ratio, span : float
        :data:`CONTACT_RATIO` and :data:`CONTACT_SPAN`.
    rise : float or None
        A pair whose :func:`gap_rise` exceeds this share of its beads' level, and
        :data:`NOISE_SIGMAS` times the image's noise (:func:`image_noise`) relative to
        the beads' median level, is open (:data:`GAP_RISE`). None: the light across the
        gap alone decides (the reading before session 25).
    polarity : {"bright", "dark"}
        As in :func:`find_beads`.

    Returns
    -------
    (E,) bool
        True where the pair touches. A pair whose surface gap (from the centres and
        radii) exceeds a bead radius never does.
    """
    gray = _polarised(image, polarity)
    centres = np.asarray(centres, float).reshape(-1, 2)
    radii = np.broadcast_to(np.asarray(radius_px, float), (len(centres),))
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        return np.zeros(0, bool)
    pair = _across_pairs(gray, centres, radii, pairs, span=span, samples=15)
    across = pair["profile"].max(axis=1)
    touching = (across < ratio * pair["bead_level"]) & (pair["gap"] < pair["mean_r"])
    if rise is not None and touching.any():
        least = max(float(rise),
                    NOISE_SIGMAS * image_noise(gray) / float(np.median(pair["level"])))
        judged = np.flatnonzero(touching)
        lit = gap_rise(gray, centres, radii, pairs[judged], span=span) > least
        touching[judged[lit]] = False
    return touching


def radius_from_contacts(centres, pairs, contact) -> float:
    """Half the median centre distance of the touching pairs [px] (NaN with none).

    Touching beads sit one diameter apart (a dried contact overlaps by a few percent of a
    radius at most), so this is the beads' radius to better than the ring templates'
    steps.
    """
    centres = np.asarray(centres, float).reshape(-1, 2)
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)[np.asarray(contact, bool)]
    if len(pairs) == 0:
        return float("nan")
    return 0.5 * float(np.median(np.linalg.norm(centres[pairs[:, 1]] - centres[pairs[:, 0]],
                                                axis=1)))
