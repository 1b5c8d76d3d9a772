"""Synthetic brightfield micrographs of DEM states, with ground truth beside them.

The renderer draws what crackvision has to cope with in a real image of a dried packing
(paper Fig. 1c-f), and nothing more: beads as disks with dark rims and textured
interiors, cracks, pores and the outside as bright bead-free background, optical blur,
shot and read noise, vignetting and an illumination gradient. It also computes, from
the state's geometry, the numbers an image analysis should recover (the truth).

Frames (model.md section 6): the image shows the state as it is, i.e. the dried beads
at their final radii and positions. ``bead_radius_um`` is the mean bead radius *as
drawn*; ``packing_radius_um`` is ``sqrt(area / pi)`` of the packing *as imaged*.

Truth lengths (see :mod:`dem.geometry` for the construction)
----------------------------------------------------------------
- ``boundary_length_um``: length of the packing outline, the boundary of the region
  obtained by joining outer beads whose surface gap is below ``bridge_gap`` (default 4
  bead radii; widened while no single outline holds 90% of the beads or the outline is
  over 1.2 times as long as a circle of its area, for packings torn apart by wide
  cracks) and offsetting that polygon outward by the bead radii; holes are filled.
- Cracked pairs: two neighbouring beads (an edge of the power-weighted Delaunay
  triangulation) have a crack between them when they lie in different clusters, or
  when they are more than ``crack_hops`` (default 3) intact bonds apart in the bond
  network with a broken bond between them (the two faces of a dead-end crack) or with
  no bond ever (neighbours of a disordered packing that were not in contact and dried
  apart, which an image shows as a crack), unless both are outline beads (a notch of
  the rim). A lone broken bond or a pore is no crack; nor is a pair whose surface
  gap is below ``min_crack_gap`` (default 0.1) bead radii (a closed crack shows no
  bead-free gap). A broken bond whose gap exceeds ``wide_crack_gap`` (default 1) bead
  radii is cracked whatever its hop distance: so wide a gap is open in any image.
- ``interior_crack_length_um``: length, inside the outline, of the power-diagram
  (Voronoi, for equal beads) edges that separate cracked pairs. For equal beads this is
  exactly the medial axis of the bead-free gap between the crack's two faces, i.e. what
  thinning a binarised crack converges to; it zig-zags at the bead scale (a crack along
  a lattice row is longer than its chord by ``sqrt(1 + (a/h)**2)``, ``a`` half the
  centre spacing along the row, about ``R``, and ``h`` the distance between the two
  rows' centre lines: 15% for a closed crack, 6% for a gap of one bead radius).
- ``centre_line_crack_length_um`` (diagnostic): the same cracks' smooth centre line,
  through the middles of the gaps of cracked edges, triangle by triangle; a straight
  crack has its chord's length. ``separating_crack_length_um``: that centre line for
  the cluster-separating cracks only.
- ``crack_length_um`` = interior + boundary: the total length of the crack network
  including the packing outline, the paper's ``L_c`` (what crackvision estimates).
- ``resolvable_crack_length_um`` (diagnostic): the same without the cracks whose gap is
  narrower than ``RESOLVABLE_GAP_PX`` (2 px), which no micrograph at this sampling
  resolves; the difference is the part of ``L_c`` below the resolution.
- ``crack_area_um2``: bead-free area of the cracks (a pore that opens onto a crack is
  part of it); ``solid_area_um2`` = outline area less it, the area the beads occupy;
  ``area_fraction`` = bead area / solid area (the ``eta`` that counts beads from area).
- ``u_crack`` = (interior + boundary/2) / bead radius and ``N_crack`` =
  ``2 sqrt(3) M A_solid / L_eff**2``: the cluster size these lengths give with the
  state's own bead count (``dem.crack_size``), which crackvision's ``N`` estimates when
  given ``area_fraction`` and ``packing_area="solid"``; ``N_cells`` =
  ``2 sqrt(3) M A_outline / L_eff**2`` the same in the cell frame (the outline's area,
  ``packing_area_um2``, cut into cells by the network), which crackvision's ``N``
  estimates with ``packing_area="cells"``. ``u``/``N_u`` and ``u_open``/``N_open`` are
  the DEM's bond counts beside them.
"""

from __future__ import annotations

import json
import math
import types
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dem.crack_size import CRACK_RULE, crack_network, crack_size
from dem.result import OPEN_GAP, hairline_breaks, hexagonal_cluster_size

__all__ = ["Rendering", "render", "write_micrograph", "truth_path", "labels_path",
           "truth_cracks_path"]

# Transmission (fraction of the illumination that reaches the camera). Beads scatter
# light out of the aperture at their edge (dark rim) and focus a little of it at their
# centre; bead-free areas (outside, cracks, pores) transmit fully.
_T_BACKGROUND = 1.0
_T_BEAD = 0.58
_T_CENTRE = 0.14     # extra transmission at the bead centre, falling off as 1 - s**2
_T_RIM = 0.38        # depth of the dark rim
_RIM_WIDTH = 0.13    # rim width [bead radii]
_FULL_SCALE = 40000.0  # DN of the unvignetted background (16-bit, leaves headroom)
_OFFSET_DN = 100.0     # camera black level [DN]
_MAX_PIXELS = 1.2e8
#: Narrowest surface gap [px] an image resolves as bead-free (blur and threshold): the
#: ``resolvable_*`` truth lengths leave out cracks narrower than this. It equals
#: crackvision's ``HAIRLINE_PX`` (tests/test_render_truth.py checks it).
RESOLVABLE_GAP_PX = 2.0


@dataclass(frozen=True)
class Rendering:
    """A synthetic micrograph and its ground truth.

    Attributes
    ----------
    image : (H, W) ndarray of uint16
        The micrograph; pixel ``(i, j)`` is centred at ``(i, j) * pixel_size_um``.
    truth : dict
        Ground truth and provenance (the ``IMAGE.truth.json`` contents; keys in the
        module docstring and DEVELOPERS.md).
    labels : (H, W) ndarray of int32 or None
        True clusters: ``k + 1`` on the pixels of beads in cluster ``k``, 0 elsewhere.
    truth_cracks : (H, W) ndarray of bool or None
        The truth's interior crack network (the medial axis of the cracked pairs,
        clipped to the packing outline) drawn one pixel wide, in the image's frame:
        what a thinned crack mask of a perfect image would be, for overlays and for
        comparing an analysis's skeleton with the truth branch by branch.
    """

    image: np.ndarray
    truth: dict
    labels: np.ndarray | None = field(default=None, repr=False)
    truth_cracks: np.ndarray | None = field(default=None, repr=False)

    @property
    def pixel_size_um(self) -> float:
        return float(self.truth["pixel_size_um"])

    def save(self, path, *, labels: bool | None = None) -> Path:
        """Write the TIFF and its truth file; see :func:`write_micrograph`."""
        return write_micrograph(self, path, labels=labels)


# --------------------------------------------------------------------------- state input

def _load_state(state):
    """Normalise a Result, a path to state.npz, a mapping or an object with attributes."""
    if isinstance(state, (str, Path)):
        path = Path(state)
        if not path.is_file():
            raise FileNotFoundError(f"state file not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (ValueError, OSError) as exc:
            raise ValueError(f"not a readable state.npz file: {path} ({exc})") from exc
        for key in ("params_json", "summary_json"):
            if key in data:
                data[key[:-5]] = json.loads(str(data[key]))
        state = data
    get = (state.get if isinstance(state, dict)
           else lambda k, d=None: getattr(state, k, d))
    missing = [k for k in ("positions", "radii", "bonds", "intact") if get(k) is None]
    if missing:
        raise ValueError(f"state lacks {', '.join(missing)} (need positions, radii, bonds, intact)")
    positions = np.asarray(get("positions"), dtype=float)
    radii = np.asarray(get("radii"), dtype=float)
    bonds = np.asarray(get("bonds"), dtype=np.int64).reshape(-1, 2)
    intact = np.asarray(get("intact"), dtype=bool).reshape(-1)
    m = len(positions)
    if positions.ndim != 2 or positions.shape[1] != 2 or m == 0:
        raise ValueError(f"positions must have shape (M, 2) with M >= 1, got {positions.shape}")
    if radii.shape != (m,) or not np.all(np.isfinite(radii)) or np.any(radii <= 0):
        raise ValueError("radii must be M finite positive numbers")
    if not np.all(np.isfinite(positions)):
        raise ValueError("positions contain NaN or inf")
    if len(intact) != len(bonds):
        raise ValueError(f"intact has {len(intact)} entries for {len(bonds)} bonds")
    if len(bonds) and (bonds.min() < 0 or bonds.max() >= m):
        raise ValueError("bonds refer to beads that do not exist")
    labels = get("labels")
    labels = _cluster_labels(m, bonds[intact]) if labels is None else np.asarray(labels, np.int64)
    if labels.shape != (m,):
        raise ValueError(f"labels must have shape ({m},), got {labels.shape}")
    summary = get("summary")
    summary = summary if isinstance(summary, dict) else {}  # Result.summary is a method
    params = get("params")
    if params is not None and not isinstance(params, dict):
        params = params.to_dict() if hasattr(params, "to_dict") else None
    u = get("u", summary.get("u"))
    u = int(3 * m - intact.sum()) if u is None else int(u)
    u_open = u - int(np.count_nonzero(hairline_breaks(positions, radii, bonds, intact)))
    return types.SimpleNamespace(positions=positions, radii=radii, bonds=bonds, intact=intact,
                                 labels=_first_bead_numbering(labels), u=u,
                                 N_u=hexagonal_cluster_size(m, u), u_open=u_open,
                                 N_open=hexagonal_cluster_size(m, u_open), params=params, M=m)


def _cluster_labels(m, pairs):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def _first_bead_numbering(labels):
    """Renumber clusters 0..K-1 in order of their first bead (the Result convention)."""
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[inverse]


# --------------------------------------------------------------------------- render

def render(state, *, px_per_radius: float = 8.0, bead_radius_um: float | None = None,
           wet_radius_um: float | None = None, seed: int = 0, shape=None,
           margin: float = 0.06, photons: float = 2000.0, read_noise: float = 5.0,
           blur_px: float = 0.8, texture: float = 0.08, bead_contrast_spread: float = 0.04,
           gradient: float = 0.15, vignetting: float = 0.2, bridge_gap: float = CRACK_RULE["bridge_gap"],
           crack_hops: int = CRACK_RULE["crack_hops"],
           min_crack_gap: float = CRACK_RULE["min_crack_gap"],
           wide_crack_gap: float = CRACK_RULE["wide_crack_gap"],
           labels: bool = False, truth_cracks: bool = False) -> Rendering:
    """Draw a brightfield-like micrograph of a packing state and compute its truth.

    Parameters
    ----------
    state : dem.Result, str or Path, dict, or object
        Anything with ``positions (M, 2)``, ``radii (M,)`` [R_wet], ``bonds (B, 2)``,
        ``intact (B,)`` and optionally ``labels (M,)`` (computed from the intact bonds
        when absent), ``u``, ``params``; or the path of a ``state.npz``.
    px_per_radius : float
        Pixels per mean bead radius as drawn [px]. 4-16 is the useful range.
    bead_radius_um : float, optional
        Mean bead radius as drawn [um]. Give this or ``wet_radius_um``.
    wet_radius_um : float, optional
        ``R_wet`` [um], the state's length unit; the drawn radius is then
        ``mean(radii) * wet_radius_um`` (the dried radius for a dried state).
    seed : int
        Seed of ``numpy.random.default_rng``; same state and seed, same image.
    shape : (int, int), optional
        Image size (rows, columns); by default the packing plus ``margin``.
    margin : float
        Background border on each side, as a fraction of the packing diameter (at least
        four bead radii).
    photons : float
        Photo-electrons per pixel of unvignetted background; shot noise is
        ``sqrt(photons)``, so fewer photons means more noise.
    read_noise : float
        Camera read noise [electrons, rms].
    blur_px : float
        Standard deviation of the Gaussian point-spread function [px].
    texture : float
        Relative rms of the smooth texture inside the beads (correlation length a
        quarter of a bead radius).
    bead_contrast_spread : float
        Relative rms of the bead-to-bead variation of bead brightness.
    gradient, vignetting : float
        Relative illumination change across the image (random direction) and relative
        fall-off at the corners.
    bridge_gap : float
        The outline spans surface gaps up to this many mean bead radii (crack mouths).
    crack_hops : int
        Neighbouring beads more than this many intact bonds apart have a crack between
        them (see the module docstring).
    min_crack_gap : float
        Pairs whose surface gap is below this many mean bead radii are not cracked:
        closed cracks show no bead-free gap in an image.
    wide_crack_gap : float
        A broken bond whose surface gap exceeds this many mean bead radii is cracked
        whatever ``crack_hops`` says: so wide a gap is an open crack in any image (the
        mouth of a crack held shut further in). ``inf`` turns the rule off.
    labels : bool
        Also return the label image of the true clusters.
    truth_cracks : bool
        Also return the truth's interior crack network as a one-pixel-wide mask
        (:attr:`Rendering.truth_cracks`).

    Returns
    -------
    Rendering
        ``image`` (uint16), ``truth`` (dict), ``labels`` (int32 or None),
        ``truth_cracks`` (bool or None).

    Examples
    --------
    >>> import dem
    >>> p = dem.lattice_disk(5, delta_hat=0.1)
    >>> state = dict(positions=p.positions, radii=p.radii, bonds=p.bonds,
    ...              intact=np.ones(len(p.bonds), bool))
    >>> r = dem.render(state, px_per_radius=6, bead_radius_um=20)
    >>> r.image.dtype, r.truth["n_clusters"], round(r.truth["interior_crack_length_um"], 6)
    (dtype('uint16'), 1, 0.0)
    """
    st = _load_state(state)
    px_per_radius = _positive("px_per_radius", px_per_radius)
    mean_r = float(st.radii.mean())
    unit_um = _unit_um(mean_r, bead_radius_um, wet_radius_um)
    _check_options(photons=photons, read_noise=read_noise, blur_px=blur_px, texture=texture,
                   bead_contrast_spread=bead_contrast_spread, gradient=gradient,
                   vignetting=vignetting, margin=margin, bridge_gap=bridge_gap)
    px_per_unit = px_per_radius / mean_r
    shape, to_px = _frame(st, px_per_unit, px_per_radius, margin, shape)
    cx, cy = to_px(st.positions)
    rad = np.ascontiguousarray(st.radii * px_per_unit)
    image, s, idx = _draw(shape, cx, cy, rad, px_per_radius, seed=seed, photons=photons,
                          read_noise=read_noise, blur_px=blur_px, texture=texture,
                          bead_contrast_spread=bead_contrast_spread, gradient=gradient,
                          vignetting=vignetting)
    label_image = None
    if labels:  # a pixel belongs to a bead when its centre lies inside the disk
        lab = np.where(s <= 1.0, idx, -1)
        label_image = np.where(lab >= 0, st.labels[np.maximum(lab, 0)] + 1, 0).astype(np.int32)

    rule = dict(bridge_gap=bridge_gap, crack_hops=crack_hops, min_crack_gap=min_crack_gap,
                wide_crack_gap=wide_crack_gap)
    geo, seen = _crack_networks(st, rule, px_per_radius)
    truth = _truth(st, geo, unit_um=unit_um, pixel_um=unit_um / px_per_unit, mean_r=mean_r,
                   shape=shape,
                   options=dict(px_per_radius=px_per_radius, seed=int(seed), photons=photons,
                                read_noise=read_noise, blur_px=blur_px, texture=texture,
                                bead_contrast_spread=bead_contrast_spread, gradient=gradient,
                                vignetting=vignetting, bridge_gap=bridge_gap, margin=margin,
                                crack_hops=int(crack_hops), min_crack_gap=min_crack_gap,
                                wide_crack_gap=wide_crack_gap),
                   resolvable_interior=seen)
    network = _draw_truth_cracks(geo, to_px, shape) if truth_cracks else None
    return Rendering(image=image, truth=truth, labels=label_image, truth_cracks=network)


def _unit_um(mean_r, bead_radius_um, wet_radius_um) -> float:
    """Micrometres per unit of the state's lengths, from exactly one of the two radii."""
    if (bead_radius_um is None) == (wet_radius_um is None):
        raise ValueError("give exactly one of bead_radius_um (as drawn) and wet_radius_um")
    if bead_radius_um is not None:
        return _positive("bead_radius_um", bead_radius_um) / mean_r
    return _positive("wet_radius_um", wet_radius_um)


def _check_options(*, photons, **nonnegative) -> None:
    _positive("photons", photons)
    for name, value in nonnegative.items():
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    if nonnegative["vignetting"] >= 1 or nonnegative["gradient"] >= 1:
        raise ValueError("gradient and vignetting must be below 1")


def _frame(st, px_per_unit, px_per_radius, margin, shape):
    """Image shape and ``to_px``, which maps state coordinates (..., 2) to pixel
    coordinates ``(x, y)`` = (column, row), each of shape (...).

    The packing is centred; pixel (i, j) is centred at (row, col) = (i, j).
    """
    lo = (st.positions - st.radii[:, None]).min(axis=0)
    hi = (st.positions + st.radii[:, None]).max(axis=0)
    centre = 0.5 * (lo + hi)
    extent = (hi - lo) * px_per_unit
    if shape is None:
        pad = max(margin * extent.max(), 4.0 * px_per_radius)
        shape = (int(math.ceil(extent[1] + 2 * pad)), int(math.ceil(extent[0] + 2 * pad)))
    shape = (int(shape[0]), int(shape[1]))
    if shape[0] * shape[1] > _MAX_PIXELS:
        raise ValueError(f"image of {shape[0]}x{shape[1]} pixels is too large; lower px_per_radius")
    if extent[0] > shape[1] or extent[1] > shape[0]:
        raise ValueError(f"packing ({extent[1]:.0f}x{extent[0]:.0f} px) does not fit in {shape}")

    def to_px(xy):
        # Rows grow downward, so y is flipped: the image shows the packing as seen from
        # above.
        xy = np.asarray(xy, dtype=float)
        return (np.ascontiguousarray((xy[..., 0] - centre[0]) * px_per_unit + (shape[1] - 1) / 2),
                np.ascontiguousarray((centre[1] - xy[..., 1]) * px_per_unit + (shape[0] - 1) / 2))

    return shape, to_px


#: Sub-pixel bits of the truth network's line drawing (cv2's ``shift``).
_LINE_SHIFT = 4


def _draw_truth_cracks(geo, to_px, shape):
    """(H, W) bool: the medial segments of ``geo`` drawn one pixel wide (8-connected,
    at sub-pixel precision), kept inside the packing outlines."""
    import cv2

    scale = float(1 << _LINE_SHIFT)
    lines = np.zeros(shape, np.uint8)
    x, y = to_px(geo["medial_segments"])
    ends = np.stack([x, y], axis=-1)  # (S, 2 ends, 2)
    # Hull edges' rays run outward a few packing diameters; only their part inside the
    # outline is kept. Each end is pulled in along its segment to a box around the frame
    # (cv2 wants int32 coordinates; a ray from inside never needs it).
    lim = 8.0 * max(shape)
    for a, b in ((1, 0), (0, 1)):
        d = ends[:, a] - ends[:, b]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(np.abs(ends[:, a]) > lim, (np.sign(ends[:, a]) * lim - ends[:, b]) / d, 1.0)
        t = np.nan_to_num(t, nan=1.0).clip(0.0, 1.0).min(axis=1)
        ends[:, a] = ends[:, b] + t[:, None] * d
    ends = np.round(ends * scale).astype(np.int32)
    for (x0, y0), (x1, y1) in ends:
        cv2.line(lines, (int(x0), int(y0)), (int(x1), int(y1)), 1, 1, cv2.LINE_8, _LINE_SHIFT)
    inside = np.zeros(shape, np.uint8)
    for poly in geo["outlines"]:
        px, py = to_px(poly)
        cv2.fillPoly(inside, [np.round(np.stack([px, py], axis=1) * scale).astype(np.int32)], 1,
                     cv2.LINE_8, _LINE_SHIFT)
    return (lines & inside).astype(bool)


def _draw(shape, cx, cy, rad, px_per_radius, *, seed, photons, read_noise, blur_px,
          texture, bead_contrast_spread, gradient, vignetting):
    """The 16-bit image, and the per-pixel nearest-bead distance ``s`` and index ``idx``.

    Random draws in a fixed order from one generator (texture, bead gains, gradient
    direction, noise), so the same seed gives the same image bytes.
    """
    import cv2

    from dem._render_kernels import expose, nearest_bead_map, shade

    reach = 1.0
    s = np.full(shape, np.float32(3.0 + reach / rad.min()), dtype=np.float32)
    idx = np.full(shape, -1, dtype=np.int32)
    nearest_bead_map(cx, cy, rad, reach, s, idx)

    rng = np.random.default_rng(seed)
    tex = _texture(rng, shape, max(0.25 * px_per_radius, 0.7))
    bead_gain = (1.0 + bead_contrast_spread * rng.standard_normal(len(rad))).astype(np.float32)
    trans = np.empty(shape, dtype=np.float32)
    shade(s, idx, rad.astype(np.float32), bead_gain, tex, texture, _T_BEAD, _T_CENTRE, _T_RIM,
          _RIM_WIDTH, _T_BACKGROUND, trans)
    if blur_px > 0:
        cv2.GaussianBlur(trans, (0, 0), blur_px, dst=trans, borderType=cv2.BORDER_REFLECT)
    angle = rng.uniform(0.0, 2 * math.pi)
    half_diag = 0.5 * math.hypot(*shape)
    noise = rng.standard_normal(shape, dtype=np.float32)
    image = np.empty(shape, dtype=np.uint16)
    expose(trans, noise, gradient / (2 * half_diag) * math.cos(angle),
           gradient / (2 * half_diag) * math.sin(angle), vignetting / half_diag ** 2,
           float(photons), float(read_noise), _FULL_SCALE / photons, _OFFSET_DN, image)
    return image, s, idx


def _crack_networks(st, rule, px_per_radius):
    """The truth's crack network, and its interior medial length without the cracks
    narrower than an image at this sampling resolves (a diagnostic: how much of L_c
    lies below the resolution; the full truth is the reference)."""
    geo = crack_network(st.positions, st.radii, st.labels, st.bonds, st.intact, **rule)
    floor = RESOLVABLE_GAP_PX / px_per_radius  # [mean bead radii]
    if floor > rule["min_crack_gap"]:
        seen = crack_network(st.positions, st.radii, st.labels, st.bonds, st.intact,
                             **{**rule, "min_crack_gap": floor})["medial_interior_length"]
    else:
        seen = geo["medial_interior_length"]
    return geo, seen


def _texture(rng, shape, sigma):
    """Smooth Gaussian random field of about unit rms, correlation length ``sigma`` [px].

    Drawn on a grid coarser by ``k ~ sigma / 2`` and interpolated up: the same field
    statistics at a fraction of the cost of blurring full-resolution white noise.
    """
    import cv2

    k = max(1, int(sigma // 2))
    coarse = rng.standard_normal((shape[0] // k + 2, shape[1] // k + 2), dtype=np.float32)
    cv2.GaussianBlur(coarse, (0, 0), sigma / k, dst=coarse, borderType=cv2.BORDER_REFLECT)
    coarse *= np.float32(2.0 * math.sqrt(math.pi) * sigma / k)  # unit rms for white input
    if k == 1:
        return np.ascontiguousarray(coarse[: shape[0], : shape[1]])
    fine = cv2.resize(coarse, ((shape[1] // k + 2) * k, (shape[0] // k + 2) * k),
                      interpolation=cv2.INTER_LINEAR)
    return np.ascontiguousarray(fine[: shape[0], : shape[1]])


def _positive(name, value):
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _truth(st, geo, *, unit_um, pixel_um, mean_r, shape, options, resolvable_interior):
    """The truth dict: lengths in um and px, clusters, DEM counts, provenance."""
    interior = geo["medial_interior_length"] * unit_um
    size = crack_size(geo, st.radii)
    boundary = geo["boundary_length"] * unit_um
    area = geo["packing_area"] * unit_um ** 2
    sizes = np.bincount(st.labels)
    gaps, weights = geo["crack_gaps"] / mean_r, geo["crack_gap_weights"]
    truth = {
        "pixel_size_um": pixel_um,
        "bead_radius_um": mean_r * unit_um,
        "packing_radius_um": math.sqrt(area / math.pi),
        "packing_area_um2": area,
        "crack_length_um": interior + boundary,
        "interior_crack_length_um": interior,
        "boundary_length_um": boundary,
        "centre_line_crack_length_um": geo["interior_length"] * unit_um,
        "resolvable_crack_length_um": resolvable_interior * unit_um + boundary,
        "resolvable_interior_crack_length_um": resolvable_interior * unit_um,
        "resolvable_gap_px": RESOLVABLE_GAP_PX,
        "separating_crack_length_um": geo["separating_length"] * unit_um,
        "n_clusters": int(len(sizes)),
        "cluster_sizes": sorted(sizes.tolist(), reverse=True),
        "M": st.M,
        "u": st.u,
        "N_u": st.N_u if math.isfinite(st.N_u) else None,
        "u_open": st.u_open,
        "N_open": st.N_open if math.isfinite(st.N_open) else None,
        "open_gap_radii": OPEN_GAP,
        "u_crack": size["u_crack"],
        "N_crack": size["N_crack"] if math.isfinite(size["N_crack"]) else None,
        "N_cells": size["N_cells"] if math.isfinite(size["N_cells"]) else None,
        "solid_area_um2": size["solid_area"] * unit_um ** 2,
        "crack_area_um2": geo["crack_area"] * unit_um ** 2,
        "area_fraction": size["area_fraction"],
        "crack_gap_radii_median": _weighted_quantile(gaps, weights, 0.5),
        "crack_gap_radii_p10": _weighted_quantile(gaps, weights, 0.1),
        "image_shape": list(shape),
        "length_unit_um": unit_um,
        "outline_bridge_gap_radii": geo["bridge_gap"] / mean_r,
        "frame": "imaged: beads drawn at the state's radii and positions",
        "render": options,
        "params": st.params,
    }
    for key in ("crack_length", "interior_crack_length", "boundary_length", "packing_radius"):
        truth[f"{key}_px"] = truth[f"{key}_um"] / pixel_um
    return truth


def _weighted_quantile(values, weights, q):
    if len(values) == 0 or weights.sum() <= 0:
        return None
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cum, q * cum[-1])])


# --------------------------------------------------------------------------- output

def _stem(path: Path) -> Path:
    name = path.name
    for suffix in (".ome.tiff", ".ome.tif", ".tiff", ".tif"):
        if name.lower().endswith(suffix):
            return path.with_name(name[: -len(suffix)])
    return path.with_suffix("")


def truth_path(image_path) -> Path:
    """``IMAGE.truth.json`` beside ``IMAGE.tif`` (the TIFF suffix is replaced)."""
    return _stem(Path(image_path)).with_name(_stem(Path(image_path)).name + ".truth.json")


def labels_path(image_path) -> Path:
    """``IMAGE.labels.tif`` beside ``IMAGE.tif``: the true-cluster label image."""
    return _stem(Path(image_path)).with_name(_stem(Path(image_path)).name + ".labels.tif")


def truth_cracks_path(image_path) -> Path:
    """``IMAGE.truth_cracks.tif`` beside ``IMAGE.tif``: the truth's crack network (1 on it)."""
    stem = _stem(Path(image_path))
    return stem.with_name(stem.name + ".truth_cracks.tif")


def write_micrograph(rendering: Rendering, path, *, labels: bool | None = None,
                     compress: bool = True) -> Path:
    """Write a rendering as a 16-bit TIFF with its pixel size, and its truth JSON beside it.

    The pixel size goes into the TIFF twice, both read by ``tifffile``: OME-XML
    ``PhysicalSizeX/Y`` in um, and the baseline ``XResolution``/``YResolution`` tags in
    pixels per centimetre with ``ResolutionUnit = CENTIMETER``. Each file is written
    atomically (temporary sibling, then rename).

    Parameters
    ----------
    rendering : Rendering
    path : str or Path
        ``IMAGE.tif``; the truth goes to ``IMAGE.truth.json``, the labels (if any) to
        ``IMAGE.labels.tif``, the truth's crack network (if drawn) to
        ``IMAGE.truth_cracks.tif`` (uint8, 1 on the network).
    labels : bool, optional
        Write the label image; by default when the rendering has one.
    compress : bool
        Deflate-compress (lossless) the TIFFs.

    Returns
    -------
    Path
        The image path.
    """
    import tifffile

    from dem._fileio import atomic_output, write_json_atomic

    path = Path(path)
    if path.suffix.lower() not in (".tif", ".tiff"):
        raise ValueError(f"image path must end in .tif or .tiff, got {path.name}")
    px = rendering.pixel_size_um
    kw = dict(photometric="minisblack", resolution=(1e4 / px, 1e4 / px),
              resolutionunit="CENTIMETER", compression="zlib" if compress else None,
              predictor=True if compress else None)
    ome = {"axes": "YX", "PhysicalSizeX": px, "PhysicalSizeXUnit": "µm",
           "PhysicalSizeY": px, "PhysicalSizeYUnit": "µm"}
    with atomic_output(path) as tmp:
        tifffile.imwrite(tmp, rendering.image, ome=True,
                         metadata={**ome, "UUID": _content_uuid(rendering.image, px)}, **kw)
    if labels is None:
        labels = rendering.labels is not None
    if labels:
        if rendering.labels is None:
            raise ValueError("this rendering has no label image (render with labels=True)")
        with atomic_output(labels_path(path)) as tmp:
            lab = rendering.labels.astype(np.uint32)
            tifffile.imwrite(tmp, lab, ome=True, metadata={**ome, "UUID": _content_uuid(lab, px)},
                             **kw)
    if rendering.truth_cracks is not None:
        with atomic_output(truth_cracks_path(path)) as tmp:
            net = rendering.truth_cracks.astype(np.uint8)
            tifffile.imwrite(tmp, net, ome=True, metadata={**ome, "UUID": _content_uuid(net, px)},
                             **kw)
    write_json_atomic(truth_path(path), rendering.truth, indent=1)
    return path


def _content_uuid(array, pixel_um):
    """OME UUID derived from the pixels (tifffile would draw a random one): same image,
    same file bytes."""
    import hashlib
    import uuid

    digest = hashlib.sha256(np.ascontiguousarray(array).tobytes() + repr(pixel_um).encode())
    return str(uuid.UUID(bytes=digest.digest()[:16], version=5))
