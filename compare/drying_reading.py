"""The crack network of a drying time lapse, read from its beads by the simulation's rule.

One micrograph of a dried packing shows where beads touch, not which neighbours held a
capillary bridge before drying; the crack rule (``dem.crack_size``) decides from the
bridges, and on disordered packings the two readings it allows differ by a median 22%
in ``N`` (``benchmarks/results/observable_truth.md``). A time lapse of the drying shows
both, so :func:`read_drying` reads the network the way the simulation defines it:

1. the wet frame: the beads (:func:`crackvision.beads.find_beads`) and which neighbours
   touch (:func:`crackvision.beads.read_contacts`); those contacts are the bonds;
2. every frame after it: the beads found and linked to the previous frame's
   (:func:`crackvision.tracking.track`), so that each wet bead is known in the dried
   frame;
3. the dried (last) frame: which bonds still touch (intact) and which opened (broken);
   the clusters are the components of the intact bonds;
4. the crack network and ``N`` by the simulation's own rule
   (:func:`dem.crack_size.crack_network`, :func:`dem.crack_size.crack_size`): ``N`` is
   ``N_cells``, lengths are the rule's (outline plus power-diagram edges between
   cracked neighbours).

A bead lost on the way (it jumped further than the tracker follows where a crack
opened beside it, or the dried frame's finder missed it) is sought in the dried frame
where its bonded neighbours carried it (:func:`_recover`). Beads not found in the wet
frame, or lost and not found again, are left out of the dried frame; each leaves a
hole, which the rule reads as a pore or, next to a broken bond, a crack. The reading
reports how many were lost. It lives in ``compare`` because it uses both
``crackvision`` (the image) and ``dem`` (the rule): one definition of a crack for the
simulation and the image.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from crackvision.beads import GAP_RISE

__all__ = ["DryingReading", "draw_reading", "read_drying"]

#: Largest displacement of a bead between consecutive frames [bead radii] that the
#: tracker follows; half the distance to a touching neighbour is one radius.
MAX_STEP = 0.7
#: ``N_err`` is half the spread of ``N`` with the contact threshold
#: (:data:`crackvision.beads.CONTACT_RATIO`, 1.2 times the beads' level) moved by this
#: much either way: how much the reading hangs on that one judgement.
CONTACT_RATIO_STEP = 0.1
#: Bead radius [px] at which the frames between the first and the last are searched.
TRACK_PX = 8.0
#: Share of the wet frame's beads lost on the way above which the reading warns (the
#: loop panel loses under 3 % where frames come often enough).
LOST_WARNING = 0.05
#: A bead lost on the way is sought this far [dried radii] from where its bonded
#: neighbours carried it (:func:`_recover`): one lost at a crack's opening leaves
#: them, and is predicted 0.6-1.1 radii off at the loop panel's cadence.
RECOVER_REACH = 1.5
#: ... among the dried frame's beads that lie at least this far [dried radii] from every
#: followed bead: two beads' centres are two radii apart less their overlap (1.9 in a
#: compressed wet packing), and the ring template's false peaks lie 1.0-1.3 radii from a
#: bead (:data:`crackvision.beads.SEPARATION`).
RECOVER_CLEAR = 1.6


@dataclass(frozen=True)
class DryingReading:
    """What :func:`read_drying` read from a time lapse.

    Lengths are in pixels, with ``_um`` twins when the pixel size is known.

    Attributes
    ----------
    N : float
        ``N_cells`` [beads] of the dried frame, by the simulation's rule.
    N_err : float
        Half the spread of ``N`` with the contact threshold moved by
        :data:`CONTACT_RATIO_STEP` either way (the contact judgement's part of the
        error; the beads lost are counted in ``beads_lost``).
    n_clusters : int
        Components of the intact bonds (lone beads included).
    crack_length_px, interior_crack_length_px, boundary_length_px : float
        ``L_c`` (outline included), its interior part and the outline [px].
    beads : int
        Beads followed from the wet frame to the dried one (the network's beads).
    beads_lost : int
        Beads found in the wet frame but not followed to the dried one.
    bonds, bonds_intact : int
        Contacts in the wet frame between followed beads, and those that still touch.
    radius_wet_px, radius_dried_px : float
        Bead radius in the first and last frames [px]: half the median distance of
        touching neighbours (short of the radius by half their overlap, 5% in a wet
        packing compressed as the simulation's).
    positions : (F, K, 2) float
        Each wet bead's position in every frame [px], NaN where it was not found.
    bond_pairs : (B, 2) int
        The bonds, as indices into the wet frame's beads.
    intact : (B,) bool
        Whether each bond still touches in the dried frame (False for a bond with a
        lost bead).
    pixel_um : float or None
    warnings : tuple of str
        One-line caveats: many beads lost (frames too far apart, or beads too small),
        few beads found.
    """

    N: float
    N_err: float
    n_clusters: int
    crack_length_px: float
    interior_crack_length_px: float
    boundary_length_px: float
    beads: int
    beads_lost: int
    bonds: int
    bonds_intact: int
    radius_wet_px: float
    radius_dried_px: float
    positions: np.ndarray = field(repr=False)
    bond_pairs: np.ndarray = field(repr=False)
    intact: np.ndarray = field(repr=False)
    pixel_um: float | None = None
    warnings: tuple = ()

    def summary(self) -> dict:
        """Scalars for a table row or ``--json`` (lengths also in um when known)."""
        out = {"N": self.N, "N_err": self.N_err, "n_clusters": self.n_clusters,
               "beads": self.beads, "beads_lost": self.beads_lost, "bonds": self.bonds,
               "bonds_intact": self.bonds_intact, "radius_wet_px": self.radius_wet_px,
               "radius_dried_px": self.radius_dried_px,
               "frames": int(self.positions.shape[0]), "pixel_size_um": self.pixel_um,
               "warnings": list(self.warnings)}
        for name in ("crack_length", "interior_crack_length", "boundary_length"):
            px = getattr(self, f"{name}_px")
            out[f"{name}_px"] = px
            if self.pixel_um is not None:
                out[f"{name}_um"] = px * self.pixel_um
        return out


def _frame_radius(image, centres, guess, pairs=None, **opts):
    from crackvision.beads import neighbour_pairs, radius_from_contacts, read_contacts

    pairs = neighbour_pairs(centres) if pairs is None else pairs
    contact = read_contacts(image, centres, guess, pairs, **opts)
    r = radius_from_contacts(centres, pairs, contact)
    return (guess if not np.isfinite(r) else r), pairs


def _coarse_factor(radius_px, track_px):
    """The integer factor by which a frame is shrunk for tracking (1: not at all)."""
    if track_px is None:
        return 1
    return max(1, int(radius_px // track_px))


def _find_coarse(image, radius_px, track_px, **find):
    """:func:`crackvision.beads.find_beads` on the image shrunk so that the beads have
    about ``track_px`` px radii (area averaging), centres and radii in full-size pixels.
    A frame shrunk by ``k`` has pixel ``j`` over full-size pixels ``k j .. k j + k - 1``,
    so its centre is at ``k j + (k - 1) / 2``."""
    import cv2

    from crackvision.beads import find_beads
    from crackvision.io import to_gray

    k = _coarse_factor(radius_px, track_px)
    if k == 1:
        return find_beads(image, radius_px, **find)
    gray = to_gray(image)
    small = cv2.resize(gray, (gray.shape[1] // k, gray.shape[0] // k),
                       interpolation=cv2.INTER_AREA)
    centres, radii = find_beads(small, radius_px / k, **find)
    return centres * k + (k - 1) / 2, radii * k


def _matched_bonds(found, centres, pairs, reach):
    """``pairs`` of beads at ``centres`` (px), as pairs of the ``found`` beads that each
    matches within ``reach`` px (one to one, nearest first); (B', 2) int, sorted, each
    pair once, those with an unmatched bead dropped."""
    from crackvision.tracking import link

    centres = np.asarray(centres, float)
    pairs = np.asarray(pairs)
    if centres.ndim != 2 or centres.shape[1] != 2 or pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ValueError(f"wet_bonds must be ((K, 2) centres, (B, 2) pairs), got shapes "
                         f"{centres.shape} and {pairs.shape}")
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= len(centres)):
        raise ValueError(f"wet_bonds: pair indices must lie in 0..{len(centres) - 1}")
    match = link(centres, found, reach)
    both = match[pairs.astype(np.int64)].reshape(-1, 2)
    # Sorted, and each pair once (a list may hold a bond twice, or both ways round).
    return np.unique(np.sort(both[(both >= 0).all(axis=1)], axis=1), axis=0)


def _recover(positions, dried_found, bonds, radius, search=None, *,
             reach=None, clear=None):
    """Give the beads lost on the way a dried position, in place, where one can be had.

    A bead last seen in frame ``f`` is predicted in the dried frame at its position
    there plus the mean displacement, from ``f`` to the dried frame, of its bonded
    neighbours that were followed to the end. Each prediction is linked
    (:func:`crackvision.tracking.link`, within ``reach`` dried radii, default
    :data:`RECOVER_REACH`) to a dried-frame bead that no track took and that lies at
    least ``clear`` radii (:data:`RECOVER_CLEAR`) from every followed bead: nearer one
    it is the ring template's false peak, not a bead. A prediction still unmatched is
    passed to ``search`` (``(G, 2) px -> (C, 2) px``: beads sought again near them,
    with weaker rings), and linked within half a radius to what it finds that is as
    clear. ``radius`` is the dried bead radius [px].
    """
    from scipy.spatial import cKDTree

    from crackvision.tracking import link

    reach = RECOVER_REACH if reach is None else reach
    clear = RECOVER_CLEAR if clear is None else clear
    seen = np.isfinite(positions).all(axis=2)                      # (F, K)
    lost = np.flatnonzero(~seen[-1] & seen[0])
    if len(lost) == 0 or len(bonds) == 0 or not seen[-1].any():
        return
    last_seen = positions.shape[0] - 1 - np.argmax(seen[::-1], axis=0)
    both = np.concatenate([bonds, bonds[:, ::-1]])
    guess = np.full((len(lost), 2), np.nan)
    for n, k in enumerate(lost):
        f = last_seen[k]
        mates = both[both[:, 0] == k, 1]
        mates = mates[seen[f, mates] & seen[-1, mates]]
        if len(mates):
            move = (positions[-1, mates] - positions[f, mates]).mean(axis=0)
            guess[n] = positions[f, k] + move

    def unplaced():
        return np.flatnonzero(np.isfinite(guess).all(axis=1)
                              & ~np.isfinite(positions[-1, lost]).all(axis=1))

    def place(candidates, within):
        """Link the unplaced predictions to those ``candidates`` [px] that are clear of
        every bead in the dried frame so far (the ones just placed included)."""
        candidates = np.asarray(candidates, float).reshape(-1, 2)
        dried = positions[-1][np.isfinite(positions[-1]).all(axis=1)]
        if len(candidates):
            candidates = candidates[cKDTree(dried).query(candidates)[0] >= clear * radius]
        todo = unplaced()
        if len(candidates) == 0 or len(todo) == 0:
            return
        match = link(guess[todo], candidates, within * radius)
        hit = match >= 0
        positions[-1, lost[todo[hit]]] = candidates[match[hit]]

    taken = link(positions[-1], dried_found, 0.5 * radius)
    place(np.delete(dried_found, taken[taken >= 0], axis=0), reach)
    if search is not None and len(unplaced()):
        place(search(guess[unplaced()]), 0.5)


def read_drying(images, radius_px: float, *, pixel_um: float | None = None,
                max_step: float = MAX_STEP, memory: int = 3, min_score: float | None = None,
                polarity: str = "bright", track_px: float | None = TRACK_PX,
                contact_ratio: float | None = None, contact_rise: float | None = GAP_RISE,
                refine: bool = True, carry: bool = True, wet_bonds=None,
                progress: bool = False) -> DryingReading:
    """Read the crack network of a drying packing from a time lapse of it.

    Parameters
    ----------
    images : iterable of (H, W) array_like
        The frames, wet first and dried last, taken often enough that a bead moves less
        than ``max_step`` radii from one to the next, by one camera that does not move.
        Read one at a time (a generator over a long stack is fine).
    radius_px : float
        Wet bead radius in the first frame [px] (to about 10%; at least 2 px, and 8 or
        more for contacts that read reliably).
    pixel_um : float, optional
        Pixel size [um], for the lengths in um.
    max_step : float
        Largest displacement between consecutive frames [bead radii].
    memory : int
        Frames a bead may go unfound and still be followed.
    min_score : float, optional
        Least ring correlation that is a bead (default
        :data:`crackvision.beads.MIN_SCORE`).
    polarity : {"bright", "dark"}
        Whether the gaps between beads are brighter than the beads (brightfield).
    track_px : float or None
        The frames between the first and the last are searched shrunk so that the
        beads have about this radius [px] (an integer factor; :data:`TRACK_PX`): they
        serve the tracking only, and cost the square of the factor less. The first and
        last frames are read at full size. None: every frame at full size (the
        reference; ``benchmarks/bench_loop_timelapse.py`` compares the two).
    contact_ratio : float, optional
        A pair touches where the light across its gap stays under this multiple of
        its beads' own level (default :data:`crackvision.beads.CONTACT_RATIO`), in the
        wet frame (the bonds) and the dried one (the intact bonds).
    contact_rise : float or None
        A pair is open where the light between its rims rises by more than this share
        of its beads' level (and twice the image's noise; :func:`crackvision.beads.
        read_contacts`, default :data:`crackvision.beads.GAP_RISE`), in both frames.
        None: the light across the gap alone decides (the reading before session 25).
    refine : bool
        Fit the dried frame's centres to the beads' rims
        (:func:`crackvision.beads.refine_centres`): the ring template's centres sit
        0.3-0.5 px towards a bead's contacts on the faces of a crack at 8 px radii, and
        the rule reads that as more crack. Not the wet frame's: its compressed contacts
        leave too few rays clear of a neighbour, and its contacts read well without.
        False: the template's centres (the reading before session 25).
    carry : bool
        A bead lost on the way (a jump at a crack's opening, longer than ``max_step``)
        is sought in the dried frame where its wet-frame contacts carried it since it
        was last seen (:func:`_recover`): among the beads no track took, up to
        :data:`RECOVER_REACH` radii off and clear of the followed beads, then as a
        weaker ring within half a radius. False: lost beads stay lost (the reading
        before session 25; session 25's sought them within half a radius only).
    wet_bonds : tuple of ((K, 2) float, (B, 2) int), optional
        Bonds known from elsewhere, used instead of the wet frame's contacts: the wet
        centres [px, (x, y)] of ``K`` beads in the first frame's pixels and ``B`` pairs
        of indices into them (a simulation's own bonds drawn by the same camera, or
        bridges seen in another channel). Each bead is matched to the nearest bead
        found in the wet frame within half a radius; a bond with an unmatched bead is
        dropped. The dried frame is read as usual, and ``N_err`` then holds only its
        contact judgement. ``benchmarks/bench_loop_timelapse.py`` uses it to measure
        what the wet frame cannot show: which touching beads hold a bridge.
    progress : bool
        Show a tqdm bar over the frames.

    Returns
    -------
    DryingReading

    Raises
    ------
    ValueError
        Fewer than two frames, frames of different shapes, or too few beads found in
        the wet frame (under 3) for a network.
    """
    from crackvision.beads import (CONTACT_RATIO, MIN_SCORE, ROOM_SCORE_SHARE, find_beads,
                                   read_contacts, refine_centres)
    from crackvision.tracking import link, track
    from dem.crack_size import crack_network, crack_size
    from dem.result import cluster_labels

    if pixel_um is not None and not (np.isfinite(pixel_um) and pixel_um > 0):
        raise ValueError(f"pixel size must be a positive number of um, got {pixel_um!r}")
    if not (np.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be a positive number of radii, got {max_step!r}")
    if track_px is not None and not (np.isfinite(track_px) and track_px >= 2):
        raise ValueError(f"track_px must be at least 2 px (or None), got {track_px!r}")
    find = dict(min_score=MIN_SCORE if min_score is None else float(min_score),
                polarity=polarity)
    ratio0 = CONTACT_RATIO if contact_ratio is None else float(contact_ratio)
    if not (np.isfinite(ratio0) and ratio0 > CONTACT_RATIO_STEP):
        raise ValueError(f"contact_ratio must be a number above {CONTACT_RATIO_STEP:g}, "
                         f"got {contact_ratio!r}")
    if contact_rise is not None and not (np.isfinite(contact_rise) and contact_rise >= 0):
        raise ValueError(f"contact_rise must be a non-negative number (or None), "
                         f"got {contact_rise!r}")
    judge = dict(polarity=polarity, rise=contact_rise)   # how every contact is read
    # Later frames: templates around the previous frame's radius, which shrinks slowly.
    near = (0.9, 0.95, 1.0, 1.05, 1.1)

    bar = None
    if progress:
        from tqdm.auto import tqdm

        total = len(images) if hasattr(images, "__len__") else None
        bar = tqdm(total=total, unit="frame", desc="tracking beads", leave=False)
    # Frame by frame, so that a long stack is never held in memory: only the wet and
    # the latest frame are kept.
    first = last = None
    found, steps = [], []
    try:
        for im in images:
            if first is None:
                first = np.asarray(im)
                centres0, rings = find_beads(first, radius_px, **find)
                if len(centres0) < 3:
                    raise ValueError(f"found {len(centres0)} beads in the wet frame; check "
                                     "radius_px and polarity")
                r_wet, pairs0 = _frame_radius(first, centres0, float(np.median(rings)),
                                              **judge)
                if wet_bonds is None:
                    bonds = pairs0[read_contacts(first, centres0, r_wet, pairs0,
                                                 ratio=ratio0, **judge)]
                else:
                    bonds = _matched_bonds(centres0, *wet_bonds, 0.5 * r_wet)
                found, r = [centres0], r_wet
            else:
                im = np.asarray(im)
                if im.shape[:2] != first.shape[:2]:
                    raise ValueError(f"the frames differ in size: {first.shape[:2]} and "
                                     f"{im.shape[:2]} (frame {len(found)})")
                last = im
                c, rings = _find_coarse(im, r, track_px, scales=near, **find)
                steps.append(max_step * r)
                found.append(c)
                if len(c) >= 3:
                    r, _ = _frame_radius(im, c, float(np.median(rings)), **judge)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    if last is None:
        raise ValueError("a time lapse needs at least two frames (wet and dried)")
    positions = track(found, steps, memory=memory)
    if _coarse_factor(r, track_px) > 1 or refine:
        # The dried frame's centres enter the rule: find them again at full resolution
        # (and fit them to the beads' rims).
        fine, fine_r = find_beads(last, r, scales=near, **find)
        if refine:
            fine = refine_centres(last, fine, fine_r, polarity=polarity)[0]
        match = link(positions[-1], fine, 0.5 * r)
        positions[-1, match >= 0] = fine[match[match >= 0]]
        found[-1] = fine
    if carry:
        def search(guesses):
            # Weaker rings (the finder's share for a bead with room) within half a
            # radius of each prediction: a bead beside a crack's light correlates less.
            region = np.zeros(last.shape[:2], bool)
            for x, y in guesses:
                # The disc of half a radius, drawn in its own box only.
                rows = slice(max(0, int(np.floor(y - 0.5 * r))),
                             min(region.shape[0], int(np.ceil(y + 0.5 * r)) + 1))
                cols = slice(max(0, int(np.floor(x - 0.5 * r))),
                             min(region.shape[1], int(np.ceil(x + 0.5 * r)) + 1))
                yy, xx = np.ogrid[rows, cols]
                region[rows, cols] |= (xx - x) ** 2 + (yy - y) ** 2 <= (0.5 * r) ** 2
            c, c_r = find_beads(last, r, region=region, scales=near,
                                **{**find, "min_score": ROOM_SCORE_SHARE * find["min_score"]})
            if refine and len(c):
                c = refine_centres(last, c, c_r, polarity=polarity)[0]
            return c

        _recover(positions, found[-1], bonds, r, search)
    dried = positions[-1]
    kept = np.isfinite(dried).all(axis=1)
    r_dried, _ = _frame_radius(last, found[-1], r, **judge)

    if int(kept.sum()) < 3:
        raise ValueError(f"only {int(kept.sum())} beads were followed to the dried frame; "
                         "take frames more often or check radius_px")
    # The network's beads: those followed to the end, renumbered.
    index = np.full(len(centres0), -1, np.int64)
    index[kept] = np.arange(int(kept.sum()))
    centres = dried[kept]
    radii = np.full(len(centres), r_dried)

    def network(bonds, ratio):
        """Bonds between followed beads, which of them touch in the dried frame, the
        rule's network and ``N_cells``."""
        both = kept[bonds].all(axis=1) if len(bonds) else np.zeros(0, bool)
        sub = index[bonds[both]]
        touching = read_contacts(last, centres, r_dried, sub, ratio=ratio, **judge)
        labels = cluster_labels(len(centres), sub, touching)
        geo = crack_network(centres, radii, labels, sub, touching)
        return both, touching, labels, geo, crack_size(geo, radii)["N_cells"]

    both, touching, labels, geo, n_cells = network(bonds, ratio0)
    # The uncertainty of the contact judgement: N with the contact threshold moved by
    # CONTACT_RATIO_STEP either way, in both frames.
    spread = [n_cells]
    for ratio in (ratio0 - CONTACT_RATIO_STEP, ratio0 + CONTACT_RATIO_STEP):
        other = bonds if wet_bonds is not None else \
            pairs0[read_contacts(first, centres0, r_wet, pairs0, ratio=ratio, **judge)]
        spread.append(network(other, ratio)[-1])
    intact = np.zeros(len(bonds), bool)
    intact[np.flatnonzero(both)] = touching
    interior = float(geo["medial_interior_length"])
    boundary = float(geo["boundary_length"])
    warnings = []
    lost = int((~kept).sum())
    if lost > LOST_WARNING * len(kept):
        # Each lost bead leaves a hole that the rule reads as a pore or a crack.
        warnings.append(f"{lost} of {len(kept)} beads were not followed to the dried frame "
                        f"(N is unreliable): take frames more often (a bead may move at "
                        f"most {max_step:g} radii between frames) or check radius_px")
    return DryingReading(
        N=float(n_cells), N_err=0.5 * float(max(spread) - min(spread)),
        n_clusters=int(labels.max() + 1) if len(labels) else 0,
        crack_length_px=interior + boundary, interior_crack_length_px=interior,
        boundary_length_px=boundary, beads=int(kept.sum()),
        beads_lost=int((~kept).sum()), bonds=int(both.sum()),
        bonds_intact=int(touching.sum()), radius_wet_px=float(r_wet),
        radius_dried_px=float(r_dried),
        positions=positions, bond_pairs=bonds, intact=intact,
        pixel_um=None if pixel_um is None else float(pixel_um), warnings=tuple(warnings))


def draw_reading(reading: DryingReading, dried_image) -> np.ndarray:
    """The dried frame with the bonds drawn: intact green, broken red; (H, W, 3) uint8.

    Each bond is a line between its beads' dried centres; a bond with a lost bead is not
    drawn. The broken bonds trace the cracks the rule reads (a broken bond between beads
    within ``crack_hops`` intact bonds of each other, a pore, is drawn red too).
    """
    import cv2

    from crackvision.io import to_gray

    gray = to_gray(np.asarray(dried_image)).astype(np.float64)
    lo, hi = np.percentile(gray, [0.5, 99.5])
    base = np.clip((gray - lo) / max(hi - lo, 1e-12) * 255, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(base, cv2.COLOR_GRAY2RGB)
    dried = reading.positions[-1]
    shift = 4
    scale = float(1 << shift)
    width = max(1, int(round(reading.radius_dried_px / 6)))
    for (i, j), ok in zip(reading.bond_pairs, reading.intact):
        a, b = dried[i], dried[j]
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            continue
        colour = (40, 200, 60) if ok else (230, 30, 30)
        cv2.line(rgb, tuple(int(v) for v in np.round(a * scale)),
                 tuple(int(v) for v in np.round(b * scale)), colour, width, cv2.LINE_AA, shift)
    return rgb
