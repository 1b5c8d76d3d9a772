"""Overlay figure: the micrograph in gray, the crack network in red, clusters tinted.

Like the paper's Fig. 1d-f. The result is an (H, W, 3) uint8 RGB array; writing it
as PNG goes through :func:`crackvision._fileio.atomic_output`.
"""

from __future__ import annotations

import numpy as np


def overlay_rgb(gray, skeleton, *, outline=None, cluster_labels=None, line_width: int = 0,
                alpha: float = 0.35, seed: int = 0, region=None) -> np.ndarray:
    """Compose the overlay image.

    Parameters
    ----------
    gray : (H, W) ndarray of float
        The micrograph (any scale; stretched between its 0.5th and 99.5th percentiles).
    skeleton : (H, W) ndarray of bool
        Crack centre lines, drawn in red.
    outline : (H, W) ndarray of bool, optional
        Packing outline pixels, drawn in red too (they are part of ``L_c``).
    cluster_labels : (H, W) ndarray of int, optional
        If given, each cluster is tinted with a random colour (``alpha`` blend).
    line_width : int
        Extra thickness of the red lines [px] (dilation radius); 0 draws 1-px lines.
    alpha : float
        Opacity of the cluster tint.
    seed : int
        Seed of the cluster colours.
    region : (H, W) ndarray of bool, optional
        The packing region given or detected (before its outline was refined): its
        edge is drawn in yellow, under the red lines.

    Returns
    -------
    (H, W, 3) ndarray of uint8
    """
    g = np.asarray(gray, np.float32)
    sub = g[:: max(1, g.shape[0] // 512), :: max(1, g.shape[1] // 512)]
    lo, hi = np.percentile(sub, [0.5, 99.5])
    g = np.clip((g - lo) / max(hi - lo, 1e-12), 0, 1)
    rgb = np.repeat(g[..., None], 3, axis=2)
    if cluster_labels is not None and np.any(cluster_labels):
        n = int(cluster_labels.max())
        rng = np.random.default_rng(seed)
        colours = np.vstack([np.zeros(3), rng.uniform(0.2, 1.0, (n, 3))]).astype(np.float32)
        tint = colours[cluster_labels]
        m = cluster_labels > 0
        rgb[m] = (1 - alpha) * rgb[m] + alpha * tint[m]
    if region is not None:
        import cv2

        r = np.ascontiguousarray(region, np.uint8)
        edge = r.astype(bool) & ~cv2.erode(r, np.ones((3, 3), np.uint8)).astype(bool)
        if line_width > 0:
            k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * line_width + 1,) * 2)
            edge = cv2.dilate(edge.view(np.uint8), k).astype(bool)
        rgb[edge] = (1.0, 0.85, 0.0)
    lines = np.asarray(skeleton, bool)
    if outline is not None:
        lines = lines | np.asarray(outline, bool)
    if line_width > 0:
        import cv2

        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * line_width + 1,) * 2)
        lines = cv2.dilate(lines.view(np.uint8), k).astype(bool)
    rgb[lines] = (1.0, 0.0, 0.0)
    return (rgb * 255 + 0.5).astype(np.uint8)


def save_png(rgb, path) -> None:
    """Write an (H, W, 3) uint8 array as a PNG file, atomically."""
    from PIL import Image

    from ._fileio import atomic_output

    with atomic_output(path, suffix=".png") as tmp:
        Image.fromarray(np.asarray(rgb, np.uint8)).save(tmp, format="PNG")


def png_bytes(rgb) -> bytes:
    """Encode an (H, W, 3) uint8 array as PNG bytes (for ``_repr_png_``)."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(rgb, np.uint8)).save(buf, format="PNG")
    return buf.getvalue()
