"""Segmentation: the packing region against the background, and the cracks inside it.

Method (all scales in pixels derive from one *scale* ``s``: the imaged bead radius when
known, else a default of 3 px). A few constants act at the pixel level (the denoising,
the smoothing of the level test, the ring left out inside the outline); they were tuned
at ``REFERENCE_SCALE_PX`` = 8 px per bead radius and grow in proportion to ``s`` above it
(:func:`pixel_scale`), so that a finer image of the same packing is read like the same
image at 8 px: with fixed pixel values, narrow necks between pores that the 8 px image
blurs shut stayed open at 16 px and chains of pores beside the cracks were read as
branches (L_c +9 to +17 % on disordered packings). Below 8 px they keep their pixel
values: pixel noise, not the bead scale, sets them there.

1. **Packing region.** The packing is textured (bead rims, bead interiors), the
   bead-free background is smooth. The local standard deviation in a window of side
   ``2 s + 1`` (after a Gaussian of ``pixel_scale(s)`` px) is split in two by Otsu's method on its
   logarithm; where the two classes differ by less than a factor ``texture_ratio``
   (default 3), e.g. beads too small to show texture, the smoothed gray level (a
   Gaussian of ``2 s``) is split instead. The candidate is closed with a disk of
   radius ``2 s`` (bridging cracks that open onto the outline), its holes filled,
   opened with the same disk, its largest component kept (at ``1/max(1, s//3)`` of
   the resolution, for speed); a packing torn into islands by wide cracks (largest
   component under 90 % of the candidate) is first joined into one region by closing
   with a disk widened 1.5x per step up to 8 times, and the plain largest component is
   tried when the joined region fails the tests that follow. It is accepted only if
   the outside is a sizeable part of the frame, touches the frame edge and has the
   gray level of bead-free background: at the far end of the packing's own levels
   (where its pores and cracks are, ``level_ratio`` 0.6 of the way to its 2nd or 98th
   percentile, on levels smoothed by a Gaussian of ``pixel_scale(s)`` px so that shot
   noise does not widen them) and at least 0.15 of full scale from its median. That test takes the
   packing's median for its beads' level. A packing *shattered* into fragments of a
   few beads is mostly bead-free background (beads on 20-35 % of it), so its median
   is the background's and its true outside fails; a candidate that fails is tried
   once more as **islands of beads** in one background with the outside. The beads'
   level is then the 10th percentile of the packing's levels on the side away from
   the outside (among bead pixels wherever beads cover over a tenth), at least 0.15
   from the outside's; pixels past the midpoint towards it are bead-like. Levels
   alone cannot tell such a packing from a frame-filling material whose bulk matches
   its "outside" (paint cells against their cracks, beads against their pores), so
   the layout must be that of islands: the outside (beyond a window of the region)
   holds at most 2 % bead-like pixels, and at least 90 % of the packing's
   background-like pixels join the outside through background-like pixels (paint
   cells are enclosed by the other phase instead; enclosed specks smaller than a
   bead, such as pores, are not counted). Otherwise the packing
   fills the frame (boundary length 0): the "outside" of a frame-filling sample with
   uneven texture or lighting is more of the same material. The accepted outline is
   then moved onto the outermost bead pixels: background-like pixels near it that
   connect to the outside are removed, and a closing of radius ``2 s`` runs the
   outline straight across crack mouths.
   With the apparatus in view (cell frame, clamps, a background inside the frame)
   the region so found can be part of the clutter; a compact, more textured region
   amid it (region.py) then replaces it, with a wider refining band. A region the
   caller gives (circle or mask) replaces the search; the polarity is then read from
   the packing's own levels.
2. **Flattening.** The illumination of the packing is the median gray level of the
   packing pixels in blocks of side ``block = clip(8 s, 16, min(H, W)/4)``, filled
   outward, smoothed over one block and interpolated back; the image is divided by
   it (beads -> about 1). This removes gradients and vignetting slower than a block.
   For a packing read as islands only its bead-like pixels enter the medians: most
   of its blocks are mostly background, whose median would flatten the gaps, not
   the beads, to 1 and hide them.
3. **Polarity** (``cracks="auto"``): cracks show the bead-free background, so they are
   bright when the outside background is brighter than the packing; when the packing
   fills the frame, the side of the longer tail of the flattened gray levels.
4. **Denoising and threshold.** The crack contrast ``d`` (``1 - flat`` for dark,
   ``flat - 1`` for bright cracks) is smoothed with a Gaussian of ``denoise`` px
   (default ``pixel_scale(s)``: 1 px up to 8 px per bead radius, ``s / 8`` above) and
   expressed as a fraction of the background contrast ``d_bg`` (the
   median contrast of the outside background near the packing, or the 99.5th
   percentile of ``d`` in a frame-filling packing). Hysteresis thresholding keeps
   pixels above ``threshold`` (default 0.5: halfway between beads and background) and
   those above ``hysteresis * threshold`` (default 0.5 * 0.5) connected to them, so a crack that fades keeps
   its faint parts without picking up isolated bead rims. A 3 x 3 closing then joins
   pieces of a thin crack that the threshold left one pixel apart.
5. **Pores are not cracks.** Pores between touching beads are isolated specks of
   background about ``0.3 s`` across; an opened crack, however narrow, is a connected
   strip running past many beads. Components of the thresholded mask whose bounding
   box is shorter than ``min_extent = 4 s`` on both sides are dropped, and holes
   smaller than ``s**2`` px in the remaining cracks are filled.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import cv2
import numpy as np
from scipy import ndimage
from skimage import filters

from . import region as _region
from .morphology import _close, _dilate, _dist, _erode, _fill_small_holes, _open  # noqa: F401
from .morphology import _dist_above, label_areas, label_extents, labels_reaching, take

DEFAULT_SCALE_PX = 3.0
#: Sampling [px per bead radius] at which the pixel-level constants were tuned (the
#: loop benchmark's images); see :func:`pixel_scale`.
REFERENCE_SCALE_PX = 8.0
#: Gaussian denoising of the crack contrast at the reference sampling [px].
DENOISE_PX = 1.0
#: Cracks are looked for this far inside the outline at the reference sampling [px]:
#: partial-volume pixels of the outside would otherwise draw a ring along it.
INNER_PX = 2.0
#: Band inside a detected packing region (region.py) where background-like pixels
#: connected to the outside are removed, as a fraction of its radius.
DETECTED_BAND = 0.15
#: Parts of a detected region's outline that hold no disk of this radius [bead radii]
#: are not beads, and are opened away (refine_outline).
ISLAND_BEAD = 0.7
#: Least |log| contrast of the bead-free background over the beads' level for voids
#: inside a packing to be told from its beads by level (:func:`_void_blocks`).
VOID_MIN_CONTRAST = 0.1
#: Least number of bead blocks to fit the illumination trend of :func:`_void_blocks`.
VOID_MIN_BLOCKS = 8
#: Least share of a block's pixels inside the packing for it to be judged a void.
VOID_BLOCK_FILL = 0.95
#: Least share of a void block's packing pixels without bead texture.
VOID_SMOOTH = 0.15
#: Least number of joined void blocks (8-connected) for a void to be taken out of the
#: illumination.
VOID_MIN_SPAN = 2
#: A block is a void when its log median lies this share of the background's log
#: contrast over the beads beyond the trend, towards the background.
VOID_SHARE = 0.8


def pixel_scale(s: float) -> float:
    """Factor applied to the pixel-level constants at scale ``s``: ``max(1, s / 8)``.

    Blur, noise and the width of the thinnest gap a threshold keeps are fixed in pixels,
    so the constants that act on them were tuned in pixels, at 8 px per bead radius. At
    finer sampling the same constants act on a physically finer image: a 1-px Gaussian
    lets gaps of about 0.15 bead radii reach the threshold at 16 px where they stay shut
    at 8 px, and a 2-px ring inside the outline is half as wide in bead radii. Scaling
    them with ``s`` above the reference reads a finer image like the same packing at
    8 px (an 8 px render upsampled 2x then reads within 2 % of it, where it read up to
    10 % long). Below the reference the pixel values stay: less denoising than 1 px
    lets shot noise through at 4 px per bead radius (L_c then swings by +-10 %).

    Parameters
    ----------
    s : float
        Scale (imaged bead radius) [px].

    Returns
    -------
    float
    """
    return max(1.0, float(s) / REFERENCE_SCALE_PX)


@dataclasses.dataclass(frozen=True)
class SegmentParams:
    """Segmentation parameters (pixels are derived from the scale ``s``).

    Attributes
    ----------
    threshold : float
        Crack threshold as a fraction of the background contrast (0..1).
    hysteresis : float
        Low threshold as a fraction of ``threshold``.
    denoise : float or None
        Gaussian smoothing of the crack contrast [px]; None (default) takes
        ``DENOISE_PX * pixel_scale(s)``: 1 px up to 8 px per bead radius, an eighth of
        the bead radius above.
    min_extent : float
        Minimum bounding-box side of a crack component, in units of ``s``.
    texture_ratio : float
        Minimum ratio of local deviations (packing / background) to accept an outline.
    packing : {"auto", "full"}
        ``"full"`` skips the outline search: the packing fills the frame.
    """

    threshold: float = 0.5
    hysteresis: float = 0.5
    denoise: float | None = None
    min_extent: float = 4.0
    texture_ratio: float = 3.0
    packing: str = "auto"

    def __post_init__(self):
        if not 0 < self.threshold < 1:
            raise ValueError(f"threshold must lie between 0 and 1, got {self.threshold}")
        if not 0 < self.hysteresis <= 1:
            raise ValueError(f"hysteresis must lie in (0, 1], got {self.hysteresis}")
        if self.denoise is not None and self.denoise < 0:
            raise ValueError(f"denoise must be >= 0 px, got {self.denoise}")
        if self.packing not in ("auto", "full"):
            raise ValueError(f"packing must be 'auto' or 'full', got {self.packing!r}")


@dataclasses.dataclass
class Segmentation:
    """Masks and levels found by :func:`segment`.

    Attributes
    ----------
    packing : (H, W) ndarray of bool
        The packing region (cracks inside it included).
    cracks : (H, W) ndarray of bool
        Crack pixels, inside the packing.
    fills_frame : bool
        True when no outline was found: the packing fills the frame.
    polarity : str
        ``"bright"`` or ``"dark"``: the cracks relative to the beads.
    contrast : (H, W) ndarray of float32
        Smoothed crack contrast as a fraction of the background contrast.
    background_contrast : float
        ``d_bg``, the contrast of the bead-free background in flattened units.
    scale_px : float
        The scale ``s`` used [px].
    islands : bool
        True when the packing was read as islands of beads in mostly bead-free
        background (a shattered packing; see :func:`find_packing`).
    region_source : str
        How the packing region was chosen: ``"auto"`` (:func:`find_packing`),
        ``"full"``, ``"detected"`` (a compact packing amid clutter, region.py), or
        ``"given"`` (a circle or mask from the caller).
    region : (H, W) ndarray of bool or None
        The detected or given region before the outline was refined (for drawing).
    polarity_evidence : float or None
        Where the polarity was read from the packing's own levels alone (a detected
        or given region, ``cracks="auto"``): their longer tail over the shorter
        (:func:`polarity_evidence`). Near 1 the levels are symmetric and the reading
        is weak (no clear cracks, or clutter in the region). None otherwise.
    region_texture : float or None
        For a detected region: the share of its pixels, cracks aside, on the textured
        side of the local deviation's Otsu split (beads are textured; background and
        plates are smooth). None otherwise.
    """

    packing: np.ndarray
    cracks: np.ndarray
    fills_frame: bool
    polarity: str
    contrast: np.ndarray
    background_contrast: float
    scale_px: float
    islands: bool = False
    region_source: str = "auto"
    region: np.ndarray | None = dataclasses.field(default=None, repr=False)
    polarity_evidence: float | None = None
    region_texture: float | None = None


def segment(gray, *, scale_px: float | None = None, cracks: str = "auto",
            params: SegmentParams | None = None, region=None) -> Segmentation:
    """Find the packing and the crack pixels in a gray micrograph.

    Parameters
    ----------
    gray : (H, W) ndarray of float
        Gray levels (any offset-free linear scale).
    scale_px : float, optional
        Imaged bead radius [px]; sets every length scale of the method. Default 3 px.
    cracks : {"auto", "bright", "dark"}
        Crack polarity relative to the beads.
    params : SegmentParams, optional
    region : (H, W) ndarray of bool, optional
        The packing region, given by the caller (region.py): no outline search; the
        outline is refined onto the outermost beads, and the polarity is read inside
        it. Without it, the region found is checked against a compact packing
        amid clutter (``region.find_compact_packing``), which replaces it when the
        region found holds a large smooth part that the compact one leaves out.

    Returns
    -------
    Segmentation

    Raises
    ------
    ValueError
        For a constant image, or one where no crack contrast can be found.
    """
    p = params or SegmentParams()
    if cracks not in ("auto", "bright", "dark"):
        raise ValueError(f"cracks must be 'auto', 'bright' or 'dark', got {cracks!r}")
    s = float(scale_px) if scale_px else DEFAULT_SCALE_PX
    g = np.asarray(gray, np.float32)
    lo, hi = np.percentile(g[:: max(1, g.shape[0] // 512), :: max(1, g.shape[1] // 512)], [0.1, 99.9])
    if not hi > lo:
        raise ValueError("image is constant (no contrast): nothing to analyse")
    if lo < 0:  # an offset scale: division by the illumination needs a zero dark level
        g = g - lo
    g = g / max(float(np.percentile(g, 99.9)), 1e-12)

    source, parts = "given", None
    if region is not None:
        packing, fills, beads = np.asarray(region, bool), False, None
    elif p.packing == "full":
        packing, fills, beads, source = np.ones(g.shape, bool), True, None, "full"
    else:
        parts = local_moments(g, s)
        packing, fills, beads = find_packing(g, s, texture_ratio=p.texture_ratio, parts=parts)
        source = "auto"
        if beads is None:
            # With the apparatus in view (frame, clamps, background), part of it can be
            # read as packing: a compact packing amid it that the region found does not
            # match is the packing.
            found = _region.find_compact_packing(g, s, parts=parts, against=packing)
            if found is not None:
                packing, fills, region, source = found, False, found, "detected"
    block = int(np.clip(8 * s, 16, max(16, min(g.shape) // 4)))
    denoise = p.denoise if p.denoise is not None else DENOISE_PX * pixel_scale(s)
    win = 2 * round(s) + 1
    # From here on every step looks no further than the ring outside the packing and
    # the blur's reach: it runs in a box around the packing, and the results are put
    # back in the frame (the same pixels; see _packing_box).
    full_shape, full_packing = g.shape, packing
    box = None if fills else _packing_box(packing, 3 * s + win + 4 * denoise + 4)
    gb = g if box is None else g[box]
    if box is not None:
        packing = packing[box]
    # The ring of outside background next to the packing, skipping the half window by
    # which the texture mask may overreach. Amid clutter it crosses clamp tips and frame
    # corners: only its smooth pixels are taken (clutter and beads are textured).
    ring, textured = None, None
    if not fills:
        # (as (d > win) & (d <= 3 s + win) of d = _dist(~packing), near the outline only)
        ring = _dist_above(~packing, win) & ~_dist_above(~packing, 3 * s + win)
        if source == "detected":
            textured = _textured(parts)
            ring &= ~(textured if box is None else textured[box])
        if ring.sum() <= 50:
            ring = None
    # Beads -> 1: the packing's block medians are its beads' level, unless the beads
    # are islands in mostly bead-free background (find_packing); then only the bead
    # pixels are lit. Blocks of a hole in the packing at the outside's raw level, and
    # smooth, are voids, not beads (illumination()). The blocks are those of the whole
    # frame, so that the light does not depend on the box.
    void_level = None
    if ring is not None and beads is None:
        void_level = float(np.median(gb[ring]))

    def smooth_px():  # only asked for when a block is at the background's level
        t = textured if textured is not None else _textured(
            parts if parts is not None else local_moments(g, s))
        return ~t

    illum = illumination(g, full_packing if beads is None else beads, block=block,
                         void_level=void_level, smooth=smooth_px)
    flat = gb / (illum if box is None else illum[box])
    smooth = cv2.GaussianBlur(flat, (0, 0), denoise) if denoise > 0 else flat

    # The outside background level, flattened by the extrapolated light.
    outside_level = float(np.median(smooth[ring])) if ring is not None else None
    # A detected or given region: the polarity from the packing's own levels (its
    # surroundings may be clutter); the ring outside it still gives the background
    # level when it lies on the cracks' side.
    inside_only = region is not None
    polarity, evidence = cracks, None
    if cracks == "auto":
        # (the levels are read only where the outside's level does not decide)
        levels = smooth[packing] if inside_only or outside_level is None else None
        polarity = _polarity(levels, None if inside_only else outside_level)
        if inside_only:
            evidence = polarity_evidence(levels)
    # (in place: smooth is this function's own array and is not needed again)
    d = np.subtract(1, smooth, out=smooth) if polarity == "dark" else np.subtract(smooth, 1, out=smooth)
    d_ring = None
    if outside_level is not None:
        d_ring = (1 - outside_level) if polarity == "dark" else (outside_level - 1)
    if d_ring is not None and not (inside_only and d_ring <= 1e-3):
        d_bg = d_ring
    else:
        d_bg = float(np.percentile(d[packing], 99.5))
    if not d_bg > 1e-3:
        raise ValueError(f"no {polarity} cracks against the beads: the background does not "
                         "differ from the packing (try --cracks bright or dark)")
    contrast = np.divide(d, np.float32(d_bg), out=d)  # float32, as d / d_bg would be
    if not fills:
        # A detected region is coarse, and may hold the background between the rim
        # and a nearby clamp: refine it over a wider band.
        band = (max(2 * round(s) + 3, DETECTED_BAND * np.sqrt(np.count_nonzero(packing) / np.pi))
                if source == "detected" else None)
        packing = refine_outline(packing, contrast > p.threshold, s, band=band)
        if not packing.any():
            raise ValueError("no packing found in the image")
    # Cracks are looked for a little inside the outline, where partial-volume pixels
    # of the outside background would otherwise draw a ring along the boundary; the
    # network extends crack ends onto the outline (network.py).
    inner = _erode(packing, INNER_PX * pixel_scale(s)) if not fills else packing
    contrast[~inner] = 0
    mask = _hysteresis(contrast, p.hysteresis * p.threshold, p.threshold)
    # A thin crack at threshold breaks into pieces a pixel apart; thinning would keep
    # the break. Closing with a 3 x 3 square joins them. (Pixel-level, so not scaled
    # with s: a closing of s/8 px at 16 px per bead radius joins pores across bead
    # contacts and reads L_c up to 10 % long.)
    mask = cv2.morphologyEx(mask.view(np.uint8), cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)).astype(bool)
    mask = remove_specks(mask, min_extent=p.min_extent * s)
    mask = _fill_small_holes(mask, max_area=max(s * s, 4.0))
    mask &= inner
    texture = None
    if textured is not None:  # a detected region: how much of it, cracks aside, is beads
        solid = packing & ~mask
        tex = textured if box is None else textured[box]
        texture = float(np.count_nonzero(tex & solid) / max(np.count_nonzero(solid), 1))
    if box is not None:
        packing, mask, contrast = (_into_frame(a, box, full_shape) for a in (packing, mask, contrast))
    return Segmentation(packing=packing, cracks=mask, fills_frame=fills, polarity=polarity,
                        contrast=contrast, background_contrast=float(d_bg), scale_px=s,
                        islands=beads is not None, region_source=source,
                        region=None if region is None else np.asarray(region, bool),
                        polarity_evidence=evidence, region_texture=texture)


def local_moments(g, s: float):
    """Lightly denoised gray levels and their local mean and mean square in a window
    of side ``2 s + 1``: (b, m1, m2), each (H, W) float32."""
    win = int(2 * round(s) + 1)
    # Shot noise is smoothed at the pixel level, at the reference sampling's scale in
    # bead radii above it (pixel_scale): with a fixed 1 px the level test read the
    # same packing (loop set dis-g) as islands at 16 px and not at 8 px.
    b = cv2.GaussianBlur(g, (0, 0), pixel_scale(s))
    return b, cv2.blur(b, (win, win)), cv2.blur(b * b, (win, win))


def find_packing(g, s: float, *, texture_ratio: float = 3.0, level_ratio: float = 0.6,
                 min_step: float = 0.15, parts=None):
    """Packing mask and whether it fills the frame (see the module docstring).

    Two candidates are tried in turn: the textured region (local deviation split by
    Otsu), then, for images where beads are too small to show texture, the region
    of the other gray level (smoothed intensity split by Otsu). A candidate is
    accepted only if the region outside it is a sizeable part of the frame that
    touches the frame edge, and whose median gray level is that of bead-free
    background: it lies at the far end of the packing's own gray levels (at least
    ``level_ratio`` of the way from the packing's median to its 2nd or 98th
    percentile, where its pores and cracks are) and differs from the packing's median
    by at least ``min_step`` of full scale. Uneven texture or lighting inside a
    frame-filling sample fails this test: its "outside" is more of the same material.

    That test takes the packing's median as its beads' level, which holds where beads
    cover most of the packing. A packing shattered into fragments of a few beads is
    mostly bead-free background (beads on 20-35 % of it): its median is the
    background's and its true outside fails. A candidate that fails is therefore
    also tried as islands of beads in one background with the outside (see
    :func:`_island_beads`); when it reads so, the bead pixels are returned so that
    the illumination is taken from them (:func:`segment`).

    Parameters
    ----------
    g : (H, W) ndarray of float32
        Gray levels.
    s : float
        Scale (bead radius) [px].
    texture_ratio : float
        Minimum ratio of typical local deviations, packing over background.
    level_ratio : float
        How far towards the packing's extreme gray levels the outside must lie.
    min_step : float
        Least gray-level difference between outside and packing (full scale 1).

    Returns
    -------
    mask : (H, W) ndarray of bool
    fills_frame : bool
    beads : (H, W) ndarray of bool or None
        The bead pixels of a packing read as islands, None otherwise.
    """
    step = max(1, min(g.shape) // 512)
    b, m1, m2 = parts if parts is not None else local_moments(g, s)

    def lsd(k):  # log local deviation on every k-th pixel (all that is used of it)
        a, a2 = m1[::k, ::k], m2[::k, ::k]
        return np.log(np.sqrt(np.maximum(a2 - a * a, 0)) + 1e-6)

    sub = lsd(step)
    f = max(1, int(s // 3))  # the coarse mask is cleaned at 1/f resolution
    candidates = []
    try:
        t = filters.threshold_otsu(sub)
        hi_cls, lo_cls = sub[sub > t], sub[sub <= t]
        if (lo_cls.size >= 0.02 * sub.size and hi_cls.size
                and np.median(hi_cls) - np.median(lo_cls) >= np.log(texture_ratio)):
            candidates.append(lsd(f) > t)
    except ValueError:
        pass

    def intensity_candidate():
        # beads too small to show texture: the region of the other gray level
        sm = cv2.GaussianBlur(g, (0, 0), max(2 * s, 2.0))
        try:
            t = filters.threshold_otsu(sm[::step, ::step])
        except ValueError:
            return None
        hi = sm > t
        edge_hi = np.concatenate([hi[0], hi[-1], hi[:, 0], hi[:, -1]]).mean()
        return (~hi if edge_hi >= 0.5 else hi)[::f, ::f]

    candidates.append(intensity_candidate)
    # Gray levels for the acceptance test, lightly denoised: shot noise widens the
    # packing's percentiles and would fail a true outline at high noise.
    gs = b[::step, ::step]
    for cand in candidates:
        cand = cand() if callable(cand) else cand  # both at 1/f resolution
        if cand is None:
            continue
        for mask in _clean_region(cand, s / f):
            if f > 1:
                mask = cv2.resize(mask.view(np.uint8), (g.shape[1], g.shape[0]),
                                  interpolation=cv2.INTER_NEAREST).astype(bool)
            ms = mask[::step, ::step]
            inside, outside = gs[ms], gs[~ms]
            if inside.size < 16 or outside.size < 16:
                continue
            med, out = float(np.median(inside)), float(np.median(outside))
            # The bead-free outside shows the level of the pores and cracks inside, at
            # the far end of the packing's gray levels: compare with the 2nd percentile
            # on that side.
            q = float(np.percentile(inside, 98 if out > med else 2))
            if abs(out - med) >= min_step and abs(out - med) >= level_ratio * abs(q - med):
                return mask, False, None
            # The test above takes the median as the beads' level. A packing shattered
            # into small fragments is mostly bead-free background, so its median is the
            # background's and a true outside fails; try it as islands of beads.
            beads = _island_beads(b, mask, out, inside, s, min_step=min_step)
            if beads is not None:
                return mask, False, beads
    return np.ones(g.shape, bool), True, None


def _island_beads(b, mask, out, inside, s, *, min_step, bead_percentile=10.0,
                  connected=0.9, outside_beads=0.02):
    """Bead pixels of a packing read as bead islands in bead-free background, or None.

    Where beads cover under about half of the packing (fragments of a few beads
    apart), the median of its gray levels is that of the background, not of the beads.
    The beads' level is then taken as the ``bead_percentile`` (10th) percentile on the
    side of the packing's levels away from the outside: beads cover at least ~20 % of
    a shattered packing, so it lies among bead pixels, away from the few darkest (or
    brightest) ones. Pixels beyond the midpoint between it and the outside's level are
    bead-like, the others background-like. Level statistics alone cannot tell such a
    packing from a frame-filling material whose bulk happens to match the "outside"
    (paint cells against their cracks, beads against their pores), so the region is
    accepted only if it also has the layout of islands in one background:

    - the outside is bead-free: at most ``outside_beads`` of it (beyond a window of
      ``2 s + 1`` px from the region, where the texture mask may overreach) is
      bead-like (more of the same material has its dark and bright parts there too);
    - the packing's background-like pixels are the outside seen between the islands:
      at least ``connected`` of them join the outside through background-like pixels
      (paint cells are enclosed by the other phase instead). Enclosed specks smaller
      than a bead (pores, the lighter centres of finely sampled beads) are not
      counted either way.

    Margins seen: rendered shattered packings (4-16 px per bead radius, down to 200
    photons) join 0.98-1.00 of their background to the outside and leave at most
    0.4 % bead-like pixels outside; the craquelure photographs
    (tests/test_vision_real.py) join 0.08-0.72, and frame-filling crops of cracked or
    intact packings either join under 0.4 or have 4-40 % bead-like pixels outside.

    Parameters
    ----------
    b : (H, W) ndarray of float32
        Gray levels, lightly denoised.
    mask : (H, W) ndarray of bool
        Candidate packing region.
    out : float
        Median gray level of the outside.
    inside : ndarray of float32
        Gray levels of the region (possibly subsampled).
    s : float
        Scale (bead radius) [px].
    min_step : float
        Least gray-level difference between outside and beads (full scale 1).

    Returns
    -------
    (H, W) ndarray of bool or None
        The bead-like pixels of the region, or None when it does not read as islands.
    """
    lo, hi = np.percentile(inside, [bead_percentile, 100 - bead_percentile])
    # The gaps show the outside's level: the beads are at the other end.
    bright = abs(out - hi) < abs(out - lo)  # the background on the bright side
    bead = float(lo if bright else hi)
    if abs(out - bead) < min_step:
        return None
    mid = 0.5 * (out + bead)
    gap = (b > mid) if bright else (b < mid)
    win = 2 * round(s) + 1
    far = _dist_above(~mask, win)
    n_far = np.count_nonzero(far)
    if n_far < 16 or np.count_nonzero(far & ~gap) > outside_beads * n_far:
        return None  # no bead-free outside to compare with
    lab, n = _label(gap)
    joined = np.zeros(n + 1, bool)
    joined[np.unique(lab[gap & ~mask])] = True
    joined[0] = False
    # Enclosed specks smaller than a bead are pores, or the lighter centres of finely
    # sampled beads: they say nothing about the layout and are left out.
    counted = joined | (np.bincount(lab.ravel(), minlength=n + 1) >= np.pi * s * s)
    counted[0] = False
    gap_in = gap & mask
    n_joined = np.count_nonzero(joined[lab] & gap_in)
    if n_joined < connected * np.count_nonzero(counted[lab] & gap_in):
        return None
    return mask & ~gap


def _clean_region(cand, s):
    """Close, fill, open; the packing region(s) to try, best first ([] if no outside
    remains): the islands joined into one region (see :func:`_main_region`), then the
    largest component alone."""
    r = max(2 * s, 4.0)
    mask = _open(_fill_holes(_close(cand, r)), r)
    if not mask.any():
        return None
    out = []
    for region in (_main_region(mask, r), _largest(mask)):
        outside = ~region
        border = np.concatenate([outside[0], outside[-1], outside[:, 0], outside[:, -1]])
        if outside.sum() >= 0.02 * outside.size and border.any():
            if not any(np.array_equal(region, o) for o in out):
                out.append(region)
    return out


def refine_outline(coarse, background_like, s: float, *, band: float | None = None):
    """Move the texture-based outline onto the outermost bead pixels.

    The local deviation smears the packing outward by about half a window. Pixels
    near the coarse outline that look like background and connect to the outside are
    removed; a closing with a disk of radius ``2 s`` then bridges the mouths of cracks
    that open onto the outline (the outline runs straight across them), and holes are
    filled.

    Parameters
    ----------
    coarse : (H, W) ndarray of bool
        Texture-based packing mask.
    background_like : (H, W) ndarray of bool
        Pixels whose gray level is that of the bead-free background.
    s : float
        Scale [px].
    band : float, optional
        Width of the band inside the coarse outline where background-like pixels
        are removed [px]; default ``2 s + 3``, the local-deviation window's overreach.

    Returns
    -------
    (H, W) ndarray of bool
    """
    win = 2 * round(s) + 1
    detected = band is not None
    band = coarse & ~_erode(coarse, win + 2 if band is None else band)
    grow = (background_like & band) | ~coarse
    lab, n = _label(grow)
    is_out = np.zeros(n + 1, bool)
    is_out[lab[~coarse]] = True
    is_out[0] = False
    outside = take(is_out, lab)
    mask = coarse & ~outside
    if detected:
        # A sliver of the gap between rim and clamp, where its level is not quite the
        # background's (the blur of the rim's edge), would be closed onto the rim with
        # the gap between read as crack. No bead fits in it, while a bead at the rim
        # holds a disk of nearly its radius: the opening by that disk removes it.
        mask = _drop_clutter_stubs(_open(mask, ISLAND_BEAD * s), coarse, background_like, s)
    return _main_region(_fill_holes(_close(mask, max(2 * s, 3.0))), max(2 * s, 3.0))


def _textured(parts):
    """Pixels on the textured side of an Otsu split of the local deviation, (H, W) bool."""
    _, m1, m2 = parts
    lsd = _region.log_deviation(m1, m2)
    step = max(1, lsd.size // 1_000_000)
    return lsd > filters.threshold_otsu(lsd.ravel()[::step])


def _drop_clutter_stubs(mask, coarse, background_like, s: float):
    """Remove the ends of clutter (a clamp's tip) that a coarse detected region took in.

    Once the background between the rim and a clamp is removed, the clamp's tip is an
    island of the mask that goes on outside the region as an object (pixels that are
    not background-like). The closing that bridges crack mouths would join it to the
    packing across the gap and enclose the gap as "crack". A cluster of beads cut off
    at the rim instead borders only background outside the region, so it stays; the
    largest component (the packing) always stays.
    """
    lab, n = _label(mask)
    if n <= 1:
        return mask
    beyond = _dilate(~coarse & ~background_like, 2.0)  # next to an object outside
    sizes = label_areas(lab, n + 1)
    sizes[0] = 0
    touching = np.bincount(lab[beyond & mask], minlength=n + 1)
    stub = touching >= max(2.0 * s, 5.0)
    stub[0] = False
    stub[int(np.argmax(sizes))] = False
    return mask & ~take(stub, lab) if stub.any() else mask


def illumination(g, mask, *, block: int, void_level: float | None = None, smooth=None):
    """Slowly varying illumination of the masked region, shape of ``g``.

    Parameters
    ----------
    g : (H, W) ndarray of float32
    mask : (H, W) ndarray of bool
        Pixels whose gray level represents the lit packing.
    block : int
        Block side [px] for the local medians.
    void_level : float, optional
        Gray level of the bead-free background (the outside of the packing). Given, the
        blocks of a void inside the packing are filled from their neighbours like empty
        blocks, so that a bead-free hole is not flattened into the beads' level and
        lost. A void block lies wholly inside the packing, at the background's level
        against the beads' trend (:func:`_void_blocks`), is mostly smooth
        (:data:`VOID_SMOOTH`, with ``smooth``) and joins :data:`VOID_MIN_SPAN` - 1 other
        such blocks.
    smooth : callable, optional
        Returns the (H, W) bool pixels without bead texture (a block of beads is
        textured whatever its level); called only when some block is a void candidate,
        so that the texture is not computed for images without any.

    Returns
    -------
    (H, W) ndarray of float32, strictly positive
    """
    h, w = g.shape
    # Subsample inside each block: a median of ~256 pixels per block is plenty.
    step = max(1, block // 16)
    gs, ms = g[::step, ::step], mask[::step, ::step]
    bs = max(1, block // step)
    nby, nbx = -(-gs.shape[0] // bs), -(-gs.shape[1] // bs)
    pad = np.full((nby * bs, nbx * bs), np.nan, np.float32)
    vals = np.where(ms, gs, np.nan)
    pad[: gs.shape[0], : gs.shape[1]] = vals
    blocks = pad.reshape(nby, bs, nbx, bs).transpose(0, 2, 1, 3).reshape(nby, nbx, bs * bs)
    count = np.sum(np.isfinite(blocks), axis=2)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN blocks are filled below
        med = np.nanmedian(np.where(count[..., None] >= max(4, bs * bs // 8), blocks, np.nan), axis=2)
    good = np.isfinite(med)
    if void_level is not None and good.sum() >= VOID_MIN_BLOCKS:
        # only blocks wholly inside the packing: a rim block's packing pixels include
        # the band by which the outline overreaches into the background
        inside = count >= VOID_BLOCK_FILL * bs * bs
        void = _void_blocks(med, good, void_level) & inside
        if smooth is not None and void.any():
            sp = np.zeros((nby * bs, nbx * bs), np.float32)
            sp[: gs.shape[0], : gs.shape[1]] = smooth()[::step, ::step] & ms
            smooth_share = sp.reshape(nby, bs, nbx, bs).sum(axis=(1, 3)) / np.maximum(count, 1)
            void &= smooth_share >= VOID_SMOOTH
        # a hole spanning several blocks (each some 4 bead diameters wide) is a void
        # where beads pulled apart; one block at the background's level can be a large
        # pore between intact beads, which the crack rules leave to the beads' light
        lab, _ = ndimage.label(void, structure=np.ones((3, 3), bool))
        sizes = np.bincount(lab.ravel())
        sizes[0] = 0
        good &= ~(sizes[lab] >= VOID_MIN_SPAN)
        med = np.where(good, med, np.nan)
    if not good.any():
        fallback = float(np.median(g[mask])) if mask.any() else float(np.median(g))
        return np.full(g.shape, max(fallback, 1e-6), np.float32)
    _, (iy, ix) = ndimage.distance_transform_edt(~good, return_indices=True)
    med = med[iy, ix]
    med = ndimage.gaussian_filter(med, 0.7, mode="nearest")
    light = cv2.resize(med.astype(np.float32), (nbx * block, nby * block),
                       interpolation=cv2.INTER_LINEAR)[:h, :w]
    floor = max(float(np.median(med)) * 1e-3, 1e-9)
    return np.maximum(light, floor).astype(np.float32)


def _void_blocks(med, good, void_level: float, *, rounds: int = 3):
    """Blocks whose median gray level is the bead-free background's, not the beads'.

    Gradient and vignetting make the lit level vary over the frame by tens of percent,
    as much as the contrast of beads against background in places, so a block is judged
    against a smooth trend rather than a global level: a quadratic in the block
    coordinates fitted to the log medians of the blocks held to be beads. The fit is
    repeated up to ``rounds`` times, each without the blocks past half the log contrast
    of the background over the beads (towards the background), so that a wide void does
    not pull the trend to its level. A block is a void when its log median lies beyond
    the final trend by more than :data:`VOID_SHARE` of that contrast: mostly bead-free.
    Nothing is flagged when the contrast is under :data:`VOID_MIN_CONTRAST` or when
    beads would be left in fewer than :data:`VOID_MIN_BLOCKS` blocks.

    Level alone is not enough (:func:`illumination` adds the rest): at 16 px per bead
    radius the beads' lighter centres put blocks of beads with open pores at the
    background's level, so a void must also be smooth (:data:`VOID_SMOOTH`); and a lone
    block can be one large pore, so a void must span :data:`VOID_MIN_SPAN` blocks.

    Parameters
    ----------
    med : (BY, BX) ndarray of float
        Block medians (NaN where a block holds too few packing pixels).
    good : (BY, BX) ndarray of bool
        Blocks with a median.
    void_level : float
        Gray level of the bead-free background, same scale as ``med``.

    Returns
    -------
    (BY, BX) ndarray of bool
    """
    flagged = np.zeros(med.shape, bool)
    lm = np.log(np.maximum(np.where(good, med, 1.0), 1e-9))
    contrast = math.log(max(void_level, 1e-9)) - float(np.median(lm[good]))
    if abs(contrast) < VOID_MIN_CONTRAST:
        return flagged
    yy, xx = np.mgrid[0:med.shape[0], 0:med.shape[1]].astype(float)
    yy, xx = yy / max(med.shape[0] - 1, 1) - 0.5, xx / max(med.shape[1] - 1, 1) - 0.5
    basis = np.stack([np.ones_like(xx), xx, yy, xx * xx, xx * yy, yy * yy], axis=-1)
    for _ in range(rounds):
        use = good & ~flagged
        if use.sum() < VOID_MIN_BLOCKS:
            return np.zeros(med.shape, bool)
        coef, *_ = np.linalg.lstsq(basis[use], lm[use], rcond=None)
        toward = (lm - basis @ coef) * np.sign(contrast) / abs(contrast)
        # blocks past half the contrast are left out of the next fit (a wide void
        # would pull the trend towards the background) ...
        new = good & (toward > 0.5)
        if np.array_equal(new, flagged):
            break
        flagged = new
    # ... but only those well past it, mostly bead-free, are voids: a block of beads
    # with a few pores between them stays the beads' level
    return good & (toward > VOID_SHARE)


def remove_specks(mask, *, min_extent: float):
    """Drop connected components whose bounding box is shorter than ``min_extent`` px."""
    n, lab = cv2.connectedComponents(np.ascontiguousarray(mask, np.uint8), connectivity=8)
    keep = label_extents(lab, n) >= min_extent
    keep[0] = False
    return take(keep, lab)


def _tails(values):
    """Spreads of the levels below and above their median: (p50 - p0.5, p99.5 - p50)."""
    sub = values[:: max(1, values.size // 200000)]
    p1, p50, p99 = np.percentile(sub, [0.5, 50, 99.5])
    return p50 - p1, p99 - p50


def polarity_evidence(values) -> float:
    """How one-sided the levels are: the longer tail over the shorter (>= 1).

    The skew rule reads the cracks on the longer tail; at a ratio near 1 it is a guess.
    """
    lo, hi = _tails(values)
    return float(max(lo, hi) / max(min(lo, hi), 1e-12))


def _polarity(values, outside_level):
    if outside_level is not None:
        return "bright" if outside_level > 1.0 else "dark"
    lo, hi = _tails(values)
    return "dark" if lo >= hi else "bright"


def _packing_box(mask, margin: float, *, min_saving: float = 0.05, align: int = 1):
    """Slices of the box around ``mask`` widened by ``margin`` px (clipped to the
    frame), or None when the mask is empty or the box would save under
    ``min_saving`` of the frame. Its first row and column are multiples of ``align``
    (widening it further), for steps that work on a grid anchored at the origin.

    Each step after the outline search reads pixels at most ``margin`` from the
    packing, and outside the packing the box holds only background: its edge is then
    the frame edge as far as those steps see (hole filling, distance to the outline,
    components reaching the edge), so the box gives the same pixels as the frame.
    """
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return None
    m = int(math.ceil(margin))
    h, w = mask.shape
    r0, r1 = max(0, rows[0] - m) // align * align, min(h, rows[-1] + 1 + m)
    c0, c1 = max(0, cols[0] - m) // align * align, min(w, cols[-1] + 1 + m)
    if (r1 - r0) * (c1 - c0) > (1 - min_saving) * h * w:
        return None
    return np.s_[r0:r1, c0:c1]


def _into_frame(a, box, shape):
    """``a`` computed in ``box``, put in a frame of ``shape`` that is 0 elsewhere."""
    out = np.zeros(shape, a.dtype)
    out[box] = a
    return out


def _label(mask, connectivity=8):
    """Connected components with OpenCV: (labels int32, count)."""
    n, lab = cv2.connectedComponents(np.ascontiguousarray(mask, np.uint8), connectivity=connectivity)
    return lab, n - 1


def _fill_holes(mask):
    """Fill the holes of ``mask``: background components not touching the frame edge."""
    return _fill_small_holes(mask)


def _main_region(mask, r, *, share=0.9, widen=1.5, max_factor=8.0):
    """The packing as one region: its largest component, holes filled.

    A packing torn apart by wide cracks images as islands: while the largest component
    holds under ``share`` of the mask, the islands are joined by closing with a disk
    widened by ``widen`` per step from ``r`` up to ``max_factor * r`` (the outline then
    spans the wide cracks, as the truth's does).
    """
    total = int(mask.sum())
    out = _largest(mask)
    f = widen
    while total and out.sum() < share * total and f <= max_factor:
        joined = _fill_holes(_close(mask, f * r))
        out = _largest(joined)
        if (out & mask).sum() >= share * total:
            break
        f *= widen
    return out


def _largest(mask):
    lab, n = _label(mask)
    if n <= 1:
        return mask
    return lab == (np.argmax(label_areas(lab, n + 1)[1:]) + 1)


def _hysteresis(image, low, high):
    """Pixels above ``low`` connected (8-neighbours) to a pixel above ``high``."""
    lab, n = _label(image > low)
    if n == 0:
        return np.zeros(image.shape, bool)
    # (the level in the image's type, as numpy compares a float32 image with a float)
    keep = labels_reaching(lab, n + 1, image, image.dtype.type(high))
    keep[0] = False
    return take(keep, lab)
