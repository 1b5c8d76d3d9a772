"""Initial packings: ordered triangular-lattice disks (and, in ``_disordered``, random ones).

All lengths are in reduced units of the wet bead radius ``R_wet`` (model.md section 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["Packing", "lattice_disk", "lattice_disk_radius_for_beads", "packing_stats"]

# Sites are kept when |r| <= R + _SITE_TOL (in lattice spacings), so that sites lying
# exactly on the circle (there are many on a triangular lattice) are included
# deterministically despite round-off.
_SITE_TOL = 1e-9
# packing_stats: a bead is interior when its centre is farther than this from the
# convex hull of the centres [mean bead radii] (two bead diameters: past the outline's
# roughness, so that a perfect lattice's interior is exactly 6-coordinated).
_INTERIOR_DEPTH = 4.0


@dataclass(frozen=True)
class Packing:
    """Bead centres, radii and the initial capillary-bond graph.

    Attributes
    ----------
    positions : (M, 2) ndarray of float64
        Bead centres [R_wet].
    radii : (M,) ndarray of float64
        Wet bead radii [R_wet]; 1 for a monodisperse packing.
    bonds : (B, 2) ndarray of int64
        Bonded pairs ``(i, j)`` with ``i < j``, sorted lexicographically.
    """

    positions: np.ndarray
    radii: np.ndarray
    bonds: np.ndarray

    @property
    def n_beads(self) -> int:
        return int(self.positions.shape[0])


def _lattice_sites(disk_radius: float) -> np.ndarray:
    """Triangular-lattice sites (unit spacing) within ``disk_radius`` of a site."""
    n = int(np.ceil(disk_radius)) + 1
    i, j = np.meshgrid(np.arange(-2 * n, 2 * n + 1), np.arange(-2 * n, 2 * n + 1), indexing="ij")
    x = i + 0.5 * j
    y = j * (np.sqrt(3.0) / 2.0)
    keep = np.hypot(x, y) <= disk_radius + _SITE_TOL
    sites = np.column_stack([x[keep], y[keep]])
    # Deterministic order: by row (y), then x.
    order = np.lexsort((sites[:, 0], sites[:, 1]))
    return sites[order]


def _sorted_pairs(pairs: np.ndarray) -> np.ndarray:
    pairs = np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1)
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return np.ascontiguousarray(pairs[order])


def lattice_disk(disk_radius: float, *, delta_hat: float) -> Packing:
    """Ordered triangular-lattice disk of equal beads, centred on a site.

    Parameters
    ----------
    disk_radius : float
        Disk radius [lattice spacings]; sites with ``|r| <= disk_radius`` are kept.
        Radii 5, 13 and 15 give the paper's 91, 613 and 823 beads.
    delta_hat : float
        Wet compression ``delta_wet / R_wet``. Neighbours start at centre distance
        ``b = 2 - delta_hat`` (model.md section 6, a choice), so the packing starts at
        the bonded force balance and force-free.

    Returns
    -------
    Packing
        Bonds join every nearest-neighbour pair.

    Examples
    --------
    >>> p = lattice_disk(5, delta_hat=0.1)
    >>> p.n_beads, len(p.bonds)
    (91, 240)
    """
    if not np.isfinite(disk_radius) or disk_radius < 0:
        raise ValueError(f"disk_radius must be a finite number >= 0, got {disk_radius!r}")
    sites = _lattice_sites(float(disk_radius))
    if len(sites) > 1:
        pairs = cKDTree(sites).query_pairs(1.0 + 1e-6, output_type="ndarray")
    else:
        pairs = np.empty((0, 2), dtype=np.int64)
    spacing = 2.0 - float(delta_hat)
    return Packing(
        positions=np.ascontiguousarray(sites * spacing),
        radii=np.ones(len(sites)),
        bonds=_sorted_pairs(pairs),
    )


def lattice_disk_radius_for_beads(beads: int) -> float:
    """Disk radius [lattice spacings] whose lattice disk has the bead count nearest ``beads``.

    Ties go to the smaller disk. ``beads = 1`` gives radius 0 (a single bead).
    """
    beads = int(beads)
    if beads < 1:
        raise ValueError(f"beads must be >= 1, got {beads}")
    # Bead counts change only at the distinct site distances from the centre.
    r_max = np.sqrt(beads / (np.pi * 2 / np.sqrt(3.0))) + 3.0
    sites = _lattice_sites(r_max)
    distances = np.unique(np.round(np.hypot(sites[:, 0], sites[:, 1]), 9))
    counts = np.searchsorted(np.sort(np.hypot(sites[:, 0], sites[:, 1])), distances + _SITE_TOL, side="right")
    best = int(np.argmin(np.abs(counts - beads)))
    return float(distances[best])


def _hull_depth(x, equations, chunk=2_000_000):
    """Distance of each point ``x (M, 2)`` inside the convex hull with facet
    ``equations (H, 3)`` (outward normals n, offsets c: ``n.x + c <= 0`` inside).

    Row blocks of at most ``chunk`` point-facet pairs: a hull has ~M^(1/3) to ~M^(1/2)
    facets, and the whole (M, H) table was 2-3 GB at 10^6 beads (the peak of a
    10^6-bead result's summary).
    """
    depth = np.empty(len(x))
    step = max(1, chunk // max(len(equations), 1))
    normals, offsets = equations[:, :2].T, equations[:, 2]
    for s0 in range(0, len(x), step):
        depth[s0:s0 + step] = -(x[s0:s0 + step] @ normals + offsets).max(axis=1)
    return depth


def packing_stats(packing: Packing, delta_hat: float) -> dict:
    """Structure of a wet packing: size, coordination, packing fraction, bond overlaps.

    Parameters
    ----------
    packing : Packing
        Centres [R_wet], radii [R_wet], bonds.
    delta_hat : float
        Wet compression, the equilibrium bonded overlap [R_wet] that overlaps are
        measured against.

    Returns
    -------
    dict
        ``M`` beads, ``B`` bonds, ``coordination`` ``2B/M``; ``interior_coordination``,
        the mean bond count of the ``n_interior`` beads whose centres lie farther than
        ``_INTERIOR_DEPTH`` = 4 mean radii inside the convex hull of the centres (nan if
        none); ``rattlers``, beads with no bond; ``packing_fraction``, the summed bead
        areas (overlaps counted twice) over the area of the centres' convex hull dilated
        by the mean radius (perfect lattice, ``delta_hat`` 0.1: 0.97, 0.95, 0.98 at
        91, 613, 3259 beads, against ``pi/(2 sqrt 3)/(1 - delta_hat/2)**2`` = 1.005
        in its interior; the hull's polygon edges set the difference);
        ``overlap_mean``, ``overlap_std``, ``overlap_min``, ``overlap_max``, the bonded
        overlaps ``(r_i + r_j - d)/delta_hat`` (nan without bonds);
        ``radius_polydispersity``, std/mean of the radii. All plain floats or ints.

    Examples
    --------
    >>> s = packing_stats(lattice_disk(5, delta_hat=0.1), 0.1)
    >>> s["M"], s["B"], s["interior_coordination"], round(s["overlap_mean"], 12)
    (91, 240, 6.0, 1.0)
    """
    from scipy.spatial import ConvexHull, QhullError

    x, r, bonds = packing.positions, packing.radii, packing.bonds
    m, b = len(x), len(bonds)
    degree = np.bincount(bonds.ravel(), minlength=m) if m else np.zeros(0, int)
    r_mean = float(r.mean()) if m else 1.0
    try:
        hull = ConvexHull(x)
        depth = _hull_depth(x, hull.equations)
        # 2D: hull.volume is the area, hull.area the perimeter (Steiner dilation)
        area = hull.volume + hull.area * r_mean + np.pi * r_mean ** 2
    except (QhullError, ValueError, IndexError):  # fewer than 3 beads, or collinear
        depth = np.zeros(m)
        area = np.nan
    interior = depth > _INTERIOR_DEPTH * r_mean
    if b:
        i, j = bonds[:, 0], bonds[:, 1]
        ov = (r[i] + r[j] - np.hypot(*(x[i] - x[j]).T)) / float(delta_hat)
        ov_stats = (ov.mean(), ov.std(), ov.min(), ov.max())
    else:
        ov_stats = (np.nan,) * 4
    return {
        "M": int(m), "B": int(b),
        "coordination": 2.0 * b / m if m else np.nan,
        "interior_coordination": float(degree[interior].mean()) if interior.any() else np.nan,
        "n_interior": int(interior.sum()),
        "rattlers": int((degree == 0).sum()),
        "packing_fraction": float(np.pi * (r ** 2).sum() / area),
        "overlap_mean": float(ov_stats[0]), "overlap_std": float(ov_stats[1]),
        "overlap_min": float(ov_stats[2]), "overlap_max": float(ov_stats[3]),
        "radius_polydispersity": float(r.std() / r.mean()) if m else np.nan,
    }
