"""Plain-NumPy references of the kernels in ``dem._kernels`` (slow, for tests only).

Written from model.md sections 3-4 directly, vectorised over pairs, with no shared code
with the kernels, so that a test comparing the two checks the kernels' algebra.
"""

from __future__ import annotations

import numpy as np

__all__ = ["pair_forces", "net_forces", "overlaps", "stiffness_bound", "prox_step",
           "gradient_mapping", "proximal_descent"]


def _geometry(pos, radii, pairs):
    i, j = pairs[:, 0], pairs[:, 1]
    rvec = pos[i] - pos[j]
    d = np.linalg.norm(rvec, axis=1)
    delta = radii[i] + radii[j] - d
    reff = radii[i] * radii[j] / (radii[i] + radii[j])
    return i, j, rvec, d, delta, reff


def pair_forces(pos, radii, pairs, bonded, delta_eq):
    """Force (positive repulsive) and energy of each pair, ``(P,), (P,)``."""
    _, _, _, _, delta, reff = _geometry(pos, radii, pairs)
    dp = np.clip(delta, 0.0, None)
    hertz = np.sqrt(reff) * dp ** 1.5 / delta_eq          # (3/4) K sqrt(R) delta^1.5, reduced
    capillary = np.where(bonded, np.sqrt(reff * dp), 0.0)  # 2 pi gamma a, reduced
    force = hertz - capillary
    energy = np.sqrt(reff) * (0.4 * dp ** 2.5 / delta_eq
                              - np.where(bonded, (2.0 / 3.0) * dp ** 1.5, 0.0))
    return force, energy


def net_forces(pos, radii, pairs, bonded, delta_eq):
    """Net pair force on each bead, ``(M, 2)``."""
    i, j, rvec, d, _, _ = _geometry(pos, radii, pairs)
    f, _ = pair_forces(pos, radii, pairs, bonded, delta_eq)
    fvec = (f / np.where(d > 0, d, 1.0))[:, None] * rvec
    out = np.zeros_like(pos)
    np.add.at(out, i, fvec)
    np.add.at(out, j, -fvec)
    return out


def overlaps(pos, radii, pairs):
    """``R_i + R_j - d`` per pair."""
    return _geometry(pos, radii, pairs)[4]


def stiffness_bound(pos, radii, pairs, bonded, delta_eq):
    """Per-bead bounds ``D_i`` of ``dem._kernels.stiffness_bound`` (see there), ``(M,)``.

    Twice the largest eigenvalue of each bead's summed 2x2 blocks ``k n n^T + (|F|/d)
    (I - n n^T)``, taken with ``numpy.linalg.eigvalsh``.
    """
    i, j, rvec, d, delta, reff = _geometry(pos, radii, pairs)
    dp = np.clip(delta, 1e-300, None)
    k_b = np.sqrt(reff) * (1.5 * np.sqrt(dp) / delta_eq - 0.5 / np.sqrt(dp))
    k_h = np.sqrt(reff) * 1.5 * np.sqrt(dp) / delta_eq
    f, _ = pair_forces(pos, radii, pairs, bonded, delta_eq)
    k_n = np.where(delta > 0, np.where(bonded, k_b, k_h), 0.0)
    k_n = np.maximum(k_n, np.sqrt(reff / delta_eq))
    k_t = np.where((delta > 0) & (d > 0), np.abs(f) / np.where(d > 0, d, 1.0), 0.0)
    on = bonded | (delta > 0)  # a non-bonded pair apart adds nothing
    n = rvec / np.where(d > 0, d, 1.0)[:, None]
    blocks = (k_t[:, None, None] * np.eye(2)
              + (k_n - k_t)[:, None, None] * n[:, :, None] * n[:, None, :])
    # coincident centres: no direction, so the block's norm in every direction
    blocks[d == 0] = np.maximum(k_n, k_t)[d == 0, None, None] * np.eye(2)
    blocks[~on] = 0.0
    a = np.zeros((len(pos), 2, 2))
    np.add.at(a, i, blocks)
    np.add.at(a, j, blocks)
    return 2.0 * np.linalg.eigvalsh(a)[:, 1]


def prox_step(y, x0, force, step, f_fr):
    """Gradient step then vector soft-threshold of the displacement from ``x0``.

    ``step``: scalar or ``(M,)`` per-bead steps.
    """
    step = np.broadcast_to(np.asarray(step, dtype=float), (len(y),))[:, None]
    v = y + step * force - x0
    nv = np.linalg.norm(v, axis=1, keepdims=True)
    thr = step * f_fr
    scale = np.where(nv > thr, 1.0 - thr / np.where(nv > 0, nv, 1.0), 0.0)
    return x0 + v * scale


def gradient_mapping(pos, x0, radii, pairs, bonded, delta_eq, f_fr, step):
    """``(x - prox(x + t F)) / t`` per bead, ``(M, 2)``."""
    force = net_forces(pos, radii, pairs, bonded, delta_eq)
    step = np.broadcast_to(np.asarray(step, dtype=float), (len(pos),))[:, None]
    return (pos - prox_step(pos, x0, force, step[:, 0], f_fr)) / step


def proximal_descent(x, x0, radii, pairs, bonded, delta_eq, f_fr, step, *, tol=1e-8,
                     max_iter=100_000):
    """Plain proximal gradient descent; returns ``(x, iterations, converged)``."""
    x = np.array(x, dtype=float)
    for it in range(1, max_iter + 1):
        force = net_forces(x, radii, pairs, bonded, delta_eq)
        xn = prox_step(x, x0, force, step, f_fr)
        g = (np.linalg.norm(x - xn, axis=1) / step).max() if len(x) else 0.0
        x = xn
        if g < tol:
            return x, it, True
    return x, max_iter, False
