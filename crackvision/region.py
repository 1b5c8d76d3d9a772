"""Where the packing is, on photographs with the apparatus in view.

A photograph of a drying packing often shows more than the packing: the cell's
frame, clamps, a background with a gradient, labels. The texture and level tests of
segment.py then take part of that clutter for packing (a region far larger than the
packing, reaching the frame edge) and the crack levels are read against the wrong
"outside". This module gives the packing region three ways:

- **given**: a circle ``(cx, cy, r)`` [px, x = column, y = row] or a mask image
  (nonzero = packing), see :func:`given_region`;
- **detected**: :func:`find_compact_packing` looks for a compact packing amid
  clutter: the textured region (local deviation split by Otsu, as segment.py does)
  and the two sides of the smoothed gray level, each closed over crack mouths and
  filled, then opened with disks of growing radius (2 % up to 16 % of the frame side)
  so that clamps, frame bars and marks narrower than the disk come off; the largest
  component that does not reach the frame edge, covers at least ``MIN_AREA`` of the
  frame and is compact (solidity, area over convex-hull area, at least ``COMPACT``)
  is the packing. Textured candidates are preferred: a packing is textured, plates
  and backgrounds are smooth;
- the rectangle ``roi`` of :func:`crop_box` restricts the whole analysis to a crop.

:func:`region_warnings` says when a reading looks wrong: a packing that touches the
frame edge, one that is not compact, or one that holds implausibly much "crack".
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from skimage import filters

from .morphology import _close

#: Least solidity (area / convex-hull area) of a compact packing.
COMPACT = 0.9
#: Notches of the outline up to this many bead radii are closed before its compactness
#: is judged: a dried packing's rim is cut by crack mouths (sample fig1f H16, a random
#: packing at Phi 8.5: solidity 0.80 as read, 0.95 closed), while clutter joined to the
#: packing (a bar: 0.75) is no notch.
NOTCH_RADII = 5.0
#: Least area of a detected packing, as a fraction of the frame.
MIN_AREA = 0.03
#: Crack area above this fraction of the packing is implausible for a packing that is
#: not shattered (shattered ones are read as islands and not judged). A drying packing
#: held at its outline leaves up to ``1 - 0.9 Phi^(-2/3)`` of it bare, 43% at Phi 2 and
#: more at higher Phi: the sample micrographs (Phi 2 and 8.5) read 34-47% and the
#: synthetic Voronoi packings 8-15%, while a wrong polarity amid clutter read 0-5% in
#: the region tests. So the area alone flags only a reading where the beads are the
#: minority (was 0.25, which warned on every sample image).
CRACK_AREA_WARN = 0.6
#: What tells a misreading by area: crack pixels barely brighter than the beads. Where
#: more than :data:`FAINT_AREA` of the packing reads as crack and the median crack
#: pixel's contrast (background 1, beads 0) is under :data:`FAINT_CONTRAST`, the bead
#: texture or pores were taken for cracks (a threshold far too low: medians 0.09-0.13 on
#: the tests' uncracked packings at threshold 0.01-0.05), not bead-free cracks (medians
#: 1.0-2.5 on the sample micrographs, 1.2-1.3 on the synthetic ones).
FAINT_AREA = 0.15
FAINT_CONTRAST = 0.4
#: A detected region overlapping the region found by segment.py by less than this
#: (intersection over union) replaces it.
SAME = 0.8
#: How much more of a detected region than of the region found must be textured
#: for the detected one to replace it (see ``find_compact_packing``).
TEXTURED = 0.2
#: Least area of a detected region, as a fraction of the region it would replace
#: (clutter taken for packing enlarged it 2-3 times in the cases seen; a small
#: textured patch inside a packing with wide smooth cracks is not the packing).
MIN_SHARE = 0.2
#: Least area of a compact region, as a fraction of a ragged region found otherwise,
#: for it to replace that one without the texture test (``find_compact_packing``).
RAGGED_SHARE = 0.5
#: Largest hole filled in a candidate region, as a fraction of the frame.
HOLE = 0.02
#: The region read with the clutter opened away first replaces the one read with
#: holes filled first when it holds at least this share of its area (and little
#: outside it): the difference is then background enclosed by clutter, not cracks.
#: (A shattered packing opened first keeps a few fragments: far less.)
OPENED_SHARE = 0.9
#: Side of the coarse grid the detection works on [px].
DETECT_SIDE = 512


def crop_box(roi, shape):
    """Validate a rectangle ``(r0, c0, r1, c1)`` [px; rows r0:r1, columns c0:c1].

    Returns
    -------
    tuple of int
        The rectangle, inside the frame.

    Raises
    ------
    ValueError
        When it is not four numbers, is empty, or lies outside the frame.
    """
    try:
        r0, c0, r1, c1 = (int(round(float(v))) for v in roi)
    except (TypeError, ValueError):
        raise ValueError(f"roi must be four numbers r0, c0, r1, c1 (pixels), got {roi!r}") from None
    h, w = shape
    if not (0 <= r0 < r1 <= h and 0 <= c0 < c1 <= w):
        raise ValueError(f"roi rows {r0}:{r1}, columns {c0}:{c1} is empty or leaves the "
                         f"{h} x {w} image")
    if min(r1 - r0, c1 - c0) < 3:
        raise ValueError(f"roi rows {r0}:{r1}, columns {c0}:{c1} is too small to analyse")
    return r0, c0, r1, c1


def given_region(shape, *, packing_circle=None, mask=None) -> np.ndarray | None:
    """The packing region the caller gives, (H, W) bool, or None.

    Parameters
    ----------
    shape : (int, int)
        Image shape.
    packing_circle : (float, float, float), optional
        ``(cx, cy, r)``: centre column, centre row and radius [px].
    mask : array_like or str or Path, optional
        Mask image of the same shape (nonzero = packing), or a file holding one.

    Raises
    ------
    ValueError
        For both at once, a bad circle, a mask of another shape, or an empty region.
    """
    if packing_circle is not None and mask is not None:
        raise ValueError("give either a packing circle or a mask, not both")
    h, w = shape
    if packing_circle is not None:
        try:
            cx, cy, r = (float(v) for v in packing_circle)
        except (TypeError, ValueError):
            raise ValueError("packing circle must be three numbers cx, cy, r (pixels), "
                             f"got {packing_circle!r}") from None
        if not all(map(math.isfinite, (cx, cy, r))) or r <= 0:
            raise ValueError(f"packing circle needs a finite centre and a positive radius, "
                             f"got {packing_circle!r}")
        yy, xx = np.ogrid[:h, :w]
        region = (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
        what = f"packing circle ({cx:g}, {cy:g}, {r:g})"
    elif mask is not None:
        if isinstance(mask, (str, bytes)) or hasattr(mask, "__fspath__"):
            from .io import read_image

            m = read_image(mask).pixels
            what = f"mask {mask}"
        else:
            m = np.asarray(mask)
            what = "mask"
        if m.shape != (h, w):
            raise ValueError(f"{what} is {m.shape[0]} x {m.shape[1]} pixels, the image "
                             f"{h} x {w}")
        region = m > 0
    else:
        return None
    if np.count_nonzero(region) < 16:
        raise ValueError(f"{what} holds no part of the {h} x {w} image")
    return region


def log_deviation(m1, m2):
    """Log of the local standard deviation from the local mean ``m1`` and mean square
    ``m2`` (``segment.local_moments``): the texture feature beads and clutter share."""
    return np.log(np.sqrt(np.maximum(m2 - m1 * m1, 0)) + 1e-6)


def touches_frame(mask) -> bool:
    """Whether a region reaches the frame edge."""
    return bool(mask[0].any() or mask[-1].any() or mask[:, 0].any() or mask[:, -1].any())


def solidity(mask, *, close_px: float = 0.0) -> float:
    """Area over convex-hull area of the largest component of ``mask`` (1 for a disk).

    ``close_px`` [px of ``mask``]: the mask is first closed by a disk of that radius (on
    the coarse grid the measure uses), so that notches narrower than it do not count.
    """
    step = max(1, max(mask.shape) // DETECT_SIDE)
    m = mask[::step, ::step]
    if close_px / step >= 0.5:
        m = _close(m, close_px / step)
    m = np.ascontiguousarray(m, np.uint8)
    contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return 0.0
    c = max(contours, key=cv2.contourArea)
    hull = cv2.contourArea(cv2.convexHull(c))
    return float(cv2.contourArea(c) / hull) if hull > 0 else 0.0


def overlap(a, b) -> float:
    """Intersection over union of two masks (on a coarse grid)."""
    step = max(1, max(a.shape) // DETECT_SIDE)
    a, b = a[::step, ::step], b[::step, ::step]
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 1.0


def find_compact_packing(g, s: float, *, parts, against=None) -> np.ndarray | None:
    """A compact packing amid clutter (see the module docstring), (H, W) bool or None.

    Parameters
    ----------
    g : (H, W) ndarray of float32
        Gray levels, full scale about 1.
    s : float
        Scale (bead radius) [px].
    parts : tuple
        ``segment.local_moments(g, s)``: the denoised levels and their local mean and
        mean square.
    against : (H, W) ndarray of bool, optional
        A packing region found otherwise (segment.py). The compact region is then
        returned only if it differs from it (overlap under ``SAME``) and is the more
        textured by ``TEXTURED`` at least (share of its pixels on the textured side
        of the Otsu split): a region found with a large smooth part (a plate, the
        background inside a frame) is not the packing, while on a noisy image whose
        background is as textured as the packing the region found stays. A region
        found that is not compact (solidity under ``COMPACT`` with notches of
        ``NOTCH_RADII`` closed) is replaced without the texture test.
    """
    from .morphology import _close, _fill_small_holes, _open

    h, w = g.shape
    f = max(1, int(math.ceil(max(h, w) / DETECT_SIDE)))
    _, m1, m2 = parts
    m1, m2 = m1[::f, ::f], m2[::f, ::f]
    lsd = log_deviation(m1, m2)
    # the gray level smoothed over about two bead radii, from a subsampled image
    sm = cv2.GaussianBlur(np.ascontiguousarray(g[::f, ::f]), (0, 0), max(2 * s / f, 1.0))
    candidates = []
    for feature in (lsd, sm):
        try:
            t = filters.threshold_otsu(feature)
        except ValueError:
            continue
        candidates.append([feature > t] if feature is lsd else [feature > t, feature <= t])
    try:
        t_tex = filters.threshold_otsu(lsd)
    except ValueError:
        return None
    side = min(m1.shape)
    close_r = max(s / f, 1.0)  # a bead radius: crack mouths, not the gap to a clamp
    for group in candidates:  # texture first, then either gray level
        # Two ways to read each candidate. Filled: the packing's cracks are filled
        # before the openings, so that wide cracks do not break it up. Opened first:
        # background that clamps, the frame and the packing's rim enclose is a "hole"
        # too, and filled it joins the packing to the frame (a 900 x 1100 cell with a
        # 320 px packing) or adds a lobe of background between clamp tips and the rim
        # (a 1000 x 800 cell); opened first, by the widest disk that leaves a packing
        # (a packing is wider than its clutter: a disk is unchanged by an opening with
        # any smaller disk), the clutter comes off and such background opens to the
        # outside, while the packing's own holes are filled afterwards.
        best = {"filled": (None, 0), "opened": (None, 0)}
        for cand in group:
            closed = _close(cand, close_r)
            filled = _fill_small_holes(closed, max_area=HOLE * cand.size)
            for frac in (0.02, 0.04, 0.08, 0.16):  # filled: the largest region found
                comp, area = _largest_compact(_open(filled, max(1.0, frac * side)))
                if comp is not None and area > best["filled"][1]:
                    best["filled"] = (comp, area)
            for frac in (0.16, 0.08, 0.04, 0.02):  # opened: the widest opening that finds one
                opened = _fill_small_holes(_open(closed, max(1.0, frac * side)),
                                           max_area=HOLE * cand.size)
                comp, area = _largest_compact(opened)
                if comp is not None:
                    if area > best["opened"][1]:
                        best["opened"] = (comp, area)
                    break
        (best, best_area), (alt, alt_area) = best["filled"], best["opened"]
        # the filled reading, unless the opened one is nearly the same region: then
        # what the filled one adds is background enclosed by clutter
        if alt is not None and (best is None or (
                alt_area >= OPENED_SHARE * best_area
                and np.count_nonzero(alt & ~best) <= (1 - OPENED_SHARE) * alt_area)):
            best, best_area = alt, alt_area
        if best is not None:
            # Stubs of clutter still attached (clamp ends, a frame corner) come off
            # with an opening of a quarter of the region's radius, which leaves a
            # disk as it is.
            trimmed = _open(best, 0.25 * math.sqrt(best_area / math.pi))
            if not trimmed.any():
                return None
            n, lab = cv2.connectedComponents(trimmed.view(np.uint8), connectivity=8)
            best = lab == (np.argmax(np.bincount(lab.ravel())[1:]) + 1)
            if np.count_nonzero(best) < 0.5 * best_area:
                return None  # mostly stubs and necks: not a compact packing
            best_area = np.count_nonzero(best)
            if against is not None:
                other = against[::f, ::f][:best.shape[0], :best.shape[1]]
                textured = lsd > t_tex
                share = [np.count_nonzero(textured & m) / max(np.count_nonzero(m), 1)
                         for m in (best, other)]
                n_other = np.count_nonzero(other)
                if overlap(best, other) >= SAME or best_area < MIN_SHARE * n_other:
                    return None
                # not more textured: the region found stays, unless it is no packing
                # either, not being compact (its notches closed): clutter as textured
                # as the packing (a textured mount) then joined it, and the texture
                # test cannot tell them apart (and the compact one must be no fragment
                # of it: at least RAGGED_SHARE of it)
                if share[0] - share[1] < TEXTURED and not (
                        best_area >= RAGGED_SHARE * n_other
                        and solidity(other, close_px=NOTCH_RADII * s / f) < COMPACT):
                    return None
            full = cv2.resize(best.view(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST)
            return full.astype(bool)
    return None


def _largest_compact(opened):
    """The largest component of ``opened`` that covers at least ``MIN_AREA`` of it,
    does not reach the frame edge and is compact: ``(mask, area)``, or ``(None, 0)``."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(opened.view(np.uint8), connectivity=8)
    best, best_area = None, 0
    for k in range(1, n):
        x, y, bw, bh, area = stats[k]
        if area < MIN_AREA * opened.size or area <= best_area:
            continue
        if x == 0 or y == 0 or x + bw >= opened.shape[1] or y + bh >= opened.shape[0]:
            continue  # reaches the frame edge: frame, clamp or background
        comp = lab == k
        if solidity(comp) >= COMPACT:
            best, best_area = comp, area
    return best, best_area


def region_warnings(packing, cracks, *, fills_frame: bool, source: str,
                    contrast=None, scale_px: float = 0.0) -> list[str]:
    """One-line warnings about a packing reading (empty when it looks sound).

    Parameters
    ----------
    packing, cracks : (H, W) ndarray of bool
        The packing region and its crack pixels.
    fills_frame : bool
        Whether the packing was taken to fill the frame (no outline).
    source : str
        How the region was chosen (``"auto"``, ``"detected"``, ``"circle"``, ...).
    contrast : (H, W) ndarray of float, optional
        Crack contrast (0 at the beads' level, 1 at the background's); with it, a large
        crack area of faint pixels is warned about too (:data:`FAINT_CONTRAST`).
    scale_px : float
        Bead radius [px]: the compactness is judged with notches up to
        :data:`NOTCH_RADII` bead radii wide closed (the crack mouths of a dried packing's
        ragged rim).
    """
    out = []
    if not fills_frame and source in ("auto", "detected"):
        if touches_frame(packing):
            out.append("the packing found touches the frame edge: the image may show "
                       "clutter around it (frame, clamps, background); check the overlay, "
                       "or give --roi, --packing-circle or --mask")
        sol = solidity(packing, close_px=NOTCH_RADII * scale_px)
        if sol < COMPACT:
            out.append(f"the packing found is not compact (solidity {sol:.2f}, a disk "
                       "gives 1): it may include clutter; check the overlay, or give "
                       "--roi, --packing-circle or --mask")
    area = np.count_nonzero(packing)
    frac = np.count_nonzero(cracks) / area if area else 0.0
    faint = None
    if contrast is not None and frac > FAINT_AREA:
        faint = float(np.median(np.asarray(contrast)[cracks]))
    if frac > CRACK_AREA_WARN:
        out.append(f"{frac:.0%} of the packing reads as crack, implausibly much for a "
                   "packing that is not shattered (the beads are the minority): check the "
                   "crack polarity (--cracks), the threshold and the packing region on the "
                   "overlay")
    elif faint is not None and faint < FAINT_CONTRAST:
        out.append(f"{frac:.0%} of the packing reads as crack, implausibly much, and most "
                   f"of it barely brighter than the beads (median contrast {faint:.2f} of "
                   "the background's): bead texture or pores taken for cracks; check the "
                   "threshold, the crack polarity (--cracks) and the overlay")
    return out
