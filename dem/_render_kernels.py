"""Numba kernel of the renderer: which bead covers each pixel, and how deep inside it.

Private. The kernel takes plain contiguous arrays in pixel units and writes into arrays
the caller allocates (architecture.md); ``nearest_bead_map_reference`` is the plain-NumPy
version the tests compare it with.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def nearest_bead_map(cx, cy, rad, reach, s_out, idx_out):  # pragma: no cover - jitted
    """Fill the nearest-bead map, visiting only each bead's bounding box.

    Parameters
    ----------
    cx, cy : (M,) ndarray of float64
        Bead centres [px]: ``cx`` along columns, ``cy`` along rows; pixel ``(i, j)`` has
        its centre at ``(cy, cx) = (i, j)``.
    rad : (M,) ndarray of float64
        Bead radii [px], > 0.
    reach : float
        Pixels farther than ``reach`` [px] outside every bead surface stay background.
    s_out : (H, W) ndarray of float32
        Output, pre-filled by the caller with a value > 1 + reach/min(rad): the smallest
        normalised distance ``|p - c| / r`` over the beads that reach pixel ``p``.
    idx_out : (H, W) ndarray of int32
        Output, pre-filled with -1: the index of that bead (-1 where none reaches).

    Notes
    -----
    Where beads overlap (dried beads keep a slight compression) the pixel goes to the
    bead in whose radius it lies deepest, so that each bead keeps its own dark rim and
    touching beads show a dark line between them, as in brightfield.
    """
    height, width = s_out.shape
    for b in range(cx.shape[0]):
        r = rad[b]
        outer = r + reach
        i0 = max(int(math.floor(cy[b] - outer)), 0)
        i1 = min(int(math.ceil(cy[b] + outer)), height - 1)
        j0 = max(int(math.floor(cx[b] - outer)), 0)
        j1 = min(int(math.ceil(cx[b] + outer)), width - 1)
        outer2 = outer * outer
        inv_r = 1.0 / r
        for i in range(i0, i1 + 1):
            dy = i - cy[b]
            for j in range(j0, j1 + 1):
                dx = j - cx[b]
                d2 = dx * dx + dy * dy
                if d2 > outer2:
                    continue
                s = math.sqrt(d2) * inv_r
                if s < s_out[i, j]:
                    s_out[i, j] = s
                    idx_out[i, j] = b


def nearest_bead_map_reference(cx, cy, rad, reach, shape):
    """Plain-NumPy reference of :func:`nearest_bead_map` (whole image per bead; slow).

    Returns
    -------
    s : (H, W) ndarray of float32
    idx : (H, W) ndarray of int32
    """
    height, width = shape
    ii, jj = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    s = np.full(shape, np.float32(np.inf), dtype=np.float32)
    idx = np.full(shape, -1, dtype=np.int32)
    for b in range(len(cx)):
        d = np.hypot(jj - cx[b], ii - cy[b])
        sb = (d / rad[b]).astype(np.float32)
        hit = (d <= rad[b] + reach) & (sb < s)
        s[hit] = sb[hit]
        idx[hit] = b
    return s, idx


@numba.njit(cache=True)
def shade(s, idx, rad, gain, tex, texture, t_bead, t_centre, t_rim, rim_width, t_bg,
          out):  # pragma: no cover - jitted
    """Transmission of every pixel from the nearest-bead map (one fused pass).

    Parameters
    ----------
    s, idx : (H, W) ndarray of float32, int32
        From :func:`nearest_bead_map`.
    rad, gain : (M,) ndarray of float32
        Bead radii [px] and relative bead brightness.
    tex : (H, W) ndarray of float32
        Smooth texture field of unit rms.
    texture : float
        Texture amplitude.
    t_bead, t_centre, t_rim, rim_width, t_bg : float
        Profile: ``t_bead + t_centre (1 - s^2) - t_rim exp(-((1 - s)/rim_width)^2)``
        inside a bead, ``t_bg`` outside, with an anti-aliased (1-px box) edge.
    out : (H, W) ndarray of float32
        Output transmission.
    """
    height, width = s.shape
    for i in range(height):
        for j in range(width):
            b = idx[i, j]
            if b < 0:
                out[i, j] = t_bg
                continue
            sij = s[i, j]
            cov = (1.0 - sij) * rad[b] + 0.5
            cov = min(max(cov, 0.0), 1.0)
            sc = min(sij, 1.0)
            q = (1.0 - sc) / rim_width
            tb = t_bead + t_centre * (1.0 - sc * sc) - t_rim * math.exp(-q * q)
            tb *= gain[b] * (1.0 + texture * tex[i, j])
            out[i, j] = cov * tb + (1.0 - cov) * t_bg


def shade_reference(s, idx, rad, gain, tex, texture, t_bead, t_centre, t_rim, rim_width, t_bg):
    """Plain-NumPy reference of :func:`shade`; returns the transmission."""
    inside = idx >= 0
    b = np.maximum(idx, 0)
    cov = np.clip((1.0 - s) * rad[b] + 0.5, 0.0, 1.0)
    sc = np.minimum(s, 1.0)
    tb = t_bead + t_centre * (1.0 - sc * sc) - t_rim * np.exp(-np.square((1.0 - sc) / rim_width))
    tb = tb * gain[b] * (1.0 + texture * tex)
    return np.where(inside, cov * tb + (1.0 - cov) * t_bg, t_bg).astype(np.float32)


@numba.njit(cache=True)
def expose(trans, noise, gx, gy, vig, photons, read_noise, dn_per_e, offset,
           out):  # pragma: no cover - jitted
    """Camera: illumination, shot and read noise, gain and offset, 16-bit clipping.

    Parameters
    ----------
    trans : (H, W) ndarray of float32
        Transmission (after blur).
    noise : (H, W) ndarray of float32
        Standard normal draws, one per pixel.
    gx, gy, vig : float
        Illumination ``(1 + gx x + gy y)(1 - vig (x^2 + y^2))``, ``x, y`` [px] from the
        image centre.
    photons, read_noise, dn_per_e, offset : float
        Electrons at unit illumination, read noise [e rms], gain [DN/e], black level [DN].
    out : (H, W) ndarray of uint16
    """
    height, width = trans.shape
    yc = 0.5 * (height - 1)
    xc = 0.5 * (width - 1)
    rn2 = read_noise * read_noise
    for i in range(height):
        y = i - yc
        for j in range(width):
            x = j - xc
            illum = (1.0 + gx * x + gy * y) * (1.0 - vig * (x * x + y * y))
            e = trans[i, j] * illum * photons
            # Shot noise in its Gaussian limit (counts >> 10 here) plus read noise.
            e += math.sqrt(max(e, 0.0) + rn2) * noise[i, j]
            dn = math.floor(e * dn_per_e + offset + 0.5)
            out[i, j] = min(max(dn, 0.0), 65535.0)


def expose_reference(trans, noise, gx, gy, vig, photons, read_noise, dn_per_e, offset):
    """Plain-NumPy reference of :func:`expose`; returns the uint16 image."""
    height, width = trans.shape
    y = (np.arange(height) - 0.5 * (height - 1))[:, None]
    x = (np.arange(width) - 0.5 * (width - 1))[None, :]
    illum = (1.0 + gx * x + gy * y) * (1.0 - vig * (x * x + y * y))
    e = trans.astype(float) * illum * photons
    e = e + np.sqrt(np.maximum(e, 0.0) + read_noise ** 2) * noise
    return np.clip(np.floor(e * dn_per_e + offset + 0.5), 0, 65535).astype(np.uint16)
