"""Where an image's crack network and the truth's agree, pixel by pixel (issue 13).

The loop's ``L_c`` and ``N`` errors are net sums: a crack the image reads that the truth
does not count, and one the truth counts that the image drops, cancel. This module
splits them. Both networks are one-pixel-wide lines in the image's frame: the analysis's
pruned skeleton and the renderer's ``truth_cracks`` (``dem.render(...,
truth_cracks=True)``). A pixel of one is *matched* when the other passes within
``tol_px``; lengths are pixel counts (both lines are 8-connected, so both count
the same way), reported as shares of the truth's.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

#: A pixel of one network is matched when the other passes within this distance [px]:
#: the skeleton and the medial axis of one gap part by up to about a pixel of thinning
#: and a pixel of blur either way.
TOL_PX = 3.0
#: Depth inside a drawn bead [px] beyond which a skeleton pixel lies on the bead, not
#: on its blurred rim.
BEAD_DEPTH_PX = 2.0


def isolated_share(truth_cracks, packing, *, max_px, rim_px=4.0):
    """Share of the truth's network in isolated short cracks.

    A piece of the network (8-connected) that comes no nearer than ``rim_px`` to the
    packing's outline and has fewer than ``max_px`` pixels is an isolated short crack:
    an opening a few beads long inside an intact packing, which an image cannot tell
    from an enlarged pore (crackvision drops such loose pieces below
    ``crackvision.network.LOOSE`` bead radii).

    Parameters
    ----------
    truth_cracks : (H, W) array_like of bool
    packing : (H, W) array_like of bool
        The packing region (its holes are filled).
    max_px : float
        Longest isolated piece counted [px].
    rim_px : float
        A piece this close to the outline [px] meets it.

    Returns
    -------
    float
        Pixels in such pieces over all the truth's pixels (NaN without any).
    """
    tr = np.asarray(truth_cracks, bool)
    if not tr.any():
        return float("nan")
    outside = ~ndi.binary_fill_holes(np.asarray(packing, bool))
    near_rim = ndi.distance_transform_edt(~outside) <= rim_px
    lab, n = ndi.label(tr, structure=np.ones((3, 3), int))
    sizes = np.bincount(lab.ravel(), minlength=n + 1)
    meets = np.zeros(n + 1, bool)
    meets[np.unique(lab[near_rim & tr])] = True
    short = ~meets & (sizes < max_px)
    short[0] = False
    return float(sizes[short].sum()) / tr.sum()


def split(skeleton, truth_cracks, *, tol_px=TOL_PX):
    """``(matched_image, image_only, truth_only)``: (H, W) bool masks of the skeleton's
    pixels near the truth, the skeleton's far from it, and the truth's far from the
    skeleton."""
    sk = np.asarray(skeleton, bool)
    tr = np.asarray(truth_cracks, bool)
    if sk.shape != tr.shape:
        raise ValueError(f"skeleton {sk.shape} and truth {tr.shape} differ in shape")
    near_image = ndi.distance_transform_edt(~sk) <= tol_px if sk.any() else np.zeros_like(sk)
    near_truth = ndi.distance_transform_edt(~tr) <= tol_px if tr.any() else np.zeros_like(tr)
    return sk & near_truth, sk & ~near_truth, tr & ~near_image


def agreement(skeleton, truth_cracks, *, tol_px=TOL_PX, rim=None, beads=None):
    """Matched, image-only and truth-only shares of two crack networks.

    Parameters
    ----------
    skeleton, truth_cracks : (H, W) array_like of bool
        The analysis's crack centre lines and the truth's, one pixel wide.
    tol_px : float
        Matching distance [px].
    rim : (H, W) array_like of bool, optional
        Pixels near the packing outline; the unmatched shares are split into rim and
        interior when given.
    beads : (H, W) array_like of bool, optional
        Pixels of drawn beads (the renderer's label image > 0); with it, the share of
        the skeleton that runs more than :data:`BEAD_DEPTH_PX` inside a bead.

    Returns
    -------
    dict
        ``truth_px`` and ``image_px`` (pixel counts), and as shares of ``truth_px``:
        ``matched`` (truth pixels the image passes near), ``truth_only``,
        ``image_only`` (image pixels far from any truth), with ``_rim`` and
        ``_interior`` parts when ``rim`` is given, and ``in_bead``; ``ratio``, the
        image's matched pixels over the truth's (1 where both trace the same cracks
        alike). Shares are NaN without any truth pixel.
    """
    i_seen, i_only, t_only = split(skeleton, truth_cracks, tol_px=tol_px)
    sk, tr = np.asarray(skeleton, bool), np.asarray(truth_cracks, bool)
    n_t, n_i = int(tr.sum()), int(sk.sum())
    t_seen = tr & ~t_only

    def share(mask):
        return float(mask.sum()) / n_t if n_t else float("nan")

    out = dict(truth_px=n_t, image_px=n_i, matched=share(t_seen), truth_only=share(t_only),
               image_only=share(i_only),
               ratio=float(i_seen.sum()) / t_seen.sum() if t_seen.any() else float("nan"))
    if rim is not None:
        rim = np.asarray(rim, bool)
        out.update(truth_only_rim=share(t_only & rim), truth_only_interior=share(t_only & ~rim),
                   image_only_rim=share(i_only & rim), image_only_interior=share(i_only & ~rim))
    if beads is not None:
        deep = ndi.distance_transform_edt(np.asarray(beads, bool)) > BEAD_DEPTH_PX
        out["in_bead"] = share(sk & deep)
    return out
