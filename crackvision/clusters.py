"""Clusters: the regions the crack network encloses inside the packing.

The packing minus the one-pixel crack centre lines is labelled with 4-connectivity
(an 8-connected centre line separates 4-connected regions), so the clusters tile the
packing up to the centre lines, as the paper's "pixels circumscribed by the network"
do. Regions smaller than ``min_area`` are specks (small loops of the skeleton, bits
of noise) and are not counted; their pixels get label 0.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pandas as pd

from .morphology import label_moments, take


@dataclasses.dataclass
class Clusters:
    """Cluster labels and areas.

    Attributes
    ----------
    labels : (H, W) ndarray of int32
        Cluster id of each pixel (1..n), 0 on the network, outside and in specks.
    table : pandas.DataFrame
        One row per cluster: ``label``, ``area_px`` [px^2], ``row``, ``col`` (centroid
        [px]), ``touches_edge`` (reaches the frame edge, so maybe cut by it).
    min_area_px : float
        The speck threshold used [px^2].
    n_specks : int
        Regions dropped as specks.
    """

    labels: np.ndarray
    table: pd.DataFrame
    min_area_px: float
    n_specks: int

    @property
    def count(self) -> int:
        """Number of clusters."""
        return len(self.table)

    @property
    def areas_px(self) -> np.ndarray:
        """Cluster areas [px^2], shape (n,)."""
        return self.table["area_px"].to_numpy(float)


def find_clusters(packing, skeleton, *, min_area_px: float) -> Clusters:
    """Label the regions of ``packing`` separated by ``skeleton``.

    Parameters
    ----------
    packing : (H, W) array_like of bool
        Packing region.
    skeleton : (H, W) array_like of bool
        Crack centre lines (8-connected, one pixel wide).
    min_area_px : float
        Smallest region kept as a cluster [px^2].

    Returns
    -------
    Clusters
    """
    free = np.asarray(packing, bool) & ~np.asarray(skeleton, bool)
    n, lab = cv2.connectedComponents(free.view(np.uint8), connectivity=4)
    area, cen = label_moments(lab, n)
    area = area.astype(float)
    cent = cen[:, ::-1]  # (x, y), as OpenCV gives centroids
    keep = area >= min_area_px
    keep[0] = False  # background (network and outside)
    new = np.zeros(n, np.int32)
    m = int(keep.sum())
    new[keep] = np.arange(1, m + 1)
    labels = take(new, lab)
    edge = np.zeros(n, bool)
    for border in (lab[0], lab[-1], lab[:, 0], lab[:, -1]):
        edge[border] = True
    table = pd.DataFrame({"label": np.arange(1, m + 1), "area_px": area[keep],
                          "row": cent[keep, 1], "col": cent[keep, 0],
                          "touches_edge": edge[keep]})
    n_specks = int(np.count_nonzero(~keep[1:]))
    return Clusters(labels=labels, table=table, min_area_px=float(min_area_px), n_specks=n_specks)
