"""``analyze``: a micrograph in, the crack network, ``L_c``, clusters and ``N`` out."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from skimage import measure as skmeasure

from . import io as _io
from . import region as _region
from .clusters import Clusters, find_clusters
from .measure import (DEFAULT_PACKING_AREA, HEX_PACKING_FRACTION, PACKING_AREAS, n_from_area,
                      n_from_length)
from .network import Network, build_network, thin
from .skeleton import RETHIN_CELL
from .segment import (DEFAULT_SCALE_PX, INNER_PX, SegmentParams, Segmentation, _close,
                      _into_frame, _packing_box, pixel_scale, segment)

#: Relative standard uncertainty of the measured ``L_c`` used in ``N_err`` by default:
#: the method's accuracy on micrographs of packings, calibrated on the loop panel
#: (``benchmarks/bench_loop.py``, "Stated uncertainty": DEM states rendered at 4-16 px
#: per bead radius, read against the renderer's truth). With it, ``N_err`` covers the
#: DEM's ``N_cells`` in 70% of the panel's 63 states and ``2 N_err`` in 95%, and ``L_c``
#: lies within 7% of its truth in 79%. (Until December 2026 this was 0.02, the accuracy
#: on drawn networks without beads, tests/test_vision_*: ``N_err`` then covered 25% of
#: the panel.) Lines drawn on a smooth background may pass ``length_rel_err=0.02``.
LENGTH_REL_ERR = 0.07
#: Contrast (relative to the threshold) above which a pixel looks like a faint crack:
#: gap bridging must run along such pixels (network.py).
GAP_LEVEL = 0.15
#: Free-ended branches fainter than this fraction of the network's median contrast
#: are dropped (network.py).
FAINT = 0.5
#: The outline is measured on the packing closed with a disk of this many bead radii:
#: the smooth envelope of the outer beads (tangents across the notches of the rim and
#: across crack mouths up to about this width), not the bead-by-bead rim.
OUTLINE_ENVELOPE = 4.0
#: Narrowest gap between beads [px] that an image resolves as background (blur and
#: threshold): five shattered DEM states read the renderer's truth counted without the
#: gaps below it within 7 % at 4 and 8 px per bead radius (tests/test_vision_shattered.py
#: checks one).
HAIRLINE_PX = 2.0
#: Fewer beads per cluster than this, in a packing not read as islands, is warned
#: about: bead rims and pores read as cracks give such values.
IMPLAUSIBLE_N = 3.0
#: A polarity read from the packing's own levels (a detected or given region) with the
#: longer tail under this many times the shorter is reported as weak. On the 42 cells
#: of benchmarks/bench_region.py, 9 detected regions read under it (1.02-1.15): three
#: polarity errors, which it turns from silent into warned, and six right readings,
#: four of them uncracked frames, where there are no cracks to tell the side.
POLARITY_CLEAR = 1.2
#: Crack running along the outline of a detected region, within RIM_BAND bead radii of
#: it and beyond what the cracks that end on it account for (RIM_BAND on either side of
#: each mouth), is warned about above RIM_ALONG of the outline's length: the gap between
#: the rim and a clamp read as crack. On the 66 cells of benchmarks/bench_region.py
#: (looked at while choosing it) the detected regions read correctly stay under 0.01;
#: the two silent failures of 900 x 1100 with packing radius 250 read 0.031.
RIM_BAND = 1.5
RIM_ALONG = 0.02
#: A detected region with less than this share of its pixels, cracks aside, showing
#: bead texture is warned about: it holds background or a plate. On the same panel the
#: regions read correctly give 0.84-1.00, the two remaining silent failures (1100 x 900,
#: dark, grown: half the packing and the dark window beside it) 0.70-0.71.
REGION_TEXTURED = 0.8


def _um_or_none(px, size, power=1):
    return None if (size is None or px is None) else float(px) * size ** power


@dataclasses.dataclass
class CrackAnalysis:
    """Result of :func:`analyze`. Lengths in pixels, with ``_um`` twins.

    Attributes
    ----------
    name : str
        Image file name, or ``"<array>"``.
    image : (H, W) ndarray of float32
        The gray image analysed.
    pixel_size_um : float or None
        Pixel size [um]; None means results exist in pixels only.
    pixel_size_source : str
        ``"argument"``, ``"ome"``, ``"imagej"``, ``"tiff"`` or ``"none"``.
    segmentation : Segmentation
        Packing and crack masks, polarity, contrast.
    network : Network
        Skeleton, branch table (the graph), node table.
    clusters : Clusters
        Cluster labels and areas.
    boundary_length_px : float
        Length of the packing outline inside the frame [px] (0 if it fills the frame).
    outline : (H, W) ndarray of bool
        Outline pixels (for drawing).
    N, N_err : float or None
        Cluster size from ``L_c`` (model.md section 6) and its uncertainty; None
        without a bead radius.
    N_area, N_area_err : float or None
        Cluster size from the mean cluster area.
    radii : dict
        Which radii entered ``N``: ``bead`` (``"imaged"`` or ``"wet"``), ``packing``
        (``"cells"``, ``"solid"``, ``"imaged"`` or ``"given"``), and their values [px]
        (for ``"cells"`` the geometric mean of the solid and outline radii).
    warnings : list of str
        Caveats about this reading (empty when there are none), e.g. a packing read as
        bead islands (segment.py), whose hairline gaps the image cannot resolve, or a
        packing region that looks wrong (region.py).
    roi : (r0, c0, r1, c1) or None
        The crop analysed, when one was asked for; ``image`` and every mask are of it.
    """

    name: str
    image: np.ndarray
    pixel_size_um: float | None
    pixel_size_source: str
    segmentation: Segmentation
    network: Network
    clusters: Clusters
    boundary_length_px: float
    outline: np.ndarray
    N: float | None
    N_err: float | None
    N_area: float | None
    N_area_err: float | None
    radii: dict
    warnings: list = dataclasses.field(default_factory=list)
    roi: tuple | None = None

    # ---- numbers in pixels -------------------------------------------------------
    @property
    def interior_crack_length_px(self) -> float:
        """Crack length inside the packing, boundary excluded [px]."""
        return self.network.length_px

    @property
    def crack_length_px(self) -> float:
        """``L_c``: interior cracks plus the packing boundary [px]."""
        return self.network.length_px + self.boundary_length_px

    @property
    def packing_area_px2(self) -> float:
        """Area of the packing region [px^2]."""
        return float(np.count_nonzero(self.segmentation.packing))

    @property
    def packing_radius_px(self) -> float:
        """Imaged packing radius ``sqrt(area/pi)`` [px] (equivalent radius if it fills the frame)."""
        return math.sqrt(self.packing_area_px2 / math.pi)

    @property
    def solid_area_px2(self) -> float:
        """Bead-covered area of the packing, crack gaps excluded [px^2].

        The area the clusters' beads fill in the image. Dried packings show opened
        cracks, so this is less than :attr:`packing_area_px2`; it is the area a count
        of beads per cluster has to tessellate (see :func:`analyze`, ``N``).
        """
        seg = self.segmentation
        return float(np.count_nonzero(seg.packing & ~seg.cracks))

    @property
    def solid_radius_px(self) -> float:
        """Radius of a disk of the solid area, ``sqrt(solid_area/pi)`` [px]."""
        return math.sqrt(self.solid_area_px2 / math.pi)

    @property
    def n_clusters(self) -> int:
        """Number of clusters (specks excluded)."""
        return self.clusters.count

    @property
    def fills_frame(self) -> bool:
        """True when the packing fills the frame (no outline in view)."""
        return self.segmentation.fills_frame

    # ---- masks and tables ----------------------------------------------------------
    @property
    def packing_mask(self) -> np.ndarray:
        """(H, W) bool: the packing region."""
        return self.segmentation.packing

    @property
    def crack_mask(self) -> np.ndarray:
        """(H, W) bool: crack pixels."""
        return self.segmentation.cracks

    @property
    def skeleton(self) -> np.ndarray:
        """(H, W) bool: pruned crack centre lines."""
        return self.network.skeleton

    @property
    def graph(self) -> pd.DataFrame:
        """Branch table of the network, with ``length_um`` when the pixel size is known."""
        df = self.network.branches.copy()
        if self.pixel_size_um is not None:
            df["length_um"] = df["length_px"] * self.pixel_size_um
        return df

    @property
    def cluster_table(self) -> pd.DataFrame:
        """One row per cluster, with ``area_um2`` when the pixel size is known."""
        df = self.clusters.table.copy()
        if self.pixel_size_um is not None:
            df["area_um2"] = df["area_px"] * self.pixel_size_um ** 2
        return df

    # ---- micrometres -----------------------------------------------------------------
    def _need_um(self):
        if self.pixel_size_um is None:
            raise ValueError(f"{self.name} has no pixel size: results are in pixels only "
                             "(give spacing=... or --pixel-size UM)")
        return self.pixel_size_um

    @property
    def crack_length_um(self) -> float:
        """``L_c`` [um]; raises ValueError without a pixel size."""
        return self.crack_length_px * self._need_um()

    @property
    def interior_crack_length_um(self) -> float:
        """Interior crack length [um]."""
        return self.interior_crack_length_px * self._need_um()

    @property
    def boundary_length_um(self) -> float:
        """Packing outline length [um]."""
        return self.boundary_length_px * self._need_um()

    # ---- output -------------------------------------------------------------------
    def summary(self) -> dict:
        """The architecture.md ``analyze`` keys (um keys None without a pixel size)."""
        s = self.pixel_size_um
        return {
            "image": self.name,
            "pixel_size_um": s,
            "pixel_size_source": self.pixel_size_source,
            "crack_length_um": _um_or_none(self.crack_length_px, s),
            "interior_crack_length_um": _um_or_none(self.interior_crack_length_px, s),
            "boundary_length_um": _um_or_none(self.boundary_length_px, s),
            "packing_area_um2": _um_or_none(self.packing_area_px2, s, 2),
            "packing_radius_um": _um_or_none(self.packing_radius_px, s),
            "solid_area_um2": _um_or_none(self.solid_area_px2, s, 2),
            "n_clusters": self.n_clusters,
            "N": self.N,
            "N_err": self.N_err,
            "N_area": self.N_area,
            "N_area_err": self.N_area_err,
            "N_radii": {"bead": self.radii.get("bead"), "packing": self.radii.get("packing")},
            "crack_length_px": self.crack_length_px,
            "interior_crack_length_px": self.interior_crack_length_px,
            "boundary_length_px": self.boundary_length_px,
            "packing_area_px2": self.packing_area_px2,
            "packing_radius_px": self.packing_radius_px,
            "solid_area_px2": self.solid_area_px2,
            "fills_frame": self.fills_frame,
            "cracks": self.segmentation.polarity,
            "scale_px": self.segmentation.scale_px,
            "mean_cluster_area_px2": (float(self.clusters.areas_px.mean())
                                      if self.n_clusters else None),
            "islands": self.segmentation.islands,
            "region": self.segmentation.region_source,
            "roi": list(self.roi) if self.roi is not None else None,
            "warnings": list(self.warnings),
        }

    def overlay(self, *, clusters: bool = True, line_width: int | None = None) -> np.ndarray:
        """(H, W, 3) uint8 RGB overlay: network and outline red, clusters tinted."""
        from .overlay import overlay_rgb

        lw = line_width if line_width is not None else max(0, min(self.image.shape) // 800)
        return overlay_rgb(self.image, self.network.skeleton, outline=self.outline,
                           cluster_labels=self.clusters.labels if clusters else None,
                           line_width=lw, region=self.segmentation.region)

    def save_overlay(self, path, *, clusters: bool = True) -> Path:
        """Write the overlay as a PNG file (atomically); returns the path."""
        from .overlay import save_png

        save_png(self.overlay(clusters=clusters), path)
        return Path(path)

    def plot(self, ax=None, *, clusters: bool = True):
        """Show the overlay on matplotlib axes (new figure if ``ax`` is None); returns ``ax``."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        ax.imshow(self.overlay(clusters=clusters), interpolation="nearest")
        unit = "um" if self.pixel_size_um else "px"
        L = self.crack_length_px * (self.pixel_size_um or 1)
        title = f"{self.name}: L_c = {L:.4g} {unit}, {self.n_clusters} clusters"
        if self.N is not None:
            title += f", N = {self.N:.3g} ± {self.N_err:.2g}"
        ax.set_title(title, fontsize="small")
        ax.set_axis_off()
        return ax

    def _repr_png_(self):
        from .overlay import png_bytes

        rgb = self.overlay()
        step = max(1, max(rgb.shape[:2]) // 1024)
        return png_bytes(rgb[::step, ::step])


def analyze(image_or_path, *, spacing=None, bead_radius=None, bead_radius_px=None,
            bead_radius_err=0.0, wet_bead_radius=None, wet_bead_radius_err=0.0,
            packing_radius=None, packing_radius_err=0.0,
            packing_fraction=HEX_PACKING_FRACTION, packing_fraction_err=0.0,
            packing_area=DEFAULT_PACKING_AREA, cracks="auto", packing="auto", threshold=0.5, hysteresis=None, denoise=None, spur=3.0,
            min_cluster_area=3.0, bridge=8.0, dead_ends=True, length_rel_err=LENGTH_REL_ERR,
            name=None, roi=None, packing_circle=None, mask=None,
            trust_resolution_tags=False) -> CrackAnalysis:
    """Crack network, ``L_c``, clusters and ``N`` of one micrograph.

    Parameters
    ----------
    image_or_path : str, Path or array_like
        An image file (TIFF, PNG, JPEG) or an array, shape (H, W) or (H, W, 3|4).
    spacing : float, optional
        Pixel size [um]; overrides the file's metadata. Without it and without
        metadata, results are in pixels only.
    bead_radius : float, optional
        Imaged bead radius [um] (needs a pixel size). Sets the scales of the method
        and enters ``N`` unless ``wet_bead_radius`` is given.
    bead_radius_px : float, optional
        The same in pixels, for images without a pixel size.
    bead_radius_err : float
        Its standard uncertainty [same unit].
    wet_bead_radius, wet_bead_radius_err : float, optional
        ``R_wet`` [um]; if given, ``N`` uses it (the paper's frame) instead of the
        imaged radius; give the initial packing radius as ``packing_radius`` with it.
    packing_radius, packing_radius_err : float, optional
        Packing radius [um] used in ``N`` instead of the imaged one (for the paper's
        frame: the initial packing radius, with ``wet_bead_radius``).
    packing_area : {"cells", "solid", "outline"}
        In the image's own frame, which areas enter ``N`` (:mod:`crackvision.measure`,
        "Frames"). ``"cells"`` (default), the cell frame: the bead count from the bead-covered
        area (crack gaps excluded), the cell count from the whole outlined area, which
        the network's centre lines (running down the middle of the opened cracks) cut
        into cells, ``N = 2 sqrt(3) eta A_solid A_outline / (pi R**2 L_eff**2)``: the
        DEM's ``N_cells``; it keeps ``N`` at about one bead in a shattered packing.
        ``"solid"``, the solid frame: both from the bead-covered area, ``Rp**4 =
        (A_solid / pi)**2``: the DEM's ``N_crack``; it undercounts by ``A_solid /
        A_outline`` where cracks are wide. ``"outline"``: both from the outlined area
        (the paper's ``Rp`` taken from the image; counts crack area as beads, so reads
        high on dried packings). Ignored when ``packing_radius`` is given.
    packing_fraction, packing_fraction_err : float
        Bead area fraction ``eta`` (default close packing, 0.9069) and its uncertainty.
    cracks : {"auto", "bright", "dark"}
        Crack polarity relative to the beads.
    packing : {"auto", "full"}
        ``"full"``: the packing fills the frame (skip the outline search).
    threshold : float
        Crack threshold, fraction of the way from the bead level to the background.
    hysteresis : float, optional
        Low threshold as a fraction of ``threshold``; default 0.7 with a bead radius
        (pores between beads must stay apart) and 0.5 without (faint cracks join).
    denoise : float, optional
        Gaussian denoising [px]. Default 1 px up to 8 px per bead radius and an eighth
        of the bead radius above (``segment.pixel_scale``): a fixed 1 px lets finer
        images resolve gaps between beads that coarser ones blur shut, so ``L_c``
        would depend on the sampling.
    spur : float
        Spur pruning length, in bead radii (default 3: a bead rim glued to a crack
        makes a spur about one bead diameter long).
    bridge : float
        Longest gap bridged ahead of a free crack end, in bead radii.
    dead_ends : bool
        Keep cracks that end freely inside the packing (default True).
    min_cluster_area : float
        Smallest cluster, in bead areas ``pi R**2`` (with a bead radius) or px^2.
    length_rel_err : float
        Relative standard uncertainty of ``L_c`` entering ``N_err`` (default
        :data:`LENGTH_REL_ERR`, 7%: calibrated on rendered packings, see there).
    name : str, optional
        Name reported for an array input.
    roi : (r0, c0, r1, c1), optional
        Analyse only rows ``r0:r1`` and columns ``c0:c1`` [px] (results and overlay
        then refer to that crop; the packing is looked for inside it).
    packing_circle : (cx, cy, r), optional
        The packing is this disk: centre column ``cx``, centre row ``cy``, radius
        ``r`` [px, full-image coordinates]. Its outline is refined onto the
        outermost beads and the crack polarity is read inside it.
    mask : array_like or str or Path, optional
        The packing is the nonzero region of this mask image (same shape as the
        image, or as the roi crop when ``roi`` is given), or of a mask file.
    trust_resolution_tags : bool
        Take a TIFF's 72 or 96 dpi resolution tags as its pixel size; by default they
        are an image editor's default and mean "no pixel size" (with a warning).

    Without ``packing_circle`` or ``mask``, a packing found touching the frame edge
    or not compact (the apparatus in view) is looked for again as a compact packing
    amid clutter (region.py), and the summary's ``warnings`` say when the reading
    still looks wrong.

    Returns
    -------
    CrackAnalysis

    Raises
    ------
    FileNotFoundError
        Missing file.
    ValueError
        Unreadable or unusable image, a length in um asked for without a pixel size, or
        an uncertainty that is negative or not a number.

    Examples
    --------
    >>> from crackvision.synthetic import voronoi_packing
    >>> s = voronoi_packing((400, 400), n_cells=8, bead_radius=4, seed=2)
    >>> res = analyze(s.image, bead_radius_px=4)
    >>> abs(res.crack_length_px / s.total_length_px - 1) < 0.03
    True
    """
    _check_uncertainties(bead_radius_err=bead_radius_err, wet_bead_radius_err=wet_bead_radius_err,
                         packing_radius_err=packing_radius_err,
                         packing_fraction_err=packing_fraction_err, length_rel_err=length_rel_err)
    mg = _load(image_or_path, spacing, trust_resolution_tags, name)
    px = mg.pixel_size_um
    pixels, packing_circle, mask, box = _crop(mg.pixels, roi, packing_circle, mask)
    given = _region.given_region(pixels.shape, packing_circle=packing_circle, mask=mask)
    r_img, r_img_err, r_wet, rp_given = _radii_px(
        mg, bead_radius=bead_radius, bead_radius_px=bead_radius_px,
        bead_radius_err=bead_radius_err, wet_bead_radius=wet_bead_radius,
        packing_radius=packing_radius)
    if packing_area not in PACKING_AREAS:
        raise ValueError(f"packing_area must be one of {', '.join(map(repr, PACKING_AREAS))}, "
                         f"got {packing_area!r}")

    if hysteresis is None:
        # Between touching beads, rows of pores can line up into faint dotted lines;
        # a higher low threshold keeps hysteresis from joining them into cracks.
        hysteresis = 0.7 if r_img is not None else 0.5
    params = SegmentParams(threshold=threshold, denoise=denoise, packing=packing, hysteresis=hysteresis)
    seg = segment(pixels, scale_px=r_img, cracks=cracks, params=params, region=given)
    s = seg.scale_px
    # The network, clusters and outline need nothing beyond the packing but the
    # outline's blur: they are found in a box around it (see _packing_box).
    # (Aligned to rethinning's window grid, skeleton.RETHIN_CELL: once needed for the
    # frame's result, since rethinning depended on the grid's origin; it no longer
    # does, and the alignment is kept.)
    pbox = None if seg.fills_frame else _packing_box(seg.packing, _OUTLINE_BLUR_PX + 4,
                                                    align=RETHIN_CELL)
    sub = seg if pbox is None else _crop_segmentation(seg, pbox)
    skel = thin(sub.cracks)
    net = build_network(skel, crack_mask=sub.cracks, packing=sub.packing, scale_px=s, spur=spur,
                        bridge=bridge, dead_ends=dead_ends,
                        gap_like=sub.contrast > GAP_LEVEL * params.threshold,
                        contrast=sub.contrast, faint=FAINT)
    min_area = min_cluster_area * (math.pi * s * s if r_img is not None else 1.0)
    clu = find_clusters(sub.packing, _separator(sub, net), min_area_px=min_area)
    boundary, outline = (_outline(sub.packing, envelope=OUTLINE_ENVELOPE * s,
                                  offset=(0, 0) if pbox is None else (pbox[0].start, pbox[1].start),
                                  shape=seg.packing.shape)
                         if not seg.fills_frame else (0.0, np.zeros_like(seg.packing)))
    if pbox is not None:
        net, clu = _box_into_frame(net, clu, pbox, seg.packing.shape)

    res = CrackAnalysis(name=mg.name, image=pixels, pixel_size_um=px,
                        pixel_size_source=mg.pixel_size_source, segmentation=seg, network=net,
                        clusters=clu, boundary_length_px=boundary, outline=outline,
                        N=None, N_err=None, N_area=None, N_area_err=None, radii={},
                        warnings=list(mg.warnings), roi=box)
    if r_img is None:
        # The method's lengths (spurs, bridged gaps, crack mouths, the smallest
        # cluster) scale with the bead radius; on the sample data's 8-px beads the
        # 3-px default reads L_c 9-43 % long and finds 1.5-4x the clusters.
        res.warnings.append(
            f"no bead radius given: the method's length scales assume beads of "
            f"{DEFAULT_SCALE_PX:g} px radius, and on larger beads L_c reads long and cells "
            "split; give --bead-radius or --bead-radius-px")
    _reading_warnings(res, seg)
    R = r_wet if r_wet is not None else r_img
    if R is None:
        return res
    R_err = (wet_bead_radius_err / px) if r_wet is not None else r_img_err
    _cluster_sizes(res, R=R, R_err=R_err, bead="wet" if r_wet is not None else "imaged",
                   rp_given=rp_given,
                   rp_given_err=(packing_radius_err / px) if rp_given is not None else 0.0,
                   packing_area=packing_area, packing_fraction=packing_fraction,
                   packing_fraction_err=packing_fraction_err, length_rel_err=length_rel_err)
    return res


def _load(image_or_path, spacing, trust_resolution_tags, name) -> _io.Micrograph:
    """The micrograph of a file or an array (pixel size from ``spacing`` or metadata)."""
    if isinstance(image_or_path, (str, Path)):
        return _io.read_image(image_or_path, pixel_size_um=spacing,
                              trust_resolution_tags=trust_resolution_tags)
    size = _io.check_pixel_size(spacing) if spacing is not None else None
    return _io.Micrograph(pixels=_io.to_gray(image_or_path), pixel_size_um=size,
                          pixel_size_source="argument" if size else "none",
                          name=name or "<array>", dtype=str(np.asarray(image_or_path).dtype))


def _crop(pixels, roi, packing_circle, mask):
    """Apply ``roi`` to the pixels and to a given circle or mask (full-image coordinates).

    Returns the (cropped) pixels, circle, mask and the crop box ``(r0, c0, r1, c1)`` or
    None. A mask given as a file is read here.
    """
    if isinstance(mask, (str, Path)):
        mask = _io.read_image(mask).pixels
    if roi is None:
        return pixels, packing_circle, mask, None
    r0, c0, r1, c1 = _region.crop_box(roi, pixels.shape)
    if packing_circle is not None:  # full-image coordinates -> the crop's
        cx, cy, rr = packing_circle
        packing_circle = (float(cx) - c0, float(cy) - r0, rr)
    if mask is not None and np.shape(mask) == pixels.shape:
        mask = np.asarray(mask)[r0:r1, c0:c1]
    return pixels[r0:r1, c0:c1], packing_circle, mask, (r0, c0, r1, c1)


def _radii_px(mg, *, bead_radius, bead_radius_px, bead_radius_err, wet_bead_radius,
              packing_radius):
    """The radii given in um (or the bead radius in px) as pixels, validated.

    Returns ``(r_img, r_img_err, r_wet, rp_given)``; None where not given.
    """
    px = mg.pixel_size_um

    def to_px(value, what):
        if value is None:
            return None
        v = float(value)
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{what} must be a positive number, got {value!r}")
        if px is None:
            raise ValueError(f"{what} was given in um but {mg.name} has no pixel size "
                             "(give spacing=... / --pixel-size UM)")
        return v / px

    r_img = to_px(bead_radius, "bead radius")
    r_img_err = (bead_radius_err / px) if (r_img is not None and bead_radius_err) else 0.0
    if r_img is None and bead_radius_px is not None:
        r_img = float(bead_radius_px)
        r_img_err = float(bead_radius_err or 0.0)
        if not (math.isfinite(r_img) and r_img > 0):
            raise ValueError(f"bead radius must be a positive number of pixels, got {bead_radius_px!r}")
    return (r_img, r_img_err, to_px(wet_bead_radius, "wet bead radius"),
            to_px(packing_radius, "packing radius"))


def _reading_warnings(res, seg) -> None:
    """Append the caveats of how the packing was read (islands, region) to ``res``."""
    if seg.islands:
        # A gap between beads narrower than about two pixels shows no background level
        # once blurred, so beads that nearly touch read as one island, while the
        # packing's crack network (the renderer's truth included) runs between them.
        # Such gaps are rare in a dense packing; in a shattered one, loose beads in
        # near contact can carry much of L_c (the disordered DEM state phi=8.5,
        # delta_hat=0.1, friction=0.01, every bond broken: 13 % of its L_c at 8 px per
        # bead radius, 33 % at 4 px). The image cannot tell how much: say so.
        res.warnings.append(
            "packing read as islands of beads in bead-free background (shattered): "
            f"gaps between beads narrower than about {HAIRLINE_PX:g} px "
            f"({HAIRLINE_PX / seg.scale_px:.2g} bead radii here) are not resolved, so beads that "
            "nearly touch count as one island and L_c reads low where such gaps are "
            "many")
    if seg.polarity_evidence is not None and seg.polarity_evidence < POLARITY_CLEAR:
        res.warnings.append(
            f"the cracks were read as {seg.polarity} on weak evidence (the levels inside "
            f"the packing are nearly symmetric, tail ratio {seg.polarity_evidence:.2f}: no "
            "clear cracks yet, or clutter inside the region); check the overlay, or give "
            "--cracks bright or dark")
    if seg.region_source == "detected":
        res.warnings.append(
            "the packing was found as a compact region amid clutter (frame, clamps, "
            f"background): radius {res.packing_radius_px:.0f} px; check the overlay, or "
            "give --packing-circle or --mask")
        if seg.region_texture is not None and seg.region_texture < REGION_TEXTURED:
            res.warnings.append(
                f"only {seg.region_texture:.0%} of the detected packing (cracks aside) shows "
                "bead texture: the region found may hold background or clutter; check the "
                "overlay, or give --packing-circle or --mask")
        along = _crack_along_rim(res.network, seg.packing, seg.scale_px)
        if res.boundary_length_px > 0 and along > RIM_ALONG * res.boundary_length_px:
            res.warnings.append(
                f"{along:.0f} px of crack runs along the outline of the detected packing "
                f"(within {RIM_BAND:g} bead radii of it, besides the cracks that end on it): "
                "often the gap between the rim and a clamp read as crack; check the "
                "overlay, or give --packing-circle or --mask")
    if not seg.islands:  # a shattered packing is mostly background between islands
        res.warnings += _region.region_warnings(seg.packing, seg.cracks, fills_frame=seg.fills_frame,
                                                source=seg.region_source, contrast=seg.contrast,
                                                scale_px=seg.scale_px)


def _crack_along_rim(net, packing, s: float) -> float:
    """Skeleton pixels of ``net`` inside ``packing`` within ``RIM_BAND * s`` of the
    outline, less ``2 RIM_BAND s`` for each crack that ends on the outline [px]."""
    if net.to_edge is None or not len(net.nodes):
        return 0.0
    band = RIM_BAND * s
    along = np.count_nonzero(net.skeleton & packing & (net.to_edge <= band))
    mouths = int(np.count_nonzero(net.nodes["kind"].to_numpy() == "boundary"))
    return float(along - 2 * band * mouths)


def _check_uncertainties(**errors) -> None:
    """Every standard uncertainty must be a finite number >= 0 (a negative one would
    enter N_err squared, unnoticed; NaN would make it NaN)."""
    for name, value in errors.items():
        try:
            ok = math.isfinite(float(value)) and float(value) >= 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


def _cluster_sizes(res, *, R, R_err, bead, rp_given, rp_given_err, packing_area,
                   packing_fraction, packing_fraction_err, length_rel_err) -> None:
    """Set ``res.N``/``N_err`` (from L_c), ``N_area``/``N_area_err`` and ``res.radii``.

    ``R``, ``R_err``: bead radius entering N [px] (``bead``: "wet" or "imaged");
    ``rp_given``, ``rp_given_err``: a given packing radius [px] or None.
    """
    seg, clu = res.segmentation, res.clusters
    rp_img = res.packing_radius_px
    # The image's own frame: the beads fill the solid area, not the opened cracks
    # between them, so the bead count comes from the solid area (model.md section 6,
    # "mind the frame"). The network's centre lines run down the middle of the cracks,
    # so the cells they cut tile the outlined area: the cell frame takes the cell count
    # from it (Rp**4 = Rp_solid**2 Rp_outline**2), the solid frame from the solid area.
    solid_ok = res.solid_area_px2 > 0
    if rp_given is not None:
        Rp, which = rp_given, "given"
    elif packing_area == "cells" and solid_ok:
        Rp, which = math.sqrt(res.solid_radius_px * rp_img), "cells"
    elif packing_area == "solid" and solid_ok:
        Rp, which = res.solid_radius_px, "solid"
    else:
        Rp, which = rp_img, "imaged"
    # An imaged radius is known to about half a pixel.
    Rp_err = rp_given_err if rp_given is not None else 0.5
    res.radii = {"bead": bead, "packing": which, "bead_radius_px": R, "packing_radius_px": Rp}
    L = res.crack_length_px
    if L > 0:
        res.N, res.N_err = n_from_length(L, packing_radius=Rp, bead_radius=R,
                                         packing_fraction=packing_fraction,
                                         boundary_length=res.boundary_length_px,
                                         crack_length_err=length_rel_err * L, packing_radius_err=Rp_err,
                                         bead_radius_err=R_err, packing_fraction_err=packing_fraction_err)
    if res.N is not None and res.N < IMPLAUSIBLE_N and not seg.islands:
        res.warnings.append(
            f"N = {res.N:.2g} beads per cluster: implausibly much crack for a packing "
            "that is not shattered (bead texture read as cracks?); check --cracks, "
            "--threshold and the packing region on the overlay")
    if clu.count:
        a = clu.areas_px
        sem = float(a.std(ddof=1) / math.sqrt(a.size)) if a.size > 1 else float(a.mean())
        # Beads per imaged cluster: its area over the outlined area, times the bead
        # count. In the cell frame that count is the solid area's, as in the solid one.
        rp_beads = res.solid_radius_px if which == "cells" else Rp
        scale = (rp_beads / rp_img) ** 2
        res.N_area, res.N_area_err = n_from_area(
            float(a.mean()), bead_radius=R, packing_fraction=packing_fraction, area_scale=scale,
            mean_area_err=sem, bead_radius_err=R_err, packing_fraction_err=packing_fraction_err,
            area_scale_rel_err=2 * Rp_err / Rp)


#: Reach of the outline's Gaussian (sigma 2 px, truncated at 4 sigma) beyond the mask [px].
_OUTLINE_BLUR_PX = 8


def _crop_segmentation(seg, box):
    """``seg`` with its (H, W) arrays cut to ``box``."""
    return dataclasses.replace(seg, packing=seg.packing[box], cracks=seg.cracks[box],
                               contrast=seg.contrast[box])


def _box_into_frame(net, clu, box, shape):
    """Network and clusters found in ``box``, in frame coordinates."""
    r0, c0 = box[0].start, box[1].start
    nodes = net.nodes.copy()
    nodes["row"] += r0
    nodes["col"] += c0
    half_width, to_edge = net.half_width, net.to_edge
    if to_edge is not None:  # (None for an empty network)
        half_width = _into_frame(half_width, box, shape)
        to_edge = np.full(shape, -0.5, net.to_edge.dtype)  # its value outside the packing
        to_edge[box] = net.to_edge
    net = dataclasses.replace(net, skeleton=_into_frame(net.skeleton, box, shape), nodes=nodes,
                              half_width=half_width, to_edge=to_edge)
    table = clu.table.copy()
    table["row"] += r0
    table["col"] += c0
    clu = dataclasses.replace(clu, labels=_into_frame(clu.labels, box, shape), table=table)
    return net, clu


def _separator(seg, net):
    """Pixels that separate clusters: the centre lines, and near the outline the
    crack pixels themselves, so that a crack mouth closes its clusters even where
    its centre line stops short of the outline."""
    sep = net.skeleton.copy()
    if seg.cracks.any():
        half, to_edge = net.half_width, net.to_edge
        if half is None or to_edge is None:
            half = cv2.distanceTransform(seg.cracks.view(np.uint8), cv2.DIST_L2, 5)
            to_edge = cv2.distanceTransform(np.pad(seg.packing, 1).view(np.uint8),
                                            cv2.DIST_L2, 5)[1:-1, 1:-1] - 0.5
        k = pixel_scale(seg.scale_px)
        reach = 2 * float(half.max()) + (INNER_PX + 3) * k  # as network._reach
        mouth = seg.cracks & (to_edge <= reach)
        # cracks are looked for INNER_PX (2 px, more above 8 px per bead radius) inside
        # the outline (segment.py): span that ring
        side = 2 * int(round(3 * k)) + 1
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (side, side))
        sep |= cv2.dilate(mouth.view(np.uint8), k).astype(bool) & seg.packing
    return sep


def _outline(mask, *, sigma: float = 2.0, chord: int = 8, envelope: float = 0.0,
             offset=(0, 0), shape=None):
    """Length [px] of the outline of ``mask`` inside the frame, and its pixels.

    The mask is smoothed by a ``sigma``-px Gaussian and contoured at level 0.5
    (marching squares, sub-pixel); the length is that of the polygon through every
    ``chord``-th contour vertex, which removes the pixel-scale wiggle of the mask edge
    (a digital disk of radius 460 px then measures within 0.01 %, where the raw
    marching-squares polygon of the unsmoothed mask runs 5 % long). Contours end where
    they meet the frame edge: the frame edge is not packing boundary. With
    ``envelope > 0`` [px] the mask is first closed with a disk of that radius: the
    outline is then the smooth envelope of the outer beads, running straight across
    the notches of the rim, not bead by bead into them.

    ``mask`` may be a box cut from a frame of ``shape`` at ``offset`` (row, column):
    the pixels are then those of the frame (the contour is rounded to pixels in frame
    coordinates, where a vertex half-way between two pixels rounds to the even one).
    """
    if envelope > 0:
        mask = _close(mask, envelope)
    m = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), sigma)
    total = 0.0
    shape = mask.shape if shape is None else shape
    pix = np.zeros(shape, bool)
    for c in skmeasure.find_contours(m, 0.5):
        if len(c) < 2:
            continue
        c = c + np.asarray(offset, float)
        keep = np.unique(np.r_[np.arange(0, len(c), chord), len(c) - 1])
        total += float(np.hypot(*np.diff(c[keep], axis=0).T).sum())
        rc = np.round(c).astype(int)
        pix[np.clip(rc[:, 0], 0, shape[0] - 1), np.clip(rc[:, 1], 0, shape[1] - 1)] = True
    return total, pix
