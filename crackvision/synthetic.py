"""Synthetic micrographs of cracked bead packings with exact geometric ground truth.

A disk-shaped packing of textured beads (hexagonal lattice, dark rims, pores showing
the background between touching beads) is cut by a Voronoi polygon network of
straight cracks of given widths; the cracks and the outside of the disk show the
bead-free background, brighter or darker than the beads. The picture is then lit
unevenly (linear gradient and vignetting), blurred and made noisy.

The ground truth is geometric, computed from the Voronoi edges and the disk, never
from the rendered pixels: the crack segments clipped to the disk, their total length,
the disk circumference, and the label image of the Voronoi cells inside the disk.

Coordinates are ``(row, col)`` in pixels, pixel centres at integer positions.

Examples
--------
>>> from crackvision.synthetic import voronoi_packing
>>> s = voronoi_packing((256, 256), n_cells=6, bead_radius=4, seed=1)
>>> s.image.shape, s.image.dtype
((256, 256), dtype('uint16'))
>>> round(s.total_length_px / s.interior_length_px, 2) > 1
True
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import ndimage, spatial


@dataclasses.dataclass(frozen=True)
class SyntheticPacking:
    """A synthetic micrograph and its ground truth.

    Attributes
    ----------
    image : (H, W) ndarray of uint16 or float32
        The rendered micrograph.
    pixel_size_um : float or None
        Pixel size [um] the image is meant to have.
    segments : (K, 2, 2) ndarray of float
        Crack centre lines clipped to the disk, ``segments[k] = [[r0, c0], [r1, c1]]`` [px].
    widths : (K,) ndarray of float
        Full width of each crack [px].
    center : (2,) ndarray of float
        Disk centre (row, col) [px].
    packing_radius_px : float
        Disk radius [px].
    bead_radius_px : float
        Bead radius [px].
    seeds : (n, 2) ndarray of float
        Voronoi seeds (one per cell) [px].
    cell_labels : (H, W) ndarray of int32
        Voronoi cell of each pixel inside the disk (1..n), 0 outside.
    cracks : str
        ``"bright"`` or ``"dark"``: the background relative to the beads.
    """

    image: np.ndarray
    pixel_size_um: float | None
    segments: np.ndarray
    widths: np.ndarray
    center: np.ndarray
    packing_radius_px: float
    bead_radius_px: float
    seeds: np.ndarray
    cell_labels: np.ndarray
    cracks: str

    @property
    def interior_length_px(self) -> float:
        """Total length of the crack segments inside the disk [px]."""
        return float(np.linalg.norm(self.segments[:, 1] - self.segments[:, 0], axis=1).sum())

    @property
    def boundary_length_px(self) -> float:
        """Circumference of the packing disk [px] (the disk lies wholly in the frame)."""
        return float(2 * np.pi * self.packing_radius_px)

    @property
    def total_length_px(self) -> float:
        """``L_c``: interior cracks plus the packing boundary [px]."""
        return self.interior_length_px + self.boundary_length_px

    @property
    def cell_areas_px(self) -> np.ndarray:
        """Area of each Voronoi cell inside the disk [px^2], shape (n,)."""
        return np.bincount(self.cell_labels.ravel(), minlength=len(self.seeds) + 1)[1:]


def voronoi_packing(shape=(1024, 1024), *, n_cells: int = 30, packing_radius: float | None = None,
                    bead_radius: float = 6.0, crack_width=(2.0, 8.0), cracks: str = "bright",
                    blur: float = 1.0, noise: float = 0.02, gradient: float = 0.3,
                    vignetting: float = 0.15, rim: float = 0.25, pixel_size_um: float | None = None,
                    dtype="uint16", seed=None, grown: float = 1.0,
                    holes=()) -> SyntheticPacking:
    """Render a disk of beads cut by a Voronoi crack network.

    Parameters
    ----------
    shape : (int, int)
        Image size (rows, cols) [px].
    n_cells : int
        Number of Voronoi seeds placed in the disk (cells of the network).
    packing_radius : float, optional
        Disk radius [px]; default 0.45 of the smaller image side.
    bead_radius : float
        Bead radius [px]; beads sit on a touching hexagonal lattice.
    crack_width : float or (float, float)
        Full crack width [px], or the range each crack's width is drawn from uniformly.
    cracks : {"bright", "dark"}
        Whether the background (cracks, pores, outside) is brighter or darker than the beads.
    blur : float
        Gaussian blur standard deviation [px].
    noise : float
        Standard deviation of additive Gaussian noise, as a fraction of full scale.
    gradient : float
        Relative change of illumination across the frame (linear, random direction).
    vignetting : float
        Relative darkening at the frame corners (quadratic in the distance to the centre).
    rim : float
        Width of the dark bead rim as a fraction of the bead radius.
    pixel_size_um : float, optional
        Carried into the result for the caller's convenience; not used in rendering.
    dtype : {"uint16", "float32"}
        Output type; uint16 uses 0..65535 for gray levels 0..1.2.
    seed : int or numpy.random.Generator, optional
        Random generator or seed.
    grown : float
        Fraction of the crack segments drawn (0..1), those nearest the disk centre
        first: a network growing from the centre, frame by frame, for one seed (0: an
        uncracked packing). ``segments`` holds the drawn ones; ``cell_labels`` stays
        that of the whole network.
    holes : sequence of (float, float, float)
        Bead-free disks ``(row, col, radius)`` [px] inside the packing, drawn as
        background like the cracks: the voids of a packing dried into strands.

    Returns
    -------
    SyntheticPacking
    """
    if cracks not in ("bright", "dark"):
        raise ValueError(f"cracks must be 'bright' or 'dark', got {cracks!r}")
    rng = np.random.default_rng(seed)
    h, w = (int(shape[0]), int(shape[1]))
    center = np.array([(h - 1) / 2, (w - 1) / 2])
    radius = float(packing_radius if packing_radius is not None else 0.45 * min(h, w))
    seeds = _seeds_in_disk(rng, n_cells, center, radius)
    segments = _clipped_voronoi_edges(seeds, center, radius)
    lo, hi = (crack_width, crack_width) if np.isscalar(crack_width) else crack_width
    widths = rng.uniform(lo, hi, len(segments))
    if grown < 1:
        if not 0 <= grown <= 1:
            raise ValueError(f"grown must lie in [0, 1], got {grown}")
        order = np.argsort(np.linalg.norm(segments.mean(axis=1) - center, axis=1), kind="stable")
        keep = np.sort(order[:int(round(grown * len(segments)))])
        segments, widths = segments[keep].reshape(-1, 2, 2), widths[keep]

    rows, cols = np.mgrid[0:h, 0:w].astype(np.float32)
    inside = (rows - center[0]) ** 2 + (cols - center[1]) ** 2 <= radius ** 2

    # Cell labels: nearest seed, inside the disk.
    labels = np.zeros((h, w), np.int32)
    tree = spatial.cKDTree(seeds)
    _, idx = tree.query(np.column_stack([rows[inside], cols[inside]]))
    labels[inside] = idx + 1

    # Beads on a touching hexagonal lattice (random orientation and offset).
    bead_level = 0.55
    bg = 0.95 if cracks == "bright" else 0.06
    rim_level = 0.28 if cracks == "bright" else 0.40
    centres = _hex_lattice(rng, center, radius + 2 * bead_radius, bead_radius)
    btree = spatial.cKDTree(centres)
    dist, bidx = btree.query(np.column_stack([rows[inside], cols[inside]]))
    u = dist / bead_radius
    texture = ndimage.gaussian_filter(rng.standard_normal((h, w)).astype(np.float32),
                                      max(bead_radius / 4, 0.7))
    texture *= 0.06 / max(float(texture.std()), 1e-9)
    per_bead = rng.normal(1.0, 0.05, len(centres))
    scene = np.full((h, w), bg, np.float32)
    vals = np.where(u < 1 - rim, bead_level * per_bead[bidx] * (1 + texture[inside]),
                    np.where(u < 1, rim_level, bg))
    scene[inside] = vals

    # Cracks: strips of background along each segment, with a soft (antialiased) edge.
    for (p0, p1), wd in zip(segments, widths):
        pad = wd / 2 + 2
        r0 = int(max(np.floor(min(p0[0], p1[0]) - pad), 0))
        r1 = int(min(np.ceil(max(p0[0], p1[0]) + pad) + 1, h))
        c0 = int(max(np.floor(min(p0[1], p1[1]) - pad), 0))
        c1 = int(min(np.ceil(max(p0[1], p1[1]) + pad) + 1, w))
        rr, cc = rows[r0:r1, c0:c1], cols[r0:r1, c0:c1]
        d = _point_segment_distance(rr, cc, p0, p1)
        cover = np.clip(wd / 2 - d + 0.5, 0, 1) * inside[r0:r1, c0:c1]
        sub = scene[r0:r1, c0:c1]
        sub[...] = sub * (1 - cover) + bg * cover

    for hr, hc, hrad in holes:
        cover = np.clip(hrad - np.hypot(rows - hr, cols - hc) + 0.5, 0, 1) * inside
        scene[...] = scene * (1 - cover) + bg * cover

    # Illumination: linear gradient in a random direction and radial vignetting.
    ang = rng.uniform(0, 2 * np.pi)
    rel_r = (rows - center[0]) / h
    rel_c = (cols - center[1]) / w
    light = 1 + gradient * (np.cos(ang) * rel_r + np.sin(ang) * rel_c)
    light *= 1 - vignetting * (rel_r ** 2 + rel_c ** 2) / 0.5
    img = scene * light
    if blur > 0:
        img = ndimage.gaussian_filter(img, blur)
    if noise > 0:
        img = img + rng.normal(0, noise, img.shape).astype(np.float32)
    if dtype == "uint16":
        img = np.clip(img / 1.2 * 65535, 0, 65535).round().astype(np.uint16)
    else:
        img = img.astype(np.float32)
    return SyntheticPacking(image=img, pixel_size_um=pixel_size_um, segments=segments,
                            widths=widths, center=center, packing_radius_px=radius,
                            bead_radius_px=float(bead_radius), seeds=seeds, cell_labels=labels,
                            cracks=cracks)


def _seeds_in_disk(rng, n, center, radius):
    """``n`` points in the disk, no two closer than about half the mean spacing."""
    dmin = 0.55 * radius * np.sqrt(np.pi / max(n, 1))
    pts = []
    tries = 0
    while len(pts) < n:
        tries += 1
        if tries > 200000:
            dmin *= 0.9
            tries = 0
        r = radius * np.sqrt(rng.uniform(0.0, 0.92))
        t = rng.uniform(0, 2 * np.pi)
        p = center + r * np.array([np.cos(t), np.sin(t)])
        if all(np.hypot(*(p - q)) >= dmin for q in pts):
            pts.append(p)
    return np.array(pts)


def _clipped_voronoi_edges(seeds, center, radius):
    """Voronoi edges of ``seeds`` clipped to the disk, shape (K, 2, 2)."""
    # Far ghost seeds make every edge that reaches the disk finite.
    ang = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    ghosts = center + 4 * radius * np.column_stack([np.cos(ang), np.sin(ang)])
    vor = spatial.Voronoi(np.vstack([seeds, ghosts]))
    out = []
    for (a, b), verts in zip(vor.ridge_points, vor.ridge_vertices):
        if -1 in verts or (a >= len(seeds) and b >= len(seeds)):
            continue
        p0, p1 = vor.vertices[verts[0]], vor.vertices[verts[1]]
        seg = _clip_to_disk(p0, p1, center, radius)
        if seg is not None and np.hypot(*(seg[1] - seg[0])) > 1e-9:
            out.append(seg)
    return np.array(out, dtype=float).reshape(-1, 2, 2)


def _clip_to_disk(p0, p1, c, r):
    d = p1 - p0
    f = p0 - c
    a = d @ d
    b = 2 * f @ d
    cc = f @ f - r * r
    disc = b * b - 4 * a * cc
    if a == 0 or disc <= 0:
        return None
    s = np.sqrt(disc)
    t0, t1 = max((-b - s) / (2 * a), 0.0), min((-b + s) / (2 * a), 1.0)
    if t0 >= t1:
        return None
    return np.array([p0 + t0 * d, p0 + t1 * d])


def _hex_lattice(rng, center, extent, bead_radius):
    """Centres of a touching hexagonal lattice covering a disk of radius ``extent``."""
    a = 2 * bead_radius
    n = int(np.ceil(1.3 * extent / a)) + 2  # the rhombus of (i, j) must cover the disk
    i, j = np.mgrid[-n:n + 1, -n:n + 1]
    x = a * (i + 0.5 * j)
    y = a * (np.sqrt(3) / 2) * j
    t = rng.uniform(0, np.pi / 3)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    pts = np.column_stack([x.ravel(), y.ravel()]) @ rot.T + rng.uniform(0, a, 2)
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= extent + a]
    return pts + center


def _point_segment_distance(rr, cc, p0, p1):
    d = p1 - p0
    L2 = float(d @ d)
    t = np.clip(((rr - p0[0]) * d[0] + (cc - p0[1]) * d[1]) / L2, 0, 1) if L2 > 0 else 0.0
    return np.hypot(rr - (p0[0] + t * d[0]), cc - (p0[1] + t * d[1]))


def apparatus(image, *, center, radius, cracks: str = "bright", gap: float = 20.0,
              seed=None) -> np.ndarray:
    """Paint a drying cell's apparatus around a rendered packing (for tests).

    Around the disk of :func:`voronoi_packing` (which should leave a wide margin):
    a dark (bright-crack images) or bright frame bar near the image edge with a
    textured mount beyond it, three textured clamps reaching from the frame to
    within ``gap`` of the packing's rim, text-like marks in the corners and a strong
    background gradient across the whole image.

    Parameters
    ----------
    image : (H, W) ndarray of uint16
        A micrograph from :func:`voronoi_packing` (gray 0..1.2 mapped to 0..65535).
    center : (2,) array_like
        Disk centre (row, col) [px].
    radius : float
        Disk radius [px].
    cracks : {"bright", "dark"}
        The image's crack polarity (the frame is drawn on the other side).
    gap : float
        Distance between the clamps' ends and the packing's rim [px].
    seed : int, optional

    Returns
    -------
    (H, W) ndarray of uint16
    """
    rng = np.random.default_rng(seed)
    img = image.astype(np.float32) / 65535 * 1.2
    h, w = img.shape
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float32)
    r = np.hypot(rows - center[0], cols - center[1])
    free = r > radius + 2  # never paint on the packing
    bar = 0.08 if cracks == "bright" else 0.95
    t = max(6, int(0.05 * min(h, w)))  # frame bar width
    m = max(3, int(0.03 * min(h, w)))  # mount beyond it
    mount = np.zeros((h, w), bool)
    mount[:m], mount[-m:], mount[:, :m], mount[:, -m:] = True, True, True, True
    frame = np.zeros((h, w), bool)
    frame[m:m + t], frame[h - m - t:h - m] = True, True
    frame[:, m:m + t], frame[:, w - m - t:w - m] = True, True
    frame &= ~mount
    rough = ndimage.gaussian_filter(rng.standard_normal((h, w)).astype(np.float32), 2.0)
    rough *= 0.12 / max(float(rough.std()), 1e-9)
    img[mount & free] = 0.5 + rough[mount & free]
    img[frame & free] = bar + 0.3 * rough[frame & free]
    # clamps: textured bars from the frame to the packing's rim
    for ang in rng.uniform(0, 2 * np.pi, 3):
        d = np.array([np.sin(ang), np.cos(ang)])
        along = (rows - center[0]) * d[0] + (cols - center[1]) * d[1]
        across = np.abs(-(rows - center[0]) * d[1] + (cols - center[1]) * d[0])
        clamp = (along > 0) & (across < 0.06 * min(h, w)) & (r > radius + gap) & ~mount
        img[clamp] = 0.35 + 2 * rough[clamp]
    # text-like marks: short strokes in the corners inside the frame
    for cr, cc in ((m + t + 10, m + t + 10), (m + t + 10, w - m - t - 60), (h - m - t - 25, m + t + 10)):
        for k in range(6):
            r0, c0 = cr + rng.integers(0, 12), cc + 8 * k
            img[r0:r0 + 12, c0:c0 + 2] = bar
            img[r0:r0 + 2, c0:c0 + 6] = bar
    light = 0.6 + 0.4 * cols / max(w - 1, 1)
    img = img * light
    return np.clip(img / 1.2 * 65535, 0, 65535).round().astype(np.uint16)
